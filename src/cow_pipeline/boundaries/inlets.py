"""Inlets: the inflow blocks of patient.yaml (`inlets`, INLET_SPEC) and the inflow by anatomy at every
other inlet node (`inlets_auto`, INLETS_AUTO_SPEC: a total shared by inflow-trunk class and inlet area,
Zarrinkoob et al. 2015). The inflow that follows territory demand instead is demand.py's."""

from __future__ import annotations

import math
from dataclasses import replace

from .. import anatomy
from ..errors import InputError
from ..io.waveform_csv import patient_file, read_flow_csv
from ..params import REQUIRED, Param, parse_block
from ..physics.boundary import FlowInlet
from ..physics.inflow import FLOW_ML_S, PERIOD_S, PeriodicWaveform
from ..physiology import population
from .ends import inlet_nodes

# inflow means (inlets' mean_ml_s, inlets_auto's total)
MEAN_FLOW_ML_S = (-1000.0, 1000.0)
MEAN_FLOW_WHY = ("a resting cardiac output is 83 ml/s, total cerebral flow 12 ml/s; a mean may be negative, "
                 "reversed flow as in a subclavian steal")

INLET_SPEC = (
    Param(name="node", unit="-", default=None, kind=str, doc="boundary node id"),
    Param(name="vessel", unit="-", default=None, kind=str, doc="or: the vessel whose from-node is the inlet"),
    Param(name="waveform_csv", unit="-", default=None, kind=str, doc="CSV with columns t_s, q_ml_s (one period)"),
    replace(PERIOD_S, doc="period of the table (default: its last time)"),
    Param(name="fourier", unit="-", default=None, kind=dict, doc="{period_s, a: [a0..], b: [b1..]} in ml/s"),
    Param(name="mean_ml_s", unit="ml/s", default=None, range=MEAN_FLOW_ML_S, why=MEAN_FLOW_WHY,
          doc="rescale the waveform to this mean flow"),
)

INLETS_AUTO_SPEC = (
    Param(name="waveform_csv", unit="-", kind=str,
          doc="CSV with columns t_s, q_ml_s: the inflow's shape, scaled to each inlet's mean flow"),
    replace(PERIOD_S, doc="period of the table (default: its last time)"),
    Param(name="total_ml_s", unit="ml/s", default=population.TOTAL_CEREBRAL_FLOW_ML_MIN / 60.0, check="positive",
          range=MEAN_FLOW_ML_S, why=MEAN_FLOW_WHY,
          doc="total mean inflow shared between the inlets (default 717 ml/min, Zarrinkoob et al. 2015)"),
    Param(name="ica_share", unit="-", default=population.INFLOW_SHARES["ICA"], check="unit_interval",
          doc="share of the total through the internal carotids when the vertebro-basilar inflow is an inlet "
              "too (Zarrinkoob et al. 2015: 72 %; the basilar or vertebrals take the rest)"),
    Param(name="flows_ml_s", unit="ml/s", default=None, kind=dict,
          doc="mean flow of named inlets, {label or vessel name: ml/s}; the other inlets share what is left "
              "of total_ml_s"),
)

def inlet_waveform(block, d, base, src) -> PeriodicWaveform:
    """The waveform of one inlet block (waveform_csv or fourier), rescaled to mean_ml_s when given."""
    if (d["waveform_csv"] is None) == (d["fourier"] is None):
        raise InputError("give exactly one of 'waveform_csv' or 'fourier'", source=src, field=block)
    if d["waveform_csv"]:
        wf = read_flow_csv(patient_file(base, d["waveform_csv"], src, f"{block}.waveform_csv"), d["period_s"])
    else:
        fd = parse_block(f"{block}.fourier", (
            replace(PERIOD_S, default=REQUIRED, doc="period"),
            replace(FLOW_ML_S, name="a", default=REQUIRED, doc="a0..aN"),
            replace(FLOW_ML_S, name="b", default=(), doc="b1..bN")), d["fourier"], source=src)
        try:
            wf = PeriodicWaveform.fourier(fd["period_s"], fd["a"], fd["b"])
        except ValueError as e:
            raise InputError(str(e), source=src, field=f"{block}.fourier") from None
    if d["mean_ml_s"] is not None:
        try:
            wf = wf.scaled_to_mean(d["mean_ml_s"])
        except ValueError as e:  # a waveform of zero mean
            raise InputError(str(e), source=src, field=f"{block}.mean_ml_s") from None
    return wf


def _inlet_vessels_of_label(network, label: str) -> list:
    """The vessels labelled `label` that start at an inlet node: one per separate system when a label comes
    in pieces (an ICA cut by a gap in the label map: blood enters each piece at its proximal end)."""
    inlets = set(inlet_nodes(network))
    return [v for v in network.vessels if v.label == label and v.from_node in inlets]


def _inlet_nodes_of(block, d, network, by_name, src) -> list[str]:
    """Inlet block -> its node(s): `node`, a vessel's from-node, or an anatomical label (R-ICA) -> the
    from-node of every piece of that label where blood enters."""
    if (d["node"] is None) == (d["vessel"] is None):
        raise InputError("give exactly one of 'node' or 'vessel'", source=src, field=block)
    if d["node"] is not None:
        return [d["node"]]
    if d["vessel"] in by_name:
        return [by_name[d["vessel"]].from_node]
    pieces = _inlet_vessels_of_label(network, d["vessel"])
    if pieces:
        return [v.from_node for v in pieces]
    labels = sorted({v.label for v in network.vessels if v.label})
    raise InputError(f"no vessel named '{d['vessel']}', and no vessel labelled so starts at an inlet; vessels: "
                     f"{', '.join(by_name)}; labels: {', '.join(labels) or 'none'}", source=src,
                     field=f"{block}.vessel")


def inlets(p, network, *, base, src) -> list:
    """The flow inlets: the `inlets` blocks, then `inlets_auto` at every other inlet node."""
    by_name = {v.name: v for v in network.vessels}
    out = []
    for i, raw in enumerate(p["inlets"]):
        block = f"inlets[{i}]"
        d = parse_block(block, INLET_SPEC, raw, source=src)
        wf = inlet_waveform(block, d, base, src)
        out += [FlowInlet(node=n, waveform=wf) for n in _inlet_nodes_of(block, d, network, by_name, src)]
    if p["inlets_auto"] is not None:
        out += _auto_inlets(network, out, p["inlets_auto"], base=base, src=src)
    if not out:
        raise InputError("no inflow: give 'inlets' (a list of inlet blocks) or 'inlets_auto'", source=src,
                         field="inlets")
    seen = set()
    for b in out:
        if b.node in seen:
            raise InputError(f"node '{b.node}' is given two inflows", source=src, field="inlets")
        seen.add(b.node)
    return out


def auto_inlet_flows(network, nodes, *, total_ml_s, ica_share, flows_ml_s=None, src=None) -> dict[str, float]:
    """Mean inflow [ml/s] of each inlet node by anatomy (Zarrinkoob et al. 2015).

    Each inlet belongs to its vessel's label. Inlets named in `flows_ml_s` (by label or vessel name) get that
    flow. The rest of `total_ml_s` goes to the remaining labels: when internal carotids (anatomy.inflow_class
    'ICA') and vertebro-basilar inlets ('VB') are both present, `ica_share` to the carotids and the rest to
    the vertebro-basilar labels; within a class, and when a label has no class (a vessel table's free text,
    V1 from a surface), in proportion to the inlet vessel's area r^2 (equal mean velocity). A label in
    pieces (separate systems of one segmentation) gives every piece the label's flow: the same blood
    crosses the gap."""
    flows_ml_s = dict(flows_ml_s or {})
    vessel_at = {}
    for n in nodes:
        (vi, _), = network.incidence()[n]
        vessel_at[n] = network.vessels[vi]
    groups: dict[str, list[str]] = {}
    for n in nodes:
        v = vessel_at[n]
        groups.setdefault(v.label or v.name, []).append(n)
    out: dict[str, float] = {}
    known = set(groups) | {v.name for v in vessel_at.values()}
    unknown = [k for k in flows_ml_s if k not in known]
    if unknown:
        raise InputError(f"no inlet labelled or named '{unknown[0]}'; inlets: {', '.join(sorted(known))}",
                         source=src, field=f"inlets_auto.flows_ml_s.{unknown[0]}")
    for k, q in flows_ml_s.items():
        if isinstance(q, bool) or not isinstance(q, (int, float)) or not (q > 0 and math.isfinite(q)):
            raise InputError(f"expected a positive mean flow in ml/s, got {q!r}", source=src,
                             field=f"inlets_auto.flows_ml_s.{k}")
    rest = {}
    for label, ns in groups.items():
        for n in ns:
            q = flows_ml_s.get(vessel_at[n].name, flows_ml_s.get(label))
            if q is not None:
                out[n] = float(q)
        if not any(n in out for n in ns):
            rest[label] = ns
    left = total_ml_s - sum(q for label, ns in groups.items() for n in ns[:1] if n in out)
    if rest and not left > 0:
        raise InputError(f"flows_ml_s take {total_ml_s - left:g} ml/s of the total {total_ml_s:g} ml/s and leave "
                         f"nothing for the inlets {', '.join(sorted(rest))}", source=src, field="inlets_auto")

    def area(label):  # the label's inlet area: its widest piece's [cm^2]
        return max(float(vessel_at[n].r0_cm(0.0)) ** 2 for n in rest[label])

    cls = {label: anatomy.inflow_class(label) for label in rest}
    if set(cls.values()) == {"ICA", "VB"}:
        class_flow = {"ICA": ica_share * left, "VB": (1.0 - ica_share) * left}
    else:  # one class, or labels without a class: by area alone
        cls = {label: "all" for label in rest}
        class_flow = {"all": left}
    for c, q_c in class_flow.items():
        members = [label for label in rest if cls[label] == c]
        a_sum = sum(area(label) for label in members)
        for label in members:
            for n in rest[label]:
                out[n] = q_c * area(label) / a_sum
    return out


def _auto_inlets(network, given, raw, *, base, src) -> list:
    """inlets_auto (INLETS_AUTO_SPEC): a flow inlet at every inlet node without one (`inlet_nodes`), mean
    flows from `auto_inlet_flows`, all with the shape of one waveform."""
    d = parse_block("inlets_auto", INLETS_AUTO_SPEC, raw, source=src)
    taken = {b.node for b in given}
    nodes = [n for n in inlet_nodes(network) if n not in taken]
    if not nodes:
        raise InputError("the network has no inlet node without a condition (an inlet is a boundary node where "
                         "its vessel starts)", source=src, field="inlets_auto")
    shape = read_flow_csv(patient_file(base, d["waveform_csv"], src, "inlets_auto.waveform_csv"), d["period_s"])
    flows = auto_inlet_flows(network, nodes, total_ml_s=d["total_ml_s"], ica_share=d["ica_share"],
                             flows_ml_s=d["flows_ml_s"], src=src)
    return [FlowInlet(node=n, waveform=shape.scaled_to_mean(flows[n])) for n in nodes]
