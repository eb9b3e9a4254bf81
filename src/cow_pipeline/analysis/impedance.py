"""Input impedance of the outlets at the harmonics of the period (thesis figure 3.4), for the report's
impedance figure: Z(omega_n) of each outlet model as the solver applies it, for a structured tree also the
tree's own recursion (physics/boundary.py, `impedance` and `exact_impedance`), and each one's impedance in
time z(t) over the period, the inverse FFT of Z at the period's harmonics 0..n_harmonics (thesis (3.23);
sum z dt = Z(0)) with Lanczos's sigma factors: Z tends to a constant at high frequency (an instantaneous
part, a delta at t = 0), so its truncated series rings (Gibbs); the factors sinc(n / (N + 1)) smooth that
delta into a pulse of width ~ T / N and leave the rest of z(t) as it is.
Units CGS: Z in dyn s/cm^5, z(t) in dyn s/cm^5 per s.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..physics.boundary import BoundaryContext
from ..physics.structured_tree import CHECKED_HARMONICS

TIME_SAMPLES = 512  # z(t) at 512 times over the period (every 2.1 ms of a 1.1 s period)


@dataclass(frozen=True)
class OutletImpedance:
    """One outlet's impedance at the harmonics f_n = n / T, n = 0..n_harmonics, and in time."""

    scenario: str
    node: str
    kind: str  # the outlet model (windkessel3, structured_tree, ...)
    f_hz: np.ndarray  # (n_harmonics + 1,)
    z_used: np.ndarray  # complex, dyn s/cm^5: the model the solver runs (for a tree: its rational fit)
    z_tree: np.ndarray | None  # complex, dyn s/cm^5: a structured tree's own recursion; None for other models
    t_s: np.ndarray | None = None  # (TIME_SAMPLES,) times over one period [s]
    zt_used: np.ndarray | None = None  # z(t) of the model the solver runs [dyn s/cm^5 / s]
    zt_tree: np.ndarray | None = None  # z(t) of a structured tree's own Z; None for other models
    fit_error: float | None = None  # a tree's fit: largest |Z_fit - Z| / |Z| at harmonics 1..CHECKED_HARMONICS


def _in_time(Z: np.ndarray, period_s: float) -> np.ndarray:
    """z(t) at TIME_SAMPLES times over the period from Z at harmonics 0..N (3.23), sigma-smoothed."""
    n = np.arange(Z.size)
    return np.fft.irfft(Z * np.sinc(n / Z.size), n=TIME_SAMPLES) * TIME_SAMPLES / period_s


def outlet_impedances(records, n_harmonics: int = CHECKED_HARMONICS, nodes=None) -> list[OutletImpedance]:
    """Every distinct outlet model (an outlet shared by several scenarios once, from the first) among the
    records' impedance boundaries; `nodes`: only those outlets (default: all)."""
    seen = set()
    out = []
    for rec in records:
        case = rec.case
        ctx = BoundaryContext(rho_g_cm3=case.blood.density_g_cm3, mu_g_cm_s=case.blood.viscosity_g_cm_s,
                              period_s=case.period_s)
        w = 2 * np.pi * np.arange(0, n_harmonics + 1) / case.period_s
        for b in case.boundaries:
            if b.role != "impedance" or b in seen or (nodes is not None and b.node not in nodes):
                continue
            seen.add(b)
            tree = b.kind == "structured_tree"
            out.append(OutletImpedance(
                scenario=rec.scenario, node=b.node, kind=b.kind, f_hz=w / (2 * np.pi),
                z_used=np.array([b.impedance(x, ctx) for x in w]),
                z_tree=b.exact_impedance(w, ctx) if tree else None,
                t_s=np.arange(TIME_SAMPLES) * case.period_s / TIME_SAMPLES,
                zt_used=_in_time(np.broadcast_to(np.asarray(b.impedance(w, ctx), dtype=complex), w.shape),
                                 case.period_s),
                zt_tree=_in_time(b.exact_impedance(w, ctx), case.period_s) if tree else None,
                fit_error=b.fit(ctx).fit_error if tree else None))
    return out
