"""The cohort's tables, from each patient's analysis files (no plotting): what the cohort report's
distribution figures draw per patient, and the count of its vessels outside their healthy bands.

* `distribution_rows`: one row per scenario and vessel of a patient's metrics.csv under its circle name
  (R-A1, R-A2, R-ICA for R-ICA-2), else its label, in one spelling (anatomy.canonical_label: R-Pcom and
  R-PComm are one label). A whole-brain tree (a territory
  with more than TREE_VESSELS_PER_TERRITORY vessels in territories.csv) is drawn per territory instead of
  per segment: one row per scenario and territory with the sum of the territory's outlet flows
  (`q_mean_ml_s`) and its share of the inflow (`flow_share`), labelled '<territory> (territory)', no
  pressure or pulsatility (a sum of outlets has neither); of its other vessels only those whose label is
  one vessel's (the inflow trunks R-ICA, L-ICA, BA) are kept, the rest (the tree's `CoW` segments) are in
  summary.csv.
* `outside_count`: a patient's vessels outside a band in its control scenario (analysis/bands.csv).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from .. import anatomy
from .bands import outside
from .tables import control_scenario

#: a circle of Willis puts at most a few vessels in a territory (A1, A2 and pieces of them); a whole-brain
#: tree tens (BraVa BG0003: 17-55)
TREE_VESSELS_PER_TERRITORY = 6
#: the metrics the cohort's distribution figures draw
DISTRIBUTION_METRICS = ("p_mean_mmHg", "q_mean_ml_s", "pulsatility_index", "flow_share")


#: the circle of Willis's names: TopCoW's labels and the geometry stage's segments (R-A1, R-A2, R-P1, R-P2)
CIRCLE_NAMES = frozenset(anatomy.TOPCOW_LABELS.values()) | frozenset(
    name for seg in anatomy.TOPCOW_SEGMENTS for name in seg[3:])


def canonical_labels(metrics: pd.DataFrame) -> pd.Series:
    """Each row's label in one spelling; the vessel's name where a row has no label."""
    label = metrics["label"].astype(object).where(metrics["label"].notna(), metrics["vessel"])
    return label.map(lambda s: anatomy.canonical_label(str(s)) or str(s))


def group_names(metrics: pd.DataFrame) -> pd.Series:
    """What a row is grouped under across patients: the vessel's circle-of-Willis name where its name
    without a piece number is one (R-A1 and R-A2 apart, though both are labelled R-ACA; R-ICA-2 -> R-ICA),
    else its label; each in one spelling."""
    roots = metrics["vessel"].astype(str).str.replace(r"-\d+$", "", regex=True).map(anatomy.canonical_label)
    return roots.where(roots.isin(CIRCLE_NAMES), canonical_labels(metrics))


def is_whole_brain_tree(territories: pd.DataFrame | None) -> bool:
    """Whether territories.csv shows a whole-brain tree: some territory with more vessels than a circle has."""
    if territories is None or territories.empty:
        return False
    own = territories[territories["territory"].isin(anatomy.TERRITORIES)]
    return bool((own["n_vessels"] > TREE_VESSELS_PER_TERRITORY).any())


def unperfused_vessels(bands: pd.DataFrame | None) -> set:
    """The vessels bands.csv leaves unchecked: those the case marks as carrying no flow (a piece the
    segmentation cut off; boundaries/demand.py), whose pulsatility and share mean nothing."""
    if bands is None or not len(bands):
        return set()
    return set(bands.loc[~bands["checked"].astype(bool), "vessel"])


def distribution_rows(metrics: pd.DataFrame, territories: pd.DataFrame | None = None, *,
                      unperfused: set = frozenset()) -> pd.DataFrame:
    """What the distribution figures draw of one patient (module docstring): columns scenario, label,
    area_reduction and DISTRIBUTION_METRICS; without the `unperfused` vessels."""
    rows = metrics[~metrics["vessel"].isin(unperfused)]
    rows = rows.assign(label=group_names(rows))
    cols = ["scenario", "label", "area_reduction", *DISTRIBUTION_METRICS]
    if not is_whole_brain_tree(territories):
        return rows[cols].reset_index(drop=True)
    per_label = rows.groupby(["scenario", "label"])["vessel"].transform("count")
    single = rows[(per_label == 1) & ~rows["label"].isin(anatomy.TERRITORIES)]
    t = territories[territories["territory"].isin(anatomy.TERRITORIES)]
    reduction = rows.groupby("scenario")["area_reduction"].max()
    terr = pd.DataFrame({"scenario": t["scenario"].to_numpy(), "label": [f"{x} (territory)" for x in t["territory"]],
                         "area_reduction": t["scenario"].map(reduction).to_numpy(),
                         "p_mean_mmHg": np.nan, "q_mean_ml_s": t["q_mean_ml_s"].to_numpy(),
                         "pulsatility_index": np.nan, "flow_share": t["share"].to_numpy()})
    return pd.concat([single[cols], terr[cols]], ignore_index=True)


def outside_count(bands: pd.DataFrame, metrics: pd.DataFrame) -> int:
    """The vessels outside one of their bands in the patient's control scenario (analysis/tables.py
    control_scenario of its metrics)."""
    return int(outside(bands, control_scenario(metrics))["vessel"].nunique())


def control_bands(bands: pd.DataFrame, metrics: pd.DataFrame) -> pd.DataFrame:
    """The checked band rows of the patient's control scenario (not the pieces without flow)."""
    return bands[(bands["scenario"] == control_scenario(metrics)) & bands["checked"].astype(bool)]
