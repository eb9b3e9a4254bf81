"""Parameter sweeps: a `sweeps:` block of patient.yaml expands into named scenarios.

    sweeps:
      - name: csens                  # prefix of every scenario name
        base: mca_stenosis_00        # the scenario the sweep starts from (default: the first)
        axes:                        # the Cartesian product of the axes
          - {stenosis: {vessel: MCA, at: inlet, length_fraction: 0.25}, parameter: area_reduction,
             values: [0.25, 0.5, 0.75, 0.9], label: MCA-ar}
          - {outlet: all, parameter: C_cm5_dyn, factors: [0.8, 1.2], label: C}
          - {wall: all, parameter: stiffness, factors: [0.9, 1.1]}
    max_scenarios: 1000              # refuse larger expansions (a guard against typos in big products)

Axes:
* `stenosis: {vessel, ...fixed stenosis keys}`, `parameter` one of the stenosis keys (area_reduction,
  length_fraction, position_fraction, Kt, Ku), `values`: the vessel's lesion is replaced by the fixed
  keys plus parameter = value (an area reduction of 0 means no lesion).
* `outlet: <vessel name> | <node id> | all`, `parameter` a numeric parameter of that outlet's model
  (R1_dyn_s_cm5, R2_dyn_s_cm5, C_cm5_dyn, R_dyn_s_cm5, lrr, r_min_cm, alpha, beta, ...), `factors`: the
  parameter is multiplied by each factor.
* `wall: <vessel name> | all`, `parameter: stiffness`, `factors`: the wall stiffness f = (4/3) E h / r0
  is multiplied by each factor (Olufsen's k1 and k3, or E).

A scenario is named `<name>_<label><value>` per axis joined by '_' (`csens_MCA-ar0.75_Cx0.8`): stable
(the same block gives the same names) and readable. Every expanded scenario is validated like a
hand-written one; an unknown key, vessel, node or parameter is an error naming it.
"""

from __future__ import annotations

import dataclasses
import itertools
import math

from .errors import InputError
from .network import STENOSIS_SPEC, WALL_SPEC, Network, Stenosis, Wall
from .params import Param, parse_block
from .physics.boundary import boundary_from_dict

MAX_SCENARIOS = 1000

SWEEP_SPEC = (
    Param(name="name", unit="-", kind=str, doc="prefix of the scenario names"),
    Param(name="base", unit="-", default=None, kind=str, doc="scenario the sweep starts from (default: the first)"),
    Param(name="description", unit="-", default="", kind=str, doc="free text"),
    Param(name="axes", unit="-", kind=list, doc="the axes; the sweep is their Cartesian product"),
)
AXIS_SPEC = (
    Param(name="stenosis", unit="-", default=None, kind=dict, doc="{vessel, fixed stenosis keys}: sweep a lesion"),
    Param(name="outlet", unit="-", default=None, kind=str, doc="vessel name, node id or 'all': scale an outlet parameter"),
    Param(name="wall", unit="-", default=None, kind=str, doc="vessel name or 'all': scale the wall stiffness"),
    Param(name="parameter", unit="-", kind=str, doc="the swept key"),
    Param(name="values", unit="-", default=None, kind=list, doc="values (stenosis axes)"),
    Param(name="factors", unit="-", default=None, kind=list, doc="multipliers (outlet and wall axes)"),
    Param(name="label", unit="-", default=None, kind=str, doc="name part for this axis (default: the parameter)"),
)
STENOSIS_PARAMETERS = tuple(p.name for p in STENOSIS_SPEC if p.name != "at")


def _fmt(x) -> str:
    return f"{x:g}"


class _Axis:
    def __init__(self, raw, block, src, case):
        d = parse_block(block, AXIS_SPEC, raw, source=src)
        targets = [k for k in ("stenosis", "outlet", "wall") if d[k] is not None]
        if len(targets) != 1:
            raise InputError("give exactly one of 'stenosis', 'outlet' or 'wall'", source=src, field=block)
        self.kind = targets[0]
        self.block, self.src, self.parameter = block, src, d["parameter"]
        self.label = d["label"] or d["parameter"]
        want, other = ("values", "factors") if self.kind == "stenosis" else ("factors", "values")
        if d[other] is not None:
            raise InputError(f"a {self.kind} axis takes '{want}', not '{other}'", source=src, field=f"{block}.{other}")
        steps = d[want]
        if not steps or not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                                for v in steps):
            raise InputError(f"'{want}' must be a non-empty list of finite numbers, got {steps!r}", source=src,
                             field=f"{block}.{want}")
        if want == "factors" and not all(v > 0 for v in steps):
            raise InputError(f"factors must be positive (a parameter scaled by zero or a negative number is no "
                             f"longer the model), got {steps!r}", source=src, field=f"{block}.factors")
        self.steps = [float(v) for v in steps]
        vessels = {v.name: v for v in case.network.vessels}
        if self.kind == "stenosis":
            fixed = dict(d["stenosis"])
            self.vessel = fixed.pop("vessel", None)
            if self.vessel not in vessels:
                raise InputError(f"no vessel named {self.vessel!r}; vessels: {', '.join(vessels)}", source=src,
                                 field=f"{block}.stenosis.vessel")
            if self.parameter not in STENOSIS_PARAMETERS:
                raise InputError(f"unknown stenosis parameter {self.parameter!r}; accepted: "
                                 f"{', '.join(STENOSIS_PARAMETERS)}", source=src, field=f"{block}.parameter")
            self.fixed = fixed
            for v in self.steps:  # each lesion checked like a hand-written one
                self._stenosis(v)
            self.name_part = [f"{self.label}{_fmt(v)}" for v in self.steps]
        elif self.kind == "outlet":
            outlets = [b for b in case.boundaries if b.role == "impedance"]
            by_vessel = {}
            for b in outlets:
                for v in case.network.vessels:
                    if b.node in (v.from_node, v.to_node):
                        by_vessel[v.name] = b.node
            target = d["outlet"]
            if target == "all":
                self.nodes = [b.node for b in outlets]
            elif target in by_vessel:
                self.nodes = [by_vessel[target]]
            elif target in {b.node for b in outlets}:
                self.nodes = [target]
            else:
                raise InputError(f"no outlet at {target!r}; accepted: 'all', an outlet vessel "
                                 f"({', '.join(by_vessel)}) or node", source=src, field=f"{block}.outlet")
            for b in outlets:
                if b.node in self.nodes and not isinstance(getattr(b, self.parameter, None), float):
                    names = [f.name for f in dataclasses.fields(b) if isinstance(getattr(b, f.name), float)]
                    raise InputError(f"outlet '{b.node}' ({b.kind}) has no parameter {self.parameter!r}; accepted: "
                                     f"{', '.join(names)}", source=src, field=f"{block}.parameter")
            for b in outlets:  # each scaled outlet checked against its declaration (ranges included)
                if b.node in self.nodes:
                    for k, f in enumerate(self.steps):
                        boundary_from_dict({**b.to_dict(), self.parameter: getattr(b, self.parameter) * f},
                                           source=src, block=f"{block}.factors[{k}]")
            self.name_part = [f"{self.label}x{_fmt(v)}" for v in self.steps]
        else:
            if self.parameter != "stiffness":
                raise InputError(f"unknown wall parameter {self.parameter!r}; accepted: stiffness", source=src,
                                 field=f"{block}.parameter")
            target = d["wall"]
            if target != "all" and target not in vessels:
                raise InputError(f"no vessel named {target!r}; accepted: 'all' or {', '.join(vessels)}", source=src,
                                 field=f"{block}.wall")
            self.vessels = list(vessels) if target == "all" else [target]
            for name in self.vessels:  # each scaled wall checked against WALL_SPEC (ranges included)
                for k, f in enumerate(self.steps):
                    w = scaled_wall(vessels[name].wall, f)
                    Wall.from_dict({p.name: getattr(w, p.name) for p in WALL_SPEC}, source=src,
                                   block=f"{block}.factors[{k}]")
            self.name_part = [f"{self.label}x{_fmt(v)}" for v in self.steps]

    def _stenosis(self, value) -> Stenosis:
        return Stenosis.from_dict({**self.fixed, self.parameter: value}, source=self.src,
                                  block=f"{self.block}.stenosis")

    def apply(self, case, k):
        v = self.steps[k]
        if self.kind == "stenosis":
            s = self._stenosis(v)
            vessels = tuple(dataclasses.replace(w, stenoses=(s,) if s.area_reduction > 0 else ())
                            if w.name == self.vessel else w for w in case.network.vessels)
            return case.with_changes(network=Network(vessels=vessels, node_xyz_mm=case.network.node_xyz_mm))
        if self.kind == "outlet":
            bcs = tuple(dataclasses.replace(b, **{self.parameter: getattr(b, self.parameter) * v})
                        if b.node in self.nodes else b for b in case.boundaries)
            return case.with_changes(boundaries=bcs)
        vessels = tuple(dataclasses.replace(w, wall=scaled_wall(w.wall, v)) if w.name in self.vessels else w
                        for w in case.network.vessels)
        return case.with_changes(network=Network(vessels=vessels, node_xyz_mm=case.network.node_xyz_mm))


def scaled_wall(wall, factor):
    """The wall with its stiffness f = (4/3) E h / r0 multiplied by factor at every r0."""
    if wall.stiffness == "olufsen_fit":
        return dataclasses.replace(wall, k1_dyn_cm2=wall.k1_dyn_cm2 * factor, k3_dyn_cm2=wall.k3_dyn_cm2 * factor)
    return dataclasses.replace(wall, E_dyn_cm2=wall.E_dyn_cm2 * factor)


def expand_sweeps(raw_sweeps, cases, *, src, max_scenarios=MAX_SCENARIOS) -> list:
    """The cases of every sweep (each from its base case), validated, in a stable order."""
    by_name = {c.scenario: c for c in cases}
    planned = []
    for i, raw in enumerate(raw_sweeps):
        block = f"sweeps[{i}]"
        d = parse_block(block, SWEEP_SPEC, raw, source=src)
        base_name = d["base"] or cases[0].scenario
        if base_name not in by_name:
            raise InputError(f"no scenario {base_name!r} to start from; scenarios: {', '.join(by_name)}", source=src,
                             field=f"{block}.base")
        base = by_name[base_name]
        if not d["axes"]:
            raise InputError("a sweep needs at least one axis", source=src, field=f"{block}.axes")
        axes = [_Axis(a, f"{block}.axes[{j}]", src, base) for j, a in enumerate(d["axes"])]
        n = 1
        for a in axes:
            n *= len(a.steps)
        planned.append((d, base, axes, n))
    total = sum(n for *_, n in planned)
    if total > max_scenarios:
        raise InputError(f"the sweeps expand to {total} scenarios, more than max_scenarios = {max_scenarios}; raise "
                         "max_scenarios if you mean it", source=src, field="max_scenarios")
    out, seen = [], set(by_name)
    for d, base, axes, _ in planned:
        for combo in itertools.product(*(range(len(a.steps)) for a in axes)):
            name = "_".join([d["name"], *(a.name_part[k] for a, k in zip(axes, combo))])
            if name in seen:
                raise InputError(f"scenario name {name!r} arises twice (from a sweep and another scenario or "
                                 "sweep)", source=src, field="sweeps")
            seen.add(name)
            case = base
            for a, k in zip(axes, combo):
                case = a.apply(case, k)
            params = {a.label: a.steps[k] for a, k in zip(axes, combo)}
            meta = {**base.metadata, "sweep": d["name"], "sweep_base": base.scenario,
                    "sweep_values": params,
                    "sweep_axes": [{"label": a.label, "kind": a.kind, "parameter": a.parameter} for a in axes],
                    "description": d["description"] or ", ".join(f"{k} {v:g}" for k, v in params.items())}
            out.append(case.with_changes(name=f"{base.name.split('/')[0]}/{name}", scenario=name,
                                         metadata=meta).validate())
    return out


def sweep_scenario_names(raw_sweeps) -> list[str]:
    """The scenario names a `sweeps:` block expands to, from the block alone (for the workflow, which plans
    jobs before any network exists). Unknown keys are left to `expand_sweeps`, which runs in the cases stage."""
    names = []
    for raw in raw_sweeps or ():
        parts = []
        for a in raw.get("axes") or ():
            label = a.get("label") or a.get("parameter", "")
            steps = a.get("values") if "stenosis" in a else a.get("factors")
            fmt = "{}{}" if "stenosis" in a else "{}x{}"
            parts.append([fmt.format(label, _fmt(float(v))) for v in steps or ()])
        for combo in itertools.product(*parts):
            names.append("_".join([raw.get("name", ""), *combo]))
    return names
