"""A result as VTK files for ParaView and 3D Slicer (docs/formats.md, "network.vtp"):

* `network.vtp`: the network drawn along its centerlines, one polyline (one cell) per vessel, a point at
  every probe (waveforms.csv's) and, where the fields were stored, at every solver grid node, with the
  last cycle's per-point statistics: `p_mean_mmHg`, `p_sys_mmHg`, `p_dia_mmHg`, `q_mean_ml_s`, the
  undeformed radius `radius_mm` (r0(x)), `x_cm` along the vessel, `is_probe` and `vessel_id`; the cells
  carry `vessel_id` and the vessel's name `vessel` (a string array), the field data the table
  `vessel_names` (index = vessel_id), `layout`, `coordinates` and `to_lps_matrix`.
* `network_series.pvd` + `network_series/t_<k>.vtp`: the last cycle at the stored times (a ParaView
  collection of .vtp files), per point `p_mmHg`, `q_ml_s` and `a_cm2` (float32, as fields.npz), with the
  same points, cells and static arrays. A .pvd, not one VTKHDF file: pyvista 0.49 reads a .pvd's time
  steps (PVDReader) but not a VTKHDF file's (its HDFReader has no time), and ParaView opens both.

Coordinates (LPS mm, as the geometry stage writes them): a vessel's point at x along it sits at the
arc-length fraction x / L of its `centerline_mm` in network.json, else of the straight line between its
nodes' `xyz_mm` (network.json's, else the case's `Network.node_xyz_mm`). A network with neither (a vessel
table, an openBF model) is drawn in the schematic layout of `schematic_layout` (z = 0, mm), which
`layout` in the field data names.
"""

from __future__ import annotations

import heapq
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..units import MMHG_DYN_CM2
from .atomic import atomic_dir, atomic_path, atomic_write_text
from .network_json import lps_matrix
from .patient_network import read_patient_network, results_folder_of

VTP_NAME = "network.vtp"
SERIES_NAME = "network_series.pvd"
SERIES_DIR = "network_series"  # the .pvd's .vtp files, one per frame
# the series default: a frame at every stored time (the solver's store_dt_s); k: every k-th; 0: no series
SERIES_EVERY = 1
POINT_STATISTICS = ("p_mean_mmHg", "p_sys_mmHg", "p_dia_mmHg", "q_mean_ml_s")
LAYOUT_CENTERLINES = ("centerlines (network.json centerline_mm, else straight between node xyz_mm), in the "
                      "geometry stage's coordinates (field data 'coordinates')")
LAYOUT_SCHEMATIC = ("schematic: x = shortest path length from the inlet along the vessels [mm], y = leaf order "
                    "of the shortest-path tree (20 mm apart), z = 0; straight vessels")
SCHEMATIC_ROW_MM = 20.0


@dataclass(frozen=True)
class PointSamples:
    """The points of the drawing: vessel index and position along it of each point, where its series come
    from (a probe k, or a grid node j of the stored fields), and its statistics over the last cycle."""

    result: object  # the SimulationResult the series are taken from
    vessel: np.ndarray  # (n,) vessel index in case.network.vessels, grouped by vessel, x increasing
    x_cm: np.ndarray  # (n,) cm from the vessel's from-node
    is_probe: np.ndarray  # (n,) 1 where the point is a probe (waveforms.csv's), 0 at a grid node
    index: np.ndarray  # (n,) the probe's index k, or the grid node's j
    stats: dict  # POINT_STATISTICS name -> (n,)

    @property
    def t_s(self) -> np.ndarray:
        """The stored times of the last cycle [s]."""
        return np.asarray(self.result.field_t_s, float)

    def series(self, quantity: str) -> np.ndarray:
        """(n, n_t) series of 'p' [dyn/cm^2], 'q' [ml/s] or 'a' [cm^2] at the stored times: a probe's
        interpolated from its own times as waveforms.csv's, a grid node's from the stored fields."""
        r, t = self.result, self.t_s
        probe = {"p": r.probe_p, "q": r.probe_q, "a": r.probe_a}[quantity]
        out = np.empty((len(self.x_cm), len(t)))
        for i in np.flatnonzero(self.is_probe == 1):
            out[i] = np.interp(t, r.t_s, probe[self.index[i]])
        nodes = np.flatnonzero(self.is_probe == 0)
        if len(nodes):
            fields = {"p": r.field_p, "q": r.field_Q, "a": r.field_A}[quantity]
            out[nodes] = np.asarray(fields, float)[:, self.index[nodes]].T
        return out


def point_samples(result, statistics) -> PointSamples:
    """The solver's grid nodes (with the stored fields, when stored) and the probes, in x order along each
    vessel; a grid node where a probe sits (to 1e-9 cm) is the probe. A probe's statistics are over its
    full series (summary.json's for the midpoint: the same samples and the same `statistics`,
    analysis/metrics.midpoint_statistics, passed in by result.py: io/ does not import analysis/, which
    imports io/); a grid node's over the stored fields."""
    index = {name: i for i, name in enumerate(result.vessel_names)}
    pv = np.array([index[v] for v in result.probe_vessel], dtype=int)
    px = np.asarray(result.probe_x_cm, float)
    rows = [statistics(result.probe_p[k], result.probe_q[k]) for k in range(len(px))]
    vessel, x_cm, is_probe, idx = [pv], [px], [np.ones(len(px), np.uint8)], [np.arange(len(px))]
    if result.field_p is not None and len(result.node_vessel):
        nv, nx = np.asarray(result.node_vessel).astype(int), np.asarray(result.node_x_cm, float)
        probe_at = {(int(v), round(x, 9)) for v, x in zip(pv.tolist(), px.tolist())}
        keep = np.array([(v, round(x, 9)) not in probe_at for v, x in zip(nv.tolist(), nx.tolist())], dtype=bool)
        nodes = np.flatnonzero(keep)
        rows += [statistics(result.field_p[:, j], result.field_Q[:, j]) for j in nodes]
        vessel, x_cm = vessel + [nv[nodes]], x_cm + [nx[nodes]]
        is_probe, idx = is_probe + [np.zeros(len(nodes), np.uint8)], idx + [nodes]
    vessel, x_cm, is_probe, idx = (np.concatenate(a) for a in (vessel, x_cm, is_probe, idx))
    order = np.lexsort((x_cm, vessel))
    stats = {k: np.array([r[k] for r in rows], dtype=float)[order] for k in POINT_STATISTICS}
    return PointSamples(result=result, vessel=vessel[order], x_cm=x_cm[order], is_probe=is_probe[order],
                        index=idx[order], stats=stats)


def result_network(sim_dir: Path) -> dict | None:
    """The network.json of the patient whose result folder is `sim_dir` (results/<patient>/sim/<scenario>/:
    results/<patient>/geometry/network.json, io/patient_network.py), or None."""
    patient_results = results_folder_of(Path(sim_dir))
    return read_patient_network(patient_results) if patient_results is not None else None


# ---- coordinates ----------------------------------------------------------------------------------
def _polyline(value) -> np.ndarray | None:
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        return None
    return a if a.ndim == 2 and a.shape[0] >= 2 and a.shape[1] == 3 and np.isfinite(a).all() else None


def vessel_lines(case, network: dict | None) -> tuple[dict[str, np.ndarray], str]:
    """(vessel name -> (m, 3) polyline from its from-node to its to-node, layout description)."""
    by_name = {v["name"]: v for v in (network or {}).get("vessels", ())}
    xyz = {str(n["id"]): n.get("xyz_mm") for n in (network or {}).get("nodes", ())}
    xyz.update({k: v for k, v in case.network.node_xyz_mm.items() if xyz.get(k) is None})
    lines = {}
    for v in case.network.vessels:
        entry = by_name.get(v.name, {})
        ends = _polyline([xyz.get(str(entry.get("from", v.from_node))), xyz.get(str(entry.get("to", v.to_node)))])
        line = _polyline(entry.get("centerline_mm"))
        if line is not None and ends is not None and (
                np.linalg.norm(line[0] - ends[0]) > np.linalg.norm(line[-1] - ends[0])):
            line = line[::-1]  # drawn from the from-node
        line = line if line is not None else ends
        if line is None:
            return schematic_layout(case), LAYOUT_SCHEMATIC
        lines[v.name] = line
    return lines, LAYOUT_CENTERLINES


def schematic_layout(case) -> dict[str, np.ndarray]:
    """A deterministic 2-D drawing of a network without coordinates (`schematic_node_positions`): every
    vessel a straight line between its nodes, (2, 3) mm."""
    pos = schematic_node_positions(case)
    return {v.name: np.array([pos[v.from_node], pos[v.to_node]]) for v in case.network.vessels}


def schematic_node_positions(case) -> dict[str, np.ndarray]:
    """Each node of a network without coordinates at x = its shortest path length from the inlets (vessel
    lengths, mm), y = minus the mean leaf row of its subtree in the shortest-path tree (leaves in
    vessel-file order, SCHEMATIC_ROW_MM apart, the first on top), z = 0. The report's network schematic
    (report/figures.network_schematic) draws the same positions."""
    vessels = case.network.vessels
    adj: dict[str, list[tuple[float, int, str]]] = {n: [] for n in case.network.nodes}
    for i, v in enumerate(vessels):
        adj[v.from_node].append((v.length_cm * 10.0, i, v.to_node))
        adj[v.to_node].append((v.length_cm * 10.0, i, v.from_node))
    seeds = [b.node for b in case.inlets] or [case.network.nodes[0]]
    dist = {n: 0.0 for n in seeds}
    parent: dict[str, str] = {}
    via: dict[str, int] = {}  # the vessel by which a node is reached
    heap = [(0.0, k, n) for k, n in enumerate(seeds)]
    while heap:
        d, _, n = heapq.heappop(heap)
        if d > dist[n]:
            continue
        for length, i, m in adj[n]:
            if m not in dist or d + length < dist[m] - 1e-12:
                dist[m], parent[m], via[m] = d + length, n, i
                heapq.heappush(heap, (d + length, i, m))
    children: dict[str, list[str]] = {n: [] for n in adj}
    for m, n in sorted(parent.items(), key=lambda mn: via[mn[0]]):  # in the order the vessels are listed
        children[n].append(m)
    row: dict[str, float] = {}
    leaves = 0
    for s in seeds:  # depth-first, children before their parent (iterative: any depth)
        stack = [(s, False)]
        while stack:
            n, done = stack.pop()
            if done:
                row[n] = float(np.mean([row[m] for m in children[n]])) if children[n] else float(leaves)
                leaves += 0 if children[n] else 1
                continue
            stack.append((n, True))
            stack.extend((m, False) for m in reversed(children[n]))
    return {n: np.array([dist.get(n, 0.0), -SCHEMATIC_ROW_MM * row.get(n, 0.0), 0.0]) for n in adj}


def along(line: np.ndarray, fraction: np.ndarray) -> np.ndarray:
    """Points at arc-length `fraction` (0..1) of a polyline (m, 3)."""
    seg = np.linalg.norm(np.diff(line, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    if s[-1] <= 0:
        return np.repeat(line[:1], len(fraction), axis=0)
    target = np.clip(fraction, 0.0, 1.0) * s[-1]
    return np.column_stack([np.interp(target, s, line[:, k]) for k in range(3)])


# ---- VTK ------------------------------------------------------------------------------------------
def network_polydata(case, samples: PointSamples, network: dict | None):
    """The vtkPolyData of the network: points, one polyline per vessel, the static point and cell data."""
    from vtkmodules.util.numpy_support import numpy_to_vtk  # deferred: vtk loads in 0.3 s, only drawing needs it
    from vtkmodules.vtkCommonCore import vtkPoints, vtkStringArray  # deferred: as above
    from vtkmodules.vtkCommonDataModel import vtkCellArray, vtkPolyData  # deferred: as above

    lines, layout = vessel_lines(case, network)
    vessels = case.network.vessels
    xyz = np.zeros((len(samples.x_cm), 3))
    radius = np.zeros(len(samples.x_cm))
    cells = vtkCellArray()
    for i, v in enumerate(vessels):
        ids = np.flatnonzero(samples.vessel == i)
        xyz[ids] = along(lines[v.name], samples.x_cm[ids] / v.length_cm)
        radius[ids] = 10.0 * np.asarray(v.r0_cm(samples.x_cm[ids]))
        cells.InsertNextCell(len(ids))
        for k in ids:
            cells.InsertCellPoint(int(k))
    poly = vtkPolyData()
    points = vtkPoints()
    points.SetData(numpy_to_vtk(xyz, deep=True))
    poly.SetPoints(points)
    poly.SetLines(cells)

    def add(data, name, values):
        arr = numpy_to_vtk(np.ascontiguousarray(values), deep=True)
        arr.SetName(name)
        data.AddArray(arr)

    def strings(data, name, values):
        arr = vtkStringArray()
        arr.SetName(name)
        for s in values:
            arr.InsertNextValue(s)
        data.AddArray(arr)

    add(poly.GetPointData(), "vessel_id", samples.vessel.astype(np.int32))
    add(poly.GetPointData(), "x_cm", samples.x_cm)
    add(poly.GetPointData(), "is_probe", samples.is_probe)
    add(poly.GetPointData(), "radius_mm", radius)
    add(poly.GetCellData(), "vessel_id", np.arange(len(vessels), dtype=np.int32))
    strings(poly.GetCellData(), "vessel", [v.name for v in vessels])
    strings(poly.GetFieldData(), "vessel_names", [v.name for v in vessels])
    strings(poly.GetFieldData(), "layout", [layout])
    strings(poly.GetFieldData(), "coordinates", [(network or {}).get("units", {}).get("coordinates", "LPS mm")
                                                 if layout == LAYOUT_CENTERLINES else "schematic mm"])
    # the 3 x 3 matrix (row-major) taking the points to LPS mm: the identity but for an SWC tree in its
    # file's frame (network.json `frame`), which the file keeps as the geometry stage wrote it
    to_lps = lps_matrix(network) if layout == LAYOUT_CENTERLINES else np.eye(3)
    add(poly.GetFieldData(), "to_lps_matrix", to_lps.ravel())
    return poly, add


def _write_vtp(poly, path: Path) -> None:
    from vtkmodules.vtkIOXML import vtkXMLPolyDataWriter  # deferred: vtk loads in 0.3 s, only drawing needs it

    writer = vtkXMLPolyDataWriter()
    writer.SetFileName(str(path))
    writer.SetInputData(poly)
    writer.SetDataModeToAppended()
    writer.SetCompressorTypeToZLib()
    if writer.Write() != 1:
        raise OSError(f"VTK could not write {path}")


def write_network_vtp(path: Path, result, network: dict | None, statistics, *, atomic: bool = True) -> None:
    """network.vtp of `result` (network: the patient's network.json dict or None; statistics: the midpoint
    rule's function, analysis/metrics.midpoint_statistics). `atomic`: through a temporary name (False
    inside a folder that io/atomic.atomic_dir already makes appear whole)."""
    samples = point_samples(result, statistics)
    poly, add = network_polydata(result.case, samples, network)
    for name, values in samples.stats.items():
        add(poly.GetPointData(), name, values)
    if not atomic:
        _write_vtp(poly, Path(path))
        return
    with atomic_path(Path(path), suffix=".vtp") as tmp:
        _write_vtp(poly, tmp)


def write_series(folder: Path, result, network: dict | None, statistics, *, every: int = SERIES_EVERY,
                 atomic: bool = True) -> None:
    """network_series.pvd with network_series/t_<k>.vtp in `folder`: the last cycle at every `every`-th
    stored time (ParaView's time collection; pyvista's PVDReader). With `atomic`, the .vtp files' folder
    appears whole (atomic_dir) and the .pvd, which names them, is written after it (atomic_path); without,
    `folder` is a temporary that io/atomic.atomic_dir makes appear whole."""
    if every < 1:
        raise ValueError(f"every = {every}: a series needs every >= 1 (0 means no series: do not call this)")
    samples = point_samples(result, statistics)
    base, _ = network_polydata(result.case, samples, network)
    frames = np.arange(0, len(samples.t_s), every)
    if atomic:
        with atomic_dir(Path(folder) / SERIES_DIR) as sub:
            rows = _write_series_files(sub, base, samples, frames)
    else:
        sub = Path(folder) / SERIES_DIR
        sub.mkdir()
        rows = _write_series_files(sub, base, samples, frames)
    text = ('<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1">\n  <Collection>\n'
            + "\n".join(rows) + "\n  </Collection>\n</VTKFile>\n")
    if atomic:
        atomic_write_text(Path(folder) / SERIES_NAME, text)
    else:
        (Path(folder) / SERIES_NAME).write_text(text)


def series_frame_arrays(samples: PointSamples) -> dict[str, np.ndarray]:
    """The per-time point arrays of the series, (n_points, n_t) float32 each: `p_mmHg`, `q_ml_s`,
    `a_cm2`."""
    return {"p_mmHg": (samples.series("p") / MMHG_DYN_CM2).astype(np.float32),
            "q_ml_s": samples.series("q").astype(np.float32), "a_cm2": samples.series("a").astype(np.float32)}


def series_polydata(base, arrays: dict[str, np.ndarray]):
    """A frame of the series: `base`'s points, cells and static arrays (shared) plus `arrays` (name ->
    (n_points,) float32) as point data."""
    from vtkmodules.util.numpy_support import numpy_to_vtk  # deferred: vtk loads in 0.3 s, only drawing needs it
    from vtkmodules.vtkCommonDataModel import vtkPolyData  # deferred: as above

    poly = vtkPolyData()
    poly.ShallowCopy(base)  # points and cells shared; the point data is the copy's own
    for name, values in arrays.items():
        arr = numpy_to_vtk(np.ascontiguousarray(values, dtype=np.float32), deep=True)
        arr.SetName(name)
        poly.GetPointData().AddArray(arr)
    return poly


def write_frame_vtp(poly, path: Path) -> bytes:
    """Write `poly` as VTK's XML writer writes a series frame (appended raw data: unencoded, uncompressed,
    little-endian, UInt64 block headers) and return the file's bytes."""
    from vtkmodules.vtkIOXML import vtkXMLPolyDataWriter  # deferred: vtk loads in 0.3 s, only drawing needs it

    writer = vtkXMLPolyDataWriter()
    writer.SetFileName(str(path))
    writer.SetInputData(poly)
    writer.SetDataModeToAppended()
    writer.SetEncodeAppendedData(False)
    writer.SetCompressorTypeToNone()
    writer.SetByteOrderToLittleEndian()
    writer.SetHeaderTypeToUInt64()
    if writer.Write() != 1:
        raise OSError(f"VTK could not write {path}")
    return Path(path).read_bytes()


@dataclass(frozen=True)
class ArraySlot:
    """Where a float32 point array of a frame file sits: its values (after its 8-byte UInt64 length header)
    and its RangeMin / RangeMax attributes, which VTK writes into fixed-width fields (value, quote, spaces)."""

    values: slice
    range_min: slice
    range_max: slice

    def fill(self, buf: bytearray, values: np.ndarray) -> None:
        """Put `values` (float32) and their range, as VTK formats it (11 significant digits), into `buf`."""
        buf[self.values] = values.astype("<f4").tobytes()
        for field, v in ((self.range_min, values.min()), (self.range_max, values.max())):
            text = f'{float(v):.11g}"'.encode("ascii")
            width = field.stop - field.start
            if len(text) > width:
                raise OSError(f"series frame: range {text!r} does not fit VTK's {width}-character field")
            buf[field] = text.ljust(width)


def array_slots(template: bytes, names, n_points: int) -> dict[str, ArraySlot]:
    """Where each float32 point array `names` sits in `template` (write_frame_vtp's bytes); the length
    header of each is checked."""
    head_end = template.index(b"<AppendedData")
    underscore = template.index(b"_", head_end) + 1  # offsets count from the byte after '_'
    head = template[:head_end].decode("ascii")
    slots = {}
    for name in names:
        m = re.search(r'<DataArray type="Float32" Name="%s" format="appended" RangeMin="([^"]*"\s*)RangeMax="'
                      r'([^"]*"\s*)offset="(\d+)"' % re.escape(name), head)
        if m is None:
            raise OSError(f"series frame: no appended Float32 array {name!r} in VTK's output")
        at = underscore + int(m.group(3))
        nbytes = int(np.frombuffer(template[at:at + 8], dtype="<u8")[0])
        if nbytes != 4 * n_points:
            raise OSError(f"series frame: array {name!r} has {nbytes} bytes, expected {4 * n_points}")
        slots[name] = ArraySlot(values=slice(at + 8, at + 8 + nbytes), range_min=slice(m.start(1), m.end(1)),
                                range_max=slice(m.start(2), m.end(2)))
    return slots


def frame_name(k: int) -> str:
    """The file of the frame at stored time k (network_series/)."""
    return f"t_{int(k):05d}.vtp"


def _write_series_files(sub: Path, base, samples: PointSamples, frames: np.ndarray) -> list[str]:
    """One .vtp per frame (an index into the stored times) in `sub`; the .pvd's <DataSet> rows.

    VTK's XML writer costs about 1 ms a call whatever the file's size: 1.1 s for the 1100 stored times of
    a cycle, more than a small case's solve. Every frame has the same layout (the same points, cells and
    arrays; only the values of the three per-time arrays and their ranges in the XML differ), so VTK writes
    the first frame and each other one is that file with those bytes replaced: the bytes VTK writes for
    that frame (tests/unit/test_vtk_files.py compares them)."""
    per_time = series_frame_arrays(samples)
    first = {name: values[:, frames[0]] for name, values in per_time.items()}
    template = write_frame_vtp(series_polydata(base, first), sub / frame_name(frames[0]))
    slots = array_slots(template, per_time, len(samples.x_cm))
    buf = bytearray(template)
    rows = []
    for j, k in enumerate(frames):
        name = frame_name(k)
        if j:
            for array, values in per_time.items():
                slots[array].fill(buf, values[:, k])
            (sub / name).write_bytes(buf)
        rows.append(f'    <DataSet timestep="{float(samples.t_s[k]):.9g}" part="0" file="{SERIES_DIR}/{name}"/>')
    return rows
