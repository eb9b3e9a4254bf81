"""Input impedance of the outlets at the harmonics of the period (thesis figure 3.4), for the report's
impedance figure: Z(omega_n) of each outlet model as the solver uses it, and for a structured tree also the
tree's own recursion (physics/boundary.py, `impedance` and `exact_impedance`). Units CGS: Z in dyn s/cm^5.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..physics.boundary import BoundaryContext


@dataclass(frozen=True)
class OutletImpedance:
    """One outlet's impedance at the harmonics f_n = n / T, n = 0..n_harmonics."""

    scenario: str
    node: str
    kind: str  # the outlet model (windkessel3, structured_tree, ...)
    f_hz: np.ndarray  # (n_harmonics + 1,)
    z_used: np.ndarray  # complex, dyn s/cm^5: the model the solver runs (for a tree: its passive fit)
    z_tree: np.ndarray | None  # complex, dyn s/cm^5: a structured tree's own recursion; None for other models


def outlet_impedances(records, n_harmonics: int = 20, nodes=None) -> list[OutletImpedance]:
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
            out.append(OutletImpedance(
                scenario=rec.scenario, node=b.node, kind=b.kind, f_hz=w / (2 * np.pi),
                z_used=np.array([b.impedance(x, ctx) for x in w]),
                z_tree=b.exact_impedance(w, ctx) if b.kind == "structured_tree" else None))
    return out
