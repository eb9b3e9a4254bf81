"""Check that every bundled patient's summary.json numbers agree between two versions of the code.

    .venv/bin/python tools/equivalence.py --old REV [--new REV_OR_WORKTREE] [--patients p1 p2 ...]
                                          [--rtol 1e-9] [--workdir DIR] [--skip-heavy]

What it checks. For each patient folder in data/patients/ (all of them, or those given with --patients;
--skip-heavy leaves out those whose name starts with ``brava_``, ~25 s per simulation), both versions run
the stages as the workflow (workflow/rules/*.smk) does, and every number of every scenario's
summary.json, and of the geometry stage's network.json for patients that have one, is compared between
the two versions.

The two versions. ``--old REV`` is a git revision of the repository this script lives in. It is made
with ``git clone --shared --no-checkout <repo> DIR`` and ``git -C DIR checkout --detach <sha>``, in the
work directory: a clone only reads the repository (its objects through an alternates file), so nothing
is added to the repository's .git (a ``git worktree add`` would register the worktree there) and
nothing is left behind; the clone is deleted at the end. ``--new`` is, by default, the current
checkout's working tree, the files as they are (tracked and untracked-but-not-ignored files, uncommitted
changes included): they are copied into the work directory when the script starts (a snapshot, so that
edits made to the checkout while the comparison runs cannot mix two states of the code into one run).
``--new`` may also be a revision (cloned like --old) or the path of another git working tree (copied
the same way as the current one).

How the stages run. Each stage is a subprocess ``PYTHONPATH=<tree>/src <this python> -m cow_pipeline
...`` with cwd = the tree (that the tree's own package is the one imported is verified first), logs in
``<workdir>/<old|new>/<patient>/logs/``:

    geometry <folder>/<patient.yaml's geometry: file> --out W/geometry --patient <folder>/patient.yaml
    cases <folder>/patient.yaml --network W/geometry/network.json --out W/cases   (patients with geometry:)
    cases <folder>/patient.yaml --out W/cases                                     (the others)
    simulate W/cases/<scenario>.json --out W/sim/<scenario>                        (each case JSON written)

At most 2 of these run at a time (both versions together). The patient folder is the NEW tree's for
both versions, so that the code is the only difference, unless the old tree's patient.yaml differs from
the new one: then each version runs its own folder, and this is reported (a note under the table).

How numbers are compared. The two JSON documents are walked together. Every number (int or float;
booleans count as 0 and 1) at the same key path is compared with the relative tolerance rtol:
``|a - b| <= rtol * max(|a|, |b|)``, both zero counting as equal (and two NaNs, or two equal
infinities). Keys that measure time are skipped: ``wall_time_s`` and every key ending in ``_time_s``.
A key present in one version only is listed, not a failure; a text (or null) value that differs is
listed as a note, not a failure. A failure is: a number outside the tolerance, a list whose length
differs, a value whose type differs (a number against text, null, a list or an object), a stage that
fails in either version, a scenario (summary.json) that only one version has.

The output. Progress lines while the stages run, then a table with one row per compared file:
patient, scenario (``network.json`` for the geometry stage's network), the count of numbers compared,
the largest relative difference, the key path where it occurs, and the verdict (``equal``, ``DIFFERENT``,
``only in old``/``only in new``, ``FAILED (<version> <stage>)``). Then the keys found in one version
only and the text notes, and a final line: ``all equal to rtol <rtol>``, or ``differences:`` followed by
the list of them (per file at most 25, the largest relative difference first, and how many more).
Exit status: 0 if all is equal, 1 if not (or a stage failed), 2 on a usage error (a bad option, an
unknown revision or patient, a work directory that is not empty, a tree whose package is not the one
imported).

The work directory (--workdir DIR; it must be empty or not exist) keeps the outputs:
``DIR/old/<patient>/`` and ``DIR/new/<patient>/`` hold each version's geometry/, cases/, sim/ and logs/;
the trees (``DIR/trees/``) are deleted at the end. Without --workdir a temporary directory is used and
deleted at the end.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import queue
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import yaml

REPO = Path(__file__).resolve().parent.parent
PATIENTS_SUBDIR = Path("data") / "patients"
MAX_PARALLEL = 2
MAX_LISTED = 25  # differences listed per compared file (largest first)
VERSIONS = ("old", "new")


class UsageError(Exception):
    pass


# ---------------------------------------------------------------------------------------------- trees


def git(*args: str, cwd: Path = REPO) -> str:
    r = subprocess.run(["git", "-C", str(cwd), *args], capture_output=True, text=True)
    if r.returncode != 0:
        raise UsageError(f"git {' '.join(args)}: {r.stderr.strip() or 'failed'}")
    return r.stdout.strip()


def resolve_rev(rev: str) -> str:
    try:
        return git("rev-parse", "--verify", "--quiet", f"{rev}^{{commit}}")
    except UsageError:
        raise UsageError(f"{rev!r} is not a revision of {REPO}") from None


def clone_rev(sha: str, dest: Path) -> None:
    """A clean checkout of commit sha at dest: a --shared clone (reads the repository, writes nothing to it)."""
    git("clone", "--quiet", "--shared", "--no-checkout", str(REPO), str(dest), cwd=dest.parent)
    git("checkout", "--quiet", "--detach", sha, cwd=dest)


def snapshot_worktree(src: Path, dest: Path) -> int:
    """Copy the working tree's files as they are (tracked and untracked, not ignored) to dest."""
    out = subprocess.run(["git", "-C", str(src), "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
                         capture_output=True, check=True).stdout
    names = sorted({n for n in out.decode().split("\0") if n})
    n = 0
    for name in names:
        f = src / name
        if not f.is_file():  # deleted in the working tree, not yet committed
            continue
        (dest / name).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(f, dest / name)
        n += 1
    return n


def make_tree(spec: str | None, dest: Path) -> str:
    """Make the tree for --old/--new spec at dest; return a description for the report."""
    dest.parent.mkdir(parents=True, exist_ok=True)
    if spec is None or (Path(spec).is_dir() and not _is_rev(spec)):
        src = REPO if spec is None else Path(spec).resolve()
        try:
            top = Path(git("rev-parse", "--show-toplevel", cwd=src))
        except UsageError:
            raise UsageError(f"{spec} is neither a revision of {REPO} nor a git working tree") from None
        dest.mkdir()
        n = snapshot_worktree(top, dest)
        head = git("rev-parse", "--short", "HEAD", cwd=top)
        dirty = git("status", "--porcelain", "--untracked-files=normal", cwd=top)
        state = f"{len(dirty.splitlines())} changed/untracked paths" if dirty else "clean"
        return f"working tree of {top} (HEAD {head}, {state}; {n} files copied at {time.strftime('%H:%M:%S')})"
    sha = resolve_rev(spec)
    clone_rev(sha, dest)
    subject = git("log", "-1", "--format=%h %s", sha)
    return f"{spec} = {subject if len(subject) <= 80 else subject[:77].rstrip() + '...'}"


def _is_rev(spec: str) -> bool:
    try:
        resolve_rev(spec)
        return True
    except UsageError:
        return False


# ----------------------------------------------------------------------------------------- running


class Runner:
    """At most MAX_PARALLEL subprocesses at a time; jobs may submit further jobs."""

    def __init__(self, python: str, n: int = MAX_PARALLEL):
        self.python = python
        self.q: queue.Queue = queue.Queue()
        self.lock = threading.Lock()
        self.pending = 0
        self.idle = threading.Event()
        self.idle.set()
        self.procs: set[subprocess.Popen] = set()
        self.stopped = False
        self.t0 = time.monotonic()
        self.workers = [threading.Thread(target=self._work, daemon=True) for _ in range(n)]
        for w in self.workers:
            w.start()

    def submit(self, fn) -> None:
        with self.lock:
            self.pending += 1
            self.idle.clear()
        self.q.put(fn)

    def _work(self) -> None:
        while True:
            fn = self.q.get()
            if fn is None:
                return
            try:
                fn()
            except Exception as e:  # a bug in a job must not hang the run
                self.say(f"internal error: {e!r}")
            finally:
                with self.lock:
                    self.pending -= 1
                    if self.pending == 0:
                        self.idle.set()

    def wait(self) -> None:
        while not self.idle.wait(0.5):
            pass
        for _ in self.workers:
            self.q.put(None)

    def kill_all(self) -> None:
        with self.lock:
            self.stopped = True
            for p in self.procs:
                if p.poll() is None:
                    p.terminate()

    def say(self, msg: str) -> None:
        with self.lock:
            print(f"[{time.monotonic() - self.t0:7.1f} s] {msg}", flush=True)

    def run(self, label: str, tree: Path, args: list[str], log: Path) -> bool:
        env = tree_env(tree)
        log.parent.mkdir(parents=True, exist_ok=True)
        self.say(f"start {label}")
        t = time.monotonic()
        with open(log, "w") as fh:
            fh.write("$ PYTHONPATH=" + env["PYTHONPATH"] + " " + " ".join([self.python, "-m", "cow_pipeline", *args])
                     + f"\n  (cwd {tree})\n")
            fh.flush()
            with self.lock:
                if self.stopped:
                    return False
                p = subprocess.Popen([self.python, "-m", "cow_pipeline", *args], cwd=tree, env=env,
                                     stdout=fh, stderr=subprocess.STDOUT)
                self.procs.add(p)
            rc = p.wait()
            with self.lock:
                self.procs.discard(p)
        dt = time.monotonic() - t
        if rc == 0:
            self.say(f"done  {label} ({dt:.1f} s)")
        else:
            tail = log.read_text(errors="replace").strip().splitlines()[-3:]
            self.say(f"FAIL  {label} (exit {rc}, {dt:.1f} s; log {log}): " + " | ".join(tail))
        return rc == 0


def tree_env(tree: Path) -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(tree / "src")
    env["PYTHONDONTWRITEBYTECODE"] = "1"
    for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
        env.setdefault(k, "1")  # one core per process: at most 2 processes on the 2 cores
    env.setdefault("MPLBACKEND", "Agg")
    return env


def check_import(python: str, tree: Path) -> None:
    r = subprocess.run([python, "-c", "import cow_pipeline; print(cow_pipeline.__file__)"], cwd=tree,
                       env=tree_env(tree), capture_output=True, text=True)
    where = Path(r.stdout.strip()).resolve() if r.returncode == 0 else None
    if where is None or not where.is_relative_to((tree / "src").resolve()):
        raise UsageError(f"PYTHONPATH={tree / 'src'} does not import that tree's cow_pipeline "
                         f"({where or r.stderr.strip()[-300:]})")


class PatientRun:
    """One version's run of one patient: its folder, outputs, scenarios and failures."""

    def __init__(self, version: str, tree: Path, folder: Path, out: Path):
        self.version, self.tree, self.folder, self.out = version, tree, folder, out
        self.failed: list[str] = []  # stage names (simulate:<scenario>)
        self.scenarios: list[str] = []
        self.has_geometry = False
        self.lock = threading.Lock()

    def prepare(self, runner: Runner, patient: str) -> None:
        label = f"{self.version} {patient}"
        yml = self.folder / "patient.yaml"
        try:
            doc = yaml.safe_load(yml.read_text())
        except (OSError, yaml.YAMLError) as e:
            runner.say(f"FAIL  {label}: cannot read {yml}: {e}")
            self.failed.append("patient.yaml")
            return
        geometry = doc.get("geometry") if isinstance(doc, dict) else None
        logs = self.out / "logs"
        if geometry:
            self.has_geometry = True
            if not runner.run(f"{label} geometry", self.tree,
                              ["geometry", str(self.folder / str(geometry)), "--out", str(self.out / "geometry"),
                               "--patient", str(yml)], logs / "geometry.log"):
                self.failed.append("geometry")
                return
            args = ["cases", str(yml), "--network", str(self.out / "geometry" / "network.json"),
                    "--out", str(self.out / "cases")]
        else:
            args = ["cases", str(yml), "--out", str(self.out / "cases")]
        if not runner.run(f"{label} cases", self.tree, args, logs / "cases.log"):
            self.failed.append("cases")
            return
        cases = sorted((self.out / "cases").glob("*.json"))
        self.scenarios = [c.stem for c in cases]
        runner.say(f"      {label}: {len(cases)} cases: {', '.join(self.scenarios)}")
        for case in cases:
            runner.submit(lambda case=case: self.simulate(runner, patient, case))

    def simulate(self, runner: Runner, patient: str, case: Path) -> None:
        sc = case.stem
        ok = runner.run(f"{self.version} {patient} simulate {sc}", self.tree,
                        ["simulate", str(case), "--out", str(self.out / "sim" / sc)],
                        self.out / "logs" / f"simulate_{sc}.log")
        if not ok:
            with self.lock:
                self.failed.append(f"simulate:{sc}")


# -------------------------------------------------------------------------------------- comparing


def skipped_key(key: str) -> bool:
    return key == "wall_time_s" or key.endswith("_time_s")


def is_number(x) -> bool:
    return isinstance(x, (int, float))  # bool is an int: True/False count as 1/0


def rel_diff(a: float, b: float) -> float:
    a, b = float(a), float(b)
    if a == b or (math.isnan(a) and math.isnan(b)):
        return 0.0
    if not (math.isfinite(a) and math.isfinite(b)):
        return math.inf
    return abs(a - b) / max(abs(a), abs(b))


class Comparison:
    def __init__(self, rtol: float):
        self.rtol = rtol
        self.n = 0
        self.max_rel = 0.0
        self.max_path = ""
        self.diffs: list[tuple[float, str, str]] = []  # (rel, path, text)
        self.only: list[tuple[str, str]] = []  # (version, path)
        self.notes: list[str] = []

    def walk(self, a, b, path: str = "") -> None:
        if isinstance(a, dict) and isinstance(b, dict):
            for k in list(a) + [k for k in b if k not in a]:
                if skipped_key(str(k)):
                    continue
                p = f"{path}.{k}" if path else str(k)
                if k not in b:
                    self.only.append(("old", p))
                elif k not in a:
                    self.only.append(("new", p))
                else:
                    self.walk(a[k], b[k], p)
        elif isinstance(a, list) and isinstance(b, list):
            if len(a) != len(b):
                self.diffs.append((math.inf, path, f"list length {len(a)} (old) vs {len(b)} (new)"))
                self._note_max(math.inf, path)
            for i, (x, y) in enumerate(zip(a, b)):
                self.walk(x, y, f"{path}[{i}]")
        elif is_number(a) and is_number(b):
            self.n += 1
            r = rel_diff(a, b)
            self._note_max(r, path)
            if not r <= self.rtol:
                self.diffs.append((r, path, f"old {a!r}, new {b!r}"))
        elif isinstance(a, (dict, list)) or isinstance(b, (dict, list)) or is_number(a) or is_number(b):
            self.diffs.append((math.inf, path, f"type differs: old {_short(a)}, new {_short(b)}"))
            self._note_max(math.inf, path)
        elif a != b:  # text or null
            self.notes.append(f"{path}: old {_short(a)}, new {_short(b)}")

    def _note_max(self, r: float, path: str) -> None:
        if r > self.max_rel:  # the first path where the largest difference occurs ("-" when all are 0)
            self.max_rel, self.max_path = r, path


def _short(x) -> str:
    s = json.dumps(x)
    return s if len(s) <= 60 else s[:57] + "..."


def compare_files(fa: Path, fb: Path, rtol: float) -> Comparison:
    c = Comparison(rtol)
    c.walk(json.loads(fa.read_text()), json.loads(fb.read_text()))
    return c


# ------------------------------------------------------------------------------------------ main


def parse_args(argv):
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--old", required=True, help="git revision of this repository")
    ap.add_argument("--new", default=None,
                    help="git revision or git working tree (default: this checkout's working tree as it is)")
    ap.add_argument("--patients", nargs="+", default=None, help="patient folder names (default: all)")
    ap.add_argument("--rtol", type=float, default=1e-9, help="relative tolerance (default 1e-9)")
    ap.add_argument("--workdir", type=Path, default=None,
                    help="empty or new directory for trees and outputs (outputs kept; default: a temporary "
                         "directory, deleted at the end)")
    ap.add_argument("--skip-heavy", action="store_true", help="leave out the brava_* patients")
    args = ap.parse_args(argv)
    if not (args.rtol >= 0 and math.isfinite(args.rtol)):
        ap.error(f"--rtol must be a finite number >= 0, not {args.rtol}")
    return args


def fmt_rel(r: float) -> str:
    return "inf" if math.isinf(r) else f"{r:.3g}"


def main(argv=None) -> int:
    args = parse_args(argv)
    python = sys.executable
    temp = args.workdir is None
    work = Path(tempfile.mkdtemp(prefix="cow-equivalence-")) if temp else args.workdir.resolve()
    if not temp:
        if work.exists() and (not work.is_dir() or any(work.iterdir())):
            print(f"equivalence: --workdir {work} exists and is not an empty directory", file=sys.stderr)
            return 2
        work.mkdir(parents=True, exist_ok=True)
    trees = {v: work / "trees" / v for v in VERSIONS}
    runner = None
    try:
        try:
            desc = {"old": make_tree(args.old, trees["old"]), "new": make_tree(args.new, trees["new"])}
            for v in VERSIONS:
                check_import(python, trees[v])
            available = sorted(d.name for d in (trees["new"] / PATIENTS_SUBDIR).iterdir()
                               if d.is_dir() and not d.name.startswith("."))
            patients = args.patients or available
            unknown = [p for p in patients if p not in available]
            if unknown:
                raise UsageError(f"no patient folder {unknown} in the new tree's {PATIENTS_SUBDIR}; "
                                 f"there are: {', '.join(available)}")
            if args.skip_heavy:
                patients = [p for p in patients if not p.startswith("brava_")]
            if not patients:
                raise UsageError("no patient left to compare")
        except UsageError as e:
            print(f"equivalence: {e}", file=sys.stderr)
            return 2

        print(f"old: {desc['old']}")
        print(f"new: {desc['new']}")
        print(f"patients: {', '.join(patients)}; rtol {args.rtol:g}; at most {MAX_PARALLEL} processes; "
              f"work directory {work}{' (temporary)' if temp else ''}", flush=True)

        notes: list[str] = []
        runs: dict[tuple[str, str], PatientRun] = {}
        for p in patients:
            new_folder = trees["new"] / PATIENTS_SUBDIR / p
            old_folder = trees["old"] / PATIENTS_SUBDIR / p
            old_yaml = old_folder / "patient.yaml"
            if not old_yaml.is_file():
                notes.append(f"{p}: the old tree has no {PATIENTS_SUBDIR / p / 'patient.yaml'}; "
                             "both versions ran the new tree's folder")
                old_folder = new_folder
            elif old_yaml.read_bytes() != (new_folder / "patient.yaml").read_bytes():
                notes.append(f"{p}: patient.yaml differs between the versions; each version ran its own folder")
            else:
                old_folder = new_folder
            runs["old", p] = PatientRun("old", trees["old"], old_folder, work / "old" / p)
            runs["new", p] = PatientRun("new", trees["new"], new_folder, work / "new" / p)

        runner = Runner(python)
        for p in patients:
            for v in VERSIONS:
                runner.submit(lambda r=runs[v, p], p=p: r.prepare(runner, p))
        runner.wait()

        # ---- compare
        rows: list[tuple[str, str, str, str, str, str]] = []
        failures: list[str] = []
        only_keys: list[str] = []
        text_notes: list[str] = []

        def compare(p, sc, fa, fb):
            c = compare_files(fa, fb, args.rtol)
            verdict = "equal" if not c.diffs else "DIFFERENT"
            rows.append((p, sc, str(c.n), fmt_rel(c.max_rel) if c.n or c.diffs else "-", c.max_path or "-",
                         verdict))
            for v, path in c.only:
                only_keys.append(f"{p} {sc}: {path} (only in {v})")
            for n in c.notes:
                text_notes.append(f"{p} {sc}: {n}")
            ds = sorted(c.diffs, key=lambda d: -d[0])
            for r, path, text in ds[:MAX_LISTED]:
                failures.append(f"{p} {sc}: {path}: {text} (relative difference {fmt_rel(r)})")
            if len(ds) > MAX_LISTED:
                failures.append(f"{p} {sc}: ... and {len(ds) - MAX_LISTED} more differences")

        for p in patients:
            ro, rn = runs["old", p], runs["new", p]
            for r in (ro, rn):
                for stage in r.failed:
                    rows.append((p, stage.split(":", 1)[1] if ":" in stage else "-", "-", "-", "-",
                                 f"FAILED ({r.version} {stage.split(':')[0]})"))
                    failures.append(f"{p}: {r.version} {stage} failed (log in {r.out / 'logs'})")
            if ro.has_geometry or rn.has_geometry:
                fa, fb = ro.out / "geometry" / "network.json", rn.out / "geometry" / "network.json"
                if fa.is_file() and fb.is_file():
                    compare(p, "network.json", fa, fb)
            for sc in ro.scenarios + [s for s in rn.scenarios if s not in ro.scenarios]:
                fa, fb = ro.out / "sim" / sc / "summary.json", rn.out / "sim" / sc / "summary.json"
                if sc not in rn.scenarios or sc not in ro.scenarios:
                    v = "old" if sc in ro.scenarios else "new"
                    rows.append((p, sc, "-", "-", "-", f"only in {v}"))
                    failures.append(f"{p} {sc}: a case of the {v} version only")
                elif fa.is_file() and fb.is_file():
                    compare(p, sc, fa, fb)

        head = ("patient", "scenario", "numbers", "max rel diff", "at", "verdict")
        widths = [max(len(str(x[i])) for x in [head, *rows]) for i in range(len(head))]
        print()
        for line in [head, tuple("-" * w for w in widths), *rows]:
            print("  ".join(str(x).ljust(w) for x, w in zip(line, widths)).rstrip())
        print()
        for title, items in (("notes", notes), ("keys in one version only", only_keys),
                             ("text values that differ (not failures)", text_notes)):
            if items:
                print(f"{title}:")
                for it in items:
                    print(f"  {it}")
        if failures:
            print("differences:")
            for f in failures:
                print(f"  {f}")
            return 1
        print(f"all equal to rtol {args.rtol:g}")
        return 0
    except KeyboardInterrupt:
        print("equivalence: interrupted", file=sys.stderr)
        return 1
    finally:
        if runner is not None:
            runner.kill_all()
        shutil.rmtree(work / "trees", ignore_errors=True)
        if temp:
            shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
