"""Analysis outputs (docs/formats.md, "Analysis"): `analysis/metrics.csv`, `analysis/sweep.csv` and
`analysis/<scenario>/wia.csv` and `analysis/<scenario>/wia_series.csv` (and `analysis/territories.csv`,
`analysis/bands.csv`), written in one atomic step; and the tables read back."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from ..errors import InputError
from ..layout import AnalysisLayout
from .atomic import atomic_dir

METRICS_ID_COLUMNS = ("scenario", "sweep", "variant", "vessel", "label", "area_reduction", "x_cm")


def write_analysis(out_dir: Path, analysis) -> None:
    with atomic_dir(Path(out_dir)) as tmp:
        files = AnalysisLayout(tmp)
        analysis.metrics.to_csv(files.metrics_csv, index=False, float_format="%.6g")
        analysis.sweep.to_csv(files.sweep_csv, index=False, float_format="%.6g")
        if getattr(analysis, "territories", None) is not None:
            analysis.territories.to_csv(files.territories_csv, index=False, float_format="%.6g")
        if getattr(analysis, "bands", None) is not None:
            analysis.bands.to_csv(files.bands_csv, index=False, float_format="%.6g")
        for scenario, table in analysis.wia.items():
            files.scenario_dir(scenario).mkdir()
            table.to_csv(files.wia_csv(scenario), index=False, float_format="%.6g")
            write_csv_rows(files.wia_series_csv(scenario), analysis.wia_series[scenario])


def write_csv_rows(path: Path, table: pd.DataFrame) -> None:
    """`table` as CSV, numbers to 6 significant digits, one %-format per row: DataFrame.to_csv with a
    float_format formats value by value and takes twice as long on a patient's 90 000 wia_series rows."""
    fmt = ",".join("%.6g" if pd.api.types.is_numeric_dtype(table[c]) else "%s" for c in table.columns)
    with open(path, "w") as fh:
        fh.write(",".join(table.columns) + "\n")
        fh.writelines(fmt % row + "\n" for row in table.itertuples(index=False, name=None))


def read_metrics(path: Path) -> pd.DataFrame:
    """analysis/metrics.csv with its columns checked; InputError naming the file otherwise."""
    path = Path(path)
    if not path.is_file():
        raise InputError("file not found; run `cow-pipeline analyse` first", source=str(path))
    try:
        df = pd.read_csv(path)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as e:
        raise InputError(f"not a readable CSV ({e})", source=str(path)) from None
    lost = [c for c in METRICS_ID_COLUMNS if c not in df.columns]
    if lost:
        raise InputError(f"columns {', '.join(lost)} missing; accepted: metrics.csv written by cow-pipeline "
                         "analyse", source=str(path))
    for c in ("sweep", "variant"):  # empty (read as NaN) for hand-written scenarios
        df[c] = df[c].astype(object).where(df[c].notna(), "").astype(str)
    return df


BANDS_ID_COLUMNS = ("scenario", "vessel", "class", "quantity", "value", "band_low", "band_high", "checked", "inside")


def read_bands(path: Path) -> pd.DataFrame:
    """analysis/bands.csv with its columns checked, `checked` as bool and `inside` as True, False or None (a
    vessel not checked); InputError naming the file otherwise."""
    path = Path(path)
    if not path.is_file():
        raise InputError("file not found; run `cow-pipeline analyse` first", source=str(path))
    try:
        df = pd.read_csv(path, keep_default_na=False, na_values={"value": [""], "band_low": [""], "band_high": [""]})
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as e:
        raise InputError(f"not a readable CSV ({e})", source=str(path)) from None
    lost = [c for c in BANDS_ID_COLUMNS if c not in df.columns]
    if lost:
        raise InputError(f"columns {', '.join(lost)} missing; accepted: bands.csv written by cow-pipeline analyse",
                         source=str(path))
    flags = {"True": True, "False": False, "": None}
    for c in ("checked", "inside"):
        bad = sorted(set(df[c].astype(str)) - set(flags))
        if bad:
            raise InputError(f"'{bad[0]}' is not True, False or empty", source=str(path), field=c)
        df[c] = df[c].astype(str).map(flags).astype(object)
    df["checked"] = df["checked"].astype(bool)
    return df
