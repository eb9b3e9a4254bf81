"""Geometry stage: a patient's segmentation (label map, surface) or centerlines -> labelled vessel network.

``run_geometry(input, out_dir)`` writes ``network.json``, ``vessels.csv``, ``variant.json`` (the circle's
variant in TopCoW's schema, anatomy/variant.py) and ``qc.png`` into out_dir (docs/contracts.md).
Everything is computed before anything is written, and each file is written to a temporary name and
renamed, so bad input leaves no partial output. See docs/geometry.md.
"""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import NamedTuple

from ..anatomy.variant import CircleVariant, variant_of_labelmap, variant_of_network
from ..errors import InputError
from ..io.centerlines import read_centerline_polydata, read_markups_curves, read_properties_table
from ..io.labelmap import is_labelmap_path, read_labelmap
from ..io.network_json import network_dict, read_network, read_network_spec, write_network
from ..io.surface import read_surface
from ..io.swc import read_swc
from ..io.variant_json import write_variant
from ..io.vessel_table import NetworkSpec
from ..io.yamlfile import read_yaml
from ..layout import VARIANT_FILE
from ..params import Param, parse_block
from . import pipeline
from .qc import network_schematic_png, render_qc
from .records import MeasuredNetwork, quiet_vtk
from .swc import from_swc, qc_png

__all__ = ["run_geometry", "extract", "extract_all", "Extraction"]

#: patient.yaml `geometry_options` (docs/geometry.md); written under `geometry:` itself, `input` names the file
GEOMETRY_OPTIONS_SPEC = (
    Param(name="input", unit="-", default=None, kind=str,
          doc="the segmentation file, when the options are written under `geometry:` instead of beside it"),
    Param(name="inlets", unit="-", default=None, kind=list,
          doc="inlet ends: TopCoW label names (R-ICA, L-ICA, BA, ...) or [x, y, z] points in LPS mm (each point "
              "belongs to the separate system with the nearest end); default: the ICA and basilar ends, else the "
              "widest end of each system. SWC trees: points in the file's coordinates, each to its nearest end, "
              "or R-ICA/L-ICA/BA among the automatic trunk ends (docs/geometry.md, SWC)"),
    Param(name="names", unit="-", default=None, kind=dict,
          doc="renaming, generated name -> name (e.g. {V1: CCA}); every generated name must exist"),
    Param(name="implausible_radius", unit="-", default="keep", kind=str, choices=("keep", "median"),
          doc="vessels with a radius QC flag (geometry/radius_qc.py): keep = the measured radii, median = r_p = "
              "r_d = their median radius outside the junction regions, k = 0"),
)

# vtk 9.6's numpy_support sets ndarray.shape, which numpy >= 2.5 deprecates; harmless, and not ours to fix
warnings.filterwarnings("ignore", message="Setting the shape on a NumPy array", category=DeprecationWarning)


def _read_patient(patient_yaml) -> dict:
    if patient_yaml is None:
        return {}
    p = Path(patient_yaml)
    d = read_yaml(p) or {}
    if not isinstance(d, dict):
        raise InputError("expected a mapping at the top level", source=str(p))
    # patient.yaml: `geometry: <input file>` and `geometry_options: {...}` (GEOMETRY_OPTIONS_SPEC)
    g = d.get("geometry_options") or {}
    fld = "geometry_options"
    if isinstance(d.get("geometry"), dict):  # options written under `geometry:` itself
        g, fld = d["geometry"], "geometry"
    opts = parse_block(fld, GEOMETRY_OPTIONS_SPEC, g, source=str(p))
    names = opts["names"]
    if names is not None and not all(isinstance(k, str) and isinstance(v, str) for k, v in names.items()):
        raise InputError("expected a mapping generated-name -> name (text)", source=str(p), field=f"{fld}.names")
    return {"inlets": opts["inlets"], "names": opts["names"], "implausible_radius": opts["implausible_radius"],
            "patient": d.get("id") or d.get("patient"), "yaml": str(p)}


def _is_table(path: Path) -> str | None:
    if path.suffix.lower() not in (".csv", ".tsv", ".txt"):
        return None
    if path.stat().st_size == 0:
        raise InputError("the file is empty (0 bytes)", source=str(path))
    head = path.read_text().splitlines()[0] if path.read_text().strip() else ""
    cols = {c.strip() for c in head.replace("\t", ",").split(",")}
    if {"Radius", "Length"} <= cols:
        return "slicer_table"
    if {"name", "from", "to", "length_mm", "r_proximal_mm"} <= cols:
        return "vessel_table"
    raise InputError(f"a table with columns {sorted(cols)} is neither a vessel table (name, from, to, length_mm, "
                     "r_proximal_mm, ...) nor a Slicer centerline properties table (Radius, Length, ...)",
                     source=str(path))


class Extraction(NamedTuple):
    """What the geometry stage computes from an input before it writes anything: the network dict
    (network.json's content), the MeasuredNetwork (None for an input that is a network already:
    network.json, a vessel table, a Slicer properties table) and the circle's variant."""

    network: dict
    measured: MeasuredNetwork | None
    variant: CircleVariant


def extract(input_path, *, patient_yaml=None) -> tuple[dict, MeasuredNetwork | None]:
    """Read any accepted input and return (network dict, the MeasuredNetwork, or None for an input that
    is a network already: network.json, a vessel table, a Slicer properties table)."""
    found = extract_all(input_path, patient_yaml=patient_yaml)
    return found.network, found.measured


def extract_all(input_path, *, patient_yaml=None) -> Extraction:
    """`extract` with the circle's variant: TopCoW's criteria on the voxels of a label map
    (variant_of_labelmap), on the vessels of the extracted network for every other input
    (variant_of_network)."""
    quiet_vtk()
    path = Path(input_path)
    cfg = _read_patient(patient_yaml)
    if not path.exists():
        raise InputError("file not found", source=str(path))
    name = path.name.lower()
    res = variant = None
    if path.is_dir() or name.endswith(".mrk.json"):
        paths = read_markups_curves(path)
        res = pipeline.from_centerlines(paths, source=str(path), src_tag="slicer_curves", cfg=cfg)
    elif is_labelmap_path(path):
        lm = read_labelmap(path)
        variant = variant_of_labelmap(lm.labels)
        res = pipeline.from_labelmap(lm, cfg=cfg)
    elif name.endswith(".swc"):
        res = from_swc(read_swc(path), cfg=cfg)
    elif name.endswith(".json"):
        net = read_network(path)
    elif (kind := _is_table(path)) is not None:
        if kind == "slicer_table":
            net = read_properties_table(path)
        else:
            nodes, vessels = read_network_spec(path, kind="vessel_table").network_rows()
            net = network_dict(nodes, vessels, source=path.name)
    elif path.suffix.lower() in (".vtp", ".vtk") and _has_lines_only(path):
        paths = read_centerline_polydata(path)
        res = pipeline.from_centerlines(paths, source=str(path), src_tag="centerlines", cfg=cfg)
    else:
        surf = read_surface(path)
        res = pipeline.from_surface(surf, source=str(path), cfg=cfg)
    if res is not None:
        net = network_dict(res.node_rows(), res.vessel_rows(), source=path.name, warnings=res.warnings,
                           patient=cfg.get("patient"),
                           coordinates=res.info.get("coordinates", "LPS mm"), frame=res.info.get("frame"))
    if variant is None:
        variant = variant_of_network(NetworkSpec.from_network_dict(net, source=path.name).vessels)
    return Extraction(net, res, variant)


def _has_lines_only(path: Path) -> bool:
    import vtk  # deferred: VTK takes a second to import; only .vtp/.vtk inputs need it

    if path.stat().st_size == 0:
        raise InputError("the file is empty (0 bytes)", source=str(path))
    r = vtk.vtkXMLPolyDataReader() if path.suffix.lower() == ".vtp" else vtk.vtkPolyDataReader()
    r.SetFileName(str(path))
    r.Update()
    p = r.GetOutput()
    return p is not None and p.GetNumberOfLines() > 0 and p.GetNumberOfPolys() == 0


def run_geometry(input_path, out_dir, *, patient_yaml=None, qc: bool = True) -> None:
    """The `cow-pipeline geometry INPUT --out DIR` stage. Raises InputError for bad input (nothing written)."""
    out_dir = Path(out_dir)
    net, res, variant = extract_all(input_path, patient_yaml=patient_yaml)
    png_problem = None
    if qc:
        _mk(out_dir)
        if res is not None and res.info.get("input") == "swc":  # a tree, no surface: projections by territory
            png_problem = qc_png(res, out_dir / "qc.png", title=Path(input_path).name)
        elif res is not None:
            png_problem = render_qc(res.surface, res.vessels, out_dir / "qc.png")
        else:  # a table: no geometry to draw over, so the figure shows the graph itself
            network_schematic_png(net, out_dir / "qc.png")
    if png_problem:
        warnings.warn(f"{out_dir / 'qc.png'}: {png_problem}; the network is written without it", stacklevel=2)
        net.setdefault("warnings", []).append(png_problem)
    write_variant(variant, out_dir / VARIANT_FILE)
    write_network(net, out_dir)


def _mk(d: Path) -> bool:
    d.mkdir(parents=True, exist_ok=True)
    return True
