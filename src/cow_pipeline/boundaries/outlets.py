"""Outlets: the outlet blocks of patient.yaml (`outlets`, OUTLET_SPEC: a Windkessel, a resistance or a
structured tree at a named node or vessel end) and automatic outlets at every other boundary node
(`outlets_auto`, OUTLETS_AUTO_SPEC: the system's inflow shared by Murray's law, each outlet's resistance
from a target mean pressure). Outlets sized to territory demand are demand.py's."""

from __future__ import annotations

import math
import warnings

from ..case import Case
from ..errors import InputError
from ..params import Param, parse_block
from ..physics import structured_tree as st
from ..physics.boundary import FlowInlet, PressureBoundary, ResistanceOutlet, StructuredTreeOutlet
from ..physics.boundary import Windkessel3
from ..physics.boundary import C_RANGE, C_WHY, P_OUT_MMHG, P_OUT_WHY, R_RANGE, R_WHY
from ..physics.inflow import PeriodicWaveform
from ..physics.wall import characteristic_impedance
from ..solver.start import mean_flow
from ..units import MMHG_DYN_CM2
from .ends import end_radius_cm, systems

OUTLET_SPEC = (
    Param(name="node", unit="-", default=None, kind=str, doc="boundary node id"),
    Param(name="vessel", unit="-", default=None, kind=str, doc="or: the vessel whose to-node is the outlet"),
    Param(name="kind", unit="-", default="windkessel3", kind=str,
          choices=("windkessel3", "resistance", "structured_tree"), doc="outlet model"),
    Param(name="R1_dyn_s_cm5", unit="dyn s/cm^5", default=None, range=R_RANGE, why=R_WHY,
          doc="Windkessel proximal resistance"),
    Param(name="R2_dyn_s_cm5", unit="dyn s/cm^5", default=None, range=R_RANGE, why=R_WHY,
          doc="Windkessel distal resistance"),
    Param(name="C_cm5_dyn", unit="cm^5/dyn", default=None, range=C_RANGE, why=C_WHY, doc="Windkessel compliance"),
    Param(name="R_dyn_s_cm5", unit="dyn s/cm^5", default=None, check="positive", range=R_RANGE, why=R_WHY,
          doc="resistance outlet, or the zero-frequency resistance of a structured tree"),
    Param(name="tree", unit="-", default=None, kind=dict,
          doc="structured tree parameters (the structured_tree block of the case format; r_root_cm defaults to "
              "the outlet vessel's radius at its end)"),
    Param(name="p_out_mmHg", unit="mmHg", default=0.0, range=P_OUT_MMHG, why=P_OUT_WHY, doc="outflow pressure"),
)

# declared once for the automatic outlets of outlets_auto and of demand (demand.py)
AUTO_KIND = Param(name="kind", unit="-", default="windkessel3", kind=str, choices=("windkessel3", "structured_tree"),
                  doc="outlet model")
FLOW_SPLIT_EXPONENT = Param(name="flow_split_exponent", unit="-", default=3.0, check="nonnegative", range=(0.0, 10.0),
                            why="0 shares the flow equally, 2 by area, 3 is Murray's law; measured exponents are 2-3",
                            doc="outlet k receives q_k ~ r_k^n of the total mean inflow (n = 3: Murray's law)")
TIME_CONSTANT_S = Param(name="time_constant_s", unit="s", default=1.0, check="positive", range=(1.0e-3, 100.0),
                        why="arterial Windkessel time constants are 0.5-2 s, the thesis's MCA 0.97 s",
                        doc="windkessel3: C_k = tau / (R1 + R2) (default: the thesis's MCA Windkessel, R2 C = 0.97 s)")
AUTO_TREE = Param(name="tree", unit="-", default=None, kind=dict,
                  doc="structured_tree: parameters shared by every tree (alpha, beta, stiffness); r_min_cm and lrr are "
                      "chosen per outlet to meet its resistance (auto_tree)")

OUTLETS_AUTO_SPEC = (
    AUTO_KIND,
    Param(name="mean_pressure_mmHg", unit="mmHg", default=None, range=(0.0, 250.0),
          why="mean arterial pressure is 70-105 mmHg, cerebral arteries' 50-100; 250 is above any hypertensive "
              "crisis",
          doc="target mean pressure at the outlets: each outlet's zero-frequency resistance (R1 + R2, or the "
              "tree's Z(0)) is (p_mean - p_out) / q_k; or give total_resistance_dyn_s_cm5"),
    Param(name="total_resistance_dyn_s_cm5", unit="dyn s/cm^5", default=None, range=R_RANGE, why=R_WHY,
          doc="or: the total peripheral resistance of the outlets in parallel, split so that outlet k's "
              "resistance is R_total / s_k with s_k = r_k^n / sum r^n its flow share"),
    Param(name="total_compliance_cm5_dyn", unit="cm^5/dyn", default=None, range=C_RANGE, why=C_WHY,
          doc="windkessel3: the total peripheral compliance, split as C_k = s_k C_total (instead of "
              "time_constant_s); both splits keep R_k C_k = R_total C_total"),
    Param(name="p_out_mmHg", unit="mmHg", default=0.0, range=P_OUT_MMHG, why=P_OUT_WHY, doc="outflow pressure"),
    Param(name="pressure_at", unit="-", default="outlets", kind=str, choices=("outlets", "inlets"),
          doc="where mean_pressure_mmHg holds: 'outlets' (every outlet at it) or 'inlets' (the flow-weighted "
              "mean inlet pressure at it: each outlet's resistance is lowered by the network's own mean "
              "pressure drop to it, so a large tree keeps its pressures physiological)"),
    FLOW_SPLIT_EXPONENT,
    TIME_CONSTANT_S,
    AUTO_TREE,
)


def outlet_block(block, raw, network, node_of, *, blood, src):
    """One outlet block of patient.yaml (OUTLET_SPEC) -> its boundary model."""
    d = parse_block(block, OUTLET_SPEC, raw, source=src)
    node = node_of(block, d, 1)
    pout = d["p_out_mmHg"] * MMHG_DYN_CM2
    if d["kind"] != "structured_tree" and d["tree"] is not None:
        raise InputError("'tree' belongs to kind: structured_tree", source=src, field=f"{block}.tree")
    if d["kind"] == "windkessel3":
        for k in ("R1_dyn_s_cm5", "R2_dyn_s_cm5", "C_cm5_dyn"):
            if d[k] is None:
                raise InputError("a windkessel3 outlet needs R1_dyn_s_cm5, R2_dyn_s_cm5 and C_cm5_dyn",
                                 source=src, field=f"{block}.{k}")
        if d["R_dyn_s_cm5"] is not None:
            raise InputError("R_dyn_s_cm5 belongs to kind: resistance or structured_tree", source=src,
                             field=f"{block}.R_dyn_s_cm5")
        return Windkessel3.from_dict({"kind": "windkessel3", "node": node, "R1_dyn_s_cm5": d["R1_dyn_s_cm5"],
                                      "R2_dyn_s_cm5": d["R2_dyn_s_cm5"], "C_cm5_dyn": d["C_cm5_dyn"],
                                      "p_out_dyn_cm2": pout}, source=src, block=block)
    if d["kind"] == "resistance":
        if d["R_dyn_s_cm5"] is None:
            raise InputError("a resistance outlet needs R_dyn_s_cm5", source=src, field=f"{block}.R_dyn_s_cm5")
        return ResistanceOutlet.from_dict({"kind": "resistance", "node": node, "R_dyn_s_cm5": d["R_dyn_s_cm5"],
                                           "p_out_dyn_cm2": pout}, source=src, block=block)
    given = [k for k in ("R1_dyn_s_cm5", "R2_dyn_s_cm5", "C_cm5_dyn") if d[k] is not None]
    if given:
        raise InputError(f"{given[0]} does not belong to kind: structured_tree (its parameters go in 'tree'; "
                         "R_dyn_s_cm5 sets its zero-frequency resistance)", source=src, field=f"{block}.{given[0]}")
    tree = {"r_root_cm": end_radius_cm(network, node, src=src, field=block), **(d["tree"] or {})}
    if d["R_dyn_s_cm5"] is not None:  # a tree with this resistance: lrr and r_min chosen as for outlets_auto
        opts = {k: v for k, v in tree.items() if k not in ("r_root_cm", "lrr", "r_min_cm")}
        if {"lrr", "r_min_cm"} & set(d["tree"] or {}):
            raise InputError("with R_dyn_s_cm5 the tree's lrr and r_min_cm are chosen to meet it; give one or the "
                             "other", source=src, field=f"{block}.tree")
        return auto_tree(node, tree["r_root_cm"], d["R_dyn_s_cm5"], pout, opts, blood=blood, src=src)
    return StructuredTreeOutlet.from_dict({"kind": "structured_tree", "node": node, "p_out_dyn_cm2": pout, **tree},
                                          source=src, block=f"{block}.tree")


# r_min candidates for automatic trees [cm]: from 20 um capillary-sized ends to 0.05 cm
AUTO_TREE_R_MIN_CM = tuple(float(r) for r in (0.002, 0.003, 0.005, 0.0075, 0.01, 0.015, 0.02, 0.03, 0.05))


def auto_tree(node, r_root, R_target, p_out, tree_opts, *, blood, src):
    """A structured tree at `node` whose zero-frequency resistance is R_target. Z(0) is proportional to
    lrr (every length scales with it), and steps with r_min (whole generations come and go), so: for
    each candidate r_min (AUTO_TREE_R_MIN_CM, below the root) the lrr that meets R_target exactly; keep
    the pair whose lrr is closest to the given (default 50) in ratio."""
    base = StructuredTreeOutlet.from_dict({"kind": "structured_tree", "node": node, "r_root_cm": r_root,
                                           "p_out_dyn_cm2": p_out, **tree_opts}, source=src,
                                          block="outlets_auto.tree")
    best = None
    for r_min in (r for r in AUTO_TREE_R_MIN_CM if r < r_root):
        g = st.TreeGeometry(**{**base.geometry.__dict__, "r_min_cm": r_min})
        z0 = float(st.root_impedance(g, [0.0], rho=blood.density_g_cm3, mu=blood.viscosity_g_cm_s)[0].real)
        lrr = base.lrr * R_target / z0
        score = abs(math.log(lrr / base.lrr))
        if best is None or score < best[0]:
            best = (score, r_min, lrr)
    if best is None:
        raise InputError(f"the outlet vessel at node '{node}' (r = {r_root:g} cm) is narrower than every candidate "
                         f"minimum radius {AUTO_TREE_R_MIN_CM}", source=src, field="outlets_auto")
    return StructuredTreeOutlet(**{**base.__dict__, "r_min_cm": best[1], "lrr": best[2]})


def mean_drops_to(network, given, q_out: dict, *, p_ref: float, blood, settings) -> dict:
    """Mean pressure drop [dyn/cm^2] from the inlets to each outlet node of `q_out` in the steady state, on
    the solver's own mean model (solver/start.py `mean_flow`) with the flow inlets' mean flows in and q_out
    [ml/s] out; in each system the pressures are referred to its flow-weighted mean inlet pressure. Every
    boundary's flow is given, so the pressures are known up to a constant per system: one inlet per system
    is held at p_ref [dyn/cm^2], the pressure the vessels are to distend at (its flow then follows from
    mass balance, and equals its own, since q_out shares out each system's inflow)."""
    inflow = {b.node: b.mean_flow() for b in given if isinstance(b, FlowInlet)}
    period = next(b.waveform.period_s for b in given if isinstance(b, FlowInlet))
    system = systems(network)
    held, bcs = set(), []
    for n, q in inflow.items():
        if system[n] not in held:
            held.add(system[n])
            bcs.append(PressureBoundary(node=n, waveform=PeriodicWaveform.constant(p_ref, period)))
        else:
            bcs.append(FlowInlet(node=n, waveform=PeriodicWaveform.constant(q, period)))
    bcs += [FlowInlet(node=n, waveform=PeriodicWaveform.constant(-q, period)) for n, q in q_out.items()]
    taken = {b.node for b in bcs}
    bcs += [b for b in given if b.node not in taken]
    flow = mean_flow(Case(name="mean pressure drops", network=network, boundaries=tuple(bcs), blood=blood,
                          solver=settings))
    ref = {}
    for k in set(system.values()):
        ins = [n for n in inflow if system[n] == k]
        w = sum(inflow[n] for n in ins)
        ref[k] = sum(inflow[n] * flow.p_end[n] for n in ins) / w if w > 0 else 0.0
    return {n: float(ref[system[n]] - flow.p_end[n]) for n in q_out}


# an automatic outlet this wide (against the widest inlet of its system) taking this share of its system's
# inflow, among at least three outlets, is likely an inflow trunk the geometry stage took for an outlet (a
# whole-brain tree is cut open at the circle, so the other ICA and the basilar artery end as leaves)
TRUNK_OUTLET_RADIUS_RATIO = 0.9
TRUNK_OUTLET_SHARE = 0.2


def _warn_trunk_outlets(network, given, ends, q_out, src) -> None:
    system = systems(network)
    r_in, q_in = {}, {}
    for b in given:
        if isinstance(b, FlowInlet):
            k = system[b.node]
            r_in[k] = max(r_in.get(k, 0.0), end_radius_cm(network, b.node))
            q_in[k] = q_in.get(k, 0.0) + b.mean_flow()
    n_out = {}
    for n, _ in ends:
        n_out[system[n]] = n_out.get(system[n], 0) + 1
    for n, (vi, e) in ends:
        v, k = network.vessels[vi], system[n]
        r = end_radius_cm(network, n)
        share = q_out[n] / q_in[k]
        if n_out[k] >= 3 and r >= TRUNK_OUTLET_RADIUS_RATIO * r_in[k] and share >= TRUNK_OUTLET_SHARE:
            warnings.warn(f"{src}: the automatic outlet at node '{n}' (vessel '{v.name}', r = {10 * r:.2f} mm) takes "
                          f"{100 * share:.0f} % of its system's inflow and is as wide as an inflow trunk: if blood "
                          "enters there (another ICA or the basilar artery), make it an inlet (inlets, inlets_auto "
                          "or geometry_options.inlets)", stacklevel=2)


def _murray_split(network, given, ends, radii, d, src) -> tuple[dict, float, float]:
    """(q_out per automatic outlet node by r^n within its system, the total inflow, the mean pressure drop
    over the outlets p_mean - p_out [dyn/cm^2]) of outlets_auto, its blocks checked."""
    q_total = sum(b.mean_flow() for b in given if isinstance(b, FlowInlet))
    if not q_total > 0:
        raise InputError("needs flow inlets with a positive total mean flow", source=src, field="outlets_auto")
    weights = [r ** d["flow_split_exponent"] for r in radii]
    # a network in separate systems (a segmentation in pieces): each system's inflow leaves by its own
    # outlets, so the shares are taken within each system
    system = systems(network)
    q_in, w_sys = {}, {}
    for b in given:
        if isinstance(b, FlowInlet):
            q_in[system[b.node]] = q_in.get(system[b.node], 0.0) + b.mean_flow()
    for (n, _), w in zip(ends, weights):
        w_sys[system[n]] = w_sys.get(system[n], 0.0) + w
    for (n, (vi, _)) in ends:
        if not q_in.get(system[n], 0.0) > 0:
            raise InputError(f"the outlet at node '{n}' (vessel '{network.vessels[vi].name}') is in a system with no "
                             "positive mean inflow; give that system a flow inlet or the outlet its own condition",
                             source=src, field="outlets_auto")
    if (d["mean_pressure_mmHg"] is None) == (d["total_resistance_dyn_s_cm5"] is None):
        raise InputError("give exactly one of mean_pressure_mmHg or total_resistance_dyn_s_cm5", source=src,
                         field="outlets_auto")
    if d["total_resistance_dyn_s_cm5"] is not None:
        if not d["total_resistance_dyn_s_cm5"] > 0:
            raise InputError("must be positive (dyn s/cm^5)", source=src, field="outlets_auto.total_resistance_dyn_s_cm5")
        dp = d["total_resistance_dyn_s_cm5"] * q_total  # the same split: R_k = R_total / s_k
    else:
        dp = (d["mean_pressure_mmHg"] - d["p_out_mmHg"]) * MMHG_DYN_CM2
    if not dp > 0:
        raise InputError("mean_pressure_mmHg must exceed p_out_mmHg", source=src, field="outlets_auto")
    if d["total_compliance_cm5_dyn"] is not None:
        if d["kind"] != "windkessel3" or not d["total_compliance_cm5_dyn"] > 0:
            raise InputError("a positive total compliance, for kind: windkessel3", source=src,
                             field="outlets_auto.total_compliance_cm5_dyn")
    q_out = {n: q_in[system[n]] * w / w_sys[system[n]] for (n, _), w in zip(ends, weights)}
    return q_out, q_total, dp


def auto_outlets(network, given, raw, *, blood, settings, src):
    """Outlets for the boundary nodes that have none: outlet k takes the share r_k^n / sum r^n of its system's
    mean inflow (r_k its vessel's distal radius; the sum over the system's automatic outlets; a network in
    separate pieces is split per piece) and gets the zero-frequency resistance
    R_k = (p_mean - p_out) / q_k (or R_total / s_k from a total peripheral resistance: the same rule, since
    p_mean - p_out = R_total q_total). windkessel3: R1 = rho c0 / A0 of its vessel end (matched to the vessel, no
    reflection of the incident wave by R1: Alastruey et al. 2007), R2 = R_k - R1, C = tau / R_k.
    structured_tree: a tree rooted at r_k with Z(0) = R_k (`auto_tree`)."""
    d = parse_block("outlets_auto", OUTLETS_AUTO_SPEC, raw, source=src)
    taken = {b.node for b in given}
    inc = network.incidence()
    ends = [(n, ends[0]) for n, ends in inc.items() if len(ends) == 1 and n not in taken]
    if not ends:
        raise InputError("every boundary node already has a condition", source=src, field="outlets_auto")
    radii = [end_radius_cm(network, n) for n, _ in ends]
    q_out, q_total, dp = _murray_split(network, given, ends, radii, d, src)
    drop = {n: 0.0 for n in q_out}
    if d["pressure_at"] == "inlets":
        if d["mean_pressure_mmHg"] is None:
            raise InputError("pressure_at: inlets needs mean_pressure_mmHg", source=src, field="outlets_auto")
        drop = mean_drops_to(network, given, q_out, p_ref=d["mean_pressure_mmHg"] * MMHG_DYN_CM2, blood=blood,
                             settings=settings)
        low = [n for n in q_out if not dp - drop[n] > 0.1 * dp]
        if low:
            n = low[0]
            raise InputError(f"the network's own resistance takes {drop[n] / MMHG_DYN_CM2:.4g} mmHg of the "
                             f"{dp / MMHG_DYN_CM2:.4g} mmHg between the inlets' mean pressure and p_out on the way "
                             f"to the outlet at node '{n}' (vessel '{network.vessels[dict(ends)[n][0]].name}'), "
                             "leaving its outlet less than a tenth; raise mean_pressure_mmHg or give that outlet "
                             "its own condition", source=src, field="outlets_auto.pressure_at")
    _warn_trunk_outlets(network, given, ends, q_out, src)
    out = []
    for (n, (vi, e)), r in zip(ends, radii):
        v = network.vessels[vi]
        q_k = q_out[n]
        share = q_k / q_total
        R = (dp - drop[n]) / q_k
        A0 = math.pi * r**2
        if d["kind"] == "structured_tree":
            out.append(auto_tree(n, r, R, d["p_out_mmHg"] * MMHG_DYN_CM2, d["tree"] or {}, blood=blood, src=src))
            continue
        if d["tree"] is not None:
            raise InputError("'tree' belongs to kind: structured_tree", source=src, field="outlets_auto.tree")
        R1 = min(characteristic_impedance(A0, v.wall.f_dyn_cm2(r), blood.density_g_cm3), 0.5 * R)
        C = d["time_constant_s"] / R if d["total_compliance_cm5_dyn"] is None else share * d["total_compliance_cm5_dyn"]
        out.append(Windkessel3(node=n, R1_dyn_s_cm5=R1, R2_dyn_s_cm5=R - R1, C_cm5_dyn=C,
                               p_out_dyn_cm2=d["p_out_mmHg"] * MMHG_DYN_CM2))
    return tuple(out)
