"""The network.json behind a patient's results, for what the case JSON does not carry: node coordinates
(`xyz_mm`), vessel centerlines (`centerline_mm`) and territories (`territory`).

Where it is looked for, in order:

1. `results/<patient>/geometry/network.json`, written by the geometry stage;
2. the file `network_json:` of the patient's `patient.yaml` names (when the patient folder is known:
   `cow-pipeline report --patient-dir`, which the workflow passes; the report resolves it with
   patient_folder.plan_patient, the one reader of a patient folder's plan).

A patient given as a vessel table has neither; everything that uses the network then does without it.
"""

from __future__ import annotations

from pathlib import Path

from ..layout import ResultsLayout
from .network_json import read_network


def network_file(patient_results: Path, network_json: Path | None = None) -> Path | None:
    """The network.json that describes these results, or None: the geometry stage's, else `network_json`
    (the file the patient's `network_json:` names, resolved by the caller from its patient folder plan)."""
    geo = ResultsLayout(patient_results).geometry_network
    if geo.is_file():
        return geo
    if network_json is not None and Path(network_json).is_file():
        return Path(network_json)
    return None


def read_patient_network(patient_results: Path, network_json: Path | None = None) -> dict | None:
    """network_file's content (checked as network.json), or None where there is none."""
    path = network_file(patient_results, network_json)
    return read_network(path) if path is not None else None


def results_folder_of(sim_dir: Path) -> Path | None:
    """results/<patient>/ for a result folder results/<patient>/sim/<scenario>/ (layout.py), else None."""
    layout = ResultsLayout.of_scenario_dir(sim_dir)
    return layout.root if layout is not None else None
