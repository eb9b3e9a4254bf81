"""A patient folder (`data/patients/<id>/`): what the workflow plans from it, the check that runs before
any other stage, and the patient's provenance record (`results/<patient>/provenance.json`).

`plan_patient` reads only patient.yaml and the folder listing (the workflow calls it for every patient
when it loads, to know the scenarios and where the network comes from); `check_patient` adds what needs
reading the files (every case of a vessel-table patient is built, inflow tables are parsed). Both raise
`InputError` naming the file, the field and what is accepted; the workflow turns a patient it cannot plan
into a failing `check` job for that patient only, so the others still run.
"""

from __future__ import annotations

import json
import platform
import re
from dataclasses import dataclass
from pathlib import Path

from . import provenance
from .boundaries.demand import read_demand
from .cases import build_cases, load_patient
from .io.waveform_csv import read_flow_csv
from .errors import InputError
from .io.yamlfile import read_yaml
from .sweeps import sweep_scenario_names

PATIENT_FILE = "patient.yaml"
SEGMENTATION_SUFFIXES = (".nii", ".nii.gz", ".nrrd", ".nhdr", ".mha", ".mhd", ".stl", ".vtp", ".vtk", ".ply", ".obj",
                         ".mrk.json", ".swc")
SCENARIO_NAME = re.compile(r"^[A-Za-z0-9_.-]+$")
PROVENANCE_FORMAT = "cow_pipeline.provenance/1"


@dataclass(frozen=True)
class PatientPlan:
    patient: str  # the folder's name: the id used under results/
    folder: Path
    raw: dict  # patient.yaml as written
    network: str  # where the vessel network comes from: vessel_table, network_json or segmentation
    network_file: Path
    scenarios: tuple  # names, hand-written ones first, then the sweeps' (file names of the cases)
    calibrated: bool = False  # patient.yaml has a calibrate: block (the calibrate stage runs before cases)


# files of a patient folder that no result depends on: its description, the Snakefile that
# `cow-pipeline new-patient` writes so that `snakemake` runs the folder on its own (docs/contracts.md), and
# logs (`snakemake --cores 2 > run.log` in the folder must not make the next run redo everything)
NOT_INPUTS = ("README.md", "Snakefile")
NOT_INPUT_SUFFIXES = (".log",)


def input_files(folder) -> list[Path]:
    """The files a patient's results depend on: every file in the folder except hidden ones, README.md, the
    folder's Snakefile and *.log, plus the files of the sub-folder `geometry:` names (a Slicer markups folder).

    No other sub-folder is an input: a patient folder run on its own keeps its results/ (and Snakemake its
    .snakemake/) inside it, and hashing those would change the inputs with every run."""
    folder = Path(folder)
    if not folder.is_dir():
        return []
    files = [p for p in folder.iterdir() if p.is_file() and not p.name.startswith(".") and p.name not in NOT_INPUTS
             and not p.name.endswith(NOT_INPUT_SUFFIXES)]
    sub = _geometry_folder(folder)
    if sub is not None:
        files += [p for p in sub.rglob("*")
                  if p.is_file() and not any(part.startswith(".") for part in p.relative_to(sub).parts)]
    return sorted(files)


def _geometry_folder(folder: Path) -> Path | None:
    """The sub-folder patient.yaml's `geometry:` names, if it names one inside the folder (else None; a
    patient.yaml that cannot be read is plan_patient's to report)."""
    try:
        d = read_yaml(folder / PATIENT_FILE)
    except InputError:
        return None
    name = d.get("geometry") if isinstance(d, dict) else None
    if not isinstance(name, str) or not name.strip():
        return None
    sub = folder / name
    inside = sub.resolve() != folder.resolve() and folder.resolve() in sub.resolve().parents
    return sub if inside and sub.is_dir() else None


def segmentation_files(folder) -> list[Path]:
    return [p for p in input_files(folder) if p.name.lower().endswith(SEGMENTATION_SUFFIXES)]


def _read_yaml(path: Path) -> dict:
    return read_yaml(path, mapping=True)


def _named_file(folder: Path, name, src: str, field: str, *, folder_ok: bool = False) -> Path:
    path = folder / str(name)
    if not (path.is_file() or (folder_ok and path.is_dir())):
        present = ", ".join(p.name for p in input_files(folder)) or "none"
        what = "a file (or a folder of Slicer *.mrk.json curves)" if folder_ok else "a file"
        raise InputError(f"file '{name}' does not exist in {folder} (files there: {present}); accepted: the name "
                         f"of {what} in the patient's folder", source=src, field=field)
    return path


def _scenario_names(p: dict, src: str) -> tuple:
    names = []
    for i, s in enumerate(p["scenarios"] or [{"name": "baseline"}]):
        name = s.get("name") if isinstance(s, dict) else None
        if not isinstance(name, str) or not SCENARIO_NAME.match(name):
            raise InputError(f"scenario name {name!r} is not usable as a file name; accepted: letters, digits, "
                             "'_', '.', '-'", source=src, field=f"scenarios[{i}].name")
        names.append(name)
    try:
        names += sweep_scenario_names(p.get("sweeps"))
    except (TypeError, ValueError, AttributeError) as e:
        raise InputError(f"cannot expand the sweeps ({e}); accepted: see docs/formats.md (sweeps)", source=src,
                         field="sweeps") from None
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise InputError(f"scenario name '{dup[0]}' used twice; accepted: distinct names", source=src,
                         field="scenarios")
    return tuple(names)


def plan_patient(folder) -> PatientPlan:
    """What the workflow needs to plan a patient's jobs, from patient.yaml and the folder listing."""
    folder = Path(folder)
    if not folder.is_dir():
        raise InputError("not a folder; accepted: a patient folder holding a patient.yaml", source=str(folder))
    yml = folder / PATIENT_FILE
    src = str(yml)
    if not yml.is_file():
        present = ", ".join(p.name for p in sorted(folder.iterdir()) if not p.name.startswith(".")) or "nothing"
        raise InputError(f"no {PATIENT_FILE} (the folder holds: {present}); accepted: a patient folder with a "
                         f"{PATIENT_FILE} (docs/formats.md) beside its vessel table or segmentation",
                         source=str(folder))
    raw = _read_yaml(yml)
    p = load_patient(yml)  # every top-level key checked: unknown, missing and mistyped keys are named
    for key in ("vessel_table", "network_json", "geometry"):
        if p[key]:
            _named_file(folder, p[key], src, key, folder_ok=key == "geometry")
    for i, inlet in enumerate(p["inlets"]):
        if isinstance(inlet, dict) and inlet.get("waveform_csv"):
            _named_file(folder, inlet["waveform_csv"], src, f"inlets[{i}].waveform_csv")
    if p["vessel_table"]:
        network, network_file = "vessel_table", folder / p["vessel_table"]
    elif p["network_json"]:
        network, network_file = "network_json", folder / p["network_json"]
    elif p["geometry"]:
        network, network_file = "segmentation", folder / p["geometry"]
    else:
        found = segmentation_files(folder)
        if len(found) != 1:
            names = ", ".join(f.name for f in found) or "none"
            raise InputError(f"no network: found {len(found)} segmentation files ({names}); accepted: "
                             "vessel_table: FILE, network_json: FILE or geometry: FILE in patient.yaml, or exactly one "
                             f"segmentation file ({' '.join(SEGMENTATION_SUFFIXES)}) in the folder", source=src,
                             field="geometry")
        network, network_file = "segmentation", found[0]
    return PatientPlan(patient=folder.name, folder=folder, raw=raw, network=network, network_file=network_file,
                       scenarios=_scenario_names(p, src), calibrated=p["calibrate"] is not None)


def check_patient(folder) -> PatientPlan:
    """`plan_patient` plus the checks that read files: a vessel-table (or network_json) patient's cases are
    all built (every block, vessel and boundary condition checked); a segmentation patient's inflow tables
    are read and its segmentation must not be empty (the geometry stage reads it)."""
    plan = plan_patient(folder)
    src = str(plan.folder / PATIENT_FILE)
    if plan.network == "segmentation":
        if plan.network_file.stat().st_size == 0:
            raise InputError("the segmentation file is empty; accepted: a label map, surface or centerline file",
                             source=str(plan.network_file))
        for i, inlet in enumerate(plan.raw.get("inlets") or []):
            if isinstance(inlet, dict) and inlet.get("waveform_csv"):
                read_flow_csv(plan.folder / inlet["waveform_csv"], inlet.get("period_s"))
        if plan.raw.get("demand") is not None:  # its values and its waveform, before the geometry stage runs
            read_demand(plan.raw["demand"], base=plan.folder, src=src)
    else:
        built = [c.scenario for c in build_cases(plan.folder / PATIENT_FILE)]
        if tuple(built) != plan.scenarios:
            raise InputError(f"the cases stage builds the scenarios {', '.join(built)} but the workflow plans "
                             f"{', '.join(plan.scenarios)}; accepted: scenario names as docs/formats.md describes",
                             source=src, field="scenarios")
    return plan


def provenance_record(plan: PatientPlan) -> dict:
    """Configuration, every input file with its SHA-256, package versions and the git revision."""
    return {
        "format": PROVENANCE_FORMAT,
        "patient": plan.patient,
        "patient_dir": str(plan.folder),
        "checked_at": provenance.now_utc(),
        "configuration": {"patient.yaml": plan.raw, "network_from": plan.network,
                          "network_file": str(plan.network_file), "scenarios": list(plan.scenarios)},
        "inputs": provenance.file_table(input_files(plan.folder)),
        "packages": provenance.package_versions(),
        "git_revision": provenance.git_revision(),
        "platform": platform.platform(),
    }


def provenance_json(plan: PatientPlan) -> str:
    return json.dumps(provenance_record(plan), indent=1, default=str)
