"""The network.json behind a patient's results, for what the case JSON does not carry: node coordinates
(`xyz_mm`), vessel centerlines (`centerline_mm`) and territories (`territory`).

Where it is looked for, in order:

1. `results/<patient>/geometry/network.json`, written by the geometry stage;
2. the file `network_json:` of the patient's `patient.yaml` names (when the patient folder is known:
   `cow-pipeline report --patient-dir`, which the workflow passes).

A patient given as a vessel table has neither; everything that uses the network then does without it.
"""

from __future__ import annotations

from pathlib import Path

from .network_json import read_network


def network_file(patient_results: Path, patient_dir: Path | None = None) -> Path | None:
    """The network.json that describes these results, or None."""
    geo = Path(patient_results) / "geometry" / "network.json"
    if geo.is_file():
        return geo
    if patient_dir is not None and (Path(patient_dir) / "patient.yaml").is_file():
        import yaml

        try:
            d = yaml.safe_load((Path(patient_dir) / "patient.yaml").read_text()) or {}
        except yaml.YAMLError:
            return None  # the check and cases stages name that error; the report draws without coordinates
        name = d.get("network_json") if isinstance(d, dict) else None
        if isinstance(name, str) and (Path(patient_dir) / name).is_file():
            return Path(patient_dir) / name
    return None


def read_patient_network(patient_results: Path, patient_dir: Path | None = None) -> dict | None:
    """network_file's content (checked as network.json), or None where there is none."""
    path = network_file(patient_results, patient_dir)
    return read_network(path) if path is not None else None


def results_folder_of(sim_dir: Path) -> Path | None:
    """results/<patient>/ for a result folder results/<patient>/sim/<scenario>/, else None."""
    sim_dir = Path(sim_dir)
    return sim_dir.parent.parent if sim_dir.parent.name == "sim" else None
