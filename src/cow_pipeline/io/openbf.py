"""openBF YAML input (INSIGNEO/openBF): SI units in, a validated CGS `Case` out.

`load_openbf(path)` reads an openBF model file and the inlet file it names and returns a `Case`.
Every key openBF reads is either honoured or rejected by name; unknown or misspelt keys are errors
(with the closest accepted key). The mapping, key by key, with the reasons for each decision, is in
docs/openbf.md; in short:

* vessel ``L, R0 | Rp/Rd, E, h0, M, Pext, gamma_profile`` -> a vessel with the square-root tube law
  p = Pext + (4/3)(E h / r0)(sqrt(A/A0) - 1), linear taper Rp -> Rd, power-law friction
  -2 (gamma + 2) pi nu q / A, wall 'constant_Eh' when ``h0`` is given and 'openbf_thickness' otherwise,
  and ``n_nodes = max(M, 5, ceil(L / 1 mm))`` as openBF's mesh does;
* the inlet is node 1 (openBF applies the inlet file to the vessel whose ``sn`` is 1): prescribed flow
  from the two-column inlet file (t [s], Q [m^3/s]; its last time is the period);
* ``R1, R2, Cc`` (+ ``Pout``) -> a three-element Windkessel; ``R1`` alone is the total peripheral
  resistance, split as openBF does into R1 = rho c0 / A0 at the outlet and R2 = R1_given - R1;
  ``Rt`` (openBF's reflection coefficient at a non-Windkessel outlet, default 0) -> the resistance
  with the same linear reflection, R = (rho c0 / A0)(1 + Rt)/(1 - Rt);
* ``solver``: ``Ccfl`` -> cfl, ``cycles`` -> max_cycles, ``jump`` -> store_dt_s = T / jump,
  ``convergence_tolerance`` tightens (never loosens) the periodic-state pressure tolerance.

Keys accepted but not used (output selection, initial state) are listed in
``case.metadata['openbf']['ignored']`` with the reason and logged at INFO level; nothing is dropped
silently. The Alastruey 2007 file's ``gamma profile`` (with a space; openBF itself ignores it) is read
as ``gamma_profile`` with an `OpenBFWarning`, as its authors meant.
"""

from __future__ import annotations

import difflib
import logging
import math
import warnings
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np

from ..case import CASE_FORMAT, Case
from ..errors import InputError
from ..network import Wall
from ..physics.wall import characteristic_impedance
from ..settings import SolverSettings
from .yamlfile import read_yaml
from ..units import KG_M3_G_CM3, M3_ML, M3_PA_CM5_DYN, M_CM, PA_DYN_CM2, PA_S_G_CM_S, PA_S_M3_DYN_S_CM5

log = logging.getLogger(__name__)

INLET_NODE = 1  # openBF: the inlet file drives the vessel whose sn is node 1

# openBF's mesh: at least 5 nodes and at least one per millimetre (vessel.jl `mesh`)
OPENBF_MIN_NODES = 5
OPENBF_NODES_PER_M = 1.0e3


class OpenBFWarning(UserWarning):
    """An openBF file was read in a way its text does not say literally (e.g. `gamma profile`)."""


# ---- accepted keys, with what happens to each --------------------------------------------------
TOP_KEYS = {
    "project_name": "case name",
    "inlet_file": "inlet file (t [s], Q [m^3/s]), relative to the YAML file; default <project_name>_inlet.dat",
    "write_results": "ignored: openBF's choice of output variables; the project always writes p, q and A",
    "output_directory": "ignored: openBF's results folder; the output directory is given on the command line",
    "blood": "blood block",
    "solver": "solver block",
    "network": "list of vessels",
}
BLOOD_KEYS = {"rho": "density [kg/m^3]", "mu": "dynamic viscosity [Pa s]"}
SOLVER_KEYS = {
    "Ccfl": "Courant number -> solver.cfl",
    "cycles": "maximum number of cardiac cycles -> solver.max_cycles",
    "jump": "samples stored per cycle -> solver.store_dt_s = period / jump",
    "convergence_tolerance": "openBF's periodic-state tolerance [mmHg]; tightens solver.tol_p_mmHg, never loosens it",
}
VESSEL_KEYS = {
    "label": "vessel name",
    "sn": "source node id (integer)",
    "tn": "target node id (integer)",
    "L": "length [m]",
    "E": "Young's modulus [Pa]",
    "R0": "uniform radius at p = Pext [m]",
    "Rp": "proximal radius [m] (linear taper to Rd)",
    "Rd": "distal radius [m]",
    "h0": "wall thickness [m]; default openBF's h(R0)",
    "M": "grid nodes (openBF uses max(M, 5, ceil(L / 1 mm)))",
    "Pext": "external (reference) pressure of the tube law [Pa]",
    "gamma_profile": "power-law velocity profile exponent (openBF default 2)",
    "R1": "Windkessel proximal resistance [Pa s/m^3]; alone: the total, split as openBF does",
    "R2": "Windkessel distal resistance [Pa s/m^3]",
    "Cc": "Windkessel compliance [m^3/Pa]",
    "Pout": "Windkessel outflow pressure [Pa] (default 0)",
    "Rt": "reflection coefficient of a non-Windkessel outlet (-1 < Rt < 1; openBF default 0)",
    "outlet": "openBF 0.x outlet flag: 'wk3', 'wk2' or 'reflection' (checked against the values given)",
    "inlet_impedance_matching": "openBF's R1 = rho c(A)/A updated every step; only false is supported",
    "visco-elastic": "openBF's visco-elastic wall; only false is supported",
    "to_save": "ignored: openBF's per-vessel output switch; every vessel is probed",
    "initial_flow": "ignored: the solver starts from the steady mean-flow state",
    "initial_pressure": "ignored: the solver starts from the steady mean-flow state (openBF reads and never uses it)",
}
# keys of openBF 0.x (spelt with spaces or per-vessel inlets): rejected with the current spelling
LEGACY_KEYS = {
    "project name": "project_name",
    "results folder": "output_directory",
    "convergence tolerance": "convergence_tolerance",
    "inlet": "the top-level inlet_file (the inlet is node 1)",
    "inlet file": "the top-level inlet_file (the inlet is node 1)",
    "inlet number": "the top-level inlet_file (openBF 2 has one inlet, node 1)",
    "phi": "nothing: the visco-elastic wall is not supported",
}


def load_openbf(path) -> Case:
    """Read an openBF YAML model and its inlet file; return a validated CGS `Case`."""

    path = Path(path)
    src = str(path)
    data = _read_yaml(path)
    if not isinstance(data, dict):
        raise InputError("an openBF file is a mapping with project_name, blood, solver and network", source=src)
    _check_keys(data, TOP_KEYS, block=None, source=src)
    ignored: dict[str, str] = {}
    notes: list[str] = []
    for k in ("write_results", "output_directory"):
        if k in data:
            ignored[k] = TOP_KEYS[k]

    name = data.get("project_name")
    if not isinstance(name, str) or not name:
        raise InputError("missing or empty (openBF requires it)", source=src, field="project_name")

    # ---- blood --------------------------------------------------------------------------------
    blood_d = _mapping(data, "blood", src)
    _check_keys(blood_d, BLOOD_KEYS, block="blood", source=src)
    rho_si = _number(blood_d, "rho", src, "blood", positive=True)
    mu_si = _number(blood_d, "mu", src, "blood", positive=True)
    rho = rho_si * KG_M3_G_CM3
    blood = {"density_g_cm3": rho, "viscosity_g_cm_s": mu_si * PA_S_G_CM_S}

    # ---- inlet file ---------------------------------------------------------------------------
    inlet_name = data.get("inlet_file", f"{name}_inlet.dat")
    if not isinstance(inlet_name, str):
        raise InputError(f"expected a file name, got {inlet_name!r}", source=src, field="inlet_file")
    inlet_path = Path(inlet_name)
    if not inlet_path.is_absolute():
        inlet_path = path.parent / inlet_path
    t_in, q_in = _read_inlet(inlet_path, yaml_source=src)
    period = float(t_in[-1])

    # ---- solver -------------------------------------------------------------------------------
    solver_d = _mapping(data, "solver", src)
    _check_keys(solver_d, SOLVER_KEYS, block="solver", source=src)
    solver = _solver_settings(solver_d, period, src, notes)

    # ---- vessels ------------------------------------------------------------------------------
    net = data.get("network")
    if not isinstance(net, list) or not net:
        raise InputError("expected a non-empty list of vessels", source=src, field="network")
    raw = []
    for i, vd in enumerate(net):
        if not isinstance(vd, dict):
            raise InputError("each vessel must be a mapping", source=src, field=f"network[{i}]")
        raw.append(_vessel_keys(vd, i, src))
    spaced = [v for v in raw if v["gamma_spaced"]]
    if spaced:
        values = sorted({repr(v["raw"]["gamma_profile"]) for v in spaced})
        msg = (f"key 'gamma profile' (with a space) in {len(spaced)} of {len(raw)} vessels (first: "
               f"'{spaced[0]['label']}') is read as 'gamma_profile' = {', '.join(values)}, as the file's authors "
               "meant; openBF itself ignores it and uses its default 2")
        warnings.warn(f"{src}: {msg}", OpenBFWarning, stacklevel=2)
        notes.append(msg)
    labels = Counter(v["label"] for v in raw)
    dup = [k for k, c in labels.items() if c > 1]
    if dup:
        raise InputError(f"label '{dup[0]}' is used by {labels[dup[0]]} vessels; openBF names its output files "
                         "by label, so labels must be unique", source=src, field="network")

    # topology: node -> [(vessel index, 'sn'|'tn')]
    ends: dict[int, list[tuple[int, str]]] = {}
    for i, v in enumerate(raw):
        ends.setdefault(v["sn"], []).append((i, "sn"))
        ends.setdefault(v["tn"], []).append((i, "tn"))
    if INLET_NODE not in ends or [e for _, e in ends[INLET_NODE]] != ["sn"]:
        raise InputError(f"openBF's inlet is node {INLET_NODE}: exactly one vessel must start there (sn: "
                         f"{INLET_NODE}) and none may end there", source=src, field="network")
    for node, es in ends.items():
        if node != INLET_NODE and len(es) == 1 and es[0][1] == "sn":
            v = raw[es[0][0]]
            raise InputError(f"node {node} (the start of vessel '{v['label']}') is reached by no vessel; openBF "
                             f"has a single inlet, node {INLET_NODE}", source=src,
                             field=f"network[{v['label']}].sn")

    vessels = []
    boundaries = [{"kind": "flow", "node": str(INLET_NODE),
                   "waveform": {"kind": "table", "t_s": [float(t) for t in t_in],
                                "q_ml_s": [float(q) for q in q_in * M3_ML], "period_s": period}}]
    splits = {}
    implicit_absorbing = []
    for i, v in enumerate(raw):
        vessel, wall_f, r_d = _vessel_block(v, src)
        vessels.append(vessel)
        terminal = len(ends[v["tn"]]) == 1
        for k in ("to_save", "initial_flow", "initial_pressure"):
            if k in v["raw"]:
                ignored[f"network[{v['label']}].{k}"] = VESSEL_KEYS[k]
        out_keys = [k for k in ("R1", "R2", "Cc", "Pout", "Rt", "outlet") if k in v["raw"]]
        if not terminal:
            if out_keys:
                raise InputError(f"vessel '{v['label']}' ends at node {v['tn']}, a junction, but has outlet "
                                 f"key(s) {', '.join(out_keys)}; openBF would ignore them there",
                                 source=src, field=f"network[{v['label']}].{out_keys[0]}")
            continue
        # outlet at tn: Z0 = rho c0 / A0 at the distal end
        z0 = characteristic_impedance(math.pi * r_d**2, wall_f, rho)  # dyn s / cm^5
        bc, split = _outlet(v, z0, src)
        if split is not None:
            splits[v["label"]] = split
        if bc is None:
            implicit_absorbing.append(v["label"])
            bc = {"kind": "resistance", "node": str(v["tn"]), "R_dyn_s_cm5": z0, "p_out_dyn_cm2": vessel["p0_dyn_cm2"]}
        boundaries.append(bc)
    if implicit_absorbing:
        msg = (f"{len(implicit_absorbing)} outlet(s) without Windkessel or Rt ({', '.join(implicit_absorbing[:5])}"
               f"{', ...' if len(implicit_absorbing) > 5 else ''}): openBF treats them as non-reflecting (Rt = 0); "
               "read as the resistance rho c0 / A0 to the external pressure")
        warnings.warn(msg, OpenBFWarning, stacklevel=2)
        notes.append(msg)

    for k, why in ignored.items():
        log.info("%s: '%s' accepted and not used (%s)", src, k, why)
    d = {
        "format": CASE_FORMAT,
        "name": name,
        "blood": blood,
        "vessels": vessels,
        "boundaries": boundaries,
        "solver": solver,
        "metadata": {
            "source_format": "openBF YAML",
            "source_file": src,
            "inlet_file": str(inlet_path),
            "openbf": {"ignored": ignored, "windkessel_split": splits, "notes": notes},
        },
    }
    return Case.from_dict(d, source=src)


# ---- reading ------------------------------------------------------------------------------------
def _read_yaml(path: Path):
    return read_yaml(path)


def _read_inlet(path: Path, *, yaml_source: str):
    src = str(path)
    if not path.exists():
        raise InputError(f"inlet file '{path.name}' not found (looked in {path.parent})", source=yaml_source,
                         field="inlet_file")
    try:
        a = np.loadtxt(path, ndmin=2)
    except ValueError as e:
        raise InputError(f"not a two-column numeric table t [s], Q [m^3/s] ({e})", source=src) from None
    if a.shape[1] != 2 or a.shape[0] < 2:
        raise InputError(f"expected two columns t [s], Q [m^3/s] and at least two rows, got shape {a.shape}",
                         source=src)
    t, q = a[:, 0], a[:, 1]
    if not np.all(np.isfinite(a)):
        raise InputError("the inlet table has non-finite values", source=src)
    if t[0] < 0:
        raise InputError("times must start at or after 0 (the last time is the period)", source=src)
    if np.max(t) != t[-1] or t[-1] <= 0:
        raise InputError("the last time is the period: it must be the largest time and positive", source=src)
    back = np.where(np.diff(t) <= 0)[0]
    if back.size:
        rows = ", ".join(str(int(i) + 2) for i in back[:6])
        warnings.warn(f"{src}: the times do not increase at row(s) {rows} (digitisation); read the way openBF "
                      "interpolates it: at each time the first row pair, in file order, that brackets it",
                      OpenBFWarning, stacklevel=3)
        t, q = _openbf_interpolant(t, q)
    return t, q


def _openbf_interpolant(t, q, jump_s=1.0e-9):
    """A strictly increasing table equal to openBF's `inputFromData` on a table whose times go back.

    openBF evaluates Q(t) on the first segment (t_i, t_i+1), in file order, with t_i <= t <= t_i+1.
    Between consecutive distinct breakpoints that segment is fixed, so the result is piecewise linear
    with (small) jumps where the chosen segment changes; a jump is kept as two rows `jump_s` apart.
    """
    seg_lo, seg_hi = t[:-1], t[1:]
    bps = np.unique(t)
    out_t, out_q = [], []
    for a, b in zip(bps[:-1], bps[1:]):
        ok = np.where((seg_lo <= a) & (seg_hi >= b))[0]
        s = int(ok[0])
        w = (q[s + 1] - q[s]) / (t[s + 1] - t[s])
        qa, qb = q[s] + (a - t[s]) * w, q[s] + (b - t[s]) * w
        if out_t and abs(out_q[-1] - qa) > 1e-12 * max(1.0, abs(qa)):
            out_t.append(a + jump_s)
            out_q.append(qa + jump_s * w)
        elif not out_t:
            out_t.append(a)
            out_q.append(qa)
        out_t.append(b)
        out_q.append(qb)
    return np.array(out_t), np.array(out_q)


# ---- key checking -----------------------------------------------------------------------------
def _check_keys(d: dict, accepted: dict, *, block: str | None, source: str, extra=()):
    names = list(accepted) + list(extra)
    for k in d:
        if k in names:
            continue
        field = k if block is None else f"{block}.{k}"
        if isinstance(k, str) and k in LEGACY_KEYS:
            raise InputError(f"'{k}' is openBF 0.x input; openBF 2 (and this reader) use "
                             f"{LEGACY_KEYS[k]} instead", source=source, field=field)
        close = difflib.get_close_matches(str(k), names, n=1)
        hint = f" (did you mean '{close[0]}'?)" if close else ""
        raise InputError(f"unknown openBF key '{k}'{hint}; accepted: {', '.join(names)}", source=source,
                         field=field)


def _mapping(d: dict, key: str, src: str) -> dict:
    v = d.get(key)
    if not isinstance(v, dict):
        raise InputError("missing, or not a mapping (openBF requires it)", source=src, field=key)
    return v


def _as_float(x):
    """A YAML number; also the strings PyYAML leaves unparsed but Julia's YAML reads as numbers (1e-10)."""
    if isinstance(x, bool):
        return None
    if isinstance(x, (int, float)):
        return float(x)
    if isinstance(x, str):
        try:
            return float(x.strip())
        except ValueError:
            return None
    return None


def _number(d: dict, key: str, src: str, block: str, *, positive=False, nonnegative=False, default=None,
            unit="SI"):
    field = f"{block}.{key}"
    if key not in d:
        if default is None:
            raise InputError("missing required key", source=src, field=field)
        return default
    x = _as_float(d[key])
    if x is None or not math.isfinite(x):
        raise InputError(f"expected a number ({unit}), got {d[key]!r}", source=src, field=field)
    if positive and not x > 0:
        raise InputError(f"must be positive ({unit}), got {d[key]!r}", source=src, field=field)
    if nonnegative and not x >= 0:
        raise InputError(f"must be zero or positive ({unit}), got {d[key]!r}", source=src, field=field)
    return x


def _integer(d: dict, key: str, src: str, block: str) -> int:
    v = d.get(key)
    if isinstance(v, bool) or not isinstance(v, int):
        raise InputError(f"expected a whole number, got {v!r}", source=src, field=f"{block}.{key}")
    return v


def _flag(d: dict, key: str, src: str, block: str) -> bool:
    v = d.get(key, False)
    if not isinstance(v, bool):
        raise InputError(f"expected true or false, got {v!r}", source=src, field=f"{block}.{key}")
    return v


# ---- solver -------------------------------------------------------------------------------------
def _solver_settings(d: dict, period: float, src: str, notes: list) -> dict:

    out: dict[str, Any] = {}
    ccfl = _number(d, "Ccfl", src, "solver", positive=True, unit="-")
    if ccfl > 1:
        raise InputError(f"must satisfy 0 < Ccfl <= 1 (the CFL bound (2.22)), got {ccfl!r}", source=src,
                         field="solver.Ccfl")
    out["cfl"] = ccfl
    cycles = _integer(d, "cycles", src, "solver")
    if cycles < 1:
        raise InputError("must be at least 1", source=src, field="solver.cycles")
    out["max_cycles"] = cycles
    out["min_cycles"] = min(SolverSettings.min_cycles, cycles)
    jump = _integer(d, "jump", src, "solver")
    if jump < 1:
        raise InputError("must be at least 1", source=src, field="solver.jump")
    out["store_dt_s"] = period / jump
    tol = _number(d, "convergence_tolerance", src, "solver", unit="mmHg")
    if tol < 0:
        # openBF's loop then never meets the tolerance and runs all `cycles`
        out["min_cycles"] = cycles
        notes.append(f"convergence_tolerance {tol} < 0: all {cycles} cycles are run, as openBF does")
    else:
        default = SolverSettings.tol_p_mmHg
        out["tol_p_mmHg"] = min(tol, default) if tol > 0 else default
        if tol > default:
            notes.append(f"convergence_tolerance {tol} mmHg (openBF: change of the cycle-mean midpoint pressure) "
                         f"is looser than the project's periodic-state test (max pointwise change {default} "
                         "mmHg, mean flows 0.1 %), which is kept")
    return out


# ---- vessels ------------------------------------------------------------------------------------
def _vessel_keys(vd: dict, i: int, src: str) -> dict:
    label = vd.get("label")
    if not isinstance(label, str) or not label:
        raise InputError("missing label (openBF requires one per vessel)", source=src, field=f"network[{i}].label")
    block = f"network[{label}]"
    vd = dict(vd)
    if "gamma profile" in vd:
        if "gamma_profile" in vd:
            raise InputError("both 'gamma profile' and 'gamma_profile' are given", source=src,
                             field=f"{block}.gamma profile")
        vd["gamma_profile"] = vd.pop("gamma profile")
        spaced = True
    else:
        spaced = False
    _check_keys(vd, VESSEL_KEYS, block=block, source=src)
    sn = _integer(vd, "sn", src, block)
    tn = _integer(vd, "tn", src, block)
    return {"label": label, "block": block, "sn": sn, "tn": tn, "raw": vd, "gamma_spaced": spaced}


def _vessel_block(v: dict, src: str):
    """(vessel dict in CGS, f at the distal end [dyn/cm^2], distal radius [cm])."""

    d, block = v["raw"], v["block"]
    L = _number(d, "L", src, block, positive=True, unit="m")
    E = _number(d, "E", src, block, positive=True, unit="Pa")
    if "R0" in d and ("Rp" in d or "Rd" in d):
        raise InputError("give R0 (uniform) or Rp/Rd (linear taper), not both", source=src, field=f"{block}.R0")
    if "R0" in d:
        rp = rd = _number(d, "R0", src, block, positive=True, unit="m")
    elif "Rp" in d:
        rp = _number(d, "Rp", src, block, positive=True, unit="m")
        rd = _number(d, "Rd", src, block, positive=True, unit="m", default=rp)
    else:
        raise InputError("missing radius: give R0, or Rp (and Rd)", source=src, field=f"{block}.R0")
    if "M" in d:
        m = d["M"]
        if isinstance(m, bool) or not isinstance(m, int) or m < 1:
            raise InputError(f"expected a whole number of grid nodes, got {m!r}", source=src, field=f"{block}.M")
    else:
        m = OPENBF_MIN_NODES
    n_nodes = max(m, OPENBF_MIN_NODES, math.ceil(L * OPENBF_NODES_PER_M - 1e-9))
    pext = _number(d, "Pext", src, block, unit="Pa", default=0.0) if "Pext" in d else 0.0
    gamma = _number(d, "gamma_profile", src, block, positive=True, unit="-") if "gamma_profile" in d else 2.0
    for flag in ("visco-elastic",):
        if _flag(d, flag, src, block):
            raise InputError("the visco-elastic wall is not supported; set it false or remove it", source=src,
                             field=f"{block}.{flag}")
    wall = {"law": "sqrt", "E_dyn_cm2": E * PA_DYN_CM2}
    if "h0" in d:
        wall["stiffness"] = "constant_Eh"
        wall["h_cm"] = _number(d, "h0", src, block, positive=True, unit="m") * M_CM
    else:
        wall["stiffness"] = "openbf_thickness"
    vessel = {
        "name": v["label"], "from": str(v["sn"]), "to": str(v["tn"]), "length_cm": L * M_CM,
        "r_proximal_cm": rp * M_CM, "r_distal_cm": rd * M_CM, "taper": "linear",
        "p0_dyn_cm2": pext * PA_DYN_CM2, "wall": wall,
        "friction": {"profile": "power_law", "gamma": gamma}, "n_nodes": n_nodes,
    }
    f_d = float(Wall.from_dict(wall, source=src, block=f"{block}.wall").f_dyn_cm2(rd * M_CM))
    return vessel, f_d, rd * M_CM


def _outlet(v: dict, z0: float, src: str):
    """(boundary dict or None for openBF's default Rt = 0, split record or None)."""
    d, block, node = v["raw"], v["block"], str(v["tn"])
    flag = d.get("outlet")
    if flag is not None and flag not in ("wk3", "wk2", "reflection"):
        raise InputError(f"got {flag!r}; accepted: wk3, wk2, reflection", source=src, field=f"{block}.outlet")
    matching = _flag(d, "inlet_impedance_matching", src, block)
    has_r1, has_r2 = "R1" in d, "R2" in d
    r2_si = _number(d, "R2", src, block, nonnegative=True, unit="Pa s/m^3") if has_r2 else 0.0
    if has_r1 or (has_r2 and r2_si != 0.0):
        if "Rt" in d:
            raise InputError("an outlet has either a Windkessel (R1, R2, Cc) or a reflection coefficient Rt, not "
                             "both", source=src, field=f"{block}.Rt")
        if flag == "reflection":
            raise InputError("outlet 'reflection' needs Rt, not Windkessel values", source=src,
                             field=f"{block}.outlet")
        if matching:
            raise InputError("inlet_impedance_matching: true makes openBF recompute R1 = rho c(A)/A from the "
                             "outlet's current area at every time step, which the constant-R1 Windkessel cannot "
                             "do; set it false (to keep the given R1), or give R1 = R1 + R2 alone to get "
                             "R1 = rho c0/A0 at the reference area", source=src,
                             field=f"{block}.inlet_impedance_matching")
        if not has_r1:
            raise InputError("R2 without R1", source=src, field=f"{block}.R1")
        r1_si = _number(d, "R1", src, block, positive=True, unit="Pa s/m^3")
        cc = _number(d, "Cc", src, block, positive=True, unit="m^3/Pa")
        pout = _number(d, "Pout", src, block, unit="Pa", default=0.0) if "Pout" in d else 0.0
        split = None
        if r2_si == 0.0:
            # openBF: R2 = R1 - rho c0 / A0 (A0, c0 at the outlet); R1 is then the characteristic impedance
            rt = r1_si * PA_S_M3_DYN_S_CM5
            r1, r2 = z0, rt - z0
            if r2 <= 0:
                raise InputError(f"R1 = {r1_si:.6g} Pa s/m^3 given alone is the total peripheral resistance; it "
                                 f"must exceed the outlet's characteristic impedance rho c0/A0 = "
                                 f"{z0 / PA_S_M3_DYN_S_CM5:.6g} Pa s/m^3", source=src, field=f"{block}.R1")
            split = {"Rt_dyn_s_cm5": rt, "R1_dyn_s_cm5": r1, "R2_dyn_s_cm5": r2}
        else:
            if flag == "wk2":
                raise InputError("outlet 'wk2' takes the total resistance as R1 alone; R2 is also given",
                                 source=src, field=f"{block}.R2")
            r1, r2 = r1_si * PA_S_M3_DYN_S_CM5, r2_si * PA_S_M3_DYN_S_CM5
        return ({"kind": "windkessel3", "node": node, "R1_dyn_s_cm5": r1, "R2_dyn_s_cm5": r2,
                 "C_cm5_dyn": cc * M3_PA_CM5_DYN, "p_out_dyn_cm2": pout * PA_DYN_CM2}, split)
    # no Windkessel: openBF's reflection-coefficient outlet
    for k in ("Cc", "Pout"):
        if k in d:
            raise InputError(f"{k} without R1: not a Windkessel outlet", source=src, field=f"{block}.{k}")
    if flag in ("wk3", "wk2"):
        raise InputError(f"outlet '{flag}' needs R1 and Cc", source=src, field=f"{block}.outlet")
    if matching:
        raise InputError("inlet_impedance_matching needs a Windkessel outlet (R1, R2, Cc)", source=src,
                         field=f"{block}.inlet_impedance_matching")
    if "Rt" not in d:
        if flag == "reflection":
            raise InputError("outlet 'reflection' needs Rt", source=src, field=f"{block}.Rt")
        return None, None
    rt = _number(d, "Rt", src, block, unit="-")
    p_ext = _number(d, "Pext", src, block, unit="Pa", default=0.0) * PA_DYN_CM2 if "Pext" in d else 0.0
    if rt == -1.0:
        return {"kind": "pressure", "node": node, "p_dyn_cm2": p_ext}, None
    if not -1.0 < rt < 1.0:
        raise InputError(f"the reflection coefficient must satisfy -1 <= Rt < 1 (1, a closed end, is not "
                         f"supported; openBF's Rt is a reflection coefficient, not a resistance), got {rt!r}",
                         source=src, field=f"{block}.Rt")
    return {"kind": "resistance", "node": node, "R_dyn_s_cm5": z0 * (1.0 + rt) / (1.0 - rt),
            "p_out_dyn_cm2": p_ext}, None
