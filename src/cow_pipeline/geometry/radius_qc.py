"""Radius plausibility of a measured network: QC flags, a warning, and optionally the robust radius.

The resistance of a vessel goes with r^4, so one radius measured across a junction blob, or a
taper fitted to a few noisy sections and extrapolated to the vessel's ends, changes the flows a
lot. Every vessel gets `qc_flags`, short codes joined by ';' (empty when plausible):

* `taper_2x`: the fitted radius changes by more than a factor 2 along the vessel,
  max(r_p, r_d) / min(r_p, r_d) > 2 (the radii the model is given);
* `profile_2x`: the measured radius profile (the part outside the junction regions, measure.py)
  spans more than a factor 2 (95th over 5th percentile);
* `above_parent`: the vessel's robust radius `r_median_mm` exceeds its parent's by more than
  `TOLERANCE`. Vessels are oriented away from the inlets, so the parents are the vessels that end
  where it starts; two or more parents (a confluence: the P2 fed by the P1 and the PComm) are
  combined by Murray's law, r = (sum r_i^3)^(1/3);
* `comm_wider`: a communicating artery (PComm, AComm) wider, by more than `TOLERANCE`, than every
  vessel it joins at both of its ends;
* `radius_median`: the radius was replaced by `r_median_mm` (r_p = r_d, k = 0) because
  patient.yaml asked for it (`geometry_options: {implausible_radius: median}`).

TOLERANCE = 0.10: the radii of the synthetic tubes are measured to 5 % (docs/geometry.md), so two
radii, each up to 5 % off, may differ by 10 % without any real difference.

`resolution_mm` (0 for the segmentation inputs, whose radii are continuous): radii given in steps of
q (an SWC tree's quantised radii, geometry/swc.py) are each known to +-q/2 only, so a flag fires only
if it holds for every radius within those bounds: taper_2x when max - q/2 > 2 (min + q/2),
above_parent when r - q/2 > (1 + TOLERANCE) of the parents' (r_i + q/2) combined, comm_wider alike.
"""

from __future__ import annotations

from collections.abc import Callable

from ..anatomy import COMMUNICATING_NAMES
from .records import MeasuredVessel

TOLERANCE = 0.10
TAPER_FACTOR = 2.0
FLAGS = ("taper_2x", "profile_2x", "above_parent", "comm_wider", "radius_median")


def _robust(v: MeasuredVessel) -> float:
    return float(v.r_median_mm or v.r_proximal_mm)


def flags_of(vessels: list[MeasuredVessel], resolution_mm: float = 0.0) -> dict[str, list[tuple[str, str]]]:
    """vessel name -> [(code, why)] for every implausible radius (measured values, each known to
    +-resolution_mm/2)."""
    h = 0.5 * float(resolution_mm)
    ending: dict[str, list[MeasuredVessel]] = {}
    touching: dict[str, list[MeasuredVessel]] = {}
    for v in vessels:
        ending.setdefault(v.to_node, []).append(v)
        for n in (v.from_node, v.to_node):
            touching.setdefault(n, []).append(v)
    out: dict[str, list[tuple[str, str]]] = {}
    for v in vessels:
        f = []
        rp, rd = float(v.r_proximal_mm), float(v.r_distal_mm)
        if max(rp, rd) - h > TAPER_FACTOR * (min(rp, rd) + h):
            f.append(("taper_2x", f"r {rp:.2f} -> {rd:.2f} mm over {float(v.length_mm):.1f} mm "
                                  f"(k = {float(v.taper_k_per_cm):.2f} /cm)"))
        ratio = float(v.profile_ratio)
        if ratio > TAPER_FACTOR:
            f.append(("profile_2x", f"measured radii span a factor {ratio:.1f}"))
        r = _robust(v)
        parents = [p for p in ending.get(v.from_node, []) if p is not v]
        if parents:
            r_par = sum((_robust(p) + h) ** 3 for p in parents) ** (1.0 / 3.0) - h
            if r - h > (1.0 + TOLERANCE) * (r_par + h):
                names = " + ".join(p.name for p in parents)
                f.append(("above_parent", f"median r {r:.2f} mm > {r_par:.2f} mm of {names}"))
        if v.label in COMMUNICATING_NAMES:
            ends = [[w for w in touching.get(n, []) if w is not v] for n in (v.from_node, v.to_node)]
            if all(ends):
                widest = max((w for side in ends for w in side), key=_robust)
                if r - h > (1.0 + TOLERANCE) * (_robust(widest) + h):
                    f.append(("comm_wider", f"median r {r:.2f} mm > {_robust(widest):.2f} mm of {widest.name}, "
                                            "the widest vessel it joins"))
        if f:
            out[v.name] = f
    return out


def check(vessels: list[MeasuredVessel], *, replace_with_median: bool, source: str, warn: Callable[[str], None],
          resolution_mm: float = 0.0) -> None:
    """Set `qc_flags` on every vessel; with replace_with_median, flagged vessels get r_p = r_d =
    r_median_mm and k = 0. One warning lists the flagged vessels."""
    found = flags_of(vessels, resolution_mm)
    for v in vessels:
        codes = [c for c, _ in found.get(v.name, [])]
        if codes and replace_with_median:
            v.r_proximal_mm = v.r_distal_mm = _robust(v)
            v.taper_k_per_cm = 0.0
            codes.append("radius_median")
        v.qc_flags = ";".join(codes)
    if not found:
        return
    parts = [f"{name} [{', '.join(c for c, _ in fl)}]: {'; '.join(w for _, w in fl)}" for name, fl in found.items()]
    what = ("replaced by their median radius (geometry_options.implausible_radius: median)" if replace_with_median
            else "used as measured; patient.yaml `geometry_options: {implausible_radius: median}` replaces them by "
                 "their median radius")
    warn(f"{source}: {len(found)} vessel(s) with an implausible radius (qc_flags in vessels.csv): "
         + " | ".join(parts) + f". Their radii are {what}")
