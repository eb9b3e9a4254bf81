"""The geometry stage's typed records: a measured vessel, a node, and the measured network they form.

Every input (label map, surface, centerline files, SWC tree) ends in a `MeasuredNetwork`: its
`nodes` (`NetworkNode`) and `vessels` (`MeasuredVessel`), each vessel carrying its measures (the
columns of vessels.csv and network.json) and, beside them, the arrays they were measured from (the
centerline, the radius profiles, the junction trims). The arrays are what the QC figures, the tests
and `network.json`'s `centerline_mm` use; the stage writes the measures through
`MeasuredNetwork.network_rows()` (the public fields only, docs/contracts.md). docs/geometry.md
"Records" describes the fields.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np

#: node kinds of network.json (io/network_json.NODE_KINDS)
INLET, OUTLET, JUNCTION = "inlet", "outlet", "junction"


@dataclass
class NetworkNode:
    """A node of the measured network: id ("n1", "s2n3", ...), kind (inlet, outlet, junction) and its
    position xyz_mm (LPS mm; an SWC tree: the file's frame, mm)."""

    id: str
    kind: str
    xyz_mm: tuple[float, float, float]

    def row(self) -> dict:
        """The node as network.json writes it (io/network_json.network_dict)."""
        return {"id": self.id, "kind": self.kind, "xyz_mm": list(self.xyz_mm)}


@dataclass
class MeasuredVessel:
    """One vessel, oriented away from the nearest inlet (path length), with its measures and the
    arrays they were measured from.

    Measures (written to vessels.csv and network.json):

    * ``length_mm``: arc length of the centerline, mm;
    * ``r_proximal_mm``, ``r_distal_mm``: r(0) and r(L) of the taper r(x) = r_p exp(-k x) (thesis
      eq. 2.11), mm; ``taper_k_per_cm`` = k = ln(r_p / r_d) / L, 1/cm;
    * ``r_mean_mm``: mean radius of the measured part, mm; ``r_median_mm``: its median (the robust
      radius the radius QC uses), mm; ``r_inscribed_mean_mm``: mean maximum-inscribed-sphere radius
      of the measured part, mm (None where no surface section was measured: SWC trees);
    * ``tortuosity``: L / chord - 1 (VMTK's definition), dimensionless;
    * ``source``: the input kind ("labelmap+vmtk", "surface+vmtk", "centerlines", "swc", ...);
    * ``territory``: the anatomy.TERRITORIES name of an SWC vessel, "" for none (None: not an SWC tree);
    * ``qc_flags``: the radius QC codes joined by ';' (geometry/radius_qc.py), "" = plausible.

    Arrays and bookkeeping (not written, except the centerline as network.json `centerline_mm`):

    * ``centerline_mm``: (n, 3) points from `from_node` to `to_node`, LPS mm (an SWC tree: file frame);
    * ``radius_mm``: (n,) radius profile the taper was fitted to, mm: the cross-section radius
      (sqrt(area / pi)) where a surface was sectioned, else the inscribed-sphere radius; an SWC tree:
      the tree's radii at ``radius_x_mm``;
    * ``radius_x_mm``: (m,) arc length of each ``radius_mm`` value from the vessel's start, mm (None:
      one value per centerline point);
    * ``inscribed_radius_mm``: (n,) maximum-inscribed-sphere radius per centerline point, mm (None for
      SWC trees);
    * ``trim_mm``: (start, end) length left out of the radius measurement at each end (junction
      regions, closed ends; measure.py), mm;
    * ``measured_mm``: length of the measured part, mm (0: the vessel lies within its junction regions);
    * ``profile_ratio``: 95th over 5th percentile of the measured radii, dimensionless (1 = constant);
    * ``dist_mm``: path length from the nearest inlet to `from_node`, mm (naming and sorting);
    * ``system``: index of the separate system of a label map the vessel belongs to (0 = the largest);
    * ``radius_fit``: how an SWC vessel's radii were fitted ("fit", "constant", "median"; "" otherwise);
    * ``type_code``: the SWC type code of the vessel (None otherwise).
    """

    from_node: str
    to_node: str
    length_mm: float
    r_proximal_mm: float
    r_distal_mm: float
    taper_k_per_cm: float
    r_mean_mm: float
    r_median_mm: float
    tortuosity: float
    source: str
    centerline_mm: np.ndarray
    radius_mm: np.ndarray
    name: str = ""
    label: str = ""
    r_inscribed_mean_mm: float | None = None
    territory: str | None = None
    qc_flags: str = ""
    radius_x_mm: np.ndarray | None = None
    inscribed_radius_mm: np.ndarray | None = None
    trim_mm: tuple[float, float] = (0.0, 0.0)
    measured_mm: float = 0.0
    profile_ratio: float = 1.0
    dist_mm: float = 0.0
    system: int = 0
    radius_fit: str = ""
    type_code: int | None = None

    def row(self) -> dict:
        """The vessel as network.json and vessels.csv take it (io/network_json.network_dict rounds and
        orders the fields): the measures, and the centerline as `centerline_mm`."""
        d = {"name": self.name, "label": self.label, "from": self.from_node, "to": self.to_node,
             "length_mm": self.length_mm, "r_proximal_mm": self.r_proximal_mm, "r_distal_mm": self.r_distal_mm,
             "taper_k_per_cm": self.taper_k_per_cm, "source": self.source, "r_mean_mm": self.r_mean_mm,
             "r_median_mm": self.r_median_mm, "tortuosity": self.tortuosity, "qc_flags": self.qc_flags,
             "centerline_mm": self.centerline_mm}
        if self.r_inscribed_mean_mm is not None:
            d["r_inscribed_mean_mm"] = self.r_inscribed_mean_mm
        if self.territory is not None:
            d["territory"] = self.territory
        return d


@dataclass
class MeasuredNetwork:
    """What the geometry stage measured from one input: nodes, vessels, the warnings given, the time
    each step took (s), the surface for the QC render (vtkPolyData, or None) and what the log and the
    QC figure report (`info`: genus, loop-closure runs, coordinates, SWC inlets and frame, ...)."""

    nodes: list[NetworkNode] = field(default_factory=list)
    vessels: list[MeasuredVessel] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    timings: dict[str, float] = field(default_factory=dict)
    surface: object = None
    info: dict = field(default_factory=dict)

    def warn(self, msg: str) -> None:
        """Record a warning for network.json and give it as a Python warning."""
        self.warnings.append(msg)
        warnings.warn(msg, stacklevel=3)

    def node_rows(self) -> list[dict]:
        return [n.row() for n in self.nodes]

    def vessel_rows(self) -> list[dict]:
        return [v.row() for v in self.vessels]


def quiet_vtk() -> None:
    """VTK and VMTK print warnings to stderr (degenerate triangles, Delaunay quality); the stage
    reports what matters itself."""
    try:
        import vtk  # deferred: VTK takes a second to import; only the stages that run VTK need it

        vtk.vtkObject.GlobalWarningDisplayOff()
    except ImportError:  # pragma: no cover - vtk is a dependency of the stage
        pass
