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

import warnings
from pathlib import Path

from . import anatomy
from .boundaries.demand import DEMAND_INLETS_SPEC, DEMAND_OUTLETS_SPEC, DEMAND_SPEC, demand_boundaries
from .boundaries.factors import scaled_boundaries
from .boundaries.inlets import INLET_SPEC, INLETS_AUTO_SPEC, inlets
from .boundaries.outlets import OUTLET_SPEC, OUTLETS_AUTO_SPEC, auto_outlets, outlet_block
from .case import Case
from .errors import InputError
from .io.network_json import read_network_spec
from .io.vessel_table import NetworkSpec
from .io.waveform_csv import patient_file
from .io.yamlfile import read_yaml
from .network import STENOSIS_SPEC, Blood, Friction, Network, Stenosis, Vessel, Wall
from .params import Param, parse_block
from .physics.boundary import TREE_SPEC
from .settings import SolverSettings
from .short_vessels import describe as describe_merged
from .short_vessels import fit_short_vessels
from .solver.start import mean_flow
from .sweeps import AXIS_SPEC, MAX_SCENARIOS, SWEEP_SPEC, expand_sweeps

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
    Param(name="demand", unit="-", default=None, kind=dict,
          doc="flows that follow each territory's demand (boundaries/demand.py, DEMAND_SPEC): a pressure source at "
              "every inlet and outlets sized to their territory's share of the total cerebral flow; instead of "
              "inlets, inlets_auto and outlets_auto"),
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

SCENARIO_SPEC = (
    Param(name="name", unit="-", kind=str, doc="scenario name (file name of the case)"),
    Param(name="description", unit="-", default="", kind=str, doc="free text"),
    Param(name="stenoses", unit="-", default=(), kind=list, doc="stenoses: {vessel, ...stenosis block}"),
    Param(name="solver", unit="-", default=None, kind=dict, doc="solver settings overriding the patient's"),
    Param(name="outlets", unit="-", default=(), kind=list,
          doc="outlet blocks replacing the patient's outlets at the same nodes (e.g. structured trees)"),
)


def _steady_pressures(network, boundaries, blood, settings):
    """The mean node pressures of the network with these boundaries (the solver's mean model, solver/start.py
    `mean_flow`), computed when first asked for."""
    cache = {}

    def get():
        if "p" not in cache:
            case = Case(name="steady pressures", network=network, boundaries=tuple(boundaries), blood=blood,
                        solver=settings)
            cache["p"] = mean_flow(case).p_node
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
    network_spec = network_spec or _network_spec(p, base, src)
    network = network_spec.to_network(wall=Wall.from_dict(p["wall"] or {}, source=src),
                                      friction=Friction.from_dict(p["friction"] or {}, source=src), source=src)
    territories = anatomy.vessel_territories(network.vessels, network_spec.territory_record())
    settings = SolverSettings.from_dict(p["solver"] or {}, source=src)
    boundaries, demand = _boundaries(p, network, territories, blood=blood, settings=settings, base=base, src=src)
    merged = []
    if settings.fit_short_vessels:
        network, merged = fit_short_vessels(network, settings, rho=blood.density_g_cm3,
                                            keep=_vessels_named(p["scenarios"], p["sweeps"], p["calibrate"]),
                                            steady_pressure=_steady_pressures(network, boundaries, blood, settings))
        if merged:
            warnings.warn(f"{src}: {len(merged)} short vessel(s) given fewer cells or merged into their junctions, "
                          f"so that they do not set the network's time step (solver.fit_short_vessels): "
                          f"{describe_merged(merged)}", stacklevel=2)
            if demand is not None:  # sized again on the network the solver runs
                boundaries, demand = _boundaries(p, network, territories, blood=blood, settings=settings, base=base,
                                                 src=src)
    if calibration is not None:
        boundaries = list(_calibrated(boundaries, calibration, src))
    meta = {"patient": p["patient"], "patient_description": p["description"], "references": list(p["references"])}
    if merged:
        meta["short_vessels"] = [m.to_dict() for m in merged]
    if demand is not None:
        meta["demand"] = demand
    scenarios = p["scenarios"] or [{"name": "baseline"}]
    cases, seen = [], set()
    for i, raw in enumerate(scenarios):
        case = _scenario_case(f"scenarios[{i}]", raw, i, p, network, tuple(boundaries), meta, blood=blood, src=src)
        if case.scenario in seen:
            raise InputError(f"scenario name '{case.scenario}' used twice", source=src, field=f"scenarios[{i}]")
        seen.add(case.scenario)
        cases.append(case)
    if p["max_scenarios"] < 1:
        raise InputError("must be at least 1", source=src, field="max_scenarios")
    return cases + expand_sweeps(p["sweeps"], cases, src=src, max_scenarios=p["max_scenarios"])


def _network_spec(p, base, src) -> NetworkSpec:
    if p["vessel_table"]:
        return read_network_spec(patient_file(base, p["vessel_table"], src, "vessel_table"), kind="vessel_table")
    if p["network_json"]:
        return read_network_spec(patient_file(base, p["network_json"], src, "network_json"), kind="network_json")
    raise InputError("no geometry: give vessel_table or network_json (or run the geometry stage)", source=src,
                     field="vessel_table")


def _node_resolver(network, src):
    """node_of(block, parsed block, end): the node a block's `node` or `vessel` names (end 0: the vessel's
    from-node, 1: its to-node)."""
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
    return node_of


def _boundaries(p, network, territories, *, blood, settings, base, src) -> tuple[list, dict | None]:
    """The patient's boundary conditions and, with `demand:`, the record of what the demand rule decided:
    the outlet blocks as given, then either the demand rule (boundaries/demand.py) at every other boundary
    node, or the inlet blocks, inlets_auto and outlets_auto (boundaries/inlets.py, outlets.py)."""
    node_of = _node_resolver(network, src)
    given = [outlet_block(f"outlets[{i}]", raw, network, node_of, blood=blood, src=src)
             for i, raw in enumerate(p["outlets"])]
    if p["demand"] is not None:
        clash = next((k for k in ("inlets", "inlets_auto", "outlets_auto") if p[k]), None)
        if clash:
            raise InputError(f"demand: sets every inlet (a pressure source) and every automatic outlet; {clash} "
                             "cannot go with it; accepted: demand with outlet blocks for the outlets you know, or "
                             "inlets / inlets_auto with outlets_auto without demand", source=src, field=clash)
        bcs, record = demand_boundaries(network, territories, given, p["demand"], blood=blood, settings=settings,
                                        base=base, src=src)
        return given + list(bcs), record
    boundaries = inlets(p, network, base=base, src=src) + given
    if p["outlets_auto"] is not None:
        boundaries += auto_outlets(network, boundaries, p["outlets_auto"], blood=blood, settings=settings, src=src)
    return boundaries, None


def _scenario_case(block, raw, order, p, network, boundaries, meta, *, blood, src) -> Case:
    """One scenario of patient.yaml (SCENARIO_SPEC): its stenoses on the network, its outlet blocks replacing
    the patient's at the same nodes, its solver settings over the patient's."""
    sc = parse_block(block, SCENARIO_SPEC, raw, source=src)
    by_name = {v.name: v for v in network.vessels}
    per_vessel: dict[str, list[Stenosis]] = {}
    for j, sd in enumerate(sc["stenoses"]):
        sblock = f"{block}.stenoses[{j}]"
        if not isinstance(sd, dict) or "vessel" not in sd:
            raise InputError("a stenosis needs 'vessel'", source=src, field=sblock)
        if sd["vessel"] not in by_name:
            raise InputError(f"no vessel named '{sd['vessel']}'", source=src, field=f"{sblock}.vessel")
        rest = {k: v for k, v in sd.items() if k != "vessel"}
        per_vessel.setdefault(sd["vessel"], []).append(Stenosis.from_dict(rest, source=src, block=sblock))
    vessels = tuple(Vessel(**{**v.__dict__, "stenoses": tuple(per_vessel.get(v.name, ()))}) for v in network.vessels)
    node_of = _node_resolver(network, src)
    replaced = {b.node: b for b in (outlet_block(f"{block}.outlets[{j}]", o, network, node_of, blood=blood, src=src)
                                    for j, o in enumerate(sc["outlets"]))}
    unknown = [n for n in replaced if n not in {b.node for b in boundaries}]
    if unknown:
        raise InputError(f"node '{unknown[0]}' has no outlet to replace", source=src, field=f"{block}.outlets")
    solver = SolverSettings.from_dict({**(p["solver"] or {}), **(sc["solver"] or {})}, source=src)
    metadata = {"patient": meta["patient"], "description": sc["description"],
                "patient_description": meta["patient_description"], "references": meta["references"], "order": order,
                **{k: v for k, v in meta.items() if k in ("short_vessels", "demand")}}
    case = Case(name=f"{p['patient']}/{sc['name']}", network=Network(vessels=vessels, node_xyz_mm=network.node_xyz_mm),
                boundaries=tuple(replaced.get(b.node, b) for b in boundaries), blood=blood, solver=solver,
                metadata=metadata, source=src, scenario=sc["name"])
    return case.validate()


def _calibrated(boundaries, record, src) -> tuple:
    """The boundaries with a calibration record's factors applied (boundaries/factors.py). The record must have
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


# for docs
ALL_SPECS = {"sweep": SWEEP_SPEC, "inlets_auto": INLETS_AUTO_SPEC, "outlets_auto": OUTLETS_AUTO_SPEC,
             "demand": DEMAND_SPEC, "demand.inlets": DEMAND_INLETS_SPEC, "demand.outlets": DEMAND_OUTLETS_SPEC,
             "tree (structured_tree outlet; also its case-file block)": TREE_SPEC, "sweep axis": AXIS_SPEC,
             "patient": PATIENT_SPEC, "inlet": INLET_SPEC, "outlet": OUTLET_SPEC, "scenario": SCENARIO_SPEC,
             "stenosis": STENOSIS_SPEC}
