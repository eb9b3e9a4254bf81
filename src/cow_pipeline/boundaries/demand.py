"""Territory demand: the default boundary conditions of an imaged circle of Willis, in which every territory
draws the flow it needs and the inflow is what the territories draw (patient.yaml `demand:`, DEMAND_SPEC;
docs/physiology.md "Territory demand" has the choices and their reasons).

1. **Whose outlet.** Every automatic outlet belongs to a territory (anatomy/territories.py: one of the six
   of TERRITORIES, from the labels, an SWC tree's territory codes or a vessel table's `territory`), to the
   third A2 (label A2-3rd), to an inflow trunk (a vessel labelled ICA, BA, VA or CCA: a trunk cut by the
   image or by a gap in the segmentation, whose blood goes on in another piece), or to none ("other": a
   branch such as a cerebellar or an ophthalmic artery).
2. **Demand.** Territory T draws D_T = s_T Q, its share of the total cerebral flow Q (Zarrinkoob et al.
   2015: per side MCA 0.21, ACA 0.12, PCA 0.08 of 717 ml/min; physiology/population.py), shared by its
   outlets as r^n (r the outlet vessel's end radius, n = 3: Murray's law). A third A2 shares the two ACAs'
   demand with their outlets (it feeds the medial frontal lobes of both sides). An "other" outlet draws
   what the territory outlets of its system draw per r^n, times its r^n. A trunk outlet draws nothing (it
   is closed). A territory with no outlet draws nothing and is reported missing.
3. **Supply.** Every inlet whose vessel is an inflow trunk is a pressure source (physics/boundary.py
   PressureSource): the source pressure has the shape of a carotid pressure waveform (Boileau et al. 2015,
   physiology/carotid_pressure.csv) and the mean P + dP_s, behind the resistance R_i = dP_s / q_i, q_i the
   trunk's Murray share of its system's demand (r_i^n / sum r^n over the system's trunk inlets, r_i the mean
   radius of the trunk's inlet vessel). A trunk
   carrying q_i has its inlet at the population mean pressure P; the network decides how the flows divide.
   A network without trunk labels has every inlet a source. Another inlet, where trunks exist, is the end
   of a piece the segmentation cut off: closed. A system with no trunk inlet is not supplied: its ends are
   closed but one, a source at P that carries no mean flow, and its territories are reported not reached.
4. **Sizing** on the solver's own mean model (solver/start.py `mean_flow`): with every outlet drawing its
   demand D_k, the mean static pressure p_k at its vessel end gives its resistance R_k = (p_k - p_out) / D_k.
   Where p_k would be below p_min (the bed fully dilated: the lower limit of autoregulation), the outlet
   gets R_k = (p_min - p_out) / D_k instead and draws less than its demand (where the network offers a
   collateral, it has carried what it can first); the others are sized again until the set is stable. The
   record names such an outlet, the vessel on its way with the largest pressure drop, that vessel's radius
   and the radius at which it would let the outlet reach p_min at its full demand (Poiseuille: a drop
   scales as r^-4).
5. **Outlet models:** a three-element Windkessel R1 = s R_k, R2 = R_k - R1, C = tau / R_k, or a structured
   tree with Z(0) = R_k (outlets.auto_tree).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from .. import anatomy
from ..case import Case
from ..errors import InputError
from ..io.waveform_csv import patient_file, read_pressure_csv
from ..params import Param, parse_block
from ..physics.boundary import ClosedEnd, P_OUT_MMHG, P_OUT_WHY, PressureBoundary, PressureSource, Windkessel3
from ..physics.inflow import PERIOD_S
from ..physiology import population
from ..units import MMHG_DYN_CM2
from .ends import boundary_nodes, end_radius_cm, end_vessel, inlet_nodes, systems
from .outlets import AUTO_KIND, AUTO_TREE, FLOW_SPLIT_EXPONENT, TIME_CONSTANT_S, auto_tree
from .targets import hold_targets

#: the bundled source-pressure shape: Boileau et al. 2015 benchmark 2's 3-D reference pressure in the common
#: carotid artery (82-125 mmHg, period 1.1 s), used for its shape (scaled to the source's mean)
CAROTID_PRESSURE_CSV = Path(__file__).resolve().parent.parent / "physiology" / "carotid_pressure.csv"
#: Zarrinkoob et al. 2015's cohort: 49 adults of mean age 25 and 45 of mean age 71, so its 717 ml/min is the
#: total cerebral flow at about (49 * 25 + 45 * 71) / 94 = 47 years
REFERENCE_AGE_YEARS = 47.0
#: Amin-Hanjani et al. 2015 (n = 325, 18-84 years): the total cerebral flow falls 2.6 ml/min per year of age
CBF_ML_MIN_PER_YEAR = -2.6
#: a vessel whose mean flow needs a Poiseuille drop above this is named (narrow_vessels): a cerebral artery of a
#: healthy adult loses a few mmHg; 10 mmHg is more than the whole way from the ICA to the M1 loses
POISEUILLE_DROP_MMHG = 10.0
#: the outlet categories beside the territories
THIRD_A2, OTHER, TRUNK = "A2-3rd", "other", "trunk"

TOTAL_WHY = ("the total cerebral blood flow of healthy adults is 616-779 ml/min (10-13 ml/s) in the PC-MRI cohorts "
             "(Buijs 1998, Zarrinkoob 2015); 50 ml/s is above any brain's flow")
DEMAND_SPEC = (
    Param(name="total_ml_s", unit="ml/s", default=None, check="positive", range=(0.1, 50.0), why=TOTAL_WHY,
          doc="total cerebral blood flow Q the territories share (default: Zarrinkoob et al. 2015's 717 ml/min, "
              "or from age_years)"),
    Param(name="age_years", unit="years", default=None, range=(18.0, 100.0),
          why="the population sources measured adults of 18-84 years",
          doc="the patient's age: Q = 717 - 2.6 (age - 47) ml/min (Zarrinkoob's 717 ml/min at their cohort's mean "
              "age of 47 years, falling 2.6 ml/min per year: Amin-Hanjani et al. 2015); give this or total_ml_s"),
    Param(name="shares", unit="-", default=None, kind=dict,
          doc="each territory's share of Q, {R-MCA: 0.21, ...} (default Zarrinkoob et al. 2015: per side MCA 0.21, "
              "ACA 0.12, PCA 0.08; the other 0.18 leaves the carotids and the basilar before them); a territory "
              "left out draws nothing"),
    replace(FLOW_SPLIT_EXPONENT, doc="outlets of a territory (and trunk inlets of a system) share by r^n"),
    Param(name="inlets", unit="-", default=None, kind=dict, doc="the supply (DEMAND_INLETS_SPEC)"),
    Param(name="outlets", unit="-", default=None, kind=dict, doc="the outlet models (DEMAND_OUTLETS_SPEC)"),
)
DEMAND_INLETS_SPEC = (
    Param(name="waveform_csv", unit="-", default=None, kind=str,
          doc="CSV with columns t_s, p_mmHg: the source pressure's shape, scaled to its mean (default the bundled "
              "carotid pressure of Boileau et al. 2015's benchmark, 82-125 mmHg)"),
    PERIOD_S,
    Param(name="mean_pressure_mmHg", unit="mmHg", default=93.0, range=(40.0, 200.0),
          why="a healthy adult's mean arterial pressure is 70-105 mmHg; 200 is above a hypertensive crisis",
          doc="mean pressure at a trunk inlet carrying its nominal flow (93 mmHg: 120/80 mmHg, MAP = DBP + "
              "(SBP - DBP) / 3)"),
    Param(name="source_drop_mmHg", unit="mmHg", default=5.0, range=(0.1, 50.0),
          why="the extracranial carotid and vertebro-basilar arteries lose a few mmHg at their flows",
          doc="mean pressure drop from the source (the aortic root) to a trunk inlet at its nominal flow: sets "
              "the source resistance"),
)
DEMAND_OUTLETS_SPEC = (
    AUTO_KIND,
    Param(name="p_out_mmHg", unit="mmHg", default=10.0, range=P_OUT_MMHG, why=P_OUT_WHY,
          doc="outflow (venous, intracranial) pressure"),
    TIME_CONSTANT_S,
    Param(name="proximal_share", unit="-", default=0.49, check="fraction", range=(0.0, 0.9),
          why="R1 / (R1 + R2) is 0.485-0.52 in Kang 2023 Table 5.1; 0.9 leaves R2 a tenth",
          doc="windkessel3: R1 = share x R (Kang 2023 Table 5.1: MCA 0.485, ACA 0.52, PComm 0.52; gives the "
              "healthy MCA pulsatility index 0.8-0.9, where R1 = rho c0 / A0 gives 1.1-1.5)"),
    Param(name="min_pressure_mmHg", unit="mmHg", default=60.0, range=(20.0, 150.0),
          why="the classical lower limit of cerebral autoregulation is a perfusion pressure of 50-60 mmHg",
          doc="lowest mean pressure at which an outlet's bed still draws its demand (fully dilated below it: "
              "60 mmHg, a perfusion pressure of 50 mmHg over p_out; Lassen 1959, Paulson et al. 1990)"),
    AUTO_TREE,
)


def read_demand(raw, *, base, src) -> dict:
    """The demand block with its sub-blocks checked and its defaults filled in: total_ml_s, shares, the
    source waveform (`waveform`, a PeriodicWaveform in dyn/cm^2 with mean P + dP_s), and the rest."""
    d = parse_block("demand", DEMAND_SPEC, raw, source=src)
    d["inlets"] = parse_block("demand.inlets", DEMAND_INLETS_SPEC, d["inlets"] or {}, source=src)
    d["outlets"] = parse_block("demand.outlets", DEMAND_OUTLETS_SPEC, d["outlets"] or {}, source=src)
    if d["total_ml_s"] is not None and d["age_years"] is not None:
        raise InputError("give total_ml_s or age_years, not both", source=src, field="demand.age_years")
    if d["total_ml_s"] is None:
        age = REFERENCE_AGE_YEARS if d["age_years"] is None else d["age_years"]
        d["total_ml_s"] = (population.TOTAL_CEREBRAL_FLOW_ML_MIN + CBF_ML_MIN_PER_YEAR * (age - REFERENCE_AGE_YEARS)) / 60.0
    d["shares"] = _shares(d["shares"], src)
    o = d["outlets"]
    if not o["min_pressure_mmHg"] > o["p_out_mmHg"]:
        raise InputError(f"must exceed p_out_mmHg = {o['p_out_mmHg']:g}", source=src, field="demand.outlets.min_pressure_mmHg")
    if o["kind"] != "structured_tree" and o["tree"] is not None:
        raise InputError("'tree' belongs to kind: structured_tree", source=src, field="demand.outlets.tree")
    s = d["inlets"]
    if s["waveform_csv"] is None:
        shape = read_pressure_csv(CAROTID_PRESSURE_CSV, s["period_s"] or 1.1)
    else:
        shape = read_pressure_csv(patient_file(base, s["waveform_csv"], src, "demand.inlets.waveform_csv"), s["period_s"])
    d["waveform"] = shape.scaled_to_mean((s["mean_pressure_mmHg"] + s["source_drop_mmHg"]) * MMHG_DYN_CM2)
    return d


def _shares(given, src) -> dict:
    """Territory -> share of the total flow: Zarrinkoob's, or the given ones (each in [0, 1], at most 1 in all)."""
    if given is None:
        return dict(population.TERRITORY_SHARES)
    out = {}
    for t, x in given.items():
        if t not in anatomy.TERRITORIES:
            raise InputError(f"unknown territory {t!r}; accepted: {', '.join(anatomy.TERRITORIES)}", source=src,
                             field=f"demand.shares.{t}")
        if isinstance(x, bool) or not isinstance(x, (int, float)) or not 0.0 <= x <= 1.0:
            raise InputError(f"expected a share of the total flow in [0, 1], got {x!r}", source=src,
                             field=f"demand.shares.{t}")
        out[t] = float(x)
    if sum(out.values()) > 1.0 + 1e-9:
        raise InputError(f"the shares add up to {sum(out.values()):.4g}, more than the whole flow; accepted: shares "
                         "of at most 1 in all", source=src, field="demand.shares")
    return out


@dataclass
class DemandPlan:
    """What the rule decides before sizing: each automatic outlet's category and demand, each inlet's
    condition, and what is not supplied."""

    category: dict = field(default_factory=dict)  # outlet node -> territory, THIRD_A2, OTHER or TRUNK
    demand: dict = field(default_factory=dict)  # outlet node -> demand [ml/s] (0: closed)
    sources: dict = field(default_factory=dict)  # inlet node -> (nominal flow [ml/s], source resistance)
    closed: list = field(default_factory=list)  # inlet and outlet nodes closed
    held: dict = field(default_factory=dict)  # node -> a source of no mean flow in a system nobody supplies
    unperfused: list = field(default_factory=list)  # {"vessels": [...], "reason": ...}
    missing: list = field(default_factory=list)  # territories with no outlet
    not_reached: list = field(default_factory=list)  # territories whose outlets no trunk supplies
    given: list = field(default_factory=list)  # territories fed by the patient's own outlet blocks


def _category(network, node, territories) -> str:
    v, _ = end_vessel(network, node)
    label = anatomy.canonical_label(v.label)
    t = territories.get(v.name)
    if t in anatomy.TERRITORIES:
        return t
    if label == THIRD_A2:
        return THIRD_A2
    if anatomy.inflow_class(label) is not None:
        return TRUNK
    return OTHER


def plan_demand(network, territories: dict, taken: set, d: dict, *, src) -> DemandPlan:
    """Step 1-3 of the module docstring: categories, demands and the supply of every automatic boundary node
    (those not in `taken`). `territories`: vessel name -> territory (anatomy.vessel_territories)."""
    plan = DemandPlan()
    system = systems(network)
    inlets = [n for n in inlet_nodes(network) if n not in taken]
    outlets = [n for n in boundary_nodes(network) if n not in taken and n not in set(inlets)]
    trunks = {n for n in inlets if anatomy.inflow_class(anatomy.canonical_label(end_vessel(network, n)[0].label))}
    supplied = {system[n] for n in (trunks or inlets)}
    for n in outlets:
        plan.category[n] = _category(network, n, territories)
    # territories the patient's own outlet blocks feed: given, not missing
    given = {_category(network, n, territories) for n in boundary_nodes(network) if n in taken}
    plan.given = sorted(given & set(anatomy.TERRITORIES))
    n_exp = d["flow_split_exponent"]
    weight = {n: end_radius_cm(network, n) ** n_exp for n in outlets}
    _territory_demand(plan, weight, d["total_ml_s"], d["shares"], supplied, system, given)
    if not any(q > 0 for q in plan.demand.values()):
        raise InputError("no outlet of the network belongs to a territory (MCA, ACA or PCA of a side: TopCoW labels, an "
                         "SWC tree's territory codes or a vessel table's territory column); demand: needs one. For "
                         "another network give inlets (flows you know) and outlets_auto", source=src, field="demand")
    _supply(plan, network, inlets, trunks or set(inlets), supplied, system, d, n_exp)
    return plan


def _territory_demand(plan, weight, total, shares, supplied, system, given) -> None:
    """plan.demand per outlet (step 2), territories missing (no outlet, none `given` by an outlet block) or
    not reached."""
    cat = plan.category
    pooled = {t: [n for n in cat if cat[n] == t] for t in anatomy.TERRITORIES}
    third = [n for n in cat if cat[n] == THIRD_A2]
    groups = {t: (shares.get(t, 0.0) * total, ns) for t, ns in pooled.items()}
    if third:  # the third A2 shares the two ACAs' demand
        aca = groups.pop("R-ACA")[0] + groups.pop("L-ACA")[0]
        groups["ACA"] = (aca, pooled["R-ACA"] + pooled["L-ACA"] + third)
    for t, (need, ns) in groups.items():
        fed = [n for n in ns if system[n] in supplied]
        if not ns and t not in given:
            plan.missing.append(t)
        elif ns and not fed:
            plan.not_reached.append(t)
        w = sum(weight[n] for n in fed)
        for n in ns:
            plan.demand[n] = need * weight[n] / w if n in fed and w > 0 else 0.0
    plan.missing = [t for t in plan.missing if shares.get(t, 0.0) > 0]
    for n, c in cat.items():  # an other outlet draws what its system's territory outlets draw per r^n
        if c == OTHER and system[n] in supplied:
            mine = [m for m in cat if system[m] == system[n] and cat[m] not in (OTHER, TRUNK) and plan.demand[m] > 0]
            w = sum(weight[m] for m in mine)
            plan.demand[n] = weight[n] * sum(plan.demand[m] for m in mine) / w if w > 0 else 0.0
        elif c in (OTHER, TRUNK):
            plan.demand[n] = 0.0


def trunk_radius_cm(network, node) -> float:
    """A trunk's radius for its Murray share: its inlet vessel's mean radius along its length, not the radius
    at its end, which the image border or a gap makes the least certain (TopCoW 003: the same right ICA is
    2.56 mm at the CT's border and 1.97 mm at the MR's, 2.56 and 2.65 mm along the vessel)."""
    v, _ = end_vessel(network, node)
    x = np.linspace(0.0, v.length_cm, 33)
    return float(np.mean(np.asarray(v.r0_cm(x), float)))


def _supply(plan, network, inlets, trunks, supplied, system, d, n_exp) -> None:
    """Step 3: sources at the trunk inlets with their nominal flows; closed ends; unsupplied systems held."""
    s = d["inlets"]
    drop = s["source_drop_mmHg"] * MMHG_DYN_CM2
    need = {}
    for n, q in plan.demand.items():
        need[system[n]] = need.get(system[n], 0.0) + q
    w = {n: trunk_radius_cm(network, n) ** n_exp for n in trunks}
    w_sys = {}
    for n in trunks:
        w_sys[system[n]] = w_sys.get(system[n], 0.0) + w[n]
    total_w = sum(w.values())
    for n in trunks:
        k = system[n]
        nominal = need.get(k, 0.0) * w[n] / w_sys[k]
        # a trunk of a system that draws nothing: its resistance as if it carried its radius's share of all
        plan.sources[n] = (nominal, drop / (nominal if nominal > 0 else d["total_ml_s"] * w[n] / total_w))
    plan.closed += [n for n in inlets if n not in trunks]
    plan.closed += [n for n, q in plan.demand.items() if q == 0.0]
    for k in sorted(set(system.values())):
        vessels = [v.name for v in network.vessels if system[v.from_node] == k]
        if k not in supplied:
            ends = [n for n in boundary_nodes(network) if system[n] == k]
            widest = max(ends, key=lambda n: end_radius_cm(network, n))
            plan.held[widest] = True
            plan.closed = [n for n in plan.closed if n != widest] + [n for n in ends if n != widest and n not in plan.closed]
            plan.unperfused.append({"vessels": vessels, "reason": "a piece of the network that no inflow trunk (ICA, "
                                    "basilar, vertebral) feeds, cut off by the segmentation: held at the mean pressure, "
                                    "no flow"})
        elif need.get(k, 0.0) == 0.0:
            labels = sorted({anatomy.canonical_label(network.vessel(v).label) for v in vessels} - {""})
            plan.unperfused.append({"vessels": vessels, "reason": f"a piece of {', '.join(labels) or 'the network'} "
                                    "that reaches no territory (cut off by the segmentation: its blood goes on in "
                                    "another piece): closed, no flow"})


def _design(plan, given, d) -> tuple:
    """The boundaries the demand's outlets are sized in (targets.hold_targets puts each demanding outlet in):
    the patient's own outlets, the sources as they will be (the mean model takes their mean), the held
    sources and the closed ends."""
    out = list(given)
    out += [PressureSource(node=n, waveform=d["waveform"], R_dyn_s_cm5=R) for n, (_, R) in plan.sources.items()]
    out += [_held(n, d) for n in plan.held]
    out += [ClosedEnd(node=n) for n in plan.closed]
    return tuple(out)


def _held(node, d):
    """The source of a system nobody supplies: the mean pressure P (no mean flow goes anywhere)."""
    return PressureBoundary(node=node, waveform=d["waveform"].scaled_to_mean(d["inlets"]["mean_pressure_mmHg"] * MMHG_DYN_CM2))


def size_outlets(network, plan, given, d, *, blood, settings, src):
    """Step 4 (targets.hold_targets): (R per demanding outlet [dyn s/cm^5], the outlets held at their lower
    limit, the mean flow at full demand, the mean flow of the sized outlets)."""
    o = d["outlets"]
    p_out, p_min = o["p_out_mmHg"] * MMHG_DYN_CM2, o["min_pressure_mmHg"] * MMHG_DYN_CM2
    demanding = {n: q for n, q in plan.demand.items() if q > 0}
    case = Case(name="demand sizing", network=network, boundaries=_design(plan, given, d), blood=blood,
                solver=settings, source=src)
    # below p_min at its demand the bed is fully dilated: R_lo = (p_min - p_out) / q; no upper bound
    held = hold_targets(case, demanding, {n: ((p_min - p_out) / q, math.inf) for n, q in demanding.items()},
                        {n: p_out for n in demanding}, what="a lower demand.outlets.min_pressure_mmHg or "
                        "demand.total_ml_s", field="demand")
    return held.R, set(held.bound), held.at_targets, held.flow


def _limiting_vessel(network, flow, node, deficit: float) -> dict:
    """The vessel with the largest mean pressure drop on the way from the supply to outlet `node` (upstream,
    at each node the vessel bringing the most flow), its radius and the radius at which its drop would be
    `deficit` [dyn/cm^2] lower (the drop of a vessel scales as r^-4: Poiseuille)."""
    into = {}
    for v in network.vessels:
        q = flow.q_ml_s[v.name]
        a, b = (v.from_node, v.to_node) if q >= 0 else (v.to_node, v.from_node)
        into.setdefault(b, []).append((abs(q), v, a))
    seen, at, best = set(), node, None
    while at in into and at not in seen:
        seen.add(at)
        _, v, up = max(into[at], key=lambda x: x[0])
        dp = abs(flow.p_node[v.from_node] - flow.p_node[v.to_node])
        if best is None or dp > best[0]:
            best = (dp, v)
        at = up
    if best is None:
        return {}
    dp, v = best
    r_mm = 5.0 * (v.r_proximal_cm + v.r_distal_cm)
    needed = r_mm * (dp / (dp - deficit)) ** 0.25 if dp > deficit else None
    return {"limiting_vessel": v.name, "r_mm": r_mm, "r_needed_mm": needed, "drop_mmHg": dp / MMHG_DYN_CM2}


def outlet_models(network, R: dict, d, *, blood, src) -> list:
    """Step 5: the outlet model of each demanding outlet with its resistance."""
    o = d["outlets"]
    p_out = o["p_out_mmHg"] * MMHG_DYN_CM2
    out = []
    for n, Rk in R.items():
        if o["kind"] == "structured_tree":
            out.append(auto_tree(n, end_radius_cm(network, n), Rk, p_out, o["tree"] or {}, blood=blood, src=src))
            continue
        R1 = o["proximal_share"] * Rk
        out.append(Windkessel3(node=n, R1_dyn_s_cm5=R1, R2_dyn_s_cm5=Rk - R1, C_cm5_dyn=o["time_constant_s"] / Rk,
                               p_out_dyn_cm2=p_out))
    return out


def demand_boundaries(network, territories: dict, given, raw, *, blood, settings, base, src) -> tuple[tuple, dict]:
    """patient.yaml `demand:` -> (the boundary conditions of every node `given` leaves open, the record of
    what was decided: case metadata `demand`, docs/formats.md). `given`: the patient's own outlet blocks."""
    d = read_demand(raw, base=base, src=src)
    plan = plan_demand(network, territories, {b.node for b in given}, d, src=src)
    R, limited, full, flow = size_outlets(network, plan, tuple(given), d, blood=blood, settings=settings, src=src)
    wf = d["waveform"]
    bcs = [PressureSource(node=n, waveform=wf, R_dyn_s_cm5=Rs) for n, (_, Rs) in plan.sources.items()]
    bcs += [_held(n, d) for n in plan.held]
    bcs += [ClosedEnd(node=n) for n in plan.closed]
    bcs += outlet_models(network, R, d, blood=blood, src=src)
    return tuple(bcs), demand_record(network, plan, d, R, limited, full, flow, mu=blood.viscosity_g_cm_s)


def narrow_vessels(network, flow, *, mu: float) -> list[dict]:
    """Vessels that carry their mean flow only with a Poiseuille drop above POISEUILLE_DROP_MMHG at their
    reference radii: the drop q int 8 mu / (pi r^4) dx of the steady (parabolic) profile, beside the model's
    own drop (its friction law: the boundary-layer profile's is r / (4 delta) of Poiseuille's in a vessel
    narrower than 4 delta), and the radius at which Poiseuille's drop would be POISEUILLE_DROP_MMHG (r scaled
    by (drop / limit)^(1/4)). Largest drop first."""
    out = []
    for v in network.vessels:
        q = abs(flow.q_ml_s[v.name])
        x = np.linspace(0.0, v.length_cm, 33)
        per_cm = 8.0 * mu / (math.pi * np.asarray(v.r0_cm(x), float) ** 4)
        drop = q * float(np.trapezoid(per_cm, x)) / MMHG_DYN_CM2
        if drop > POISEUILLE_DROP_MMHG:
            r_mm = 5.0 * (v.r_proximal_cm + v.r_distal_cm)
            out.append({"vessel": v.name, "label": v.label, "r_mm": r_mm, "q_ml_s": q, "poiseuille_drop_mmHg": drop,
                        "model_drop_mmHg": abs(flow.p_node[v.from_node] - flow.p_node[v.to_node]) / MMHG_DYN_CM2,
                        "r_needed_mm": r_mm * (drop / POISEUILLE_DROP_MMHG) ** 0.25})
    return sorted(out, key=lambda r: -r["poiseuille_drop_mmHg"])


def _inflow(network, flow, node) -> float:
    v, e = end_vessel(network, node)
    return flow.q_ml_s[v.name] if e == 0 else -flow.q_ml_s[v.name]


def demand_record(network, plan, d, R, limited, full, flow, *, mu: float) -> dict:
    """What the rule decided, for the case metadata and the report: the population values used, each
    territory's demand and status, each outlet and source, the outlets at their lower limit with the
    vessel that limits them, and the pieces that carry no flow."""
    o, s = d["outlets"], d["inlets"]
    p_out, p_min = o["p_out_mmHg"] * MMHG_DYN_CM2, o["min_pressure_mmHg"] * MMHG_DYN_CM2
    outlets = []
    for n, q in plan.demand.items():
        v, _ = end_vessel(network, n)
        expected = (flow.p_end[n] - p_out) / R[n] if n in R else 0.0
        outlets.append({"node": n, "vessel": v.name, "category": plan.category[n], "demand_ml_s": q,
                        "expected_ml_s": expected, "R_dyn_s_cm5": R.get(n), "limited": n in limited})
    territories = []
    pooled = any(r["category"] == THIRD_A2 for r in outlets)  # the ACAs and the third A2 share one demand
    for t in anatomy.TERRITORIES + (THIRD_A2, OTHER):
        mine = [r for r in outlets if r["category"] == t]
        if t in (THIRD_A2, OTHER) and not mine:
            continue
        status = ("missing" if t in plan.missing else "not reached" if t in plan.not_reached else
                  "limited" if any(r["limited"] for r in mine) else
                  "shared with the third A2" if pooled and t in ("R-ACA", "L-ACA", THIRD_A2) else
                  "met" if mine else "given (an outlet block)" if t in plan.given else "none")
        territories.append({"territory": t, "share": d["shares"].get(t), "outlets": len(mine),
                            "demand_ml_s": sum(r["demand_ml_s"] for r in mine),
                            "expected_ml_s": sum(r["expected_ml_s"] for r in mine), "status": status})
    lim = []
    for n in sorted(limited):
        row = next(r for r in outlets if r["node"] == n)
        at_full = full.p_end[n]
        lim.append({"node": n, "vessel": row["vessel"], "territory": row["category"], "demand_ml_s": row["demand_ml_s"],
                    "expected_ml_s": row["expected_ml_s"], "p_at_demand_mmHg": at_full / MMHG_DYN_CM2,
                    **_limiting_vessel(network, full, n, p_min - at_full)})
    inlets = []
    for n, (nominal, Rs) in plan.sources.items():
        v, _ = end_vessel(network, n)
        inlets.append({"node": n, "vessel": v.name, "label": anatomy.canonical_label(v.label),
                       "r_mm": 10.0 * trunk_radius_cm(network, n), "nominal_ml_s": nominal,
                       "expected_ml_s": _inflow(network, flow, n), "R_source_dyn_s_cm5": Rs})
    return {"total_ml_s": d["total_ml_s"], "age_years": d["age_years"], "shares": d["shares"],
            "mean_pressure_mmHg": s["mean_pressure_mmHg"], "source_drop_mmHg": s["source_drop_mmHg"],
            "p_out_mmHg": o["p_out_mmHg"], "min_pressure_mmHg": o["min_pressure_mmHg"],
            "territories": territories, "missing": list(plan.missing), "not_reached": list(plan.not_reached),
            "limited": lim, "unperfused": list(plan.unperfused), "inlets": inlets, "outlets": outlets,
            "narrow": narrow_vessels(network, flow, mu=mu)}
