# Shared helpers: which patients and scenarios exist (read once, when the workflow loads).
import os
import sys

import yaml

# The CLI of the environment snakemake runs in (the project's .venv under `make demo`).
COW = f'"{sys.executable}" -m cow_pipeline'

PATIENTS_DIR = os.path.normpath(config["patients_dir"])
RESULTS = os.path.normpath(config["results_dir"])


# results/cohort/ belongs to the cohort rule: a patient is never called "cohort"
wildcard_constraints:
    patient="(?!cohort/)[^/]+",
    scenario="[^/]+",


def _patient_ids():
    wanted = config.get("patients") or []
    found = sorted(
        d
        for d in os.listdir(PATIENTS_DIR)
        if os.path.isfile(os.path.join(PATIENTS_DIR, d, "patient.yaml"))
    )
    missing = [p for p in wanted if p not in found]
    if missing:
        raise ValueError(f"config patients: no patient.yaml for {missing} in {PATIENTS_DIR}")
    return wanted or found


def _load_patient(pid):
    with open(os.path.join(PATIENTS_DIR, pid, "patient.yaml")) as fh:
        d = yaml.safe_load(fh)
    validate(d, "../schemas/patient.schema.yaml")
    return d


PATIENTS = {pid: _load_patient(pid) for pid in _patient_ids()}


def scenarios_of(pid):
    names = [s["name"] for s in (PATIENTS[pid].get("scenarios") or [{"name": "baseline"}])]
    wanted = config.get("scenarios") or []
    return [s for s in names if not wanted or s in wanted]


def geometry_source(pid):
    """The network a patient's cases are built from: its vessel table, or the geometry stage's output."""
    d = PATIENTS[pid]
    if d.get("vessel_table"):
        return os.path.join(PATIENTS_DIR, pid, d["vessel_table"])
    return os.path.join(RESULTS, pid, "geometry", "network.json")


def patient_files(pid):
    """Every input file in a patient's folder (patient.yaml, tables, waveforms): an edit reruns its cases."""
    folder = os.path.join(PATIENTS_DIR, pid)
    return sorted(
        os.path.join(folder, f)
        for f in os.listdir(folder)
        if os.path.isfile(os.path.join(folder, f)) and not f.startswith(".") and f != "README.md"
    )


def sim_files(pid, name):
    """`name` (summary.json, fields.npz, waveforms.csv) of every scenario of a patient that runs."""
    return [os.path.join(RESULTS, pid, "sim", sc, name) for sc in scenarios_of(pid)]


def qc_image(pid):
    """The geometry stage's QC render, for patients whose network comes from a segmentation."""
    return [os.path.join(RESULTS, pid, "geometry", "qc.png")] if pid in geometry_patients() else []


def all_targets():
    """Every patient's report and the cohort report (which pull in everything before them)."""
    out = [os.path.join(RESULTS, pid, "report.html") for pid in PATIENTS]
    return out + [os.path.join(RESULTS, "cohort", "report.html")]


# ---- geometry stage inputs ----
GEOMETRY_SUFFIXES = (".nii", ".nii.gz", ".nrrd", ".nhdr", ".mha", ".mhd", ".stl", ".vtp", ".vtk", ".ply",
                     ".obj", ".mrk.json")


def _geometry_files(pid):
    folder = os.path.join(PATIENTS_DIR, pid)
    return sorted(f for f in os.listdir(folder)
                  if os.path.isfile(os.path.join(folder, f)) and f.lower().endswith(GEOMETRY_SUFFIXES))


def geometry_input(pid):
    d = PATIENTS.get(pid) or {}
    if isinstance(d.get("geometry"), str):
        return os.path.join(PATIENTS_DIR, pid, d["geometry"])
    found = _geometry_files(pid)
    if len(found) != 1:
        raise ValueError(f"{os.path.join(PATIENTS_DIR, pid)}: expected one segmentation file "
                         f"({', '.join(GEOMETRY_SUFFIXES)}), found {found or 'none'}; name it in patient.yaml "
                         "as `geometry: FILE`")
    return os.path.join(PATIENTS_DIR, pid, found[0])


def geometry_patients():
    """Patients whose network comes from the geometry stage (a segmentation and no vessel table)."""
    wanted = config.get("patients") or []
    out = []
    for pid in sorted(os.listdir(PATIENTS_DIR)):
        if not os.path.isdir(os.path.join(PATIENTS_DIR, pid)) or (wanted and pid not in wanted):
            continue
        d = PATIENTS.get(pid) or {}
        if d.get("vessel_table"):
            continue
        if isinstance(d.get("geometry"), str) or _geometry_files(pid):
            out.append(pid)
    return out


def geometry_targets():
    return [os.path.join(RESULTS, pid, "geometry", "network.json") for pid in geometry_patients()]
