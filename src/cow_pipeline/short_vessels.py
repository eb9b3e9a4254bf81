"""Short vessels: fewer cells, or merged into their junctions, so that no short (or strongly tapered)
vessel sets the whole network's time step.

The explicit scheme's step is the smallest dx / (|u| + c) over every cell of the network (CFL, thesis
(2.22)). A vessel gets round(L / dz) cells, at least 4, and more where its area changes by more than
max_area_change_per_cell per cell (solver/grid.py `vessel_cells`). So a vessel a few dz long gets cells
of L / 4: on a whole-brain tree (BraVa BG0003, dz 1 mm) a 0.9 mm vessel between two branch points gets
0.23 mm cells; and a small vessel whose radius falls threefold over 9 mm gets 44 cells of 0.2 mm. Each
cuts the step of all 8,000 cells to a fraction.

Such a vessel is far shorter than a wavelength (c / f ~ 0.6 m at the 16th harmonic of 0.9 Hz even in a
10 m/s vessel). So a vessel whose own cells would allow a step below `short_vessel_step_ratio` times the
step dz itself allows (the smallest dx / c0 of the vessels at least four dz long, at round(L / dz) cells):
1. gets as few cells as that needs, down to grid.MIN_SHORT_CELLS = 3 (its `n_nodes`) and to no more
   than `short_vessel_area_change` of area change per cell (the scheme's error grows with it, thesis
   (2.17): a tapered vessel keeps the cells its taper needs, and may still set the step); what it
   contributes, its resistance, inertance and volume, stays whole;
2. if three cells are still too short and it is *internal* (junctions at both ends), it is contracted:
   its two end nodes become one junction (the solver takes any number of vessels at a node), losing its
   viscous pressure drop; so only where that drop in the steady state with the case's boundaries
   (steady_network.py) is below `short_vessel_max_drop_mmHg` (0.1 mmHg). A narrow short vessel carrying
   much flow (BraVa BG0002: 0.9 mm at r 0.31 mm, 0.36 ml/s, 3.3 mmHg) keeps three cells and may set the
   step. A terminal vessel keeps its outlet and is never merged, nor one whose contraction would join two
   nodes another vessel already joins (a loop onto itself), nor one a scenario names (a stenosis on it).

Steps are compared at the reference state, c0 = sqrt(f / (2 rho)) (physics/wall.py); the solver's own
bound then holds at the cycle's pressures. What was changed is written into the case's metadata and
warned about; tests/accuracy/test_short_vessels.py checks that mean pressures and flows stay within 0.5 %
of a fine grid that keeps every vessel whole.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .network import Network
from .physics.wall import wave_speed0
from .solver.grid import MIN_NODES, MIN_SHORT_CELLS, vessel_cells
from .units import MMHG_DYN_CM2


@dataclass(frozen=True)
class ShortVessel:
    """A vessel given fewer cells (action 'cells') or merged into its junctions (action 'merged')."""

    name: str
    action: str
    from_node: str
    to_node: str
    length_cm: float
    r_mean_cm: float
    cells: int  # the cells it has now (0 when merged)
    step_s: float  # its own CFL step at the reference state with the usual cells
    step_rest_s: float  # the rest of the network's

    def describe(self) -> str:
        what = "merged" if self.action == "merged" else f"{self.cells} cells"
        return (f"{self.name} ({10 * self.length_cm:.2f} mm, r {10 * self.r_mean_cm:.2f} mm: {what}; its usual cells "
                f"allow a step of {self.step_s:.3g} s against {self.step_rest_s:.3g} s for the rest)")

    def to_dict(self) -> dict:
        return {"name": self.name, "action": self.action, "from": self.from_node, "to": self.to_node,
                "length_mm": round(10 * self.length_cm, 6), "r_mean_mm": round(10 * self.r_mean_cm, 6),
                "cells": self.cells}


def _wave_speed(v, rho: float) -> float:
    """The largest c0 along the vessel (at its narrower end or its middle: Olufsen's fit is stiffest where
    the vessel is narrowest) [cm/s]."""
    rs = (float(v.r0_cm(0.0)), float(v.r0_cm(0.5 * v.length_cm)), float(v.r0_cm(v.length_cm)))
    return max(float(wave_speed0(v.wall.f_dyn_cm2(r), rho)) for r in rs)


def fit_short_vessels(network: Network, settings, *, rho: float, keep=frozenset(),
                      steady_pressure=None) -> tuple[Network, list[ShortVessel]]:
    """The network with its short vessels given fewer cells or merged (module docstring), and what was
    changed. Vessels named in `keep` (a scenario places a stenosis on them) are left as they are.
    `steady_pressure()` gives the node pressures of the steady state with the case's boundaries
    (steady_network.py): a vessel whose mean pressure drop is above settings.short_vessel_max_drop_mmHg is
    never merged (it gets three cells)."""
    ratio = settings.short_vessel_step_ratio
    inc = network.incidence()
    c = {v.name: _wave_speed(v, rho) for v in network.vessels}
    step = {v.name: v.length_cm / vessel_cells(v, settings) / c[v.name] for v in network.vessels}
    # the step dz itself allows: the vessels long enough for four cells of about dz, at dz
    dz_cells = {v.name: max(MIN_NODES - 1, round(v.length_cm / settings.dz_cm)) for v in network.vessels}
    rest = [v.length_cm / dz_cells[v.name] / c[v.name] for v in network.vessels
            if v.length_cm >= (MIN_NODES - 1) * settings.dz_cm]
    if not rest:
        return network, []
    step_rest = min(rest)
    short = sorted((v for v in network.vessels if step[v.name] < ratio * step_rest and v.name not in keep
                    and not v.n_nodes), key=lambda v: v.length_cm)
    alias: dict[str, str] = {}

    def root(n):
        while n in alias:
            n = alias[n]
        return n

    changed, cells, dropped = [], {}, set()
    for v in short:
        r_mean = 0.5 * (float(v.r0_cm(0.0)) + float(v.r0_cm(v.length_cm)))
        # the most cells whose length still allows ratio * step_rest (at least MIN_SHORT_CELLS)
        # the fewest cells its taper allows (short_vessel_area_change per cell), at least MIN_SHORT_CELLS
        dlnA = abs(2.0 * math.log(v.r_distal_cm / v.r_proximal_cm))
        n_taper = max(MIN_SHORT_CELLS, math.ceil(dlnA / settings.short_vessel_area_change - 1e-9))
        # the most cells whose length still allows ratio * step_rest
        n = max(n_taper, math.floor(v.length_cm / (ratio * step_rest * c[v.name]) + 1e-9))
        if n >= vessel_cells(v, settings):
            continue
        if v.length_cm / n / c[v.name] >= ratio * step_rest or n_taper > MIN_SHORT_CELLS:
            cells[v.name] = n
            changed.append(ShortVessel(v.name, "cells", v.from_node, v.to_node, v.length_cm, r_mean, n,
                                       step[v.name], step_rest))
            continue
        a, b = root(v.from_node), root(v.to_node)
        internal = len(inc[v.from_node]) > 1 and len(inc[v.to_node]) > 1
        parallel = [w for w in network.vessels if w.name != v.name and w.name not in dropped
                    and {root(w.from_node), root(w.to_node)} == {a, b}]
        drop = 0.0
        if steady_pressure is not None:
            p = steady_pressure()
            drop = abs(p[v.from_node] - p[v.to_node]) / MMHG_DYN_CM2
        if not internal or a == b or parallel or drop > settings.short_vessel_max_drop_mmHg:
            cells[v.name] = MIN_SHORT_CELLS  # the best it can do; it still sets the step
            changed.append(ShortVessel(v.name, "cells", v.from_node, v.to_node, v.length_cm, r_mean,
                                       MIN_SHORT_CELLS, step[v.name], step_rest))
            continue
        alias[b] = a
        dropped.add(v.name)
        changed.append(ShortVessel(v.name, "merged", v.from_node, v.to_node, v.length_cm, r_mean, 0, step[v.name],
                                   step_rest))
    vessels = tuple(type(w)(**{**w.__dict__, "from_node": root(w.from_node), "to_node": root(w.to_node),
                               "n_nodes": cells[w.name] + 1 if w.name in cells else w.n_nodes})
                    for w in network.vessels if w.name not in dropped)
    kept = {n for w in vessels for n in (w.from_node, w.to_node)}  # a merged vessel's far node is gone
    return Network(vessels=vessels, node_xyz_mm={n: x for n, x in network.node_xyz_mm.items() if n in kept}), changed


def describe(merged: list[ShortVessel]) -> str:
    return "; ".join(m.describe() for m in merged)

