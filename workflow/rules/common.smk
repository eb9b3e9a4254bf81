# Shared helpers: which patients and scenarios exist (planned once, when the workflow loads).
# Every sub-folder of patients_dir is a patient. Its patient.yaml is read by cow_pipeline.patient_folder
# (the same code as the `check` rule); a folder that cannot be planned (no patient.yaml, bad YAML or keys,
# a named file that does not exist) gets only its `check` job, which fails with the reason in
# results/<patient>/logs/check.log, so the other patients still run (`--keep-going`).
import os
import shlex
import sys

from cow_pipeline.errors import CowError
from cow_pipeline.layout import CohortLayout, ResultsLayout
from cow_pipeline.patient_folder import input_files, plan_patient

# The rules call the `cow-pipeline` entry point found on PATH: with --software-deployment-method conda the
# rule's environment (workflow/envs/cow_pipeline.yaml) is activated in front of PATH and its cow-pipeline
# runs; without it, that of the Python environment snakemake runs in (put first on PATH here, so that
# `.venv/bin/snakemake` works without activating .venv; the jobs inherit PATH).
COW = "cow-pipeline"


envvars:
    "PATH",


os.environ["PATH"] = os.pathsep.join([os.path.dirname(sys.executable), os.environ.get("PATH", "")])
# The onsuccess/onerror handlers run inside snakemake's own process, never in a rule's environment.
COW_HERE = f'"{sys.executable}" -m cow_pipeline'

# patient_dir: one patient folder run on its own (the Snakefile `cow-pipeline new-patient` writes into a
# folder sets it to "."). The folder's name is the patient id and its parent plays patients_dir, so every
# path below is the same as for a cohort; patients_dir and patients are then not used.
ONE_PATIENT = config.get("patient_dir")
if ONE_PATIENT:
    _one = os.path.abspath(ONE_PATIENT)
    PATIENTS_DIR = os.path.relpath(os.path.dirname(_one))
    if not os.path.isdir(_one) or os.path.basename(_one) == "cohort" or os.path.basename(_one).startswith("."):
        raise ValueError(f"config patient_dir: {ONE_PATIENT} ({_one}) must be a patient folder whose name is not "
                         "'cohort' and does not start with '.'")
else:
    PATIENTS_DIR = os.path.normpath(config["patients_dir"])
RESULTS = os.path.normpath(config["results_dir"])
COHORT = CohortLayout(RESULTS)
# A patient's paths with the rules' wildcards in them: PATTERN.provenance is results/{patient}/provenance.json
PATTERN = ResultsLayout.of(RESULTS, "{patient}")
CASES_PER_JOB = int(config.get("cases_per_job", 10))
FIELDS_ARG = "" if config.get("store_fields", True) else "--no-fields"
# unset: the command's own default (io/vtk_network.py SERIES_EVERY, the one home of that number)
SERIES_ARG = "" if config.get("vtk_series_every") is None else f"--series-every {int(config['vtk_series_every'])}"


# results/cohort/ belongs to the cohort rule: a patient is never called "cohort"
wildcard_constraints:
    patient="(?!cohort/)[^/]+",
    batch=r"\d+",


def _patient_ids():
    if ONE_PATIENT:
        return [os.path.basename(os.path.abspath(ONE_PATIENT))]
    wanted = config.get("patients") or []
    found = sorted(d for d in os.listdir(PATIENTS_DIR)
                   if os.path.isdir(os.path.join(PATIENTS_DIR, d)) and not d.startswith(".") and d != "cohort")
    missing = [p for p in wanted if p not in found]
    if missing:
        raise ValueError(f"config patients: no folder {missing} in {PATIENTS_DIR}; folders there: {found}")
    return wanted or found


def _plan(pid):
    try:
        return plan_patient(os.path.join(PATIENTS_DIR, pid))
    except CowError:
        return None  # the check job reports why


PATIENTS = _patient_ids()
PLANS = {pid: plan for pid in PATIENTS if (plan := _plan(pid)) is not None}
BROKEN = [pid for pid in PATIENTS if pid not in PLANS]


def scenarios_of(pid):
    """The patient's scenarios that run: its hand-written ones, then its sweeps', filtered by config scenarios."""
    wanted = config.get("scenarios") or []
    return [s for s in PLANS[pid].scenarios if not wanted or s in wanted]


# Planned patients with at least one scenario selected; the others are left out of this run.
RUN = [pid for pid in PLANS if scenarios_of(pid)]


def batches_of(pid):
    """The patient's scenarios in simulation jobs of at most cases_per_job cases each."""
    names = scenarios_of(pid)
    return [names[i:i + CASES_PER_JOB] for i in range(0, len(names), CASES_PER_JOB)]


def batch_scenarios(pid, batch):
    return batches_of(pid)[int(batch) - 1]


def layout(pid):
    return ResultsLayout.of(RESULTS, pid)


def path_str(path):
    """A layout path as the string Snakemake matches."""
    return str(path)


def batch_manifests(pid):
    """sim/batch_<k>.json of every simulation job of the patient: written last, when all its cases ran."""
    return [path_str(layout(pid).batch_manifest(k)) for k in range(1, len(batches_of(pid)) + 1)]


def sim_dirs(pid):
    return [path_str(layout(pid).scenario_dir(sc)) for sc in scenarios_of(pid)]


def checked(pid):
    """The check rule's output: the patient passed its check (and this is its provenance record)."""
    return path_str(layout(pid).provenance)


def patient_dir(pid):
    return os.path.join(PATIENTS_DIR, pid)


def patient_files(pid):
    """Every input file in a patient's folder (patient.yaml, tables, waveforms): an edit reruns its jobs."""
    return [str(p) for p in input_files(patient_dir(pid))]


def geometry_patients():
    """Patients whose network comes from the geometry stage (a segmentation and no vessel table)."""
    return [pid for pid in RUN if PLANS[pid].network == "segmentation"]


def geometry_input(pid):
    return str(PLANS[pid].network_file)


def geometry_source(pid):
    """The network a patient's cases are built from: its vessel table or network.json, or the geometry stage's."""
    if PLANS[pid].network == "segmentation":
        return path_str(layout(pid).geometry_network)
    return str(PLANS[pid].network_file)


def calibration_of(pid):
    """The calibrate rule's output for a patient with a `calibrate:` block (else nothing): its cases' outlets."""
    return [path_str(layout(pid).calibration_dir)] if PLANS[pid].calibrated else []


def qc_image(pid):
    """The geometry stage's QC render, for patients whose network comes from a segmentation."""
    return [path_str(layout(pid).geometry_qc)] if pid in geometry_patients() else []


def later_outputs(pid, stage):
    """What the stage's job removes when it starts (ResultsLayout.invalidated: the later stages' outputs
    and status files), for `rm -rf`; a status pattern status/simulate_*.json stays a shell pattern."""
    def word(path):
        if "*" in path.name:
            return f"{shlex.quote(str(path.parent))}/{path.name}"
        return shlex.quote(str(path))

    return " ".join(word(p) for p in layout(pid).invalidated(stage))


def status_inputs(paths):
    """The --status-inputs words of a job: its input files and folders, shell-quoted."""
    return " ".join(shlex.quote(str(p)) for p in paths)


def patient_targets():
    """Each patient's last file: its report, or for a patient that cannot be planned its (failing) check."""
    return [path_str(layout(pid).report_html) for pid in RUN] + [checked(pid) for pid in BROKEN]


def all_targets():
    """Every patient's report and the cohort report (which pull in everything before them)."""
    return patient_targets() + [path_str(COHORT.report_html)]


def geometry_targets():
    return [path_str(layout(pid).geometry_network) for pid in geometry_patients()]


def cohort_patients():
    return RUN + BROKEN
