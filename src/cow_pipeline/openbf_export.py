"""openBF YAML output: a `Case` written as an openBF model (SI units) and its inlet file, the inverse of
io/openbf.py's `load_openbf` (docs/openbf.md, "Export"). A top-level module, not one in io/: it writes a
vessel's grid as the solver makes it (solver/grid.vessel_cells), and solver/ imports io/ (through
result.py), so io/ cannot import solver/.

`export_openbf(case, out, approximate=False)` writes `out` (the YAML) and `<out stem>_inlet.dat` beside it.
Everything openBF can express is written so that `load_openbf` reads back the same case (the same
`Case.to_dict()` up to the node ids, which openBF numbers from the inlet, node 1, and the vessels'
anatomical labels, which openBF has no key for: both are written as YAML comments). What openBF cannot
express is either

* an approximation (`APPROXIMATIONS` below: Olufsen walls, the boundary-layer friction, exponential
  taper, stenoses, structured trees, static-pressure junctions, a Fourier inflow, solver settings openBF
  has no key for, ...): without `approximate` the export stops with an InputError naming each one and
  writes nothing; with it, the nearest openBF equivalent is written and each approximation is listed in
  the file's header (YAML comments); or
* impossible (no openBF equivalent at all: a pressure inlet, several inlets, an inlet or outlet at a
  vessel's wrong end, ...): the export always stops.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from pathlib import Path

import numpy as np

from .errors import InputError
from .network import Wall
from .physics.boundary import (BoundaryContext, ClosedEnd, FlowInlet, PressureBoundary, PressureSource,
                                ResistanceOutlet, StructuredTreeOutlet, Windkessel3)
from .physics.wall import characteristic_impedance
from .settings import SolverSettings
from .solver.grid import vessel_cells
from .units import KG_M3_G_CM3, M3_ML, M3_PA_CM5_DYN, M_CM, PA_DYN_CM2, PA_S_G_CM_S, PA_S_M3_DYN_S_CM5
from .io.atomic import atomic_write_text
from .io.openbf import INLET_NODE, OPENBF_MIN_NODES, OPENBF_NODES_PER_M, SOLVER_KEYS, VESSEL_KEYS

#: the solver settings load_openbf sets from the file (SOLVER_KEYS); every other one takes its default
SOLVER_FROM_FILE = ("cfl", "max_cycles", "min_cycles", "store_dt_s", "tol_p_mmHg")
FOURIER_SAMPLES = 1000  # rows of the inlet table a Fourier inflow is sampled at (linear interpolation)
TREE_FIT_HARMONICS = 10  # harmonics of the inflow a structured tree's Windkessel is fitted over
GAMMA_RANGE = (1.0, 100.0)  # the power-law exponents the importer accepts (network.FRICTION_SPEC)
#: the approximations, by kind: what the case has, what is written instead (the header repeats the line)
APPROXIMATIONS = {
    "olufsen_law": "Olufsen's tube law p - p0 = f (1 - sqrt(A0/A)) (thesis 2.10) is written as openBF's "
                   "p - p0 = f (sqrt(A/A0) - 1) with the same f (the same wave speed c0 at A0)",
    "olufsen_fit": "the Olufsen stiffness fit E h / r0 = k1 exp(k2 r0) + k3 is written as openBF's constant "
                   "E h (h0 = openBF's h(R0), E = 3 f r / (4 h0)), matching f at the vessel's mean radius",
    "boundary_layer": "the boundary-layer friction -2 pi nu r q / (delta A) is written as openBF's power law "
                      "-2 (gamma + 2) pi nu q / A with gamma + 2 = r / delta at the mean radius, within the "
                      f"accepted {GAMMA_RANGE[0]:g} <= gamma <= {GAMMA_RANGE[1]:g}",
    "exponential_taper": "the exponential taper r0 = r_p exp(-k x) (thesis 2.11) is written as openBF's "
                         "linear taper between the same end radii",
    "stenosis": "a stenosis (a Young-Tsai loss, thesis 6.1) is written as a narrowed vessel piece: radius "
                "r sqrt(1 - area_reduction) over the lesion's length; its turbulent and inertance losses "
                "have no openBF equivalent",
    "structured_tree": "a structured-tree outlet is written as the three-element Windkessel with the same "
                       "zero-frequency resistance R1 + R2 = Z(0) whose R1 and C fit the tree's impedance Z(omega) "
                       f"best over the inflow's first {TREE_FIT_HARMONICS} harmonics (least squares, each "
                       "weighted by the inflow's amplitude there)",
    "static_junctions": "junction_pressure: static (static pressure continuous at junctions) is written as "
                        "openBF's junctions, which conserve total pressure (junction_pressure: total)",
    "fourier_inflow": f"a Fourier inflow is written as {FOURIER_SAMPLES} table rows over the period "
                      "(openBF interpolates the inlet file linearly)",
    "grid": "a vessel's grid is below openBF's minimum of max(5, ceil(L / 1 mm)) nodes; openBF's is written",
    "store_dt": "solver.store_dt_s is not the period over a whole number of samples (openBF's jump)",
    "solver": "solver settings openBF has no key for are written as nothing: the import takes the defaults",
}


@dataclass
class OpenBFModel:
    """What `openbf_model` builds: the YAML text's parts and what could not be written exactly."""

    top: dict
    vessels: list  # openBF vessel mappings, in order, with "_comment"
    inlet_t_s: np.ndarray
    inlet_q_m3_s: np.ndarray
    node_ids: dict  # case node id -> openBF node number
    approximations: list = field(default_factory=list)  # (kind, what) pairs
    impossible: list = field(default_factory=list)  # what has no openBF equivalent

    def approx(self, kind: str, what: str) -> None:
        self.approximations.append((kind, what))

    def messages(self) -> list[str]:
        kinds = {}
        for kind, what in self.approximations:
            kinds.setdefault(kind, []).append(what)
        return [f"{', '.join(dict.fromkeys(whats))}: {APPROXIMATIONS[kind]}" for kind, whats in kinds.items()]

    def short(self) -> str:
        """The approximations by kind, for the error message: 'stenosis (vessel 'MCA' ...); ...'."""
        kinds = {}
        for kind, what in self.approximations:
            kinds.setdefault(kind, []).append(what)
        return "; ".join(f"{kind.replace('_', ' ')} ({', '.join(dict.fromkeys(whats))})"
                         for kind, whats in kinds.items())


# ---- the model ------------------------------------------------------------------------------------
def openbf_model(case, *, inlet_file: str) -> OpenBFModel:
    """The openBF model of `case` (nothing written): its parts, approximations and impossibilities."""
    model = OpenBFModel(top={}, vessels=[], inlet_t_s=np.zeros(0), inlet_q_m3_s=np.zeros(0), node_ids={})
    inlet = _inlet(case, model)
    model.node_ids = _node_numbers(case, inlet.node if inlet is not None else None)
    model.top = {"project_name": case.name, "inlet_file": inlet_file,
                 "blood": {"rho": case.blood.density_g_cm3 / KG_M3_G_CM3,
                           "mu": case.blood.viscosity_g_cm_s / PA_S_G_CM_S},
                 "solver": _solver(case, model)}
    inc = case.network.incidence()
    ctx = BoundaryContext(rho_g_cm3=case.blood.density_g_cm3, mu_g_cm_s=case.blood.viscosity_g_cm_s,
                          period_s=case.period_s)
    next_node = [max(model.node_ids.values(), default=0) + 1]
    for v in case.network.vessels:
        pieces = _vessel_pieces(case, v, model, next_node)
        outlet = case.boundary_at(v.to_node) if len(inc[v.to_node]) == 1 else None
        if outlet is not None:
            pieces[-1].update(_outlet(case, v, pieces[-1], outlet, ctx, model))
        if len(inc[v.from_node]) == 1 and not isinstance(case.boundary_at(v.from_node), FlowInlet):
            model.impossible.append(f"the boundary at node '{v.from_node}' is the start of vessel '{v.name}'; "
                                    "openBF's outlets are the ends (tn) of their vessels")
        model.vessels.extend(pieces)
    return model


def _inlet(case, model: OpenBFModel):
    flows = [b for b in case.boundaries if isinstance(b, FlowInlet)]
    inc = case.network.incidence()
    for b in case.boundaries:
        if isinstance(b, PressureBoundary) and not _is_pext_outlet(case, b):
            model.impossible.append(f"the pressure boundary at node '{b.node}' (openBF prescribes a flow at its "
                                    "inlet and a pressure only as Rt = -1 at an outlet, equal to the vessel's Pext)")
    for b in case.boundaries:
        if isinstance(b, PressureSource):
            model.impossible.append(f"the pressure source at node '{b.node}' (openBF prescribes the flow at its one "
                                    "inlet; a patient with demand: has a source at every inlet)")
    if len(flows) != 1:
        model.impossible.append(f"{len(flows)} flow inlets (openBF has exactly one, node {INLET_NODE})")
        return flows[0] if flows else None
    b = flows[0]
    (vi, end), = inc[b.node]
    if end != 0:
        model.impossible.append(f"the inlet node '{b.node}' is the end of vessel '{case.network.vessels[vi].name}'; "
                                "openBF's inlet is the start (sn) of its vessel")
    w = b.waveform
    if w.kind == "table":
        t, q = np.array(w.t_s), np.array(w.values)
        if t[0] > 0:  # the case closes the period with v(0) = v(T) (physics/inflow.py): the same rows
            t, q = np.insert(t, 0, 0.0), np.insert(q, 0, q[-1])
        if t[-1] < w.period_s:
            t, q = np.append(t, w.period_s), np.append(q, q[0])
    else:
        n = 2 if len(w.a) == 1 else FOURIER_SAMPLES
        t = np.linspace(0.0, w.period_s, n + 1 if n > 2 else 2)
        q = w(t)
        if len(w.a) > 1:
            model.approx("fourier_inflow", f"the inflow at node '{b.node}'")
    model.inlet_t_s, model.inlet_q_m3_s = t, q / M3_ML
    return b


def _is_pext_outlet(case, b) -> bool:
    inc = case.network.incidence()
    (vi, end), = inc[b.node]
    v = case.network.vessels[vi]
    w = b.waveform
    return end == 1 and w.kind == "fourier" and len(w.a) == 1 and w.a[0] == v.p0_dyn_cm2


def _node_numbers(case, inlet_node) -> dict:
    """Case node -> openBF node number: kept where every id is a whole number and the inlet is node 1,
    else the inlet 1 and the others 2, 3, ... in the order the vessels name them."""
    nodes = case.network.nodes
    if all(n.isdigit() and str(int(n)) == n for n in nodes) and inlet_node == str(INLET_NODE):
        return {n: int(n) for n in nodes}
    order = [inlet_node] + [n for n in nodes if n != inlet_node] if inlet_node is not None else nodes
    return {n: k for k, n in enumerate(order, start=1)}


def _solver(case, model: OpenBFModel) -> dict:
    s, default = case.solver, SolverSettings()
    T = case.period_s
    jump = max(1, round(T / s.store_dt_s))
    if abs(T / jump - s.store_dt_s) > 1e-9 * s.store_dt_s:
        model.approx("store_dt", f"store_dt_s = {s.store_dt_s:g} s (written jump {jump}: every {T / jump:.6g} s)")
    tol = s.tol_p_mmHg
    if tol > default.tol_p_mmHg:
        model.approx("solver", f"tol_p_mmHg = {tol:g} (the import never loosens {default.tol_p_mmHg:g})")
        tol = default.tol_p_mmHg
    cycles = s.max_cycles
    if s.min_cycles == cycles and cycles > default.min_cycles:
        if tol != default.tol_p_mmHg:
            model.approx("solver", f"tol_p_mmHg = {tol:g} with every cycle run (the import's is the default)")
        tol = -1.0  # openBF runs all cycles; the import sets min_cycles = cycles
    elif s.min_cycles != min(default.min_cycles, cycles):
        model.approx("solver", f"min_cycles = {s.min_cycles}")
    for f in fields(SolverSettings):
        if f.name in SOLVER_FROM_FILE or getattr(s, f.name) == getattr(default, f.name):
            continue
        if f.name == "junction_pressure":
            model.approx("static_junctions", "solver.junction_pressure = static")
        elif f.name != "dz_cm":  # the grid is written per vessel (M)
            model.approx("solver", f"{f.name} = {getattr(s, f.name)!r}")
    return {"Ccfl": s.cfl, "cycles": cycles, "jump": jump, "convergence_tolerance": tol}


# ---- vessels --------------------------------------------------------------------------------------
def _lesions(v, model: OpenBFModel) -> list[tuple[float, float, float]]:
    """(x0, x1, area_reduction) of the vessel's stenoses [cm], in x order; an overlap is impossible."""
    out = []
    for s in v.stenoses:
        if s.area_reduction <= 0:
            continue
        ls = s.length_fraction * v.length_cm
        centre = {"inlet": 0.5 * ls, "outlet": v.length_cm - 0.5 * ls}.get(s.at, s.position_fraction * v.length_cm)
        out.append((max(0.0, centre - 0.5 * ls), min(v.length_cm, centre + 0.5 * ls), s.area_reduction))
        model.approx("stenosis", f"vessel '{v.name}' ({s.at}, area reduction {s.area_reduction:g})")
    out.sort()
    for a, b in zip(out[:-1], out[1:]):
        if b[0] < a[1]:
            model.impossible.append(f"overlapping stenoses in vessel '{v.name}'")
    return out


def _vessel_pieces(case, v, model: OpenBFModel, next_node: list) -> list[dict]:
    """The openBF vessels of case vessel `v`: one, or several where a stenosis narrows a piece of it."""
    lesions = _lesions(v, model)
    cuts, narrowed = [0.0], []
    for x0, x1, s in lesions:
        for x in (x0, x1):
            if cuts[-1] < x < v.length_cm:
                cuts.append(x)
        narrowed.append((x0, x1, s))
    cuts.append(v.length_cm)
    nodes = [model.node_ids[v.from_node]]
    for _ in cuts[1:-1]:
        nodes.append(next_node[0])
        next_node[0] += 1
    nodes.append(model.node_ids[v.to_node])
    n_cells = vessel_cells(v, case.solver)
    if v.taper == "exponential" and v.r_proximal_cm != v.r_distal_cm:
        model.approx("exponential_taper", f"vessel '{v.name}'")
    pieces = []
    for k, (a, b) in enumerate(zip(cuts[:-1], cuts[1:])):
        s = next((s for x0, x1, s in narrowed if x0 <= a and b <= x1), 0.0)
        scale = math.sqrt(1.0 - s)
        rp, rd = (float(v.r0_cm(x)) * scale for x in (a, b))
        name = v.name if len(cuts) == 2 else f"{v.name}_{k + 1}"
        cells = n_cells if len(cuts) == 2 else max(OPENBF_MIN_NODES - 1, round(n_cells * (b - a) / v.length_cm))
        piece = _vessel_dict(case, v, name, nodes[k], nodes[k + 1], b - a, rp, rd, cells + 1, model)
        piece["_comment"] = (f"anatomical label: {v.label}" if v.label else "") + (
            f"; piece {k + 1} of {len(cuts) - 1} of '{v.name}'" + (f", narrowed (area reduction {s:g})" if s else "")
            if len(cuts) > 2 else "")
        pieces.append(piece)
    return pieces


def _vessel_dict(case, v, name, sn, tn, length_cm, rp, rd, n_nodes, model: OpenBFModel) -> dict:
    d = {"label": name, "sn": sn, "tn": tn, "L": length_cm / M_CM}
    if rp == rd:
        d["R0"] = rp / M_CM
    else:
        d.update(Rp=rp / M_CM, Rd=rd / M_CM)
    d.update(_wall(v, name, 0.5 * (rp + rd), model))
    if v.p0_dyn_cm2 != 0.0:
        d["Pext"] = v.p0_dyn_cm2 / PA_DYN_CM2
    d["gamma_profile"] = _gamma(case, v, name, 0.5 * (rp + rd), model)
    openbf_min = max(OPENBF_MIN_NODES, math.ceil(length_cm / M_CM * OPENBF_NODES_PER_M - 1e-9))
    if n_nodes < openbf_min:
        model.approx("grid", f"vessel '{name}' ({n_nodes} nodes, openBF {openbf_min})")
    d["M"] = max(n_nodes, openbf_min)
    return d


def _wall(v, name: str, r_mean_cm: float, model: OpenBFModel) -> dict:
    """E [Pa] and h0 [m] (or E alone for openBF's own thickness law) of the vessel's wall."""
    w = v.wall
    if w.law != "sqrt":
        model.approx("olufsen_law", f"vessel '{name}'")
    if w.stiffness == "constant_Eh":
        return {"E": w.E_dyn_cm2 / PA_DYN_CM2, "h0": w.h_cm / M_CM}
    if w.stiffness == "openbf_thickness":
        return {"E": w.E_dyn_cm2 / PA_DYN_CM2}
    model.approx("olufsen_fit", f"vessel '{name}'")
    f = float(w.f_dyn_cm2(r_mean_cm))
    h_cm = r_mean_cm * float(Wall(law="sqrt", stiffness="openbf_thickness", E_dyn_cm2=1.0).f_dyn_cm2(r_mean_cm)) * 0.75
    return {"E": 0.75 * f * r_mean_cm / h_cm / PA_DYN_CM2, "h0": h_cm / M_CM}


def _gamma(case, v, name: str, r_mean_cm: float, model: OpenBFModel) -> float:
    fr = v.friction
    if fr.profile == "power_law":
        return fr.gamma
    model.approx("boundary_layer", f"vessel '{name}'")
    delta = fr.delta_cm or math.sqrt(case.blood.nu_cm2_s * case.period_s / (2.0 * math.pi))
    return float(min(max(r_mean_cm / delta - 2.0, GAMMA_RANGE[0]), GAMMA_RANGE[1]))


# ---- outlets --------------------------------------------------------------------------------------
def _outlet(case, v, piece: dict, b, ctx, model: OpenBFModel) -> dict:
    """The openBF outlet keys of the vessel (last piece) ending at boundary `b`."""
    if isinstance(b, Windkessel3):
        if b.R1_dyn_s_cm5 <= 0 or b.C_cm5_dyn <= 0:
            model.impossible.append(f"the Windkessel at node '{b.node}' has R1 = {b.R1_dyn_s_cm5:g} and C = "
                                    f"{b.C_cm5_dyn:g} (openBF needs both positive)")
        return _windkessel(b.R1_dyn_s_cm5, b.R2_dyn_s_cm5, b.C_cm5_dyn, b.p_out_dyn_cm2)
    if isinstance(b, StructuredTreeOutlet):
        model.approx("structured_tree", f"the tree at node '{b.node}'")
        r1, r2, c = tree_windkessel(b, case.inlets[0].waveform if case.inlets else None, ctx)
        return _windkessel(r1, r2, c, b.p_out_dyn_cm2)
    if isinstance(b, ResistanceOutlet):
        if b.p_out_dyn_cm2 != v.p0_dyn_cm2:
            model.impossible.append(f"the resistance at node '{b.node}' drains to {b.p_out_dyn_cm2:g} dyn/cm^2, "
                                    f"not to its vessel's reference pressure {v.p0_dyn_cm2:g} (openBF's Rt outlet)")
        z0 = _z0(case, piece)
        return {"Rt": (b.R_dyn_s_cm5 - z0) / (b.R_dyn_s_cm5 + z0)}
    if isinstance(b, PressureBoundary) and _is_pext_outlet(case, b):
        return {"Rt": -1.0}
    if isinstance(b, ClosedEnd):  # openBF's reflection coefficient 1: the incoming wave mirrors, no flow
        return {"Rt": 1.0}
    if not isinstance(b, (FlowInlet, PressureBoundary)):  # a flow or pressure at an outlet end: _inlet says so
        model.impossible.append(f"the {b.kind} boundary at node '{b.node}' (openBF's outlets are Windkessels and "
                                "reflection coefficients)")
    return {}


def tree_windkessel(tree, inflow, ctx) -> tuple[float, float, float]:
    """(R1, R2 [dyn s/cm^5], C [cm^5/dyn]) of the Windkessel nearest the tree: R1 + R2 = Z(0) and (R1, C)
    minimising sum_k |Q_k| |Z_wk(k omega) - Z_tree(k omega)|^2 over k = 1..TREE_FIT_HARMONICS (Q_k the
    inflow's harmonics; equal weights without an inflow), on a grid and then refined by least squares."""
    from scipy.optimize import least_squares  # deferred: scipy.optimize is needed only for a tree's export

    omega = 2.0 * math.pi / ctx.period_s * np.arange(1, TREE_FIT_HARMONICS + 1)
    z_tree = np.array([complex(tree.impedance(w, ctx)) for w in omega])
    z0 = float(np.real(tree.impedance(0.0, ctx)))
    weight = (np.abs(inflow.harmonics(TREE_FIT_HARMONICS)[1:]) if inflow is not None
              else np.ones(TREE_FIT_HARMONICS))
    weight = np.sqrt(weight / weight.max())

    def residual(x):  # x = (R1 / Z(0), log10 of R2 C omega_1)
        r1 = x[0] * z0
        r2 = z0 - r1
        tau = 10.0 ** x[1] / omega[0]
        z = r1 + r2 / (1.0 + 1j * omega * tau)
        d = weight * (z - z_tree) / z0
        return np.concatenate([d.real, d.imag])

    grid = [(a, b) for a in np.linspace(0.02, 0.98, 25) for b in np.linspace(-3.0, 3.0, 61)]
    start = min(grid, key=lambda x: float(np.sum(residual(x) ** 2)))
    fit = least_squares(residual, start, bounds=([1e-6, -6.0], [1.0 - 1e-6, 6.0]))
    r1 = float(fit.x[0] * z0)
    r2 = z0 - r1
    return r1, r2, 10.0 ** float(fit.x[1]) / omega[0] / r2


def _windkessel(r1, r2, c, p_out) -> dict:
    d = {"R1": r1 / PA_S_M3_DYN_S_CM5, "R2": r2 / PA_S_M3_DYN_S_CM5, "Cc": c / M3_PA_CM5_DYN}
    if p_out != 0.0:
        d["Pout"] = p_out / PA_DYN_CM2
    return d


def _z0(case, piece: dict) -> float:
    """rho c0 / A0 at the distal end of the openBF vessel `piece`, as load_openbf computes it."""
    rd = piece.get("Rd", piece.get("R0")) * M_CM
    wall = {"law": "sqrt", "E_dyn_cm2": piece["E"] * PA_DYN_CM2}
    wall.update({"stiffness": "constant_Eh", "h_cm": piece["h0"] * M_CM} if "h0" in piece
                else {"stiffness": "openbf_thickness"})
    f = float(Wall.from_dict(wall).f_dyn_cm2(rd))
    return characteristic_impedance(math.pi * rd**2, f, case.blood.density_g_cm3)


# ---- writing --------------------------------------------------------------------------------------
def _number(x) -> str:
    """A float as YAML that PyYAML and Julia's YAML both read as a number (1.0e-10, not 1e-10)."""
    if isinstance(x, (bool, int)):
        return str(x)
    s = repr(float(x))
    mant, _, exp = s.partition("e")
    if "." not in mant:
        mant += ".0"
    return mant + (f"e{exp}" if exp else "")


def _quote(s: str) -> str:
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'


def model_yaml(case, model: OpenBFModel, *, approximated: bool) -> str:
    lines = [f"# openBF model written by cow-pipeline export-openbf from case {case.name!r}"
             + (f" (scenario {case.scenario})" if case.scenario else ""),
             "# SI units; the inlet file holds t [s], Q [m^3/s]; read back with cow-pipeline simulate or load_openbf.",
             "# node ids (case -> openBF): " + ", ".join(f"{k} -> {n}" for k, n in model.node_ids.items())]
    if approximated:
        lines.append("# APPROXIMATIONS (written with --approximate; docs/openbf.md, 'Export'):")
        lines += [f"#  - {m}" for m in model.messages()]
    t = model.top
    lines += [f"project_name: {_quote(t['project_name'])}", f"inlet_file: {_quote(t['inlet_file'])}",
              "blood:", f"  rho: {_number(t['blood']['rho'])}", f"  mu: {_number(t['blood']['mu'])}", "solver:"]
    _check_keys(t["solver"], SOLVER_KEYS, "solver")
    lines += [f"  {k}: {_number(val)}" for k, val in t["solver"].items()]
    lines.append("network:")
    for d in model.vessels:
        if d.get("_comment"):
            lines.append(f"  # {d['_comment'].lstrip('; ')}")
        keys = [k for k in d if k != "_comment"]
        _check_keys(keys, VESSEL_KEYS, f"network[{d['label']}]")
        lines.append(f"  - label: {_quote(d['label'])}")
        lines += [f"    {k}: {_number(d[k])}" for k in keys if k != "label"]
    return "\n".join(lines) + "\n"


def _check_keys(keys, accepted: dict, block: str) -> None:
    """Every key written is one load_openbf reads (its tables): a programming error otherwise."""
    stray = [k for k in keys if k not in accepted]
    if stray:
        raise ValueError(f"{block}: the exporter wrote keys {stray} that load_openbf does not read")


def inlet_text(model: OpenBFModel) -> str:
    return "".join(f"{t!r} {q!r}\n" for t, q in zip(model.inlet_t_s.tolist(), model.inlet_q_m3_s.tolist()))


def export_openbf(case, out, *, approximate: bool = False) -> OpenBFModel:
    """Write `case` as the openBF model `out` (.yaml) and `<out stem>_inlet.dat` beside it (each file
    atomically, the inlet first). InputError, with nothing written, if the case has something openBF
    cannot express at all, or, without `approximate`, something it can only approximate."""
    out = Path(out)
    inlet_name = f"{out.stem}_inlet.dat"
    model = openbf_model(case, inlet_file=inlet_name)
    src = case.source or case.name
    if model.impossible:
        raise InputError("openBF cannot express: " + "; ".join(model.impossible) + " (nothing written)",
                         source=src)
    if model.approximations and not approximate:
        raise InputError("openBF cannot express exactly: " + model.short() + "; give --approximate to write the "
                         "nearest openBF model with each approximation listed in its header (nothing written)",
                         source=src)
    atomic_write_text(out.parent / inlet_name, inlet_text(model))
    atomic_write_text(out, model_yaml(case, model, approximated=bool(model.approximations)))
    return model

