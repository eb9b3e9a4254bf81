"""Per-vessel measures: length, radius profile, exponential taper fit (thesis eq. 2.11), tortuosity.

Junction regions. Where vessels meet, the lumen swells (the bifurcation blob, the carina) and the
cross-section cut normal to one vessel also cuts the others, so radii measured there are too large
and, through the r^4 of the resistance, matter. As VMTK's branch splitting
(vtkvmtkCenterlineBranchExtractor: a branch begins where its centerline leaves the
maximum-inscribed-sphere tube of the other centerlines, and the bifurcation region reaches one
sphere further, the "touching sphere"), `junction_exit` finds, walking away from a junction, the
first centerline point whose own inscribed sphere lies outside the junction's inscribed sphere (the
largest inscribed sphere at the node) and outside the inscribed-sphere tubes of the other vessels
that meet there. The part before it is the junction region and is not measured; a closed end leaves
out one radius (the inscribed sphere shrinks into the end cap).

Taper: r(x) = r_p exp(-k x) is fitted by least squares to ln r(x) over the measured part;
r_proximal and r_distal are the fitted values at x = 0 and x = L, and k = ln(r_p / r_d) / L as in
(2.11b). The fit is extrapolated over the junction regions to the vessel's ends, so it needs a
measured part of at least half the vessel (`FIT_FRACTION`); a shorter one cannot resolve a taper
(its slope would be carried over more than twice its length: the P1 of TopCoW CT 003, measured over
2.8 of its 6.9 mm, went from 0.33 to 2.00 mm) and the vessel gets the median radius of its measured
part and k = 0. A vessel whose measured part is shorter than a quarter of it (an AComm of a few mm
between two junctions) gets the narrowest section of its middle half (junction swelling only widens
the lumen) and k = 0. The
robust radius `r_median_mm` is the median of the measured part (the constant radius when there is
none); the radius QC (`radius_qc.py`) uses it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: the taper is fitted only over a measured part of at least this fraction of the vessel
FIT_FRACTION = 0.5
#: a measured part shorter than this fraction of the vessel is no measurement (constant narrowest section)
MEASURED_FRACTION = 0.25


@dataclass
class VesselMeasures:
    length_mm: float
    r_proximal_mm: float
    r_distal_mm: float
    r_mean_mm: float
    taper_k_per_cm: float
    tortuosity: float  # L / chord - 1 (VMTK's definition)
    r_median_mm: float  # median radius of the measured part (the constant radius if there is none)
    measured_mm: float  # length of the measured part (0: the vessel lies within its junction regions)
    profile_ratio: float  # 95th over 5th percentile of the measured radii (1 for a constant radius)


def arc_length(xyz: np.ndarray) -> np.ndarray:
    return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(xyz, axis=0), axis=1))])


def junction_exit(xyz: np.ndarray, r: np.ndarray, node_xyz: np.ndarray, r_node: float,
                  others: list[tuple[np.ndarray, np.ndarray]]) -> float:
    """Arc length from the junction end xyz[0] to the first point whose inscribed sphere (radius r)
    is outside the junction's inscribed sphere (centre node_xyz, radius r_node) and outside the
    inscribed-sphere tube of every other vessel at the junction (`others`: (points, radii)).
    The whole length when the vessel never leaves the junction region."""
    s = arc_length(xyz)
    out = np.linalg.norm(xyz - node_xyz, axis=1) >= r_node + r
    for oxyz, orad in others:
        # distance from each point to the other vessel's tube surface, min over its spheres
        gap = np.linalg.norm(xyz[:, None, :] - oxyz[None, :, :], axis=2) - orad[None, :]
        out &= gap.min(axis=1) >= r
    k = np.flatnonzero(out)
    return float(s[k[0]]) if k.size else float(s[-1])


def measure(xyz: np.ndarray, r: np.ndarray, *, trim_start: float | bool = True,
            trim_end: float | bool = True) -> VesselMeasures:
    """trim_*: length (mm) left out of the measured part at that end; True = one median radius."""
    s = arc_length(xyz)
    L = float(s[-1])
    rm = float(np.median(r))
    ta = rm if trim_start is True else float(trim_start or 0.0)
    tb = rm if trim_end is True else float(trim_end or 0.0)
    a, b = ta, L - tb
    chord = float(np.linalg.norm(xyz[-1] - xyz[0]))
    tort = L / chord - 1.0 if chord > 0 else float("inf")
    sel = (s >= a) & (s <= b) & (r > 0)
    if b - a < MEASURED_FRACTION * L or sel.sum() < 3:
        mid = (s >= 0.25 * L) & (s <= 0.75 * L) & (r > 0)
        rr = float(np.min(r[mid])) if mid.any() else rm
        return VesselMeasures(length_mm=L, r_proximal_mm=rr, r_distal_mm=rr, r_mean_mm=rr, taper_k_per_cm=0.0,
                              tortuosity=tort, r_median_mm=rr, measured_mm=0.0, profile_ratio=1.0)
    x, lr = s[sel], np.log(r[sel])
    p5, p95 = np.percentile(r[sel], [5, 95])
    r_med = float(np.median(r[sel]))
    if x[-1] - x[0] < FIT_FRACTION * L:
        return VesselMeasures(length_mm=L, r_proximal_mm=r_med, r_distal_mm=r_med, r_mean_mm=float(np.mean(r[sel])),
                              taper_k_per_cm=0.0, tortuosity=tort, r_median_mm=r_med, measured_mm=float(x[-1] - x[0]),
                              profile_ratio=float(p95 / p5))
    if np.ptp(x) > 0:
        slope, icpt = np.polyfit(x, lr, 1)
    else:
        slope, icpt = 0.0, float(np.log(rm))
    rp = float(np.exp(icpt))
    rd = float(np.exp(icpt + slope * L))
    return VesselMeasures(length_mm=L, r_proximal_mm=rp, r_distal_mm=rd, r_mean_mm=float(np.mean(r[sel])),
                          taper_k_per_cm=float(-slope * 10.0), tortuosity=tort, r_median_mm=r_med,
                          measured_mm=float(x[-1] - x[0]), profile_ratio=float(p95 / p5))
