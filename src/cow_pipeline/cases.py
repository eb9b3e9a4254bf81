"""patient.yaml + a vessel network -> simulation cases, one per scenario.

patient.yaml (user-facing units: mm in the vessel table, mmHg, ml/s; resistances in dyn s/cm^5 and
compliances in cm^5/dyn as the thesis's Table 5.1 gives them):

    patient: <id>
    description: free text
    references: [free text, ...]
    vessel_table: vessels.csv           # or network_json: the geometry stage's network.json
    blood: {density_g_cm3, viscosity_g_cm_s}
    wall: {law, stiffness, ...}          # defaults for every vessel (network.WALL_SPEC)
    friction: {profile, gamma, delta_cm}
    inlets:  [{node | vessel, waveform_csv: file with t_s,q_ml_s | fourier: {period_s, a, b},
               mean_ml_s: rescale to this mean (optional)}]
    outlets: [{node | vessel, kind: windkessel3 | resistance | structured_tree,
               R1_dyn_s_cm5, R2_dyn_s_cm5, C_cm5_dyn, p_out_mmHg | R_dyn_s_cm5, p_out_mmHg |
               tree: {alpha, beta, lrr, r_min_cm, r_root_cm (default: the vessel end's radius), ...}, p_out_mmHg}]
    outlets_auto: {kind: windkessel3 | structured_tree, mean_pressure_mmHg, ...}  # every other outlet
    solver: {...}                        # settings.SOLVER_SPEC
    scenarios: [{name, description, stenoses: [{vessel, at, area_reduction, length_fraction, ...}],
                 solver: {...}, outlets: [outlet blocks replacing the patient's at the same nodes]}]
    sweeps: [{name, base, axes: [...]}]  # expands into more scenarios (sweeps.py)
    max_scenarios: 1000
    calibrate: {scenario, targets: [...], parameters: [...], max_simulations}  # calibration.py

`vessel: X` on an inlet means the from-node of X; on an outlet, the to-node of X.
"""

from __future__ import annotations

import csv
import math
import warnings
from dataclasses import replace
from pathlib import Path


from . import anatomy, steady_network
from .physiology import population
from .case import Case
from .errors import InputError
from .io.network_json import read_network_spec
from .io.vessel_table import NetworkSpec
from .io.yamlfile import read_yaml
from .network import STENOSIS_SPEC, Blood, Friction, Network, Stenosis, Vessel, Wall
from .outlet_factors import scaled_boundaries
from .params import REQUIRED, Param, check_number, parse_block
from .physics import structured_tree as st
from .physics.boundary import TREE_SPEC, FlowInlet, ResistanceOutlet, StructuredTreeOutlet, Windkessel3
from .physics.boundary import C_RANGE, C_WHY, P_OUT_MMHG, P_OUT_WHY, R_RANGE, R_WHY
from .physics.inflow import FLOW_ML_S, PERIOD_S, TIME_S, PeriodicWaveform
from .physics.wall import characteristic_impedance
from .settings import SolverSettings
from .short_vessels import describe as describe_merged
from .short_vessels import fit_short_vessels
from .sweeps import AXIS_SPEC, MAX_SCENARIOS, SWEEP_SPEC, expand_sweeps
from .units import MMHG_DYN_CM2

# inflow means (inlets' mean_ml_s, inlets_auto's total)
MEAN_FLOW_ML_S = (-1000.0, 1000.0)
MEAN_FLOW_WHY = ("a resting cardiac output is 83 ml/s, total cerebral flow 12 ml/s; a mean may be negative, "
                 "reversed flow as in a subclavian steal")

PATIENT_SPEC = (
    Param(name="patient", unit="-", kind=str, doc="patient id (folder name)"),
    Param(name="description", unit="-", default="", kind=str, doc="free text"),
    Param(name="references", unit="-", default=(), kind=list, doc="sources of the values"),
    Param(name="vessel_table", unit="-", default=None, kind=str, doc="vessel table CSV (mm)"),
    Param(name="network_json", unit="-", default=None, kind=str, doc="geometry stage network.json"),
    Param(name="geometry", unit="-", default=None, kind=str,
          doc="segmentation input for the geometry stage (surface, label map or centerlines)"),
    Param(name="geometry_options", unit="-", default=None, kind=dict, doc="options for the geometry stage"),
    Param(name="blood", unit="-", default=None, kind=dict, doc="blood block"),
    Param(name="wall", unit="-", default=None, kind=dict, doc="default wall block"),
    Param(name="friction", unit="-", default=None, kind=dict, doc="default friction block"),
    Param(name="inlets", unit="-", default=(), kind=list,
          doc="inflow boundary conditions (INLET_SPEC); give inlets, inlets_auto or both"),
    Param(name="inlets_auto", unit="-", default=None, kind=dict,
          doc="inflow at every inlet node not named in inlets, by anatomy (INLETS_AUTO_SPEC)"),
    Param(name="outlets", unit="-", default=(), kind=list, doc="outlet boundary conditions"),
    Param(name="outlets_auto", unit="-", default=None, kind=dict,
          doc="Windkessels for every boundary node not named in inlets/outlets (OUTLETS_AUTO_SPEC)"),
    Param(name="solver", unit="-", default=None, kind=dict, doc="solver settings"),
    Param(name="scenarios", unit="-", default=None, kind=list, doc="scenarios (default: one 'baseline')"),
    Param(name="sweeps", unit="-", default=(), kind=list, doc="parameter sweeps expanding into scenarios (sweeps.py)"),
    Param(name="max_scenarios", unit="-", default=MAX_SCENARIOS, kind=int,
          doc="largest number of scenarios the sweeps may expand to"),
    Param(name="calibrate", unit="-", default=None, kind=dict,
          doc="outlets calibrated to measurements (calibration.py; the calibrate, calibrate target and calibrate "
              "parameter blocks); the factors found apply to every scenario"),
)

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

OUTLETS_AUTO_SPEC = (
    Param(name="kind", unit="-", default="windkessel3", kind=str, choices=("windkessel3", "structured_tree"),
          doc="outlet model"),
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
    Param(name="flow_split_exponent", unit="-", default=3.0, check="nonnegative", range=(0.0, 10.0),
          why="0 shares the flow equally, 2 by area, 3 is Murray's law; measured exponents are 2-3",
          doc="outlet k receives q_k ~ r_k^n of the total mean inflow (n = 3: Murray's law)"),
    Param(name="time_constant_s", unit="s", default=1.0, check="positive", range=(1.0e-3, 100.0),
          why="arterial Windkessel time constants are 0.5-2 s, the thesis's MCA 0.97 s",
          doc="windkessel3: C_k = tau / (R1 + R2) (default: the thesis's MCA Windkessel, R2 C = 0.97 s)"),
    Param(name="tree", unit="-", default=None, kind=dict,
          doc="structured_tree: parameters shared by every tree (alpha, beta, stiffness); r_min_cm and lrr are "
              "chosen per outlet to meet its resistance (cases._auto_tree)"),
)

SCENARIO_SPEC = (
    Param(name="name", unit="-", kind=str, doc="scenario name (file name of the case)"),
    Param(name="description", unit="-", default="", kind=str, doc="free text"),
    Param(name="stenoses", unit="-", default=(), kind=list, doc="stenoses: {vessel, ...stenosis block}"),
    Param(name="solver", unit="-", default=None, kind=dict, doc="solver settings overriding the patient's"),
    Param(name="outlets", unit="-", default=(), kind=list,
          doc="outlet blocks replacing the patient's outlets at the same nodes (e.g. structured trees)"),
)


def _steady_pressures(network, boundaries, blood):
    """The steady pressures of the network with these boundaries, computed when first asked for."""
    period = next((b.waveform.period_s for b in boundaries if isinstance(b, FlowInlet)), None)
    cache = {}

    def get():
        if "p" not in cache:
            cache["p"] = steady_network.pressures_with_boundaries(network, boundaries, blood=blood,
                                                                  period_s=period or 1.0)
        return cache["p"]
    return get


def _vessels_named(*blocks) -> frozenset:
    """Every `vessel:` value in the scenarios', sweeps' and calibrate blocks (stenoses, outlets, targets): vessels kept
    whole."""
    out, todo = set(), list(blocks)
    while todo:
        x = todo.pop()
        if isinstance(x, dict):
            if isinstance(x.get("vessel"), str):
                out.add(x["vessel"])
            todo.extend(x.values())
        elif isinstance(x, (list, tuple)):
            todo.extend(x)
    return frozenset(out)


def _resolve(base: Path, name: str, src: str, field: str) -> Path:
    p = (base / name).resolve()
    if not p.exists():
        raise InputError(f"file '{name}' not found (looked in {base})", source=src, field=field)
    return p


def read_waveform_csv(path: Path, period_s=None) -> PeriodicWaveform:
    try:
        rows = list(csv.DictReader(Path(path).read_text().splitlines()))
    except (OSError, UnicodeDecodeError) as e:
        raise InputError(f"cannot read ({e})", source=str(path)) from None
    if not rows or not {"t_s", "q_ml_s"} <= set(rows[0]):
        raise InputError("expected CSV columns t_s, q_ml_s", source=str(path))
    unknown = [c for c in rows[0] if c not in ("t_s", "q_ml_s")]
    if unknown:
        raise InputError(f"unknown column {unknown[0]!r}; accepted: t_s, q_ml_s", source=str(path),
                         field=str(unknown[0]))
    # every cell a finite number within its declaration's range, named by its row (1 = the header) and column
    cols = {"t_s": [], "q_ml_s": []}
    for i, r in enumerate(rows, start=2):
        if None in r:  # csv.DictReader's key for the values beyond the header's columns
            raise InputError(f"row {i}: more values than the columns t_s, q_ml_s", source=str(path))
        for key, p in (("t_s", TIME_S), ("q_ml_s", FLOW_ML_S)):
            text = (r.get(key) or "").strip()
            try:
                x = float(text)
            except ValueError:
                raise InputError(f"row {i}: expected a number in {p.unit}, got {text!r}", source=str(path),
                                 field=key) from None
            cols[key].append(check_number(p, x, source=str(path), field=key, where=f"row {i}: "))
    try:
        return PeriodicWaveform.table(cols["t_s"], cols["q_ml_s"], period_s)
    except (ValueError, TypeError) as e:
        raise InputError(str(e), source=str(path), field="t_s") from None


def load_patient(path) -> dict:
    path = Path(path)
    return parse_block("patient", PATIENT_SPEC, read_yaml(path), source=str(path))


def build_cases(patient_yaml, *, network_spec: NetworkSpec | None = None,
                calibration: dict | None = None) -> list[Case]:
    """All scenario cases of a patient. `network_spec` (io.network_json.read_network_spec) overrides the
    patient's geometry source. `calibration`: a calibration.json record (calibration.py) whose outlet
    factors and inflow scale apply to the patient's outlets and inlets in every scenario (a scenario's own
    `outlets:` replace them as given); applied after the short-vessel fit, so that the network is the one
    the calibration ran on."""
    patient_yaml = Path(patient_yaml)
    src = str(patient_yaml)
    base = patient_yaml.parent
    p = load_patient(patient_yaml)
    blood = Blood.from_dict(p["blood"] or {}, source=src)
    wall = Wall.from_dict(p["wall"] or {}, source=src)
    friction = Friction.from_dict(p["friction"] or {}, source=src)
    if network_spec is None:
        if p["vessel_table"]:
            network_spec = read_network_spec(_resolve(base, p["vessel_table"], src, "vessel_table"),
                                             kind="vessel_table")
        elif p["network_json"]:
            network_spec = read_network_spec(_resolve(base, p["network_json"], src, "network_json"),
                                             kind="network_json")
        else:
            raise InputError("no geometry: give vessel_table or network_json (or run the geometry stage)",
                             source=src, field="vessel_table")
    network = network_spec.to_network(wall=wall, friction=friction, source=src)
    by_name = {v.name: v for v in network.vessels}

    def node_of(block, d, end):
        if (d["node"] is None) == (d["vessel"] is None):
            raise InputError("give exactly one of 'node' or 'vessel'", source=src, field=block)
        if d["node"] is not None:
            return d["node"]
        v = by_name.get(d["vessel"])
        if v is None:
            raise InputError(f"no vessel named '{d['vessel']}'; vessels: {', '.join(by_name)}", source=src,
                             field=f"{block}.vessel")
        return v.from_node if end == 0 else v.to_node

    boundaries: list = _inlets(p, network, base=base, src=src)
    for i, raw in enumerate(p["outlets"]):
        boundaries.append(_outlet(f"outlets[{i}]", raw, network, node_of, blood=blood, src=src))
    if p["outlets_auto"] is not None:
        boundaries += _auto_outlets(network, boundaries, p["outlets_auto"], blood=blood, src=src)
    base_settings = SolverSettings.from_dict(p["solver"] or {}, source=src)
    merged = []
    if base_settings.fit_short_vessels:
        network, merged = fit_short_vessels(network, base_settings, rho=blood.density_g_cm3,
                                            keep=_vessels_named(p["scenarios"], p["sweeps"], p["calibrate"]),
                                            steady_pressure=_steady_pressures(network, boundaries, blood))
        if merged:
            warnings.warn(f"{src}: {len(merged)} short vessel(s) given fewer cells or merged into their junctions, "
                          f"so that they do not set the network's time step (solver.fit_short_vessels): "
                          f"{describe_merged(merged)}", stacklevel=2)
        by_name = {v.name: v for v in network.vessels}
    if calibration is not None:
        boundaries = list(_calibrated(boundaries, calibration, src))
    base_solver = p["solver"] or {}
    scenarios = p["scenarios"] or [{"name": "baseline"}]
    cases = []
    seen = set()
    for i, raw in enumerate(scenarios):
        block = f"scenarios[{i}]"
        sc = parse_block(block, SCENARIO_SPEC, raw, source=src)
        if sc["name"] in seen:
            raise InputError(f"scenario name '{sc['name']}' used twice", source=src, field=block)
        seen.add(sc["name"])
        per_vessel: dict[str, list[Stenosis]] = {}
        for j, sd in enumerate(sc["stenoses"]):
            sblock = f"{block}.stenoses[{j}]"
            if not isinstance(sd, dict) or "vessel" not in sd:
                raise InputError("a stenosis needs 'vessel'", source=src, field=sblock)
            if sd["vessel"] not in by_name:
                raise InputError(f"no vessel named '{sd['vessel']}'", source=src, field=f"{sblock}.vessel")
            rest = {k: v for k, v in sd.items() if k != "vessel"}
            per_vessel.setdefault(sd["vessel"], []).append(Stenosis.from_dict(rest, source=src, block=sblock))
        vessels = tuple(
            Vessel(**{**v.__dict__, "stenoses": tuple(per_vessel.get(v.name, ()))}) for v in network.vessels)
        replaced = {b.node: b for b in (_outlet(f"{block}.outlets[{j}]", o, network, node_of, blood=blood, src=src)
                                        for j, o in enumerate(sc["outlets"]))}
        unknown = [n for n in replaced if n not in {b.node for b in boundaries}]
        if unknown:
            raise InputError(f"node '{unknown[0]}' has no outlet to replace", source=src, field=f"{block}.outlets")
        scenario_bcs = tuple(replaced.get(b.node, b) for b in boundaries)
        solver = SolverSettings.from_dict({**base_solver, **(sc["solver"] or {})}, source=src)
        meta = {"patient": p["patient"], "description": sc["description"],
                "patient_description": p["description"], "references": list(p["references"]), "order": i}
        if merged:
            meta["short_vessels"] = [m.to_dict() for m in merged]
        case = Case(name=f"{p['patient']}/{sc['name']}", network=Network(vessels=vessels, node_xyz_mm=network.node_xyz_mm),
                    boundaries=scenario_bcs, blood=blood, solver=solver, metadata=meta, source=src,
                    scenario=sc["name"])
        cases.append(case.validate())
    if p["max_scenarios"] < 1:
        raise InputError("must be at least 1", source=src, field="max_scenarios")
    return cases + expand_sweeps(p["sweeps"], cases, src=src, max_scenarios=p["max_scenarios"])


def _calibrated(boundaries, record, src) -> tuple:
    """The boundaries with a calibration record's factors applied (outlet_factors.py). The record must have
    been made for these outlets: each of its nodes an outlet of the same kind."""
    where = record.get("path") or "calibration.json"
    outlets = record.get("outlets")
    scale = record.get("inflow_scale", 1.0)
    if not isinstance(outlets, dict) or isinstance(scale, bool) or not isinstance(scale, (int, float)) or not scale > 0:
        raise InputError("not a calibration record (outlets: {node: factors}, inflow_scale > 0); accepted: the "
                         "calibration.json that `cow-pipeline calibrate` writes", source=where, field="outlets")
    by_node = {b.node: b for b in boundaries}
    factors = {}
    for n, o in outlets.items():
        b = by_node.get(n)
        if b is None or not isinstance(o, dict) or b.kind != o.get("kind"):
            raise InputError(f"the calibration names an outlet at node '{n}' that {src} does not have (or not of "
                             "that kind); accepted: a calibration.json made from this patient.yaml (rerun "
                             "`cow-pipeline calibrate`)", source=where, field=f"outlets.{n}")
        factors[n] = (float(o["resistance_factor"]), float(o["compliance_factor"]))
    return scaled_boundaries(boundaries, factors, float(scale))


def _inlet_waveform(block, d, base, src) -> PeriodicWaveform:
    """The waveform of one inlet block (waveform_csv or fourier), rescaled to mean_ml_s when given."""
    if (d["waveform_csv"] is None) == (d["fourier"] is None):
        raise InputError("give exactly one of 'waveform_csv' or 'fourier'", source=src, field=block)
    if d["waveform_csv"]:
        wf = read_waveform_csv(_resolve(base, d["waveform_csv"], src, f"{block}.waveform_csv"), d["period_s"])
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


def inlet_nodes(network) -> list[str]:
    """The network's inlet nodes: boundary nodes (one vessel end) where their vessel starts. The geometry
    stage orients every vessel away from the inlets (docs/geometry.md), and hand-written tables run from
    the heart's side, so the from-node of a terminal vessel is where blood enters."""
    return [n for n, ends in network.incidence().items() if len(ends) == 1 and ends[0][1] == 0]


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


def _inlets(p, network, *, base, src) -> list:
    """The flow inlets: the `inlets` blocks, then `inlets_auto` at every other inlet node."""
    by_name = {v.name: v for v in network.vessels}
    out = []
    for i, raw in enumerate(p["inlets"]):
        block = f"inlets[{i}]"
        d = parse_block(block, INLET_SPEC, raw, source=src)
        wf = _inlet_waveform(block, d, base, src)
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
    shape = read_waveform_csv(_resolve(base, d["waveform_csv"], src, "inlets_auto.waveform_csv"), d["period_s"])
    flows = auto_inlet_flows(network, nodes, total_ml_s=d["total_ml_s"], ica_share=d["ica_share"],
                             flows_ml_s=d["flows_ml_s"], src=src)
    return [FlowInlet(node=n, waveform=shape.scaled_to_mean(flows[n])) for n in nodes]


def _outlet(block, raw, network, node_of, *, blood, src):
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
    tree = {"r_root_cm": _end_radius(network, node, src=src, field=block), **(d["tree"] or {})}
    if d["R_dyn_s_cm5"] is not None:  # a tree with this resistance: lrr and r_min chosen as for outlets_auto
        opts = {k: v for k, v in tree.items() if k not in ("r_root_cm", "lrr", "r_min_cm")}
        if {"lrr", "r_min_cm"} & set(d["tree"] or {}):
            raise InputError("with R_dyn_s_cm5 the tree's lrr and r_min_cm are chosen to meet it; give one or the "
                             "other", source=src, field=f"{block}.tree")
        return _auto_tree(node, tree["r_root_cm"], d["R_dyn_s_cm5"], pout, opts, blood=blood, src=src)
    return StructuredTreeOutlet.from_dict({"kind": "structured_tree", "node": node, "p_out_dyn_cm2": pout, **tree},
                                          source=src, block=f"{block}.tree")


def _systems(network) -> dict:
    """node -> the index of its connected system (vessels joined at nodes)."""
    adj: dict[str, set] = {n: set() for n in network.nodes}
    for v in network.vessels:
        adj[v.from_node].add(v.to_node)
        adj[v.to_node].add(v.from_node)
    out: dict[str, int] = {}
    for start in adj:
        if start in out:
            continue
        k = len(set(out.values()))
        out[start], stack = k, [start]
        while stack:
            for m in adj[stack.pop()]:
                if m not in out:
                    out[m] = k
                    stack.append(m)
    return out


def _end_radius(network, node, *, src=None, field=None) -> float:
    """Undeformed radius of the single vessel end at a boundary node [cm]."""
    ends = network.incidence().get(node, [])
    if len(ends) != 1:
        raise InputError(f"node '{node}' is not an outlet (it has {len(ends)} vessel ends)", source=src, field=field)
    (vi, e), = ends
    v = network.vessels[vi]
    return float(v.r0_cm(v.length_cm if e == 1 else 0.0))


# r_min candidates for automatic trees [cm]: from 20 um capillary-sized ends to 0.05 cm
AUTO_TREE_R_MIN_CM = tuple(float(r) for r in (0.002, 0.003, 0.005, 0.0075, 0.01, 0.015, 0.02, 0.03, 0.05))


def _auto_tree(node, r_root, R_target, p_out, tree_opts, *, blood, src):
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


def _mean_pressure_drops(network, given, q_out: dict, *, blood) -> dict:
    """Mean pressure drop [dyn/cm^2] from the inlets to each automatic outlet node in the steady state
    (steady_network.py) with the inlets' mean flows in and q_out out; in each system the pressures are
    referred to its flow-weighted mean inlet pressure."""
    inflow = {b.node: b.mean_flow() for b in given if isinstance(b, FlowInlet)}
    period = next(b.waveform.period_s for b in given if isinstance(b, FlowInlet))
    p = steady_network.pressures_with_outflows(network, inflow, q_out, blood=blood, period_s=period)
    system = _systems(network)
    ref = {}
    for k in set(system.values()):
        ins = [n for n in inflow if system[n] == k]
        w = sum(inflow[n] for n in ins)
        ref[k] = sum(inflow[n] * p[n] for n in ins) / w if w > 0 else 0.0
    return {n: float(ref[system[n]] - p[n]) for n in q_out}


# an automatic outlet this wide (against the widest inlet of its system) taking this share of its system's
# inflow, among at least three outlets, is likely an inflow trunk the geometry stage took for an outlet (a
# whole-brain tree is cut open at the circle, so the other ICA and the basilar artery end as leaves)
TRUNK_OUTLET_RADIUS_RATIO = 0.9
TRUNK_OUTLET_SHARE = 0.2


def _warn_trunk_outlets(network, given, ends, q_out, src) -> None:
    inc, system = network.incidence(), _systems(network)
    r_in, q_in = {}, {}
    for b in given:
        if isinstance(b, FlowInlet):
            (vi, e), = inc[b.node]
            v, k = network.vessels[vi], system[b.node]
            r_in[k] = max(r_in.get(k, 0.0), float(v.r0_cm(0.0 if e == 0 else v.length_cm)))
            q_in[k] = q_in.get(k, 0.0) + b.mean_flow()
    n_out = {}
    for n, _ in ends:
        n_out[system[n]] = n_out.get(system[n], 0) + 1
    for n, (vi, e) in ends:
        v, k = network.vessels[vi], system[n]
        r = float(v.r0_cm(v.length_cm if e == 1 else 0.0))
        share = q_out[n] / q_in[k]
        if n_out[k] >= 3 and r >= TRUNK_OUTLET_RADIUS_RATIO * r_in[k] and share >= TRUNK_OUTLET_SHARE:
            warnings.warn(f"{src}: the automatic outlet at node '{n}' (vessel '{v.name}', r = {10 * r:.2f} mm) takes "
                          f"{100 * share:.0f} % of its system's inflow and is as wide as an inflow trunk: if blood "
                          "enters there (another ICA or the basilar artery), make it an inlet (inlets, inlets_auto "
                          "or geometry_options.inlets)", stacklevel=2)


def _auto_outlets(network, given, raw, *, blood, src):
    """Outlets for the boundary nodes that have none: outlet k takes the share r_k^n / sum r^n of its system's
    mean inflow (r_k its vessel's distal radius; the sum over the system's automatic outlets; a network in
    separate pieces is split per piece) and gets the zero-frequency resistance
    R_k = (p_mean - p_out) / q_k (or R_total / s_k from a total peripheral resistance: the same rule, since
    p_mean - p_out = R_total q_total). windkessel3: R1 = rho c0 / A0 of its vessel end (matched to the vessel, no
    reflection of the incident wave by R1: Alastruey et al. 2007), R2 = R_k - R1, C = tau / R_k.
    structured_tree: a tree rooted at r_k with Z(0) = R_k (`_auto_tree`)."""
    d = parse_block("outlets_auto", OUTLETS_AUTO_SPEC, raw, source=src)
    taken = {b.node for b in given}
    inc = network.incidence()
    ends = [(n, ends[0]) for n, ends in inc.items() if len(ends) == 1 and n not in taken]
    if not ends:
        raise InputError("every boundary node already has a condition", source=src, field="outlets_auto")
    q_total = sum(b.mean_flow() for b in given if isinstance(b, FlowInlet))
    if not q_total > 0:
        raise InputError("needs flow inlets with a positive total mean flow", source=src, field="outlets_auto")
    radii = []
    for n, (vi, e) in ends:
        v = network.vessels[vi]
        radii.append(float(v.r0_cm(v.length_cm if e == 1 else 0.0)))
    weights = [r ** d["flow_split_exponent"] for r in radii]
    # a network in separate systems (a segmentation in pieces): each system's inflow leaves by its own
    # outlets, so the shares are taken within each system
    system = _systems(network)
    q_in = {}
    for b in given:
        if isinstance(b, FlowInlet):
            q_in[system[b.node]] = q_in.get(system[b.node], 0.0) + b.mean_flow()
    w_sys = {}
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
    drop = {n: 0.0 for n in q_out}
    if d["pressure_at"] == "inlets":
        if d["mean_pressure_mmHg"] is None:
            raise InputError("pressure_at: inlets needs mean_pressure_mmHg", source=src, field="outlets_auto")
        drop = _mean_pressure_drops(network, given, q_out, blood=blood)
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
    for (n, (vi, e)), r, w in zip(ends, radii, weights):
        v = network.vessels[vi]
        q_k = q_out[n]
        share = q_k / q_total
        R = (dp - drop[n]) / q_k
        A0 = math.pi * r**2
        if d["kind"] == "structured_tree":
            out.append(_auto_tree(n, r, R, d["p_out_mmHg"] * MMHG_DYN_CM2, d["tree"] or {}, blood=blood, src=src))
            continue
        if d["tree"] is not None:
            raise InputError("'tree' belongs to kind: structured_tree", source=src, field="outlets_auto.tree")
        R1 = min(characteristic_impedance(A0, v.wall.f_dyn_cm2(r), blood.density_g_cm3), 0.5 * R)
        C = d["time_constant_s"] / R if d["total_compliance_cm5_dyn"] is None else share * d["total_compliance_cm5_dyn"]
        out.append(Windkessel3(node=n, R1_dyn_s_cm5=R1, R2_dyn_s_cm5=R - R1, C_cm5_dyn=C,
                               p_out_dyn_cm2=d["p_out_mmHg"] * MMHG_DYN_CM2))
    return tuple(out)


# for docs
ALL_SPECS = {"sweep": SWEEP_SPEC, "inlets_auto": INLETS_AUTO_SPEC, "outlets_auto": OUTLETS_AUTO_SPEC, "tree (structured_tree outlet; also its case-file block)": TREE_SPEC, "sweep axis": AXIS_SPEC, "patient": PATIENT_SPEC, "inlet": INLET_SPEC, "outlet": OUTLET_SPEC, "scenario": SCENARIO_SPEC,
             "stenosis": STENOSIS_SPEC}
