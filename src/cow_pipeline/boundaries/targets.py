"""Outlet resistances that hold target mean flows, each within its bounds, on the solver's own mean model
(solver/start.py `mean_flow`): what the territory demand sizes its outlets with (demand.py: the lower bound
is the bed fully dilated at the lower limit of autoregulation) and what autoregulation restores after a
lesion (autoregulation.py: the bounds are the vasodilation and vasoconstriction limits).

With every target outlet drawing its target flow q_k (a constant sink), the mean static pressure p_k at
its vessel end gives the resistance that draws it, R_k = (p_k - p_out,k) / q_k. An outlet whose R_k falls
outside [R_lo,k, R_hi,k] is held at the bound it crossed (a resistance to its outflow pressure), draws
what that bound lets it, and every other outlet is sized again; an outlet held at a bound that would now
draw beyond its target on the side it crossed is let go again. The set settles in a few solves (each a
mean solve): a bound only moves a flow the way that takes an outlet away from its bound.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..case import Case
from ..errors import InputError
from ..physics.boundary import FlowInlet, ResistanceOutlet
from ..physics.inflow import PeriodicWaveform
from ..solver.start import mean_flow

#: at most this many mean solves while outlets reach their bounds
MAX_SOLVES = 12


@dataclass(frozen=True)
class Held:
    """The resistances found: R [dyn s/cm^5] per target outlet, the outlets held at a bound ('lo' or 'hi'),
    the mean flow with every target drawn in full (before any bound) and the mean flow found."""

    R: dict
    bound: dict
    at_targets: object
    flow: object


def hold_targets(case: Case, targets: dict, bounds: dict, p_out: dict, *, what: str, field: str) -> Held:
    """The resistances of the outlets in `targets` (node -> target mean flow, ml/s) that hold those flows in
    `case` (whose boundaries at those nodes are replaced), each within bounds[node] = (R_lo, R_hi) to its
    outflow pressure p_out[node] [dyn/cm^2]. `what`/`field` name the block in the message of a set that does
    not settle."""
    period = case.period_s
    held: dict = {}
    at_targets = None
    for _ in range(MAX_SOLVES):
        bcs = [b for b in case.boundaries if b.node not in targets]
        for n, q in targets.items():
            bcs.append(ResistanceOutlet(node=n, R_dyn_s_cm5=bounds[n][0 if held[n] == "lo" else 1], p_out_dyn_cm2=p_out[n])
                       if n in held else FlowInlet(node=n, waveform=PeriodicWaveform.constant(-q, period)))
        flow = mean_flow(case.with_changes(boundaries=tuple(bcs)))
        at_targets = at_targets or flow
        changed = False
        for n, q in targets.items():
            if n in held:
                R = bounds[n][0 if held[n] == "lo" else 1]
                drawn = (flow.p_end[n] - p_out[n]) / R
                if (drawn > q) if held[n] == "lo" else (drawn < q):  # past its target: the bound no longer binds
                    del held[n]
                    changed = True
                continue
            R = (flow.p_end[n] - p_out[n]) / q
            side = "lo" if R < bounds[n][0] else "hi" if R > bounds[n][1] else None
            if side:
                held[n] = side
                changed = True
        if not changed:
            R = {n: bounds[n][0 if held[n] == "lo" else 1] if n in held else (flow.p_end[n] - p_out[n]) / q
                 for n, q in targets.items()}
            return Held(R=R, bound=dict(held), at_targets=at_targets, flow=flow)
    raise InputError(f"the outlets reaching their bounds did not settle in {MAX_SOLVES} mean solves; accepted: "
                     f"{what}", source=case.source, field=field)
