"""No traceback, ever (issue 13): seeded random mutations of bundled patient folders through `cases` and
`simulate`, and the four failures such mutations found before every number was checked where it is read.

Each mutant is a copy of the two- or three-daughter folder (patient.yaml, vessels.csv, the inflow table)
with one random change: a number scaled by 10^-6..10^6, negated, made NaN or infinite; a key deleted, a value
of the wrong type, a string, an extra key; a CSV cell emptied, made text or non-finite, a row or column
deleted or added. Every mutant goes through `cow-pipeline cases` (the CLI's own `main`, in this process, so
that the compiled solver loads once), and every accepted one through `cow-pipeline simulate --cycles 1` on one
of the cases it wrote. The copies get `solver.max_memory_gib: 0.5`, so that no mutant can take more of the
machine than that.

What must hold, from outside the code:
* exit status 0 or 2 only, and never a traceback;
* a number made NaN or infinite is refused by `cases`, and the message names its key (or its CSV row and
  column) and says it must be finite;
* every value in these folders is a positive physical quantity (a density, a length, a resistance, a
  period, a stenosis's area reduction ...), so a negated non-zero value is refused, naming the key;
* values far outside physiology are refused naming the key: a blood density ten times off (denser than
  iron, lighter than any liquid), a period a hundred times off (a heart rate below one a minute or above
  5000), a vessel length or radius ten thousand times off (metres, or microns);
* a refusal that states a range ("must be within") names the field and the value given.
"""

from __future__ import annotations

import csv
import io
import json
import math
import random
import re
import shutil
import signal
import time
import traceback
import tracemalloc
import warnings
from contextlib import redirect_stderr, redirect_stdout
from dataclasses import dataclass
from pathlib import Path

import pytest
import yaml

from cow_pipeline.cli import main
from tests.conftest import PATIENTS, tube_case

SEED = 13
MUTANTS = {"kang2023_two_daughter": 90, "kang2023_three_daughter": 60}
INFLOW = "inflow_ica.csv"
VESSEL_NUMBERS = ("length_mm", "r_proximal_mm", "r_distal_mm")
# decades by which a value is certainly no longer physiological (see the module docstring)
UNPHYSICAL_DECADES = {"density_g_cm3": 1.0, "period_s": 2.0, "length_mm": 4.0, "r_proximal_mm": 4.0,
                      "r_distal_mm": 4.0}


def cli(*argv) -> tuple[object, str]:
    """(exit status or 'traceback', stderr) of `cow-pipeline argv`, run by its `main` in this process; the
    global state main sets (warning format, SIGTERM handler) is put back afterwards."""
    err = io.StringIO()
    fmt, handler = warnings.formatwarning, signal.getsignal(signal.SIGTERM)
    try:
        with warnings.catch_warnings(), redirect_stdout(io.StringIO()), redirect_stderr(err):
            try:
                rc = main([str(a) for a in argv])
            except BaseException:  # what must never happen: an exception out of main is a traceback
                rc = "traceback"
                err.write(traceback.format_exc())
    finally:
        warnings.formatwarning = fmt
        signal.signal(signal.SIGTERM, handler)
    return rc, err.getvalue()


@dataclass
class Mutation:
    file: str
    what: str  # scale, negate, nonfinite, delete, type, string, extra, empty, row, column, swap
    path: str  # the key path as the code names it (e.g. scenarios[1].stenoses[0].area_reduction) or the column
    key: str  # the key or column itself
    row: int | None = None  # CSV row, 1 = the header
    before: object = None
    after: object = None
    decades: float = 0.0

    def __str__(self):
        where = f" row {self.row}" if self.row else ""
        return f"{self.file}{where} {self.path}: {self.what} {self.before!r} -> {self.after!r}"


# ---- mutations ------------------------------------------------------------------------------------------
def _leaves(node, path=(), seen=None):
    """(path, container, key) of every value in a YAML tree, each shared (anchored) object once, first path first."""
    seen = set() if seen is None else seen
    items = node.items() if isinstance(node, dict) else enumerate(node) if isinstance(node, list) else ()
    for k, v in items:
        p = path + (k,)
        yield p, node, k
        if isinstance(v, (dict, list)) and id(v) not in seen:
            seen.add(id(v))
            yield from _leaves(v, p, seen)


def _dotted(path) -> str:
    out = ""
    for k in path:
        out += f"[{k}]" if isinstance(k, int) else (f".{k}" if out else str(k))
    return out


def _is_number(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def mutate_yaml(folder: Path, rng: random.Random) -> Mutation:
    f = folder / "patient.yaml"
    d = yaml.safe_load(f.read_text())
    leaves = list(_leaves(d))
    numbers = [(p, c, k) for p, c, k in leaves if _is_number(c[k])]
    if rng.random() < 0.6:  # most mutations change a number: that is where the physics is
        path, cont, key = rng.choice(numbers)
        x = cont[key]
        what = rng.choice(["scale", "scale", "scale", "negate", "nonfinite", "type", "string"])
        if what == "scale":
            dec = rng.uniform(-6.0, 6.0)
            cont[key] = x * 10.0**dec
        elif what == "negate":
            cont[key] = -x
        elif what == "nonfinite":
            cont[key] = rng.choice([math.nan, math.inf, -math.inf])
        elif what == "type":
            cont[key] = rng.choice([[x], {"value": x}, True, None])
        else:
            cont[key] = rng.choice(["abc", "", "1,5", "12 mm"])
        m = Mutation("patient.yaml", what, _dotted(path), str(path[-1] if isinstance(path[-1], str) else path[-2]),
                     before=x, after=cont[key], decades=dec if what == "scale" else 0.0)
    else:
        path, cont, key = rng.choice(leaves)
        what = rng.choice(["delete", "type", "string", "extra"])
        x = cont[key]
        if what == "delete":
            del cont[key]
        elif what == "type":
            cont[key] = rng.choice([42, [1, 2], {"a": 1}, None, True])
        elif what == "string":
            cont[key] = rng.choice(["abc", "", "nan", "1e6"])
        else:
            target = cont if isinstance(cont, dict) else d
            target["unexpected_key"] = rng.choice([1.0, "x", [1]])
        m = Mutation("patient.yaml", what, _dotted(path), str(key), before=x, after=cont.get(key) if
                     isinstance(cont, dict) else None)
    f.write_text(yaml.safe_dump(d, sort_keys=False))
    return m


def mutate_csv(folder: Path, name: str, numeric: tuple, rng: random.Random) -> Mutation:
    f = folder / name
    rows = list(csv.reader(f.read_text().splitlines()))
    header, body = rows[0], rows[1:]
    what = rng.choice(["scale", "scale", "negate", "nonfinite", "nonfinite", "string", "empty", "row", "column",
                       "extra", "swap"])
    i = rng.randrange(len(body))
    col = rng.choice(numeric)
    j = header.index(col)
    before = body[i][j]
    m = Mutation(name, what, col, col, row=i + 2, before=before)
    if what == "scale":
        m.decades = rng.uniform(-6.0, 6.0)
        body[i][j] = repr(float(before) * 10.0**m.decades)
    elif what == "negate":
        body[i][j] = repr(-float(before))
    elif what == "nonfinite":
        body[i][j] = rng.choice(["nan", "NaN", "inf", "-inf", "Infinity"])
    elif what == "string":
        body[i][j] = rng.choice(["abc", "1,5", "0x10", "--"])
    elif what == "empty":
        body[i][j] = ""
    elif what == "row":
        del body[i]
    elif what == "column":
        header.pop(j)
        for r in body:
            r.pop(j)
    elif what == "extra":
        header.append("unexpected_column")
        for r in body:
            r.append("1")
    else:  # two rows swapped
        k = rng.randrange(len(body))
        body[i], body[k] = body[k], body[i]
    m.after = body[i][j] if what in ("scale", "negate", "nonfinite", "string", "empty") else None
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerows([header] + body)
    f.write_text(buf.getvalue())
    return m


def make_mutant(src: Path, dst: Path, rng: random.Random) -> Mutation:
    shutil.copytree(src, dst)
    r = rng.random()
    if r < 0.5:
        m = mutate_yaml(dst, rng)
    elif r < 0.75:
        m = mutate_csv(dst, "vessels.csv", VESSEL_NUMBERS, rng)
    else:
        m = mutate_csv(dst, INFLOW, ("t_s", "q_ml_s"), rng)
    # a cap on what any one mutant may take of the machine (the copy keeps the mutation itself)
    d = yaml.safe_load((dst / "patient.yaml").read_text())
    if isinstance(d, dict) and isinstance(d.get("solver"), dict) and "max_memory_gib" not in d["solver"]:
        d["solver"]["max_memory_gib"] = 0.5
        (dst / "patient.yaml").write_text(yaml.safe_dump(d, sort_keys=False))
    return m


def _field(stderr: str) -> str | None:
    found = re.search(r"field '([^']*)'", stderr)
    return found.group(1) if found else None


def _names(stderr: str, m: Mutation) -> bool:
    """The message names the mutated value: its CSV file, column and row, or its key path (the first two parts
    of it at least: a sweep's values are checked as the stenosis or outlet parameter they set)."""
    if m.file != "patient.yaml":
        return m.file in stderr and f"'{m.key}'" in stderr and f"row {m.row}" in stderr
    field = _field(stderr) or ""
    parts = re.findall(r"[^.\[\]]+|\[\d+\]", m.path)
    need = "".join(p if p.startswith("[") else ("." + p) for p in parts[:2]).lstrip(".")
    return field.startswith(need) or field == m.path


# ---- the fuzz run -------------------------------------------------------------------------------------------
@pytest.mark.slow  # 150 mutants through the CLI (20 s)
def test_random_mutations_never_give_a_traceback(tmp_path):
    t0 = time.perf_counter()
    counts = {"mutants": 0, "accepted": 0, "refused": 0, "simulated": 0, "sim_refused": 0}
    problems = []
    for patient, n in MUTANTS.items():
        for k in range(n):
            rng = random.Random(f"{SEED}-{patient}-{k}")
            folder = tmp_path / f"{patient}-{k}"
            m = make_mutant(PATIENTS / patient, folder, rng)
            counts["mutants"] += 1
            rc, err = cli("cases", folder / "patient.yaml", "--out", folder / "cases")
            if rc not in (0, 2) or "Traceback" in err:
                problems.append(f"cases: {m}: exit {rc}\n{err}")
                continue
            if m.what == "nonfinite" and not (rc == 2 and "finite" in err and _names(err, m)):
                problems.append(f"non-finite value not refused, or not named: {m}: exit {rc}: {err}")
            if (m.what == "negate" and m.file != INFLOW and float(m.before) != 0.0
                    and not (rc == 2 and _names(err, m))):
                problems.append(f"negated positive quantity not refused, or not named: {m}: exit {rc}: {err}")
            if (m.what == "scale" and abs(m.decades) >= UNPHYSICAL_DECADES.get(m.key, math.inf)
                    and not (rc == 2 and _names(err, m))):
                problems.append(f"unphysical value not refused, or not named: {m}: exit {rc}: {err}")
            if rc == 2 and "must be within" in err and not (_field(err) and "got" in err):
                problems.append(f"a range refusal without its field or value: {m}: {err}")
            if rc == 2:
                counts["refused"] += 1
                continue
            counts["accepted"] += 1
            case = rng.choice(sorted((folder / "cases").glob("*.json")))
            rc, err = cli("simulate", case, "--out", folder / "sim", "--cycles", "1", "--no-fields")
            counts["simulated"] += 1
            counts["sim_refused"] += rc == 2
            if rc not in (0, 2) or "Traceback" in err:
                problems.append(f"simulate {case.name}: {m}: exit {rc}\n{err}")
    wall = time.perf_counter() - t0
    print(f"\nfuzz: {counts['mutants']} mutants, {counts['accepted']} accepted by cases, {counts['refused']} refused; "
          f"{counts['simulated']} simulated ({counts['sim_refused']} stopped with exit 2); {wall:.1f} s")
    assert not problems, "\n\n".join(problems[:10])
    # the mutations exercise both sides: refusals and accepted mutants that ran
    assert counts["refused"] >= 0.3 * counts["mutants"] and counts["accepted"] >= 0.15 * counts["mutants"]


# ---- the four failures the mutations found ------------------------------------------------------------------
def _copy(tmp_path, patient="kang2023_two_daughter") -> Path:
    dst = tmp_path / patient
    shutil.copytree(PATIENTS / patient, dst)
    return dst


def _edit_yaml(folder: Path, fn) -> Path:
    f = folder / "patient.yaml"
    d = yaml.safe_load(f.read_text())
    fn(d)
    f.write_text(yaml.safe_dump(d, sort_keys=False))
    return f


@pytest.mark.parametrize("value", ["nan", "inf", "-inf"])
@pytest.mark.parametrize("column", ["t_s", "q_ml_s"])
def test_non_finite_inflow_refused_by_cases_naming_row_and_column(tmp_path, column, value):
    # before: a NaN inflow passed `cases` and failed in the solver as "Courant number nan"
    folder = _copy(tmp_path)
    f = folder / INFLOW
    lines = f.read_text().splitlines()
    t, q = lines[7].split(",")  # the 7th data row: row 8 counting the header
    lines[7] = f"{value},{q}" if column == "t_s" else f"{t},{value}"
    f.write_text("\n".join(lines) + "\n")
    rc, err = cli("cases", folder / "patient.yaml", "--out", tmp_path / "out")
    assert rc == 2 and "Traceback" not in err, err
    assert INFLOW in err and f"field '{column}'" in err and "row 8" in err and "finite" in err, err
    assert not (tmp_path / "out").exists()


def test_a_period_of_13_days_stops_at_cases_and_at_simulate(tmp_path):
    # before: inlets[0].period_s 1.1e6 s passed and died in numpy: "Unable to allocate 512. GiB"
    folder = _copy(tmp_path)
    _edit_yaml(folder, lambda d: d["inlets"][0].update(period_s=1.1e6))
    rc, err = cli("cases", folder / "patient.yaml", "--out", tmp_path / "out")
    assert rc == 2 and "Traceback" not in err, err
    assert "field 'inlets[0].period_s'" in err and "1100000.0" in err and "[0.2, 5] s" in err, err
    # a case file with that period (written by hand, not by `cases`) stops at simulate, as bad input
    assert cli("cases", PATIENTS / "kang2023_two_daughter" / "patient.yaml", "--out", tmp_path / "ok")[0] == 0
    d = json.loads((tmp_path / "ok" / "mca_stenosis_00.json").read_text())
    d["boundaries"][0]["waveform"]["period_s"] = 1.1e6
    (tmp_path / "long.json").write_text(json.dumps(d))
    rc, err = cli("simulate", tmp_path / "long.json", "--out", tmp_path / "sim")
    assert rc == 2 and "Traceback" not in err and "bad input" in err, err
    assert "boundaries[0].waveform.period_s" in err and "[0.2, 5] s" in err, err


@pytest.mark.parametrize("edit,field,value", [
    (lambda d: d["blood"].update(density_g_cm3=1.06e-6), "blood.density_g_cm3", "1.06e-06"),
    (lambda d: d["outlets"][0].update(p_out_mmHg=-1e30), "outlets[0].p_out_mmHg", "-1e+30"),
])
def test_unphysical_density_and_outflow_pressure_refused_by_cases(tmp_path, edit, field, value):
    # before: both passed `cases` and were reported by the solver as a time step above the CFL bound
    folder = _copy(tmp_path)
    _edit_yaml(folder, edit)
    rc, err = cli("cases", folder / "patient.yaml", "--out", tmp_path / "out")
    assert rc == 2 and "Traceback" not in err, err
    assert f"field '{field}'" in err and "must be within" in err and f"got {value}" in err, err


TINY_L, TINY_R, TINY_NODES = 0.068, 0.03, 2001  # cm, cm: a 0.68 mm vessel in 2000 cells of 0.34 um


def _tiny_vessel_case(**solver):
    """The tube of tests/conftest.py followed by a 0.68 mm vessel of radius 0.3 mm in 2000 cells: its cells set a
    stable step of about 1e-8 s, as the 226-vessel tree's start did (1.5e-8 s, 67 GiB asked of numpy)."""
    d = tube_case()
    d["vessels"].append({"name": "tiny", "from": "b", "to": "c", "length_cm": TINY_L, "r_proximal_cm": TINY_R,
                         "n_nodes": TINY_NODES})
    d["boundaries"][1]["node"] = "c"
    d["solver"].update(solver)
    return d


def _olufsen_c0(r_cm, rho=1.06):
    """c0 = sqrt(f / (2 rho)), f = (4/3)(k1 exp(k2 r) + k3): Olufsen et al. 2000's fit, k1 2e7, k2 -22.53, k3 8.65e5."""
    return math.sqrt(4.0 / 3.0 * (2.0e7 * math.exp(-22.53 * r_cm) + 8.65e5) / (2.0 * rho))


@pytest.mark.parametrize("solver,limit,field", [
    ({}, "solver.max_steps_per_cycle = 2e+06", "solver.max_steps_per_cycle"),
    ({"max_steps_per_cycle": 10**9, "probe_sampling": "step"}, "solver.max_memory_gib = 8 GiB",
     "solver.max_memory_gib"),
])
def test_a_step_beyond_the_limits_stops_before_allocation_naming_the_vessel(tmp_path, solver, limit, field):
    from cow_pipeline.case import Case
    from cow_pipeline.errors import InputError
    from cow_pipeline.solver import prepare

    case = Case.from_dict(_tiny_vessel_case(**solver), source="tiny.json")
    tracemalloc.start()
    try:
        with pytest.raises(InputError) as e:
            prepare(case)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    msg = str(e.value)
    dx = TINY_L / (TINY_NODES - 1)
    assert e.value.field == field and limit in msg, msg
    assert "vessel 'tiny'" in msg and f"length {TINY_L:g} cm" in msg and f"radius {TINY_R:g} cm" in msg, msg
    assert f"cells of {dx:.4g} cm" in msg, msg
    # the cells cross a wave in dx / c0 = 1.3e-8 s at least (the flow only shortens it): at least
    # T c0 / dx steps in the 1 s cycle
    steps = float(re.search(r"gives ([0-9.e+]+) steps per 1 s cycle", msg).group(1))
    assert steps >= 1.0 * _olufsen_c0(TINY_R) / dx
    gib = float(re.search(r"an estimated ([0-9.e+]+) GiB", msg).group(1))
    # the bound is at most 1/(cfl) of the stable step: the per-step boundary samples alone are 2 x steps x 8 bytes
    assert gib * 2**30 >= 2 * steps * 8
    assert peak < 200e6, f"{peak / 1e6:.0f} MB allocated before the refusal"  # not the GiB the run would need
    # the command line: exit 2, the same message, nothing written
    (tmp_path / "tiny.json").write_text(json.dumps(_tiny_vessel_case(**solver)))
    rc, err = cli("simulate", tmp_path / "tiny.json", "--out", tmp_path / "sim")
    assert rc == 2 and "Traceback" not in err and "bad input" in err and "vessel 'tiny'" in err, err
    assert not (tmp_path / "sim").exists()


def test_a_grid_beyond_the_memory_limit_stops_before_it_is_built():
    # a billion nodes on one vessel: the grid alone would take hundreds of GiB; refused before any of its arrays
    from cow_pipeline.case import Case
    from cow_pipeline.errors import InputError
    from cow_pipeline.solver import prepare

    d = tube_case()
    d["vessels"][0]["n_nodes"] = 10**9
    tracemalloc.start()
    try:
        with pytest.raises(InputError) as e:
            prepare(Case.from_dict(d, source="big.json"))
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    msg = str(e.value)
    assert e.value.field == "solver.max_memory_gib" and "1e+09 nodes" in msg and "'V'" in msg, msg
    assert "max_memory_gib = 8 GiB" in msg and peak < 50e6, msg
