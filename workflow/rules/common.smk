# Shared helpers: which patients and scenarios exist (planned once, when the workflow loads).
# Every sub-folder of patients_dir is a patient. Its patient.yaml is read by cow_pipeline.patient_folder
# (the same code as the `check` rule); a folder that cannot be planned (no patient.yaml, bad YAML or keys,
# a named file that does not exist) gets only its `check` job, which fails with the reason in
# results/<patient>/logs/check.log, so the other patients still run (`--keep-going`).
import os
import shlex
import sys

from cow_pipeline.errors import CowError
from cow_pipeline.patient_folder import input_files, plan_patient

# The CLI of the environment snakemake runs in (the project's .venv under `make demo`).
COW = f'"{sys.executable}" -m cow_pipeline'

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
CASES_PER_JOB = int(config.get("cases_per_job", 10))
FIELDS_ARG = "" if config.get("store_fields", True) else "--no-fields"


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


def batch_manifests(pid):
    """sim/batch_<k>.json of every simulation job of the patient: written last, when all its cases ran."""
    return [os.path.join(RESULTS, pid, "sim", f"batch_{k}.json") for k in range(1, len(batches_of(pid)) + 1)]


def sim_dirs(pid):
    return [os.path.join(RESULTS, pid, "sim", sc) for sc in scenarios_of(pid)]


def checked(pid):
    """The check rule's output: the patient passed its check (and this is its provenance record)."""
    return os.path.join(RESULTS, pid, "provenance.json")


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
        return os.path.join(RESULTS, pid, "geometry", "network.json")
    return str(PLANS[pid].network_file)


def qc_image(pid):
    """The geometry stage's QC render, for patients whose network comes from a segmentation."""
    return [os.path.join(RESULTS, pid, "geometry", "qc.png")] if pid in geometry_patients() else []


# What each stage's job removes when it starts: the same patient's outputs of the later stages. Snakemake
# does not redo a missing intermediate file while the files after it look up to date, so a run killed
# mid-way must not leave those behind (they were built from what is being redone).
LATER = {
    "check": ("geometry", "cases", "sim", "analysis", "report.html", "figures"),
    "geometry": ("cases", "sim", "analysis", "report.html", "figures"),
    "cases": ("sim", "analysis", "report.html", "figures"),
    "simulate": ("analysis", "report.html", "figures"),
    "analyse": ("report.html", "figures"),
}


def later_outputs(pid, stage):
    return " ".join(shlex.quote(os.path.join(RESULTS, pid, name)) for name in LATER[stage])


def patient_targets():
    """Each patient's last file: its report, or for a patient that cannot be planned its (failing) check."""
    return [os.path.join(RESULTS, pid, "report.html") for pid in RUN] + [checked(pid) for pid in BROKEN]


def all_targets():
    """Every patient's report and the cohort report (which pull in everything before them)."""
    return patient_targets() + [os.path.join(RESULTS, "cohort", "report.html")]


def geometry_targets():
    return [os.path.join(RESULTS, pid, "geometry", "network.json") for pid in geometry_patients()]


def cohort_patients():
    return RUN + BROKEN
