"""Simulation outputs (docs/formats.md, "Results"): the format of a result folder, written atomically and
read back with its checks. The one result class, which calls these, is `cow_pipeline.result.SimulationResult`
(`write` and `read`); here are the files, in both directions:

Write side: `write_results` writes a result's `waveforms.csv`, `summary.json` (`summary_dict`), `fields.npz`,
`case.json`, `network.vtp` and the last cycle's time series `network_series.pvd` (+ `network_series/`;
io/vtk_network.py, for ParaView and 3D Slicer), all in one folder that appears complete or not at all.

Read side: `read_result_folder` checks one folder and returns the result's fields. A missing, truncated or
inconsistent file is an `InputError` naming the file and what was expected.
"""

from __future__ import annotations

import json
import zipfile
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..units import MMHG_DYN_CM2
from .atomic import atomic_dir
from .case_json import read_case
from .jsonfile import read_json
from .vtk_network import SERIES_EVERY, VTP_NAME, result_network, write_network_vtp, write_series

WAVEFORM_COLUMNS = ("vessel", "x_cm", "t_s", "p_mmHg", "q_ml_s", "a_cm2", "u_cm_s")
RESULT_FILES = ("waveforms.csv", "summary.json", "fields.npz", "case.json")
SUMMARY_KEYS = ("converged", "cycles", "dt_s", "n_cells", "wall_time_s", "mass_balance_error", "vessels")
PROBE_ARRAYS = ("t_s", "probe_vessel", "probe_x_cm", "probe_p_dyn_cm2", "probe_q_ml_s", "probe_a_cm2", "dt_s")
FIELD_ARRAYS = {"field_A": "field_a_cm2", "field_Q": "field_q_ml_s", "field_p": "field_p_dyn_cm2"}
#: the keys summary.json adds to a boundary's description (`boundaries`), read back into the result's fields
BOUNDARY_MEANS = ("q_mean_out_ml_s", "p_mean_mmHg")


def summary_dict(result, vessels: dict) -> dict:
    """summary.json of a result; `vessels`: each vessel's midpoint statistics (analysis/metrics.py,
    midpoint_statistics, with the probe's x_cm)."""
    return {
        "case": result.case.name,
        "converged": bool(result.converged),
        "cycles": int(result.cycles),
        "dt_reductions": int(result.dt_reductions),
        "dt_s": result.dt_s,
        "probe_dt_s": float(result.t_s[1] - result.t_s[0]) if len(result.t_s) > 1 else result.dt_s,
        "store_dt_s": float(result.field_t_s[1] - result.field_t_s[0]) if len(result.field_t_s) > 1 else result.dt_s,
        "dx_cm": result.dx_cm,
        "n_cells": int(result.n_cells),
        "substeps": int(result.substeps),
        "substepped_vessels": list(result.substepped_vessels),
        "cell_updates_per_cycle": int(result.cell_updates_per_cycle),
        "wall_time_s": float(result.wall_time_s),
        "mass_balance_error": float(result.mass_balance_error),
        "cycle_changes": [{"dp_mmHg": a, "dq_rel": b} for a, b in result.history],
        "boundaries": {n: {**result.boundary_info.get(n, {}), "q_mean_out_ml_s": result.boundary_mean_flow[n],
                           "p_mean_mmHg": result.boundary_mean_pressure[n] / MMHG_DYN_CM2}
                       for n in result.boundary_mean_flow},
        "vessels": vessels,
        "measured_at": "vessel midpoint; the last cycle",
    }


def write_waveforms_csv(path: Path, result) -> None:
    """The probe series at the stored times (probes recorded at every step are interpolated to them)."""
    t = result.field_t_s
    same = len(result.t_s) == len(t) and np.allclose(result.t_s, t)

    def at_store(series):
        return series if same else np.interp(t, result.t_s, series)

    with open(path, "w") as fh:
        fh.write(",".join(WAVEFORM_COLUMNS) + "\n")
        for k, vessel in enumerate(result.probe_vessel):
            a = at_store(result.probe_a[k])
            q = at_store(result.probe_q[k])
            p = at_store(result.probe_p[k]) / MMHG_DYN_CM2
            block = np.column_stack([np.full_like(t, result.probe_x_cm[k]), t, p, q, a, q / a])
            # one %-format per row over plain tuples: twice as fast as an f-string per row
            row = vessel.replace("%", "%%") + ",%.6g,%.6g,%.6g,%.6g,%.6g,%.6g"
            fh.write("\n".join(map(row.__mod__, map(tuple, block.tolist()))) + "\n")


def write_npz(path: Path, arrays: dict) -> None:
    """An .npz (np.load reads it) with every array stored uncompressed and a fixed entry date (the same
    result gives the same bytes). Not deflated: the float64 probe series compress to ~80 % and the float32
    fields to ~78 % (measured on TopCoW CT 003: 4.6 against 5.2 MB), which cost 0.11 s per case to write,
    a quarter of the solver's own time on a cohort case, and the series are read on every analysis."""
    with zipfile.ZipFile(path, "w", allowZip64=True) as zf:
        for name, value in arrays.items():
            info = zipfile.ZipInfo(name + ".npy", date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_STORED
            with zf.open(info, "w", force_zip64=True) as fh:
                np.lib.format.write_array(fh, np.asanyarray(value), allow_pickle=False)


def write_results(out_dir: Path, result, summary: dict, statistics, network: dict | None = None, *,
                  series_every: int = SERIES_EVERY) -> None:
    """Write the whole result folder (`summary`: summary_dict's; `statistics`: the midpoint rule's function,
    analysis/metrics.midpoint_statistics, for network.vtp's points); it appears complete or not at all.
    `network`: the patient's network.json dict for network.vtp's coordinates; None: the one of the
    results folder results/<patient>/ when `out_dir` is its sim/<scenario>/ (io/patient_network.py),
    else the case's node positions, else a schematic layout (io/vtk_network.py). `series_every`: a series
    frame every this many stored times (0: no series)."""
    out_dir = Path(out_dir)
    network = network if network is not None else result_network(out_dir)
    # probe series stay float64: at dt = 1.6e-5 s a step changes the pressure by ~4e-6 of its value, and
    # float32 rounding (6e-8 relative) would put 2 % noise on dP and 0.2 % on wave-intensity peaks
    with atomic_dir(out_dir) as tmp:
        write_waveforms_csv(tmp / "waveforms.csv", result)
        (tmp / "summary.json").write_text(json.dumps(summary, indent=1))
        arrays = dict(
            t_s=result.field_t_s, probe_t_s=result.t_s, probe_vessel=np.array(list(result.probe_vessel)),
            probe_x_cm=np.asarray(result.probe_x_cm, dtype=float),
            probe_p_dyn_cm2=result.probe_p, probe_q_ml_s=result.probe_q,
            probe_a_cm2=result.probe_a, node_vessel=result.node_vessel,
            node_x_cm=result.node_x_cm, vessel_names=np.array(result.vessel_names), dt_s=result.dt_s,
        )
        fields = {}
        if result.field_A is not None:
            # float32: 7 significant digits resolve the smallest sample-to-sample change that wave
            # intensity needs (about 1e-4 of the pressure) and halve the file for large networks
            fields = {FIELD_ARRAYS[k]: getattr(result, k).astype(np.float32) for k in FIELD_ARRAYS}
        write_npz(tmp / "fields.npz", {**arrays, **fields})
        (tmp / "case.json").write_text(json.dumps(result.case.to_dict(), indent=1))
        write_network_vtp(tmp / VTP_NAME, result, network, statistics, atomic=False)
        if series_every:
            write_series(tmp, result, network, statistics, every=series_every, atomic=False)


# ---------------------------------------------------------------------------------------------
# Read side


def read_result_folder(sim_dir: Path, *, fields: bool = False) -> dict:
    """Read and check one result folder: the fields of its SimulationResult (cow_pipeline/result.py).
    InputError (naming the file) if it is not a complete result. `fields`: also the full fields."""
    sim_dir = Path(sim_dir)
    if not sim_dir.is_dir():
        raise InputError("not a folder; accepted: a simulation result folder (sim/<scenario>/ with "
                         + ", ".join(RESULT_FILES) + ")", source=str(sim_dir))
    missing = [f for f in RESULT_FILES if not (sim_dir / f).is_file()]
    if missing:
        raise InputError(f"not a simulation result: {', '.join(missing)} missing; a result folder holds "
                         + ", ".join(RESULT_FILES), source=str(sim_dir / missing[0]))
    summary = read_json(sim_dir / "summary.json")
    if not isinstance(summary, dict) or any(k not in summary for k in SUMMARY_KEYS):
        lost = [k for k in SUMMARY_KEYS if not isinstance(summary, dict) or k not in summary]
        raise InputError(f"missing keys {', '.join(lost)}; accepted: a summary written by cow-pipeline simulate",
                         source=str(sim_dir / "summary.json"))
    case = read_case(sim_dir / "case.json")
    arrays = _read_npz(sim_dir / "fields.npz", fields=fields)
    known = {v.name for v in case.network.vessels}
    strangers = sorted(set(arrays["probe_vessel"]) - known)
    if strangers:
        raise InputError(f"probes on vessels {strangers} that case.json does not have",
                         source=str(sim_dir / "fields.npz"))
    _check_waveforms_csv(sim_dir / "waveforms.csv", n_rows=len(arrays["probe_vessel"]) * len(arrays["field_t_s"]))
    return {"case": case, "sim_dir": sim_dir, **arrays, **_summary_fields(summary)}


def _read_npz(npz_path: Path, *, fields: bool) -> dict:
    """The probe series (float64), the stored times, the node layout and, with `fields`, the fields."""
    try:
        with open(npz_path, "rb") as fh, np.load(fh) as z:
            names = set(z.files)
            lost = [k for k in PROBE_ARRAYS if k not in names]
            if lost:
                raise InputError(f"arrays {', '.join(lost)} missing; accepted: fields.npz written by "
                                 "cow-pipeline simulate", source=str(npz_path))
            out = dict(
                t_s=np.asarray(z["probe_t_s"] if "probe_t_s" in names else z["t_s"], dtype=float),
                field_t_s=np.asarray(z["t_s"], dtype=float),
                probe_vessel=tuple(str(s) for s in z["probe_vessel"]),
                probe_x_cm=np.asarray(z["probe_x_cm"], dtype=float),
                probe_p=np.asarray(z["probe_p_dyn_cm2"], dtype=float),
                probe_q=np.asarray(z["probe_q_ml_s"], dtype=float),
                probe_a=np.asarray(z["probe_a_cm2"], dtype=float),
                node_vessel=np.asarray(z["node_vessel"]) if "node_vessel" in names else np.zeros(0, dtype=int),
                node_x_cm=np.asarray(z["node_x_cm"], dtype=float) if "node_x_cm" in names else np.zeros(0),
                dt_s=float(z["dt_s"]),
            )
            if fields:
                out.update({k: np.asarray(z[name]) for k, name in FIELD_ARRAYS.items() if name in names})
    except InputError:
        raise
    except (zipfile.BadZipFile, EOFError, ValueError, OSError, KeyError) as e:
        raise InputError(f"unreadable or truncated ({type(e).__name__}: {e}); accepted: fields.npz written by "
                         "cow-pipeline simulate", source=str(npz_path)) from None
    shape = (len(out["probe_vessel"]), len(out["t_s"]))
    p, q, a = out["probe_p"], out["probe_q"], out["probe_a"]
    if out["probe_x_cm"].shape != shape[:1] or p.shape != shape or q.shape != shape or a.shape != shape:
        raise InputError(f"probe arrays disagree in shape (p {p.shape}, q {q.shape}, A {a.shape}, "
                         f"{shape[0]} probes, {shape[1]} times)", source=str(npz_path))
    return out


def _summary_fields(summary: dict) -> dict:
    """summary_dict read back: the run's figures. The boundaries' mean pressure is written in mmHg and read
    back in dyn/cm^2; divided by MMHG_DYN_CM2 again it is the written number (a result read back writes the
    same summary.json: tests/unit/test_result_files.py)."""
    boundaries = summary.get("boundaries") or {}
    return dict(
        converged=bool(summary["converged"]), cycles=int(summary["cycles"]), dx_cm=dict(summary.get("dx_cm") or {}),
        n_cells=int(summary["n_cells"]), wall_time_s=float(summary["wall_time_s"]),
        mass_balance_error=float(summary["mass_balance_error"]),
        boundary_mean_flow={n: float(b["q_mean_out_ml_s"]) for n, b in boundaries.items()},
        boundary_mean_pressure={n: float(b.get("p_mean_mmHg", float("nan"))) * MMHG_DYN_CM2
                                for n, b in boundaries.items()},
        boundary_info={n: {k: v for k, v in b.items() if k not in BOUNDARY_MEANS} for n, b in boundaries.items()},
        history=[(c["dp_mmHg"], c["dq_rel"]) for c in summary.get("cycle_changes") or ()],
        dt_reductions=int(summary.get("dt_reductions", 0)), substeps=int(summary.get("substeps", 1)),
        cell_updates_per_cycle=int(summary.get("cell_updates_per_cycle", 0)),
        substepped_vessels=list(summary.get("substepped_vessels") or ()),
    )


def _check_waveforms_csv(path: Path, *, n_rows: int) -> None:
    """waveforms.csv has the contract's header and one complete row per probe and stored time."""
    with open(path, "rb") as fh:
        header = fh.readline().decode("utf-8", "replace").strip()
        if tuple(header.split(",")) != WAVEFORM_COLUMNS:
            raise InputError(f"header {header!r}; accepted: {','.join(WAVEFORM_COLUMNS)}", source=str(path))
        rows = 0
        last = b""
        for line in fh:
            rows += 1
            last = line
    if rows != n_rows or (rows and (not last.endswith(b"\n") or last.count(b",") != len(WAVEFORM_COLUMNS) - 1)):
        raise InputError(f"{rows} data rows where fields.npz implies {n_rows} (probes x stored times): the file "
                         "is truncated or belongs to another run", source=str(path))

