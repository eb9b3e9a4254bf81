"""The vessel network model: nodes, vessels, walls, stenoses and boundary conditions (CGS).

A network is any directed graph of vessels between nodes: any number of vessels may meet at a node,
entering or leaving, loops are allowed, and there may be several inlets. The direction of a vessel
(`from_node` -> `to_node`) only fixes where x = 0 is and the sign of q; flow may go either way.

Every block declares its parameters (`*_SPEC`, with units and defaults) and `from_dict` rejects
unknown keys naming the block. Topology is checked once by `Network.validate`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Mapping

import numpy as np

from .errors import InputError
from .params import Param, parse_block
from .physics import wall as wall_law
from .units import MMHG_DYN_CM2

# Shared ranges and their reasons (physics/wall.py: the tree's outlets use them too)
EH_WHY, RADIUS_CM, RADIUS_WHY = wall_law.EH_WHY, wall_law.RADIUS_CM, wall_law.RADIUS_WHY

# --------------------------------------------------------------------------------------------
# Blood
BLOOD_SPEC = (
    Param(name="density_g_cm3", unit="g/cm^3", default=1.06, check="positive", range=(0.9, 1.2),
          why="plasma 1.025, whole blood 1.04-1.07 at any haematocrit, water 1.0, the water-glycerol blood "
              "analogues of flow phantoms about 1.1",
          doc="blood density rho (thesis 2.3)"),
    Param(name="viscosity_g_cm_s", unit="g/(cm s)", default=0.0488, check="positive", range=(1.0e-6, 10.0),
          why="blood 0.03-0.05, plasma 0.012, water 0.01; down to 1e-6 for the practically inviscid fluid of wave "
              "tests, up to 10: the Womersley-number-0.5 test fluid is 2.1",
          doc="dynamic viscosity mu; default gives nu = 0.046 cm^2/s (Olufsen 2000)"),
)


_BLOOD = {p.name: p.default for p in BLOOD_SPEC}  # the dataclasses take their defaults from the SPECs


@dataclass(frozen=True, kw_only=True)
class Blood:
    density_g_cm3: float = _BLOOD["density_g_cm3"]
    viscosity_g_cm_s: float = _BLOOD["viscosity_g_cm_s"]

    @property
    def nu_cm2_s(self) -> float:
        return self.viscosity_g_cm_s / self.density_g_cm3

    @classmethod
    def from_dict(cls, d: Mapping, *, source=None) -> "Blood":
        return cls(**parse_block("blood", BLOOD_SPEC, d, source=source))


# --------------------------------------------------------------------------------------------
# Wall
WALL_SPEC = (
    Param(name="law", unit="-", default="olufsen", kind=str, choices=wall_law.LAWS,
          doc="tube law: 'olufsen' p-p0=f(1-sqrt(A0/A)) (thesis 2.10) or 'sqrt' p-p0=f(sqrt(A/A0)-1) "
              "(Formaggia/Alastruey/openBF); f = (4/3) E h / r0"),
    Param(name="stiffness", unit="-", default="olufsen_fit", kind=str, choices=wall_law.STIFFNESS_MODELS,
          doc="how E h / r0 is found: 'olufsen_fit' k1 exp(k2 r0) + k3; 'constant_Eh' from E_dyn_cm2 and "
              "h_cm; 'openbf_thickness' E_dyn_cm2 with h = r0 (0.2802 exp(-505.3 r0[m]) + 0.1324 exp(-11.14 r0[m]))"),
    Param(name="k1_dyn_cm2", unit="dyn/cm^2", default=wall_law.OLUFSEN_K1_DYN_CM2, range=(0.0, 1.0e9), why=EH_WHY,
          doc="Olufsen fit k1"),
    Param(name="k2_per_cm", unit="1/cm", default=wall_law.OLUFSEN_K2_PER_CM, range=(-1000.0, 0.0),
          why="E h / r0 falls with the radius, Olufsen 2000: -22.53; at -1000 the k1 term is gone within 50 um",
          doc="Olufsen fit k2"),
    Param(name="k3_dyn_cm2", unit="dyn/cm^2", default=wall_law.OLUFSEN_K3_DYN_CM2, range=(0.0, 1.0e9), why=EH_WHY,
          doc="Olufsen fit k3"),
    Param(name="E_dyn_cm2", unit="dyn/cm^2", default=None, range=(1.0e4, 1.0e9),
          why="arterial walls are 0.1-10 MPa = 1e6-1e8 dyn/cm^2, the openBF networks' 0.2-1.6 MPa; from 1 kPa, a "
              "collapsible tube, to 100 MPa, beyond calcified tissue",
          doc="Young's modulus (constant_Eh, openbf_thickness)"),
    Param(name="h_cm", unit="cm", default=None, range=(1.0e-4, 1.0),
          why="cerebral arteries 0.02-0.05 cm, the aorta about 0.2 cm; 1 um to 1 cm",
          doc="wall thickness (constant_Eh)"),
)


_WALL = {p.name: p.default for p in WALL_SPEC}


@dataclass(frozen=True, kw_only=True)
class Wall:
    law: str = _WALL["law"]
    stiffness: str = _WALL["stiffness"]
    k1_dyn_cm2: float = _WALL["k1_dyn_cm2"]
    k2_per_cm: float = _WALL["k2_per_cm"]
    k3_dyn_cm2: float = _WALL["k3_dyn_cm2"]
    E_dyn_cm2: float | None = _WALL["E_dyn_cm2"]
    h_cm: float | None = _WALL["h_cm"]

    @classmethod
    def from_dict(cls, d: Mapping, *, source=None, block="wall") -> "Wall":
        v = parse_block(block, WALL_SPEC, d, source=source)
        if v["stiffness"] in ("constant_Eh", "openbf_thickness"):
            if v["E_dyn_cm2"] is None or not v["E_dyn_cm2"] > 0:
                raise InputError(f"stiffness '{v['stiffness']}' needs a positive E_dyn_cm2", source=source,
                                 field=f"{block}.E_dyn_cm2")
        if v["stiffness"] == "constant_Eh" and (v["h_cm"] is None or not v["h_cm"] > 0):
            raise InputError("stiffness 'constant_Eh' needs a positive h_cm", source=source, field=f"{block}.h_cm")
        return cls(**v)

    def f_dyn_cm2(self, r0_cm):
        """(4/3) E h / r0 at undeformed radius r0 (array or float)."""
        return wall_law.stiffness_f(self, r0_cm)

    def df_dr0(self, r0_cm):
        return wall_law.stiffness_df_dr0(self, r0_cm)


# --------------------------------------------------------------------------------------------
# Friction
FRICTION_SPEC = (
    Param(name="profile", unit="-", default="boundary_layer", kind=str, choices=("boundary_layer", "power_law"),
          doc="velocity profile for wall friction: thesis boundary layer -2 pi nu q r/(delta A) or power law "
              "-2 (gamma+2) pi nu q / A"),
    Param(name="gamma", unit="-", default=9.0, check="positive", range=(1.0, 100.0),
          why="2 is Poiseuille's parabola, 9 the blunt profile of Alastruey/openBF; below 1 the profile would be "
              "more peaked than a parabola, above 100 it is a plug",
          doc="power-law exponent (2 = Poiseuille)"),
    Param(name="delta_cm", unit="cm", default=None, range=(1.0e-4, 10.0),
          why="sqrt(nu T / (2 pi)) is 0.09 cm for blood at 1.1 s; 10 cm is wider than any artery",
          doc="boundary-layer thickness; default sqrt(nu T / (2 pi)) with T the inflow period"),
)


_FRICTION = {p.name: p.default for p in FRICTION_SPEC}


@dataclass(frozen=True, kw_only=True)
class Friction:
    profile: str = _FRICTION["profile"]
    gamma: float = _FRICTION["gamma"]
    delta_cm: float | None = _FRICTION["delta_cm"]

    @classmethod
    def from_dict(cls, d: Mapping, *, source=None, block="friction") -> "Friction":
        v = parse_block(block, FRICTION_SPEC, d, source=source)
        if v["delta_cm"] is not None and not v["delta_cm"] > 0:
            raise InputError("must be positive", source=source, field=f"{block}.delta_cm")
        return cls(**v)


# --------------------------------------------------------------------------------------------
# Stenosis
STENOSIS_SPEC = (
    Param(name="at", unit="-", default="inlet", kind=str,
          doc="'inlet' (at the junction into the vessel, thesis (6.3)/(6.5)), 'outlet', or 'interior'"),
    Param(name="position_fraction", unit="-", default=0.5, check="unit_interval",
          doc="for 'interior': centre of the lesion as a fraction of the vessel length from its from-node"),
    Param(name="area_reduction", unit="-", check="fraction", doc="1 - As/Ap, 0 <= s < 1"),
    Param(name="length_fraction", unit="-", default=0.25, check="unit_interval",
          doc="lesion length Ls as a fraction of the vessel length (thesis 6.4: 25 %)"),
    Param(name="Kt", unit="-", default=1.52, check="nonnegative", range=(0.0, 20.0),
          why="Young and Tsai 1973 measured 1.52 on their models; 20 is more than ten times that",
          doc="turbulent loss coefficient (Young-Tsai)"),
    Param(name="Ku", unit="-", default=1.2, check="nonnegative", range=(0.0, 20.0),
          why="Young and Tsai 1973 measured 1.2; 20 is more than ten times that",
          doc="inertance coefficient (Young-Tsai)"),
)


_STENOSIS = {p.name: p.default for p in STENOSIS_SPEC}


@dataclass(frozen=True, kw_only=True)
class Stenosis:
    area_reduction: float
    at: str = _STENOSIS["at"]
    position_fraction: float = _STENOSIS["position_fraction"]
    length_fraction: float = _STENOSIS["length_fraction"]
    Kt: float = _STENOSIS["Kt"]
    Ku: float = _STENOSIS["Ku"]

    @classmethod
    def from_dict(cls, d: Mapping, *, source=None, block="stenosis") -> "Stenosis":
        v = parse_block(block, STENOSIS_SPEC, d, source=source)
        if v["at"] not in ("inlet", "outlet", "interior"):
            raise InputError(f"got {v['at']!r}; accepted: inlet, outlet, interior", source=source, field=f"{block}.at")
        return cls(**v)


# --------------------------------------------------------------------------------------------
# Vessel
VESSEL_SPEC = (
    Param(name="name", unit="-", kind=str, doc="unique vessel name"),
    Param(name="from", unit="-", kind=str, doc="node id at x = 0"),
    Param(name="to", unit="-", kind=str, doc="node id at x = L"),
    Param(name="length_cm", unit="cm", check="positive", range=(1.0e-3, 300.0),
          why="from 10 um, far below the 0.2-1 mm voxels of clinical angiography, to 3 m, twice an adult's longest "
              "arterial path, heart to foot",
          doc="centerline length L"),
    Param(name="r_proximal_cm", unit="cm", check="positive", range=RADIUS_CM, why=RADIUS_WHY,
          doc="undeformed radius at x = 0"),
    Param(name="r_distal_cm", unit="cm", default=None, check="positive", range=RADIUS_CM, why=RADIUS_WHY,
          doc="undeformed radius at x = L (default: r_proximal)"),
    Param(name="taper", unit="-", default="exponential", kind=str, choices=("exponential", "linear"),
          doc="radius profile: r0(x) = r_p exp(-k x), k = ln(r_p/r_d)/L (thesis 2.11), or linear"),
    Param(name="label", unit="-", default="", kind=str, doc="anatomical label (e.g. R-MCA)"),
    Param(name="p0_dyn_cm2", unit="dyn/cm^2", default=0.0, range=(-50.0 * MMHG_DYN_CM2, 300.0 * MMHG_DYN_CM2),
          why="-50 to 300 mmHg: the pressure at which the radius was measured, 0 in the thesis, a mean arterial "
              "pressure such as the openBF networks' 75 mmHg",
          doc="reference pressure at which A = A0"),
    Param(name="wall", unit="-", default=None, kind=dict, doc="wall block (see Wall); default: case wall"),
    Param(name="friction", unit="-", default=None, kind=dict, doc="friction block; default: case friction"),
    Param(name="stenoses", unit="-", default=(), kind=list, doc="list of stenosis blocks"),
    Param(name="n_nodes", unit="-", default=None, doc="grid nodes on this vessel (default from solver dz_cm)"),
)


@dataclass(frozen=True, kw_only=True)
class Vessel:
    name: str
    from_node: str
    to_node: str
    length_cm: float
    r_proximal_cm: float
    r_distal_cm: float
    wall: Wall
    friction: Friction
    taper: str = "exponential"
    label: str = ""
    p0_dyn_cm2: float = 0.0
    stenoses: tuple[Stenosis, ...] = ()
    n_nodes: int | None = None

    @property
    def taper_k_per_cm(self) -> float:
        """k of r0(x) = r_p exp(-k x), (2.11b) with the sign that makes k > 0 for narrowing."""
        return math.log(self.r_proximal_cm / self.r_distal_cm) / self.length_cm

    def r0_cm(self, x_cm):
        """Undeformed radius at x (array-friendly)."""
        x = np.asarray(x_cm, dtype=float)
        if self.taper == "exponential":
            return self.r_proximal_cm * np.exp(-self.taper_k_per_cm * x)
        return self.r_proximal_cm + (self.r_distal_cm - self.r_proximal_cm) * x / self.length_cm

    def dr0_dx(self, x_cm):
        x = np.asarray(x_cm, dtype=float)
        if self.taper == "exponential":
            return -self.taper_k_per_cm * self.r0_cm(x)
        return np.full_like(x, (self.r_distal_cm - self.r_proximal_cm) / self.length_cm)

    @classmethod
    def from_dict(cls, d: Mapping, *, default_wall: Wall, default_friction: Friction, source=None) -> "Vessel":
        name = d.get("name", "?") if isinstance(d, Mapping) else "?"
        block = f"vessels[{name}]"
        v = parse_block(block, VESSEL_SPEC, d, source=source)
        rd = v["r_distal_cm"] if v["r_distal_cm"] is not None else v["r_proximal_cm"]
        if not (isinstance(rd, (int, float)) and rd > 0):
            raise InputError(f"must be positive (cm), got {rd!r}", source=source, field=f"{block}.r_distal_cm")
        wall = Wall.from_dict(v["wall"], source=source, block=f"{block}.wall") if v["wall"] is not None else default_wall
        fr = (Friction.from_dict(v["friction"], source=source, block=f"{block}.friction")
              if v["friction"] is not None else default_friction)
        sten = tuple(
            Stenosis.from_dict(s, source=source, block=f"{block}.stenoses[{i}]") for i, s in enumerate(v["stenoses"])
        )
        n_nodes = v["n_nodes"]
        if n_nodes is not None and (int(n_nodes) != n_nodes or n_nodes < 3):
            raise InputError("must be a whole number >= 3", source=source, field=f"{block}.n_nodes")
        return cls(
            name=v["name"], from_node=v["from"], to_node=v["to"], length_cm=v["length_cm"],
            r_proximal_cm=v["r_proximal_cm"], r_distal_cm=float(rd), taper=v["taper"], label=v["label"],
            p0_dyn_cm2=v["p0_dyn_cm2"], wall=wall, friction=fr, stenoses=sten,
            n_nodes=None if n_nodes is None else int(n_nodes),
        )

    def to_dict(self) -> dict:
        d = {
            "name": self.name, "from": self.from_node, "to": self.to_node, "length_cm": self.length_cm,
            "r_proximal_cm": self.r_proximal_cm, "r_distal_cm": self.r_distal_cm, "taper": self.taper,
            "label": self.label, "p0_dyn_cm2": self.p0_dyn_cm2,
            "wall": {k: getattr(self.wall, k) for k in [p.name for p in WALL_SPEC]},
            "friction": {k: getattr(self.friction, k) for k in [p.name for p in FRICTION_SPEC]},
            "stenoses": [{k: getattr(s, k) for k in [p.name for p in STENOSIS_SPEC]} for s in self.stenoses],
        }
        if self.n_nodes is not None:
            d["n_nodes"] = self.n_nodes
        return d


@dataclass(frozen=True, kw_only=True)
class Network:
    """Vessels plus the node ids they connect. Node kinds are derived from the boundary conditions."""

    vessels: tuple[Vessel, ...]
    node_xyz_mm: Mapping[str, tuple[float, float, float]] = field(default_factory=dict)

    @property
    def nodes(self) -> list[str]:
        seen: dict[str, None] = {}
        for v in self.vessels:
            seen.setdefault(v.from_node, None)
            seen.setdefault(v.to_node, None)
        return list(seen)

    def vessel(self, name: str) -> Vessel:
        for v in self.vessels:
            if v.name == name:
                return v
        raise KeyError(name)

    def incidence(self) -> dict[str, list[tuple[int, int]]]:
        """node -> [(vessel index, end)] with end 0 = the vessel's x = 0, 1 = its x = L."""
        inc: dict[str, list[tuple[int, int]]] = {n: [] for n in self.nodes}
        for i, v in enumerate(self.vessels):
            inc[v.from_node].append((i, 0))
            inc[v.to_node].append((i, 1))
        return inc
