"""`cow-pipeline <command>`: argument parsing and error reporting only.

Bad input gives a one-paragraph message naming the file and field, exit status 2, no traceback;
numerical failures likewise name the vessel, time and value. Outputs are written atomically; SIGTERM
(a cancelled job) stops a command like Ctrl-C, so its temporary files are removed.
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
import threading
import warnings
from pathlib import Path
from typing import NamedTuple

from .analysis.tables import analyse_patient
from .batch import result_line, run_case, simulate_batch, with_cycles
from .case_files import load_case_any, patient_calibration
from .calibration import calibrate_patient, check_calibrate_block
from .cases import build_cases
from .errors import CowError, InputError
from .geometry import run_geometry
from .io.analysis_files import write_analysis
from .io.network_json import read_network, read_network_spec
from .io.variant_json import read_variant
from .io.vtk_network import SERIES_EVERY
from .openbf_export import export_openbf
from .io.atomic import atomic_dir, atomic_write_text
from .layout import CALIBRATION_FILE, VARIANT_FILE, ResultsLayout
from .new_patient import new_patient
from .patient_folder import check_patient, provenance_json
from .report.cohort import build_cohort, patient_status
from .report.patient import build_patient_report
from .result import SimulationResult
from .stage_status import FAILED, OK, input_hashes, write_status

EXIT_BAD_INPUT = 2
#: the workflow stage each stage command is (its status file's "stage")
STAGE_OF_COMMAND = {"check": "check", "geometry": "geometry", "calibrate": "calibrate", "cases": "cases",
                    "simulate-batch": "simulate",
                    "analyse": "analyse", "report": "report"}


class Done(NamedTuple):
    """What a command did: `line` is printed (when not empty); `reason` (default: line) and `cases` go to
    its status file."""

    line: str
    reason: str = ""
    cases: list | None = None


def cmd_simulate(args) -> Done:
    case = load_case_any(Path(args.case), patient=Path(args.patient) if args.patient else None,
                         scenario=args.scenario, calibration=Path(args.calibration) if args.calibration else None)
    case = with_cycles(case, args.cycles)
    _, result = run_case(case, Path(args.out), store_fields=not args.no_fields, series_every=args.series_every,
                         indent="")
    line = result_line(case, result, args.out)
    print(line, flush=True)
    if not result.converged:
        print(f"warning: {case.name} did not reach the periodic state within {result.cycles} cycles "
              f"(last changes {result.history[-1] if result.history else 'n/a'}); summary.json says converged: false",
              file=sys.stderr)
    return Done("", reason=line)


def cmd_simulate_batch(args) -> Done:
    record = simulate_batch([Path(c) for c in args.cases], Path(args.out_root),
                            manifest=Path(args.manifest) if args.manifest else None, store_fields=not args.no_fields,
                            series_every=args.series_every,
                            cycles=args.cycles)
    n = len(record["cases"])
    return Done("", reason=f"batch done: {n} of {n} case(s) ran, 0 failed"
                + (f"; wrote {args.manifest}" if args.manifest else ""), cases=record["cases"])


def cmd_check(args) -> Done:
    plan = check_patient(Path(args.patient_dir))
    if plan.calibrated and plan.network != "segmentation":  # its fields against the network, no simulation
        check_calibrate_block(plan.folder / "patient.yaml")
    if args.out:
        atomic_write_text(Path(args.out), provenance_json(plan))
    shown = ", ".join(plan.scenarios[:8]) + (f", ... ({len(plan.scenarios)} in all)" if len(plan.scenarios) > 8 else "")
    return Done(f"{plan.patient}: checked; network from {plan.network} {plan.network_file.name}; "
                f"{len(plan.scenarios)} scenario(s): {shown}" + (f"; wrote {args.out}" if args.out else ""))


def cmd_status(args) -> Done:
    return Done("\n".join(patient_status(pid, ResultsLayout.of(args.results, pid)) for pid in args.patients))


def cmd_calibrate(args) -> Done:
    spec = read_network_spec(Path(args.network), kind="network_json") if args.network else None
    rec = calibrate_patient(Path(args.patient), network_spec=spec, say=lambda line: print(line, flush=True))
    out = Path(args.out)
    with atomic_dir(out) as tmp:
        (tmp / CALIBRATION_FILE).write_text(json.dumps(rec, indent=1) + "\n")
    missed = f"; missed: {', '.join(rec['missed'])}" if rec["missed"] else "; every target within its tolerance"
    return Done(f"calibrated {rec['patient']}/{rec['scenario']}: "
                + ", ".join(f"{p['name']} x{p['factor']:.4g}" for p in rec["parameters"])
                + f"{missed}; {rec['simulations']} simulation(s), {rec['seconds']:.1f} s; "
                f"wrote {out / CALIBRATION_FILE}")


def cmd_cases(args) -> Done:
    spec = read_network_spec(Path(args.network), kind="network_json") if args.network else None
    calibration = patient_calibration(Path(args.patient), Path(args.calibration) if args.calibration else None)
    cases = build_cases(Path(args.patient), network_spec=spec, calibration=calibration)
    out = Path(args.out)
    if args.scenario:
        chosen = [c for c in cases if c.scenario == args.scenario]
        if not chosen:
            names = ", ".join(c.scenario for c in cases)
            raise InputError(f"no scenario '{args.scenario}'; accepted: {names}", source=args.patient,
                             field="scenarios")
        atomic_write_text(out, json.dumps(chosen[0].to_dict(), indent=1))
        return Done(f"wrote {out}")
    with atomic_dir(out) as tmp:
        for c in cases:
            (tmp / f"{c.scenario}.json").write_text(json.dumps(c.to_dict(), indent=1))
    return Done(f"wrote {len(cases)} cases to {out}: {', '.join(c.scenario for c in cases)}")


def cmd_geometry(args) -> Done:
    try:
        run_geometry(Path(args.input), Path(args.out), patient_yaml=Path(args.patient) if args.patient else None)
    except ModuleNotFoundError as e:  # the geometry extras (vtk, vmtk, SimpleITK) are not installed
        raise InputError(f"the geometry stage is not available ({e})", source=args.input) from None
    names = [v["name"] for v in json.loads((Path(args.out) / "network.json").read_text())["vessels"]]
    variant = read_variant(Path(args.out) / VARIANT_FILE)
    wrote = f"{args.out}/network.json, vessels.csv, {VARIANT_FILE}"
    return Done(f"{args.input}: {len(names)} vessels ({', '.join(names)}); wrote {wrote}"
                + (" and qc.png" if (Path(args.out) / "qc.png").is_file() else "") + f"; {variant.line}")


def cmd_new_patient(args) -> Done:
    out = new_patient(Path(args.input), Path(args.out))
    files = ", ".join(sorted(p.name for p in Path(out).iterdir()))
    return Done(f"wrote {out}/ ({files}); run it with: cd {out} && snakemake --cores 2")


def cmd_analyse(args) -> Done:
    records = [SimulationResult.read(Path(d)) for d in args.sim_dirs]
    names = [r.scenario for r in records]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise InputError(f"scenario '{dup[0]}' given twice; accepted: one result folder per scenario",
                         source=str(args.sim_dirs[names.index(dup[0])]))
    write_analysis(Path(args.out), analyse_patient(records))
    return Done(f"analysed {len(records)} scenario(s): {', '.join(names)}; wrote {args.out}/metrics.csv, sweep.csv, "
                "territories.csv, bands.csv and <scenario>/{wia,wia_series}.csv")


def cmd_export_vtk(args) -> Done:
    network = read_network(Path(args.network)) if args.network else None
    for d in args.sim_dirs:
        SimulationResult.read(Path(d), fields=True).write_vtk(Path(d), series_every=args.series_every,
                                                              network=network)
    what = "network.vtp" + (" and network_series.pvd (+ network_series/)" if args.series_every else "")
    return Done(f"wrote {what} in {len(args.sim_dirs)} result folder(s)")


def cmd_export_openbf(args) -> Done:
    case = load_case_any(Path(args.case), patient=Path(args.patient) if args.patient else None,
                         scenario=args.scenario, calibration=Path(args.calibration) if args.calibration else None)
    model = export_openbf(case, Path(args.out), approximate=args.approximate)
    inlet = Path(args.out).parent / model.top["inlet_file"]
    n = len(model.messages())
    return Done(f"wrote {args.out} ({len(model.vessels)} openBF vessels) and {inlet}"
                + (f"; {n} approximation(s), listed in its header" if n else "; exact"))


def cmd_report(args) -> Done:
    out = build_patient_report(Path(args.patient_results), Path(args.out),
                               patient_dir=Path(args.patient_dir) if args.patient_dir else None)
    return Done(f"wrote {out} ({out.stat().st_size / 1e6:.2f} MB)")


def cmd_cohort(args) -> Done:
    out, missing = build_cohort(Path(args.results), Path(args.out), patients=args.patients or None)
    for m in missing:
        print(f"missing patient {m['patient']}: {m['reason']}", file=sys.stderr)
    return Done(f"wrote {out}/summary.csv and {out}/report.html")


def add_status_options(parser: argparse.ArgumentParser) -> None:
    """--status and --status-inputs of a stage command (the workflow passes them; stage_status.py)."""
    parser.add_argument("--status", metavar="FILE",
                        help="status file to write when the command ends, ok or failed (removed when it starts)")
    parser.add_argument("--status-inputs", nargs="*", default=[], metavar="PATH",
                        help="the job's input files and folders, listed with SHA-256 in the status file")


def series_every(text: str) -> int:
    """--series-every's value: an integer >= 0."""
    try:
        k = int(text)
    except ValueError:
        k = -1
    if k < 0:
        raise argparse.ArgumentTypeError(f"{text!r}: accepted: an integer >= 0 (0 = no time series)")
    return k


def add_series_option(parser: argparse.ArgumentParser) -> None:
    """--series-every of the commands that write result folders (io/vtk_network.py's SERIES_EVERY)."""
    parser.add_argument("--series-every", type=series_every, default=SERIES_EVERY, metavar="K",
                        help="network_series.pvd (+ network_series/): the last cycle for ParaView, a .vtp every K "
                             f"stored times (default {SERIES_EVERY}: every stored time; 0: no time series)")


def add_calibration_option(parser: argparse.ArgumentParser) -> None:
    """--calibration of the commands that build a case from a patient.yaml or a vessel table."""
    parser.add_argument("--calibration", help="calibration.json (`cow-pipeline calibrate`): its outlet factors apply "
                                              "to the case built from a patient.yaml or vessel table")


def add_export_commands(sub) -> None:
    """`export-vtk` and `export-openbf`: a result folder for ParaView and 3D Slicer, a case for openBF."""
    x = sub.add_parser("export-vtk", help="network.vtp (and the last cycle's time series) of result folders, "
                                          "for ParaView and 3D Slicer")
    x.add_argument("sim_dirs", nargs="+", metavar="SIM_DIR", help="result folders sim/<scenario>/")
    add_series_option(x)
    x.add_argument("--network", help="network.json for the coordinates (default: results/<patient>/geometry/"
                                     "network.json beside sim/)")
    x.set_defaults(func=cmd_export_vtk)
    o = sub.add_parser("export-openbf", help="write a case as an openBF model (YAML) with its inlet file")
    o.add_argument("case", help="case .json (results/<patient>/cases/<scenario>.json), openBF .yaml, patient.yaml, "
                                "or vessel table .csv")
    o.add_argument("--out", required=True, help="the openBF .yaml to write; the inlet file <stem>_inlet.dat goes "
                                                "beside it")
    o.add_argument("--approximate", action="store_true",
                   help="write the nearest openBF model where openBF cannot express the case exactly, listing each "
                        "approximation in the file's header (default: stop and name them)")
    o.add_argument("--patient", help="patient.yaml for a vessel table (default: beside the table)")
    o.add_argument("--scenario", help="scenario name, for a patient.yaml with several")
    add_calibration_option(o)
    o.set_defaults(func=cmd_export_openbf)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="cow-pipeline", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)
    s = sub.add_parser("simulate", help="run a case to its periodic state")
    s.add_argument("case", help="case .json, openBF .yaml, patient.yaml, or vessel table .csv")
    s.add_argument("--out", required=True, help="output folder (waveforms.csv, summary.json, fields.npz)")
    s.add_argument("--patient", help="patient.yaml for a vessel table (default: beside the table)")
    s.add_argument("--scenario", help="scenario name, for a patient.yaml with several")
    s.add_argument("--cycles", type=int, help="override the maximum number of cycles")
    s.add_argument("--no-fields", action="store_true", help="do not store full fields in fields.npz")
    add_calibration_option(s)
    add_series_option(s)
    s.set_defaults(func=cmd_simulate)
    b = sub.add_parser("simulate-batch", help="run many cases in one process (one result folder each)")
    b.add_argument("cases", nargs="+", metavar="CASE", help="case .json files (or openBF .yaml)")
    b.add_argument("--out-root", required=True,
                   help="results go to OUT_ROOT/<case file name without .json>/ (as `simulate --out`)")
    b.add_argument("--manifest", help="write this JSON list of the cases run, last, only if every case succeeded")
    b.add_argument("--cycles", type=int, help="override the maximum number of cycles")
    b.add_argument("--no-fields", action="store_true", help="do not store full fields in fields.npz")
    add_series_option(b)
    add_status_options(b)
    b.set_defaults(func=cmd_simulate_batch)
    k = sub.add_parser("check", help="check a patient folder; write its provenance record")
    k.add_argument("patient_dir", help="the patient's folder (patient.yaml and its files)")
    k.add_argument("--out", help="provenance.json to write (configuration, input SHA-256, versions, git revision)")
    add_status_options(k)
    k.set_defaults(func=cmd_check)
    t = sub.add_parser("status", help="one line per patient: cases run, failures, where the report is")
    t.add_argument("results", help="the results folder (one sub-folder per patient)")
    t.add_argument("--patients", nargs="+", required=True, help="the patients to list")
    t.set_defaults(func=cmd_status)
    q = sub.add_parser("calibrate", help="calibrate a patient's outlets to its calibrate: targets")
    q.add_argument("patient", help="patient.yaml with a calibrate: block")
    q.add_argument("--network", help="network.json from the geometry stage (default: the patient's table)")
    q.add_argument("--out", required=True, help=f"output folder ({CALIBRATION_FILE})")
    add_status_options(q)
    q.set_defaults(func=cmd_calibrate)
    c = sub.add_parser("cases", help="write one case JSON per scenario of a patient")
    c.add_argument("patient", help="patient.yaml")
    c.add_argument("--network", help="network.json from the geometry stage (default: the patient's table)")
    c.add_argument("--scenario", help="write only this scenario, to the file --out")
    c.add_argument("--calibration", help="calibration.json (`cow-pipeline calibrate`): its outlet factors apply to "
                                         "every scenario")
    c.add_argument("--out", required=True, help="output folder (or file, with --scenario)")
    add_status_options(c)
    c.set_defaults(func=cmd_cases)
    g = sub.add_parser("geometry", help="segmentation -> labelled vessel network")
    g.add_argument("input", help="surface, label map, centerline file or vessel table")
    g.add_argument("--out", required=True, help="output folder")
    g.add_argument("--patient", help="patient.yaml (labels, inlet choice)")
    add_status_options(g)
    g.set_defaults(func=cmd_geometry)
    n = sub.add_parser("new-patient", help="a patient folder for one segmentation, with defaults that name no vessel")
    n.add_argument("input", help="label map, surface, centerlines (.vtp, .swc, Slicer markups), network.json or "
                                 "vessel table")
    n.add_argument("--out", required=True, help="the patient folder to write (new or empty; its name is the patient id)")
    n.set_defaults(func=cmd_new_patient)
    a = sub.add_parser("analyse", help="wave intensity, metrics and sweep tables of simulation results")
    a.add_argument("sim_dirs", nargs="+", metavar="SIM_DIR", help="result folders sim/<scenario>/ of one patient")
    a.add_argument("--out", required=True, help="output folder (metrics.csv, sweep.csv, <scenario>/{wia,wia_series}.csv)")
    add_status_options(a)
    a.set_defaults(func=cmd_analyse)
    add_export_commands(sub)
    r = sub.add_parser("report", help="a patient's self-contained report.html")
    r.add_argument("patient_results", help="results/<patient>/ (with sim/ and, if run, analysis/ and geometry/)")
    r.add_argument("--out", required=True, help="report .html file; figures go to figures/ beside it")
    r.add_argument("--patient-dir", help="the patient's input folder, listed with SHA-256 in the report")
    add_status_options(r)
    r.set_defaults(func=cmd_report)
    h = sub.add_parser("cohort", help="cohort summary.csv and report.html over all patients' results")
    h.add_argument("results", help="the results folder (one sub-folder per patient)")
    h.add_argument("--out", required=True, help="output folder (summary.csv, report.html)")
    h.add_argument("--patients", nargs="*", help="the patients expected (default: every folder in RESULTS)")
    h.set_defaults(func=cmd_cohort)
    return p


def _stop(signum, frame):
    raise KeyboardInterrupt


class StatusFile:
    """A stage command's status file (`--status`), or nothing when the command was run without one."""

    def __init__(self, args):
        self.path = Path(args.status) if getattr(args, "status", None) else None
        self.stage = STAGE_OF_COMMAND.get(args.command, args.command)
        self.inputs = getattr(args, "status_inputs", [])
        if self.path is not None:
            self.path.unlink(missing_ok=True)  # a job killed before its end leaves no status, not an old one

    def write(self, status: str, reason: str, cases: list | None = None) -> None:
        if self.path is not None:
            write_status(self.path, stage=self.stage, status=status, reason=reason,
                         inputs=input_hashes(self.inputs), cases=cases)


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, _stop)  # a cancelled job cleans up its temporaries like Ctrl-C
    warnings.simplefilter("default")
    warnings.formatwarning = lambda msg, cat, *a, **k: f"warning: {msg}\n"
    status = StatusFile(args)
    try:
        done = args.func(args)
    except CowError as e:
        kind = "bad input" if isinstance(e, InputError) else "numerical failure"
        message = f"cow-pipeline {args.command}: {kind}: {e}"
        print(message, file=sys.stderr)
        status.write(FAILED, message, cases=getattr(e, "cases", None))
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        message = f"cow-pipeline {args.command}: interrupted; what was being written was removed"
        print(message, file=sys.stderr)
        status.write(FAILED, message)
        return 130
    except Exception as e:  # a bug: the traceback goes to the log, the status says where to look
        status.write(FAILED, f"cow-pipeline {args.command}: internal error: {type(e).__name__}: {e} (the traceback "
                             "is in the log)")
        raise
    if done.line:
        print(done.line, flush=True)
    status.write(OK, done.reason or done.line, cases=done.cases)
    return 0


if __name__ == "__main__":
    sys.exit(main())
