"""Waveform tables a patient folder brings: one period of a flow (columns t_s, q_ml_s) or of a pressure
(columns t_s, p_mmHg), read into physics/inflow.PeriodicWaveform in the solver's units (ml/s;
dyn/cm^2). Every cell must be a finite number within its declaration's range, named by row and column
when it is not; a file a patient.yaml names is looked up in the patient's folder (`patient_file`)."""

from __future__ import annotations

import csv
from dataclasses import replace
from pathlib import Path

from ..errors import InputError
from ..params import check_number
from ..physics.inflow import FLOW_ML_S, TIME_S, PeriodicWaveform
from ..units import MMHG_DYN_CM2

#: a pressure table's values [mmHg]: the range of a prescribed pressure (physics/boundary.py PRESSURE_DYN_CM2)
PRESSURE_MMHG = replace(FLOW_ML_S, name="p_mmHg", unit="mmHg", range=(-50.0, 300.0),
                        why="arterial pressures are 60-140 mmHg, 300 above a hypertensive crisis, -50 where a "
                            "vessel collapses", doc="pressure at the table times")


def patient_file(base: Path, name: str, src: str, field: str) -> Path:
    """The file `name` of a patient folder `base` (patient.yaml's `src`, its key `field`), which must exist."""
    p = (Path(base) / name).resolve()
    if not p.exists():
        raise InputError(f"file '{name}' not found (looked in {base})", source=src, field=field)
    return p


def _read_table(path: Path, value) -> tuple[list, list]:
    """(t_s, values) of a two-column CSV: t_s and `value.name`."""
    cols = ("t_s", value.name)
    try:
        rows = list(csv.DictReader(Path(path).read_text().splitlines()))
    except (OSError, UnicodeDecodeError) as e:
        raise InputError(f"cannot read ({e})", source=str(path)) from None
    if not rows or not set(cols) <= set(rows[0]):
        raise InputError(f"expected CSV columns {', '.join(cols)}", source=str(path))
    unknown = [c for c in rows[0] if c not in cols]
    if unknown:
        raise InputError(f"unknown column {unknown[0]!r}; accepted: {', '.join(cols)}", source=str(path),
                         field=str(unknown[0]))
    # every cell a finite number within its declaration's range, named by its row (1 = the header) and column
    out = {c: [] for c in cols}
    for i, r in enumerate(rows, start=2):
        if None in r:  # csv.DictReader's key for the values beyond the header's columns
            raise InputError(f"row {i}: more values than the columns {', '.join(cols)}", source=str(path))
        for key, p in zip(cols, (TIME_S, value)):
            text = (r.get(key) or "").strip()
            try:
                x = float(text)
            except ValueError:
                raise InputError(f"row {i}: expected a number in {p.unit}, got {text!r}", source=str(path),
                                 field=key) from None
            out[key].append(check_number(p, x, source=str(path), field=key, where=f"row {i}: "))
    return out["t_s"], out[value.name]


def _waveform(path, t, values, period_s) -> PeriodicWaveform:
    try:
        return PeriodicWaveform.table(t, values, period_s)
    except (ValueError, TypeError) as e:
        raise InputError(str(e), source=str(path), field="t_s") from None


def read_flow_csv(path, period_s=None) -> PeriodicWaveform:
    """One period of a flow, columns t_s [s], q_ml_s [ml/s] (period: `period_s`, else the last time)."""
    t, q = _read_table(Path(path), FLOW_ML_S)
    return _waveform(path, t, q, period_s)


def read_pressure_csv(path, period_s=None) -> PeriodicWaveform:
    """One period of a pressure, columns t_s [s], p_mmHg [mmHg], as a waveform in dyn/cm^2."""
    t, p = _read_table(Path(path), PRESSURE_MMHG)
    return _waveform(path, t, [x * MMHG_DYN_CM2 for x in p], period_s)
