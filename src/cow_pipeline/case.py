"""A simulation case: network + blood + boundary conditions + solver settings, self-contained.

Case files are JSON (``format: cow_pipeline.case/1``), CGS units with the unit in every key:

    {"format": "cow_pipeline.case/1", "name": "...",
     "blood": {...}, "wall": {...}, "friction": {...},        # defaults for every vessel
     "vessels": [{"name", "from", "to", "length_cm", "r_proximal_cm", "r_distal_cm", ...}],
     "boundaries": [{"kind": "flow"|"pressure"|"pressure_source"|"closed"|"windkessel3"|"resistance"|
                     "structured_tree", "node": ...}],
     "solver": {...}, "metadata": {...}}

The scenario a case belongs to (the cases stage's `patient.yaml` scenario or sweep name) is the typed
field `Case.scenario`; case files keep it where they always had it, as `metadata.scenario`.

`Case.validate` checks the topology once: every boundary node (one vessel end) has exactly one
boundary condition, no junction has one, every node is reached from an inlet, names are unique.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field
from typing import Any

from .errors import InputError
from .network import Blood, Friction, Network, Vessel, Wall
from .params import Param, parse_block
from .physics.boundary import ClosedEnd, FlowInlet, PressureBoundary, PressureSource, boundary_from_dict
from .settings import SolverSettings

CASE_FORMAT = "cow_pipeline.case/1"

CASE_SPEC = (
    Param(name="format", unit="-", kind=str, doc=f"'{CASE_FORMAT}'"),
    Param(name="name", unit="-", kind=str, doc="case name"),
    Param(name="blood", unit="-", default=None, kind=dict, doc="blood block"),
    Param(name="wall", unit="-", default=None, kind=dict, doc="default wall block for all vessels"),
    Param(name="friction", unit="-", default=None, kind=dict, doc="default friction block"),
    Param(name="vessels", unit="-", kind=list, doc="vessel blocks"),
    Param(name="boundaries", unit="-", kind=list, doc="boundary-condition blocks"),
    Param(name="solver", unit="-", default=None, kind=dict, doc="solver settings"),
    Param(name="metadata", unit="-", default=None, kind=dict, doc="free-form provenance (not used by the solver)"),
)


@dataclass(frozen=True, kw_only=True)
class Case:
    name: str
    network: Network
    boundaries: tuple
    blood: Blood = field(default_factory=Blood)
    solver: SolverSettings = field(default_factory=SolverSettings)
    metadata: dict = field(default_factory=dict)  # free-form provenance; the scenario is not in it
    source: str | None = None
    scenario: str | None = None  # the scenario's name (patient.yaml scenario or sweep); None: a lone case

    def __post_init__(self):
        if "scenario" in self.metadata:  # a programming error: one place for the scenario
            raise ValueError("the scenario goes in Case.scenario, not in Case.metadata")

    # ---- derived ------------------------------------------------------------------------------
    @property
    def inlets(self):
        """The boundaries where blood enters: prescribed inflows, pressure sources, and prescribed pressures at
        a node where their vessel starts (a prescribed pressure where a vessel ends is an outlet)."""
        starts = {v.from_node for v in self.network.vessels}
        return [b for b in self.boundaries if isinstance(b, (FlowInlet, PressureSource))
                or (isinstance(b, PressureBoundary) and b.node in starts)]

    @property
    def outlets(self):
        """The boundaries where blood leaves: every boundary but the inlets and the closed ends."""
        inlets = {b.node for b in self.inlets}
        return [b for b in self.boundaries if b.node not in inlets and not isinstance(b, ClosedEnd)]

    @property
    def period_s(self) -> float:
        """The period of the prescribed waveforms (a constant's counts only where every one is constant: the
        friction's boundary layer and the harmonics depend on it); 1 s where none gives one."""
        waves = [b.waveform for b in self.boundaries if hasattr(b, "waveform") and not isinstance(b, ClosedEnd)]
        periods = {round(w.period_s, 12) for w in waves if not (w.kind == "fourier" and len(w.a) == 1)}
        if not periods:
            periods = {round(w.period_s, 12) for w in waves} if len({w.period_s for w in waves}) == 1 else set()
        if not periods:
            return 1.0
        if len(periods) > 1:
            raise InputError(f"all prescribed waveforms must share one period; got {sorted(periods)} s",
                             source=self.source, field="boundaries")
        return periods.pop()

    def boundary_at(self, node: str):
        for b in self.boundaries:
            if b.node == node:
                return b
        return None

    def with_changes(self, **kw) -> "Case":
        d = dict(name=self.name, network=self.network, boundaries=self.boundaries, blood=self.blood,
                 solver=self.solver, metadata=self.metadata, source=self.source, scenario=self.scenario)
        d.update(kw)
        return Case(**d)

    # ---- checks -------------------------------------------------------------------------------
    def validate(self) -> "Case":
        src = self.source
        vessels = self.network.vessels
        if not vessels:
            raise InputError("the network has no vessels", source=src, field="vessels")
        dup = [n for n, c in Counter(v.name for v in vessels).items() if c > 1]
        if dup:
            raise InputError(f"vessel name '{dup[0]}' is used more than once", source=src, field="vessels")
        for v in vessels:
            if v.from_node == v.to_node:
                raise InputError(f"vessel '{v.name}' starts and ends at node '{v.from_node}'", source=src,
                                 field=f"vessels[{v.name}]")
        inc = self.network.incidence()
        bnodes = Counter(b.node for b in self.boundaries)
        for n, c in bnodes.items():
            if n not in inc:
                raise InputError(f"boundary condition on node '{n}', which no vessel touches", source=src,
                                 field="boundaries")
            if c > 1:
                raise InputError(f"node '{n}' has {c} boundary conditions; one is allowed", source=src,
                                 field="boundaries")
        for n, ends in inc.items():
            if len(ends) == 1 and n not in bnodes:
                vname = vessels[ends[0][0]].name
                raise InputError(
                    f"node '{n}' (the {'start' if ends[0][1] == 0 else 'end'} of vessel '{vname}') is a boundary "
                    "but has no boundary condition; accepted: flow, pressure, pressure_source, closed, windkessel3, "
                    "resistance, structured_tree",
                    source=src, field="boundaries")
            if len(ends) > 1 and n in bnodes:
                raise InputError(f"node '{n}' joins {len(ends)} vessels; boundary conditions go on nodes with "
                                 "one vessel end", source=src, field="boundaries")
        for v in vessels:
            for s in v.stenoses:
                end_node = {"inlet": v.from_node, "outlet": v.to_node}.get(s.at)
                if end_node is not None and len(inc[end_node]) == 1 and isinstance(self.boundary_at(end_node),
                                                                                   FlowInlet):
                    raise InputError(f"a stenosis at the '{s.at}' of vessel '{v.name}' sits on a prescribed-flow "
                                     "inlet, where it cannot change the flow; use at: interior",
                                     source=src, field=f"vessels[{v.name}].stenoses")
        flow_inlets = [b for b in self.boundaries if isinstance(b, (FlowInlet, PressureSource))]
        press = [b for b in self.boundaries if isinstance(b, PressureBoundary)]
        if not flow_inlets and not press:
            raise InputError("the case has no inlet (a 'flow', 'pressure_source' or 'pressure' boundary)", source=src,
                             field="boundaries")
        # every node reached from a prescribed boundary (undirected)
        adj: dict[str, set] = {n: set() for n in inc}
        for v in vessels:
            adj[v.from_node].add(v.to_node)
            adj[v.to_node].add(v.from_node)
        seeds = [b.node for b in flow_inlets + press]  # a separate system may be held by a pressure alone
        seen, stack = set(seeds), list(seeds)
        while stack:
            for m in adj[stack.pop()]:
                if m not in seen:
                    seen.add(m)
                    stack.append(m)
        lost = [n for n in inc if n not in seen]
        if lost:
            names = [v.name for v in vessels if v.from_node == lost[0] or v.to_node == lost[0]]
            raise InputError(f"node '{lost[0]}' (vessel '{names[0]}') is not connected to any inlet",
                             source=src, field="vessels")
        _ = self.period_s
        return self

    # ---- files --------------------------------------------------------------------------------
    @classmethod
    def from_dict(cls, d: Any, *, source: str | None = None) -> "Case":
        v = parse_block("case", CASE_SPEC, d, source=source)
        if v["format"] != CASE_FORMAT:
            raise InputError(f"got {v['format']!r}; accepted: {CASE_FORMAT!r}", source=source, field="format")
        blood = Blood.from_dict(v["blood"] or {}, source=source)
        wall = Wall.from_dict(v["wall"] or {}, source=source)
        fr = Friction.from_dict(v["friction"] or {}, source=source)
        vessels = []
        for i, vd in enumerate(v["vessels"]):
            if not isinstance(vd, dict):
                raise InputError("each vessel must be a mapping", source=source, field=f"vessels[{i}]")
            vessels.append(Vessel.from_dict(vd, default_wall=wall, default_friction=fr, source=source))
        bcs = tuple(boundary_from_dict(b, source=source, block=f"boundaries[{i}]")
                    for i, b in enumerate(v["boundaries"]))
        solver = SolverSettings.from_dict(v["solver"] or {}, source=source)
        metadata = dict(v["metadata"] or {})
        scenario = metadata.pop("scenario", None)
        if scenario is not None and not isinstance(scenario, str):
            raise InputError(f"got {scenario!r}; accepted: the scenario's name, a string", source=source,
                             field="metadata.scenario")
        case = cls(name=v["name"], network=Network(vessels=tuple(vessels)), boundaries=bcs, blood=blood,
                   solver=solver, metadata=metadata, source=source, scenario=scenario)
        return case.validate()

    def to_dict(self) -> dict:
        return {
            "format": CASE_FORMAT,
            "name": self.name,
            "blood": {"density_g_cm3": self.blood.density_g_cm3, "viscosity_g_cm_s": self.blood.viscosity_g_cm_s},
            "vessels": [v.to_dict() for v in self.network.vessels],
            "boundaries": [b.to_dict() for b in self.boundaries],
            "solver": self.solver.to_dict(),
            "metadata": self.metadata_dict(),
        }

    def metadata_dict(self) -> dict:
        """The `metadata` block of a case file: the metadata with `scenario` where the cases stage writes it
        (after `patient`, else first), so that a case file reads back to the same case and is written as
        before the scenario became a field."""
        if self.scenario is None:
            return dict(self.metadata)
        items = list(self.metadata.items())
        at = next((i + 1 for i, (k, _) in enumerate(items) if k == "patient"), 0)
        return dict(items[:at] + [("scenario", self.scenario)] + items[at:])

