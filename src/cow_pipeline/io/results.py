"""Simulation outputs (docs/formats.md, "Results"): written atomically, read back with their checks.

Write side: `write_results` turns a `SimulationResult` into `waveforms.csv`, `summary.json`,
`fields.npz` and `case.json`, all in one folder that appears complete or not at all.

Read side: `read_simulation` returns one `SimulationRecord` per result folder, so that analysis and
reports work from files only and never rerun the solver. A missing, truncated or inconsistent file is an
`InputError` naming the file and what was expected.
"""

from __future__ import annotations

import json
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..case import Case
from ..errors import InputError
from ..layout import ResultsLayout
from ..units import MMHG_DYN_CM2
from .atomic import atomic_dir
from .case_json import read_case
from .jsonfile import read_json

WAVEFORM_COLUMNS = ("vessel", "x_cm", "t_s", "p_mmHg", "q_ml_s", "a_cm2", "u_cm_s")
RESULT_FILES = ("waveforms.csv", "summary.json", "fields.npz", "case.json")
SUMMARY_KEYS = ("converged", "cycles", "dt_s", "n_cells", "wall_time_s", "mass_balance_error", "vessels")
PROBE_ARRAYS = ("t_s", "probe_vessel", "probe_x_cm", "probe_p_dyn_cm2", "probe_q_ml_s", "probe_a_cm2", "dt_s")


def summary_dict(result) -> dict:
    vessels = {}
    for name in result.vessel_names:
        k = result.midpoint(name)
        p = result.probe_p[k] / MMHG_DYN_CM2
        q = result.probe_q[k]
        vessels[name] = {
            "p_mean_mmHg": float(p.mean()), "p_sys_mmHg": float(p.max()), "p_dia_mmHg": float(p.min()),
            "q_mean_ml_s": float(q.mean()), "q_max_ml_s": float(q.max()), "q_min_ml_s": float(q.min()),
            "x_cm": result.probes[k].x_cm,
        }
    return {
        "case": result.case_name,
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
        for k, pr in enumerate(result.probes):
            a = at_store(result.probe_a[k])
            q = at_store(result.probe_q[k])
            p = at_store(result.probe_p[k]) / MMHG_DYN_CM2
            block = np.column_stack([np.full_like(t, pr.x_cm), t, p, q, a, q / a])
            # one %-format per row over plain tuples: twice as fast as an f-string per row
            row = pr.vessel.replace("%", "%%") + ",%.6g,%.6g,%.6g,%.6g,%.6g,%.6g"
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


def write_results(out_dir: Path, result, *, case_dict: dict | None = None) -> None:
    """Write the whole result folder; it appears complete or not at all."""
    out_dir = Path(out_dir)
    # probe series stay float64: at dt = 1.6e-5 s a step changes the pressure by ~4e-6 of its value, and
    # float32 rounding (6e-8 relative) would put 2 % noise on dP and 0.2 % on wave-intensity peaks
    with atomic_dir(out_dir) as tmp:
        write_waveforms_csv(tmp / "waveforms.csv", result)
        (tmp / "summary.json").write_text(json.dumps(summary_dict(result), indent=1))
        arrays = dict(
            t_s=result.field_t_s, probe_t_s=result.t_s, probe_vessel=np.array([p.vessel for p in result.probes]),
            probe_x_cm=np.array([p.x_cm for p in result.probes]),
            probe_p_dyn_cm2=result.probe_p, probe_q_ml_s=result.probe_q,
            probe_a_cm2=result.probe_a, node_vessel=result.node_vessel,
            node_x_cm=result.node_x_cm, vessel_names=np.array(result.vessel_names), dt_s=result.dt_s,
        )
        fields = {}
        if result.field_A is not None:
            # float32: 7 significant digits resolve the smallest sample-to-sample change that wave
            # intensity needs (about 1e-4 of the pressure) and halve the file for large networks
            fields = {"field_a_cm2": result.field_A.astype(np.float32),
                      "field_q_ml_s": result.field_Q.astype(np.float32),
                      "field_p_dyn_cm2": result.field_p.astype(np.float32)}
        write_npz(tmp / "fields.npz", {**arrays, **fields})
        if case_dict is not None:
            (tmp / "case.json").write_text(json.dumps(case_dict, indent=1))


# ---------------------------------------------------------------------------------------------
# Read side


@dataclass(frozen=True)
class SimulationRecord:
    """One simulation read back from `sim/<scenario>/`: the case that ran, its summary and its probe
    series (CGS). Probe k is at `probe_x_cm[k]` cm from the from-node of vessel `probe_vessel[k]`;
    `t_s` are the probe sample times within the last cycle (every solver step when the case ran with
    `solver.probe_sampling: step`, else every `store_dt_s`)."""

    sim_dir: Path
    scenario: str
    case: Case
    summary: dict
    t_s: np.ndarray  # (n_t,) s
    dt_s: float  # the solver's time step
    probe_vessel: tuple  # (n_probes,) vessel names
    probe_x_cm: np.ndarray  # (n_probes,) cm from the vessel's from-node
    p_dyn_cm2: np.ndarray  # (n_probes, n_t)
    q_ml_s: np.ndarray  # (n_probes, n_t)
    a_cm2: np.ndarray  # (n_probes, n_t)
    field_arrays: tuple = field(default=(), repr=False)  # names of the full-field arrays in fields.npz

    @property
    def period_s(self) -> float:
        return self.case.period_s

    @property
    def sample_dt_s(self) -> float:
        return float(self.t_s[1] - self.t_s[0]) if len(self.t_s) > 1 else self.dt_s

    @property
    def vessel_names(self) -> list[str]:
        return [v.name for v in self.case.network.vessels]

    def probes_of(self, vessel: str) -> list[int]:
        """Probe indices on `vessel`, from its from-node to its to-node."""
        ks = [k for k, v in enumerate(self.probe_vessel) if v == vessel]
        return sorted(ks, key=lambda k: self.probe_x_cm[k])

    def nearest_probe(self, vessel: str, x_cm: float) -> int:
        ks = self.probes_of(vessel)
        if not ks:
            raise KeyError(vessel)
        return min(ks, key=lambda k: abs(self.probe_x_cm[k] - x_cm))

    def midpoint(self, vessel: str) -> int:
        return self.nearest_probe(vessel, 0.5 * self.case.network.vessel(vessel).length_cm)

    def fields(self) -> dict:
        """The full fields (every grid node at every stored time), read on demand."""
        with np.load(self.sim_dir / "fields.npz") as z:
            return {k: z[k] for k in ("t_s", "node_vessel", "node_x_cm", *self.field_arrays)}


def read_simulation(sim_dir) -> SimulationRecord:
    """Read and check one result folder. InputError (naming the file) if it is not a complete result."""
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
    npz_path = sim_dir / "fields.npz"
    try:
        with open(npz_path, "rb") as fh, np.load(fh) as z:
            names = set(z.files)
            lost = [k for k in PROBE_ARRAYS if k not in names]
            if lost:
                raise InputError(f"arrays {', '.join(lost)} missing; accepted: fields.npz written by "
                                 "cow-pipeline simulate", source=str(npz_path))
            t = np.asarray(z["probe_t_s"] if "probe_t_s" in names else z["t_s"], dtype=float)
            t_store = np.asarray(z["t_s"], dtype=float)
            pv = tuple(str(s) for s in z["probe_vessel"])
            px = np.asarray(z["probe_x_cm"], dtype=float)
            p = np.asarray(z["probe_p_dyn_cm2"], dtype=float)
            q = np.asarray(z["probe_q_ml_s"], dtype=float)
            a = np.asarray(z["probe_a_cm2"], dtype=float)
            dt = float(z["dt_s"])
            field_arrays = tuple(k for k in ("field_a_cm2", "field_q_ml_s", "field_p_dyn_cm2") if k in names)
    except InputError:
        raise
    except (zipfile.BadZipFile, EOFError, ValueError, OSError, KeyError) as e:
        raise InputError(f"unreadable or truncated ({type(e).__name__}: {e}); accepted: fields.npz written by "
                         "cow-pipeline simulate", source=str(npz_path)) from None
    shape = (len(pv), len(t))
    if px.shape != (len(pv),) or p.shape != shape or q.shape != shape or a.shape != shape:
        raise InputError(f"probe arrays disagree in shape (p {p.shape}, q {q.shape}, A {a.shape}, "
                         f"{len(pv)} probes, {len(t)} times)", source=str(npz_path))
    known = {v.name for v in case.network.vessels}
    strangers = sorted(set(pv) - known)
    if strangers:
        raise InputError(f"probes on vessels {strangers} that case.json does not have", source=str(npz_path))
    _check_waveforms_csv(sim_dir / "waveforms.csv", n_rows=len(pv) * len(t_store))
    scenario = str(case.metadata.get("scenario") or sim_dir.name)
    return SimulationRecord(sim_dir=sim_dir, scenario=scenario, case=case, summary=summary, t_s=t, dt_s=dt,
                            probe_vessel=pv, probe_x_cm=px, p_dyn_cm2=p, q_ml_s=q, a_cm2=a,
                            field_arrays=field_arrays)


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


def find_simulations(patient_results: Path) -> list[Path]:
    """The result folders `sim/<scenario>/` under a patient's results, sorted by name."""
    return ResultsLayout(patient_results).simulations()
