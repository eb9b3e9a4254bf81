"""Outlets calibrated to a patient's measurements: patient.yaml's `calibrate:` block (issue 15).

The block names targets (a mean, systolic or diastolic pressure at a vessel's midpoint or at a node; a
vessel's mean flow; the flow share of a vessel, of the outlets of a label or of a territory), each with a
tolerance, and the parameters the calibration may move (factors on the total resistance of one outlet,
of each outlet, of a label's, a territory's or all outlets; on the compliance of such a group; on the
inflow: boundaries/factors.py says what a factor does to each outlet model). It runs on one scenario, the
control (`calibrate.scenario`, default the first), and its factors then apply to the patient's outlets in
every scenario and sweep (cases.build_cases, `calibration=`), which differ only by their own changes.

Method, with theta the logarithms of the factors and r(theta) = w (y(theta) - y*) / tol the targets'
residuals in units of their tolerances:

1. The linear fit: y_lin(theta) from the network's own mean and linearised solution, the one the solver
   starts from (solver/start.py: the nonlinear lumped mean flow, then the transmission-line harmonics of
   the inflow about it); theta_1 minimises |r_lin|^2 (scipy's trust-region least squares, bounded by the
   factors' lower and upper limits). About 15-100 ms per evaluation on the bundled networks.
2. The correction with full simulations (output space mapping; Gauss-Newton with the linear model's
   Jacobian): simulate at theta_k, take the defect d_k = y_sim(theta_k) - y_lin(theta_k), and fit again
   y_lin(theta) + d_k = y*. The defect (the nonlinear terms, the junctions' losses, the discretisation)
   changes slowly with the outlets, so each simulation removes most of what is left; stop when every
   target is within its tolerance, or after `max_simulations`. A target the parameters cannot meet (a
   factor at its limit) ends with the best fit and a warning naming it.

Before any fit, the targets' number of independent directions is the rank of their linear Jacobian with
respect to every outlet's resistance and compliance and the inflow; more of those than parameters, with
no target weighted, is bad input (a least-squares compromise needs the user's weights).

calibration.json (`CALIBRATION_FORMAT`; docs/formats.md) holds the factors found, each target against the
linear fit and what the last simulation reached, the iterations, the simulations used and the seconds.
"""

from __future__ import annotations

import json
import math
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

from . import anatomy
from .analysis.metrics import midpoint_statistics
from .anatomy import vessel_territories
from .cases import build_cases, load_patient
from .errors import InputError
from .boundaries.factors import COMPLIANCE_KINDS, RESISTANCE_KINDS, scaled_boundaries
from .params import Param, parse_block
from .physics.boundary import FlowInlet
from .solver import simulate
from .solver.grid import Grid
from .solver.start import mean_state, node_harmonics
from .units import MMHG_DYN_CM2

CALIBRATION_FORMAT = "cow_pipeline.calibration/1"
QUANTITIES = ("p_mean_mmHg", "p_sys_mmHg", "p_dia_mmHg", "q_mean_ml_s", "flow_share")
PRESSURES = ("p_mean_mmHg", "p_sys_mmHg", "p_dia_mmHg")
PARAMETER_KINDS = ("resistance", "compliance", "inflow_scale")
FACTOR_RANGE = (1.0e-4, 1.0e4)
FACTOR_WHY = "a factor on a resistance, a compliance or the inflow; 1e-4 to 1e4 spans every physiological change"
PULSE_SAMPLES = 256  # samples per period of the linear model's pressure, for its systolic and diastolic values

CALIBRATE_SPEC = (
    Param(name="scenario", unit="-", default=None, kind=str,
          doc="the scenario the targets are measured on, the control (default: the first scenario); it must use "
              "the patient's outlets (no outlets: of its own)"),
    Param(name="targets", unit="-", kind=list, doc="the measurements to meet (calibrate target)"),
    Param(name="parameters", unit="-", kind=list, doc="what the calibration may move (calibrate parameter)"),
    Param(name="max_simulations", unit="-", default=6, kind=int, range=(0, 50),
          why="each is a full simulation of the control; 0 stops after the linear fit",
          doc="the most full simulations of the correction"),
)

TARGET_SPEC = (
    Param(name="quantity", unit="-", kind=str, choices=QUANTITIES,
          doc="p_mean_mmHg, p_sys_mmHg, p_dia_mmHg (at a vessel's midpoint or a node), q_mean_ml_s (a vessel's "
              "mean flow, in its from -> to direction), flow_share (a vessel's mean flow, or the mean outflow of "
              "the outlets of a label or territory, over the total mean inflow)"),
    Param(name="vessel", unit="-", default=None, kind=str, doc="the vessel (its midpoint, as summary.json)"),
    Param(name="node", unit="-", default=None, kind=str,
          doc="or, for a pressure: the node (the end of its first vessel there)"),
    Param(name="label", unit="-", default=None, kind=str,
          doc="or, for a flow_share: the outlets whose vessel carries this label"),
    Param(name="territory", unit="-", default=None, kind=str, choices=anatomy.TERRITORIES,
          doc="or, for a flow_share: the outlets of this territory (analysis/territories.py)"),
    Param(name="value", unit="the quantity's", range=(-1.0e4, 1.0e4),
          why="a pressure in mmHg, a flow in ml/s or a share (a share must also be within [0, 1])",
          doc="the measured value"),
    Param(name="tolerance", unit="the quantity's", check="positive", range=(1.0e-9, 1.0e4),
          why="how close is met: e.g. 1 mmHg, 0.01 of a share",
          doc="the target is met when the simulation is within value +- tolerance"),
    Param(name="weight", unit="-", default=None, check="positive", range=(1.0e-6, 1.0e6),
          why="relative weights of a least-squares compromise",
          doc="the target's weight when there are more independent targets than parameters (default 1)"),
)

PARAMETER_SPEC = (
    Param(name="kind", unit="-", kind=str, choices=PARAMETER_KINDS,
          doc="resistance (outlets' total resistance), compliance (Windkessels' C) or inflow_scale (every flow "
              "inlet's waveform)"),
    Param(name="outlets", unit="-", default=None, kind=str,
          doc="which outlets: 'all' (one factor for all), 'each' (one factor per outlet), or a vessel name or "
              "node (one outlet)"),
    Param(name="label", unit="-", default=None, kind=str, doc="or: the outlets whose vessel carries this label"),
    Param(name="territory", unit="-", default=None, kind=str, choices=anatomy.TERRITORIES,
          doc="or: the outlets of this territory"),
    Param(name="lower", unit="-", default=0.01, check="positive", range=FACTOR_RANGE, why=FACTOR_WHY,
          doc="the smallest factor allowed"),
    Param(name="upper", unit="-", default=100.0, check="positive", range=FACTOR_RANGE, why=FACTOR_WHY,
          doc="the largest factor allowed"),
)


@dataclass(frozen=True)
class Target:
    name: str  # e.g. "p_mean_mmHg at MCA", "flow_share of territory R-MCA"
    field: str  # calibrate.targets[i], for messages
    quantity: str
    where: str  # vessel, node, label or territory
    key: str
    value: float
    tolerance: float
    weight: float
    outlets: tuple = ()  # the outlet nodes of a label or territory share


@dataclass(frozen=True)
class Parameter:
    name: str  # e.g. "resistance of MCA", "compliance of all"
    field: str
    kind: str
    nodes: tuple  # the outlet nodes it moves (empty for inflow_scale)
    lower: float
    upper: float


@dataclass
class Problem:
    """A parsed `calibrate:` block on its control case (the uncalibrated case of `scenario`)."""

    case: object
    source: str
    targets: list
    parameters: list
    max_simulations: int
    weighted: bool
    grid_nodes: dict = field(default_factory=dict)  # target index -> grid node of a pressure target
    linear_evaluations: int = 0

    @property
    def vector(self) -> np.ndarray:
        return np.array([t.value for t in self.targets])

    @property
    def scale(self) -> np.ndarray:
        """w / tol of every target: the residual in tolerances."""
        return np.array([t.weight / t.tolerance for t in self.targets])


# ---- parsing ---------------------------------------------------------------------------------
def _outlet_vessels(case) -> dict:
    """outlet node -> its vessel (the impedance outlets: every boundary but the prescribed ones)."""
    inc = case.network.incidence()
    return {b.node: case.network.vessels[inc[b.node][0][0]] for b in case.boundaries if b.role == "impedance"}


def _group(d, case, src, block) -> tuple[str, list]:
    """The outlets a block names: (description, [nodes]); 'each' gives one description per outlet."""
    outlets = _outlet_vessels(case)
    given = [k for k in ("outlets", "label", "territory") if d.get(k) is not None]
    if len(given) != 1:
        raise InputError("accepted: exactly one of 'outlets' (all, each, a vessel or node), 'label' or 'territory'",
                         source=src, field=block)
    k = given[0]
    if k == "outlets":
        name = d["outlets"]
        if name in ("all", "each"):
            return name, list(outlets)
        hit = [n for n, v in outlets.items() if n == name or v.name == name]
        if not hit:
            raise InputError(f"no outlet at a vessel or node named '{name}'; accepted: all, each, or one of the "
                             f"outlet vessels {', '.join(v.name for v in outlets.values())} or nodes "
                             f"{', '.join(outlets)}", source=src, field=f"{block}.outlets")
        return outlets[hit[0]].name, hit
    if k == "label":
        hit = [n for n, v in outlets.items() if v.label == d["label"]]
        if not hit:
            labels = sorted({v.label for v in outlets.values() if v.label})
            raise InputError(f"no outlet's vessel is labelled '{d['label']}'; accepted: the outlets' labels "
                             f"{', '.join(labels) or '(none)'}", source=src, field=f"{block}.label")
        return f"label {d['label']}", hit
    terr = vessel_territories(case.network.vessels)
    hit = [n for n, v in outlets.items() if terr.get(v.name) == d["territory"]]
    if not hit:
        have = sorted({terr.get(v.name) for v in outlets.values() if terr.get(v.name)})
        raise InputError(f"the network has no outlet in territory '{d['territory']}'; accepted: the territories "
                         f"its outlets reach: {', '.join(have) or '(none)'}", source=src, field=f"{block}.territory")
    return f"territory {d['territory']}", hit


def _target(i, raw, case, src) -> Target:
    block = f"calibrate.targets[{i}]"
    d = parse_block(block, TARGET_SPEC, raw, source=src)
    given = [k for k in ("vessel", "node", "label", "territory") if d[k] is not None]
    if len(given) != 1:
        raise InputError("accepted: exactly one of 'vessel', 'node', 'label' or 'territory'", source=src, field=block)
    where, q = given[0], d["quantity"]
    allowed = {"vessel": QUANTITIES, "node": PRESSURES, "label": ("flow_share",), "territory": ("flow_share",)}
    if q not in allowed[where]:
        raise InputError(f"got {q}; accepted for a {where} target: quantity {', '.join(allowed[where])}", source=src,
                         field=f"{block}.quantity")
    names = [v.name for v in case.network.vessels]
    if where == "vessel" and d["vessel"] not in names:
        raise InputError(f"no vessel named '{d['vessel']}'; accepted: {', '.join(names)}", source=src,
                         field=f"{block}.vessel")
    if where == "node" and d["node"] not in case.network.nodes:
        raise InputError(f"no node '{d['node']}'; accepted: {', '.join(case.network.nodes)}", source=src,
                         field=f"{block}.node")
    outlets = ()
    if where in ("label", "territory"):
        _, outlets = _group({where: d[where]}, case, src, block)
    if q == "flow_share" and not 0.0 <= d["value"] <= 1.0:
        raise InputError(f"got {d['value']!r}; accepted: a flow share within [0, 1] (of the total mean inflow)",
                         source=src, field=f"{block}.value")
    return Target(name=f"{q} at {where} {d[where]}", field=block, quantity=q, where=where, key=d[where],
                  value=d["value"], tolerance=d["tolerance"], weight=d["weight"] or 1.0, outlets=tuple(outlets))


def _parameters(i, raw, case, src) -> list[Parameter]:
    block = f"calibrate.parameters[{i}]"
    d = parse_block(block, PARAMETER_SPEC, raw, source=src)
    if not d["lower"] < 1.0 < d["upper"]:
        raise InputError(f"got lower {d['lower']:g} and upper {d['upper']:g}; accepted: lower < 1 < upper (the start, "
                         "factor 1, within them)", source=src, field=block)
    if d["kind"] == "inflow_scale":
        extra = [k for k in ("outlets", "label", "territory") if d[k] is not None]
        if extra:
            raise InputError(f"'{extra[0]}' does not belong to kind: inflow_scale (it scales every flow inlet); "
                             "accepted: kind and the limits",
                             source=src, field=f"{block}.{extra[0]}")
        if not any(isinstance(b, FlowInlet) for b in case.boundaries):
            raise InputError("the case has no flow inlet to scale (with demand: the inlets are pressure sources, whose "
                             "flow follows from the outlets); accepted: resistance or compliance", source=src,
                             field=f"{block}.kind")
        return [Parameter("inflow scale", block, "inflow_scale", (), d["lower"], d["upper"])]
    name, nodes = _group(d, case, src, block)
    kinds = RESISTANCE_KINDS if d["kind"] == "resistance" else COMPLIANCE_KINDS
    vessels = _outlet_vessels(case)
    for n in nodes:
        b = case.boundary_at(n)
        if b.kind not in kinds:
            raise InputError(f"the outlet at node '{n}' (vessel '{vessels[n].name}') is a {b.kind}; accepted for a "
                             f"{d['kind']} factor: {' or '.join(kinds)} outlets", source=src, field=block)
    if name == "each":
        return [Parameter(f"{d['kind']} of {vessels[n].name}", block, d["kind"], (n,), d["lower"], d["upper"])
                for n in nodes]
    return [Parameter(f"{d['kind']} of {name}", block, d["kind"], tuple(nodes), d["lower"], d["upper"])]


def _check_shares(targets, src) -> None:
    """Outlet groups' flow shares that add up to more than the whole inflow are unreachable."""
    groups = [t for t in targets if t.outlets]
    seen: set = set()
    for t in groups:
        if seen & set(t.outlets):
            return  # overlapping groups: no simple bound
        seen |= set(t.outlets)
    low = sum(t.value - t.tolerance for t in groups)
    if len(groups) > 1 and low > 1.0:
        raise InputError(f"the flow shares of {', '.join(t.name for t in groups)} add up to at least {low:.4g} of the "
                         "total inflow, which no non-negative resistances give (the outlets' shares add up to 1); "
                         "accepted: shares of separate outlets adding up to at most 1", source=src,
                         field="calibrate.targets")


def parse_problem(raw, case, *, source: str) -> Problem:
    """The `calibrate:` block (CALIBRATE_SPEC) on its control case -> a Problem (InputError naming the field)."""
    d = parse_block("calibrate", CALIBRATE_SPEC, raw, source=source)
    if not d["targets"]:
        raise InputError("no target; accepted: a list of target blocks (docs/formats.md)", source=source,
                         field="calibrate.targets")
    if not d["parameters"]:
        raise InputError("no parameter; accepted: a list of parameter blocks (docs/formats.md)", source=source,
                         field="calibrate.parameters")
    targets = [_target(i, t, case, source) for i, t in enumerate(d["targets"])]
    params = [p for i, raw_p in enumerate(d["parameters"]) for p in _parameters(i, raw_p, case, source)]
    names = [p.name for p in params]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise InputError(f"the parameter '{dup[0]}' is given twice; accepted: each outlet group once per kind",
                         source=source, field="calibrate.parameters")
    _check_shares(targets, source)
    weighted = any(isinstance(t, dict) and t.get("weight") is not None for t in d["targets"])
    prob = Problem(case=case, source=source, targets=targets, parameters=params,
                   max_simulations=d["max_simulations"], weighted=weighted)
    grid = Grid(case)
    inc = case.network.incidence()
    for k, t in enumerate(targets):
        if t.quantity in PRESSURES:
            prob.grid_nodes[k] = _grid_node(grid, case, t, inc)
    return prob


def _grid_node(grid, case, t, inc) -> int:
    """The grid node of a pressure target: its vessel's node nearest L/2, or its node's first vessel end."""
    if t.where == "node":
        return grid.end_node_index(grid.node_ends[t.key][0])
    vi = next(i for i, v in enumerate(case.network.vessels) if v.name == t.key)
    half = 0.5 * case.network.vessels[vi].length_cm
    best = min(((abs(grid.x_node[i] - half), i) for s in grid.seg_of_vessel[vi]
                for i in range(grid.off[s], grid.off[s] + grid.nn[s])))
    return int(best[1])


# ---- the model: factors -> case -> target values ----------------------------------------------
def factors(prob: Problem, theta) -> tuple[dict, float]:
    """(node -> (resistance factor, compliance factor), inflow scale) of log factors theta (a factor is the
    product of every parameter's that names the outlet)."""
    out: dict = {}
    scale = 1.0
    for p, th in zip(prob.parameters, theta):
        f = math.exp(th)
        if p.kind == "inflow_scale":
            scale *= f
        for n in p.nodes:
            r, c = out.get(n, (1.0, 1.0))
            out[n] = (r * f, c) if p.kind == "resistance" else (r, c * f)
    return out, scale


def case_at(prob: Problem, theta):
    f, s = factors(prob, theta)
    return prob.case.with_changes(boundaries=scaled_boundaries(prob.case.boundaries, f, s))


def _total_inflow(case, outflow_at) -> float:
    """The mean flow in at every inlet of `case` (flow inlets and pressure sources), from `outflow_at(node)`,
    the mean outflow at a boundary node (negative where blood enters): of the linear model or a simulation."""
    return float(-sum(outflow_at(b.node) for b in case.inlets))


def _outflow_linear(case, q_mean, node) -> float:
    inc = case.network.incidence()
    vi, end = inc[node][0]
    return float(q_mean[vi] if end == 1 else -q_mean[vi])


def linear_values(prob: Problem, theta) -> np.ndarray:
    """The targets' values from the control's mean and linearised solution at log factors theta."""
    case = case_at(prob, theta)
    grid = Grid(case)
    n_h = case.solver.start_harmonics
    q_mean, p_bar = mean_state(grid, n_h)
    pulse = {}
    if any(t.quantity in ("p_sys_mmHg", "p_dia_mmHg") for t in prob.targets):
        t_s = np.arange(PULSE_SAMPLES) * case.period_s / PULSE_SAMPLES
        harm = node_harmonics(grid, n_h)
        for k, i in prob.grid_nodes.items():
            p = np.full(PULSE_SAMPLES, p_bar[i])
            for w, P, _ in harm:
                p += (P[i] * np.exp(1j * w * t_s)).real
            pulse[k] = p
    prob.linear_evaluations += 1
    names = [v.name for v in case.network.vessels]
    q_in = _total_inflow(case, lambda n: _outflow_linear(case, q_mean, n))
    out = []
    for k, t in enumerate(prob.targets):
        if t.quantity == "p_mean_mmHg":
            out.append(p_bar[prob.grid_nodes[k]] / MMHG_DYN_CM2)
        elif t.quantity in ("p_sys_mmHg", "p_dia_mmHg"):
            p = pulse[k]
            out.append((p.max() if t.quantity == "p_sys_mmHg" else p.min()) / MMHG_DYN_CM2)
        elif t.quantity == "q_mean_ml_s":
            out.append(q_mean[names.index(t.key)])
        elif t.where == "vessel":
            out.append(q_mean[names.index(t.key)] / q_in)
        else:
            out.append(sum(_outflow_linear(case, q_mean, n) for n in t.outlets) / q_in)
    return np.array(out, dtype=float)


def simulated_values(prob: Problem, result) -> np.ndarray:
    """The targets' values from a full simulation (the midpoint statistics of summary.json; a node's
    pressure at the end of its first vessel; outlets' mean outflow from the boundaries)."""
    case = result.case
    q_in = _total_inflow(case, lambda n: result.boundary_mean_flow[n])
    inc = case.network.incidence()
    out = []
    for t in prob.targets:
        if t.where == "vessel":
            k = result.midpoint(t.key)
        elif t.where == "node":
            vi, end = inc[t.key][0]
            v = case.network.vessels[vi]
            k = result.nearest_probe(v.name, v.length_cm if end == 1 else 0.0)
        if t.where in ("vessel", "node"):
            s = midpoint_statistics(result.probe_p[k], result.probe_q[k])
            out.append(s["q_mean_ml_s"] / q_in if t.quantity == "flow_share" else s[t.quantity])
        else:
            out.append(sum(result.boundary_mean_flow[n] for n in t.outlets) / q_in)
    return np.array(out, dtype=float)


# ---- the fits ------------------------------------------------------------------------------------
def _bounds(prob):
    return (np.log([p.lower for p in prob.parameters]), np.log([p.upper for p in prob.parameters]))


def _fit(prob: Problem, theta0, defect) -> np.ndarray:
    """argmin over theta of |w (y_lin(theta) + defect - y*) / tol|^2 within the factors' limits."""
    lo, hi = _bounds(prob)
    x0 = np.clip(theta0, lo + 1e-12, hi - 1e-12)
    target, scale = prob.vector, prob.scale
    sol = least_squares(lambda th: scale * (linear_values(prob, th) + defect - target), x0, bounds=(lo, hi),
                        method="trf", diff_step=1e-6, xtol=1e-12, ftol=1e-12, gtol=1e-12, max_nfev=200)
    return sol.x


def independent_targets(prob: Problem) -> int:
    """The rank of the targets' linear Jacobian with respect to the log of every outlet's resistance and
    compliance (where the model has one) and of the inflow: how many independent directions they take."""
    case = prob.case
    base = Problem(case=case, source=prob.source, targets=prob.targets, parameters=[], max_simulations=0,
                   weighted=False, grid_nodes=prob.grid_nodes)
    full = []
    for b in case.boundaries:
        if b.kind in RESISTANCE_KINDS:
            full.append(Parameter("R", "", "resistance", (b.node,), 0.01, 100.0))
        if b.kind in COMPLIANCE_KINDS:
            full.append(Parameter("C", "", "compliance", (b.node,), 0.01, 100.0))
    full.append(Parameter("s", "", "inflow_scale", (), 0.01, 100.0))
    base.parameters = full
    h = 1e-4
    y0 = linear_values(base, np.zeros(len(full)))
    J = np.empty((len(prob.targets), len(full)))
    for j in range(len(full)):
        th = np.zeros(len(full))
        th[j] = h
        J[:, j] = (linear_values(base, th) - y0) / h
    prob.linear_evaluations += base.linear_evaluations
    J *= prob.scale[:, None]
    sv = np.linalg.svd(J, compute_uv=False)
    return int(np.sum(sv > 1e-6 * sv.max())) if sv.size and sv.max() > 0 else 0


@dataclass
class Outcome:
    theta: np.ndarray
    linear_theta: np.ndarray
    linear: np.ndarray  # the targets' values at the linear fit (linear model)
    reached: np.ndarray | None  # what the best simulation reached (None without simulations)
    iterations: list
    simulations: int
    seconds: float
    linear_seconds: float
    converged: bool
    missed: list  # names of the targets outside their tolerance


def _within(prob, y) -> np.ndarray:
    return np.abs(y - prob.vector) <= np.array([t.tolerance for t in prob.targets])


def _at_limit(prob, theta) -> bool:
    lo, hi = _bounds(prob)
    return bool(np.any(theta <= lo + 1e-6) or np.any(theta >= hi - 1e-6))


def run(prob: Problem, *, run_simulation=None, say=print) -> Outcome:
    """The linear fit, then the correction by full simulations (module docstring)."""
    run_simulation = run_simulation or (lambda case: simulate(case, store_fields=False))
    t0 = time.perf_counter()
    n_ind = independent_targets(prob)
    if n_ind > len(prob.parameters) and not prob.weighted:
        raise InputError(f"the {len(prob.targets)} targets take {n_ind} independent directions (the rank of their "
                         f"linear Jacobian) but there are only {len(prob.parameters)} parameters "
                         f"({', '.join(p.name for p in prob.parameters)}); accepted: at most as many independent "
                         "targets as parameters, or a weight on the targets for a least-squares compromise",
                         source=prob.source, field="calibrate.targets")
    theta = _fit(prob, np.zeros(len(prob.parameters)), 0.0)
    linear = linear_values(prob, theta)
    linear_theta = theta.copy()
    t_lin = time.perf_counter() - t0
    iterations = [{"iteration": 0, "kind": "linear fit", "factors": _named(prob, theta),
                   "values": _by_target(prob, linear), "seconds": t_lin}]
    say(f"linear fit ({prob.linear_evaluations} evaluations, {t_lin:.2f} s): "
        + ", ".join(f"{p.name} x{math.exp(th):.4g}" for p, th in zip(prob.parameters, theta)))
    best = None
    sims = 0
    for k in range(1, prob.max_simulations + 1):
        ts = time.perf_counter()
        result = run_simulation(case_at(prob, theta))
        sims += 1
        y = simulated_values(prob, result)
        cost = float(np.sum((prob.scale * (y - prob.vector)) ** 2))
        ok = _within(prob, y)
        iterations.append({"iteration": k, "kind": "simulation", "factors": _named(prob, theta),
                           "values": _by_target(prob, y), "within_tolerance": bool(ok.all()),
                           "converged": bool(result.converged), "seconds": time.perf_counter() - ts})
        say(f"simulation {k}: " + ", ".join(f"{t.name} {v:.5g} (target {t.value:g} +- {t.tolerance:g})"
                                            for t, v in zip(prob.targets, y)))
        if best is None or cost < best[0]:
            best = (cost, theta.copy(), y)
        if ok.all():
            break
        new = _fit(prob, theta, y - linear_values(prob, theta))
        if np.max(np.abs(new - theta)) < 1e-7 or (_at_limit(prob, new) and np.max(np.abs(new - theta)) < 1e-3):
            break  # no further step: a target can only be approached
        theta = new
    if best is None:
        theta_b, y_b = theta, None
        missed_mask = ~_within(prob, linear)
    else:
        _, theta_b, y_b = best
        missed_mask = ~_within(prob, y_b)
    missed = [t.name for t, m in zip(prob.targets, missed_mask) if m]
    if missed:
        warnings.warn(f"{prob.source}: field 'calibrate.targets': the best fit misses "
                      + "; ".join(f"{t.name} (target {t.value:g} +- {t.tolerance:g}, reached "
                                  f"{(y_b if y_b is not None else linear)[i]:.5g}; {t.field})"
                                  for i, t in enumerate(prob.targets) if missed_mask[i])
                      + (": a factor is at its limit, the target can only be approached" if _at_limit(prob, theta_b)
                         else f" after {sims} simulation(s) (calibrate.max_simulations)"), stacklevel=2)
    return Outcome(theta=theta_b, linear_theta=linear_theta, linear=linear, reached=y_b, iterations=iterations,
                   simulations=sims, seconds=time.perf_counter() - t0, linear_seconds=t_lin,
                   converged=not missed, missed=missed)


def _named(prob, theta) -> dict:
    return {p.name: math.exp(th) for p, th in zip(prob.parameters, theta)}


def _by_target(prob, y) -> dict:
    return {t.name: float(v) for t, v in zip(prob.targets, y)}


# ---- a patient ---------------------------------------------------------------------------------
def control_case(patient_yaml, *, network_spec=None):
    """(the calibrate block, the control's uncalibrated case) of a patient with a `calibrate:` block."""
    patient_yaml = Path(patient_yaml)
    src = str(patient_yaml)
    p = load_patient(patient_yaml)
    if p["calibrate"] is None:
        raise InputError("no calibrate: block to run; accepted: a patient.yaml with calibrate: {targets, parameters} "
                         "(docs/formats.md)", source=src, field="calibrate")
    raw = p["calibrate"]
    cases = [c for c in build_cases(patient_yaml, network_spec=network_spec) if not c.metadata.get("sweep")]
    scenario = raw.get("scenario") if isinstance(raw, dict) else None
    scenario = scenario if isinstance(scenario, str) else cases[0].scenario
    chosen = [c for c in cases if c.scenario == scenario]
    if not chosen:
        raise InputError(f"no scenario '{scenario}'; accepted: {', '.join(c.scenario for c in cases)}", source=src,
                         field="calibrate.scenario")
    sc = next((s for s in (p["scenarios"] or []) if isinstance(s, dict) and s.get("name") == scenario), {})
    if sc.get("outlets"):
        raise InputError(f"scenario '{scenario}' replaces outlets of its own; accepted: a control that uses the "
                         "patient's outlets (the calibrated factors apply to those)", source=src,
                         field="calibrate.scenario")
    return raw, chosen[0]


def calibrate_patient(patient_yaml, *, network_spec=None, run_simulation=None, say=print) -> dict:
    """Calibrate a patient's outlets: calibration.json's record (`record`)."""
    raw, case = control_case(patient_yaml, network_spec=network_spec)
    prob = parse_problem(raw, case, source=str(patient_yaml))
    out = run(prob, run_simulation=run_simulation, say=say)
    return record(prob, out)


def record(prob: Problem, out: Outcome) -> dict:
    """calibration.json: the factors, each target against the linear fit and the simulation, the outlets'
    values before and after, the iterations, the simulations used and the seconds."""
    f, s = factors(prob, out.theta)
    calibrated = case_at(prob, out.theta)
    vessels = _outlet_vessels(prob.case)
    before = {b.node: b for b in prob.case.boundaries}
    outlets = {}
    for n, (rf, cf) in f.items():
        outlets[n] = {"vessel": vessels[n].name, "kind": before[n].kind, "resistance_factor": rf,
                      "compliance_factor": cf, "before": before[n].to_dict(),
                      "after": calibrated.boundary_at(n).to_dict()}
    targets = []
    for i, t in enumerate(prob.targets):
        reached = None if out.reached is None else float(out.reached[i])
        targets.append({"name": t.name, "quantity": t.quantity, t.where: t.key, "value": t.value,
                        "tolerance": t.tolerance, "weight": t.weight, "linear_fit": float(out.linear[i]),
                        "reached": reached,
                        "within_tolerance": None if reached is None else abs(reached - t.value) <= t.tolerance})
    return {"format": CALIBRATION_FORMAT, "patient": prob.case.metadata.get("patient"),
            "scenario": prob.case.scenario, "source": prob.source, "converged": out.converged, "missed": out.missed,
            "method": "linear fit on the mean and linearised solution, then Gauss-Newton with the linear model's "
                      "Jacobian on the simulated targets (output space mapping)",
            "parameters": [{"name": p.name, "kind": p.kind, "outlets": list(p.nodes),
                            "vessels": [vessels[n].name for n in p.nodes], "factor": math.exp(th),
                            "linear_fit_factor": math.exp(th0), "lower": p.lower, "upper": p.upper}
                           for p, th, th0 in zip(prob.parameters, out.theta, out.linear_theta)],
            "targets": targets, "outlets": outlets, "inflow_scale": s, "iterations": out.iterations,
            "simulations": out.simulations, "linear_evaluations": prob.linear_evaluations,
            "linear_seconds": out.linear_seconds, "seconds": out.seconds}


def read_calibration(path) -> dict:
    """A calibration.json read back for the cases stage (InputError naming the file if it is not one)."""
    path = Path(path)
    try:
        d = json.loads(path.read_text())
    except (OSError, ValueError) as e:
        raise InputError(f"cannot read ({e}); accepted: the calibration.json `cow-pipeline calibrate` writes",
                         source=str(path)) from None
    if not isinstance(d, dict) or d.get("format") != CALIBRATION_FORMAT:
        got = d.get("format") if isinstance(d, dict) else type(d).__name__
        raise InputError(f"got {got!r}; accepted: {CALIBRATION_FORMAT!r}", source=str(path), field="format")
    return {**d, "path": str(path)}


def check_calibrate_block(patient_yaml, *, network_spec=None) -> Problem:
    """The `calibrate:` block parsed against the control's network, without fitting (the check stage's)."""
    raw, case = control_case(patient_yaml, network_spec=network_spec)
    return parse_problem(raw, case, source=str(patient_yaml))
