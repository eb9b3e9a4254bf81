"""A case from any file a user names: a case JSON, an openBF YAML, a patient.yaml (with a scenario), or a
vessel table with its patient.yaml. The `simulate` and `batch` commands read their cases through it."""

from __future__ import annotations

from pathlib import Path

from .cases import build_cases
from .errors import InputError
from .io.case_json import read_case
from .io.openbf import load_openbf
from .io.network_json import read_network_spec
from .io.yamlfile import read_yaml


def load_case_any(path: Path, *, patient: Path | None = None, scenario: str | None = None):
    """A case from a case JSON, an openBF YAML, a patient.yaml, or a vessel table + patient.yaml."""
    path = Path(path)
    if not path.exists():
        raise InputError("file not found", source=str(path))
    suffix = path.suffix.lower()
    if suffix == ".json":
        return read_case(path)
    if suffix in (".yaml", ".yml"):
        d = read_yaml(path)
        if isinstance(d, dict) and "network" in d and "patient" not in d:
            return load_openbf(path)
        return _pick_scenario(path, None, scenario)
    if suffix in (".csv", ".tsv"):
        patient = patient or path.parent / "patient.yaml"
        if not patient.exists():
            raise InputError("a vessel table needs a patient.yaml (boundary conditions): give --patient",
                             source=str(path))
        return _pick_scenario(patient, read_network_spec(path, kind="vessel_table"), scenario)
    raise InputError(f"unknown case format '{suffix}'; accepted: case .json, openBF .yaml, patient.yaml, "
                     "vessel table .csv with patient.yaml", source=str(path))


def _pick_scenario(patient_yaml: Path, network_spec, scenario):
    cases = build_cases(patient_yaml, network_spec=network_spec)
    if scenario is None:
        if len(cases) > 1:
            names = ", ".join(c.scenario for c in cases)
            raise InputError(f"the patient has {len(cases)} scenarios; choose one with --scenario ({names})",
                             source=str(patient_yaml), field="scenarios")
        return cases[0]
    for c in cases:
        if c.scenario == scenario:
            return c
    names = ", ".join(c.scenario for c in cases)
    raise InputError(f"no scenario '{scenario}'; accepted: {names}", source=str(patient_yaml), field="scenarios")
