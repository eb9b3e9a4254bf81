"""A case from any file a user names: a case JSON, an openBF YAML, a patient.yaml (with a scenario), or a
vessel table with its patient.yaml. The `simulate` and `batch` commands read their cases through it."""

from __future__ import annotations

import warnings
from pathlib import Path

from .calibration import read_calibration
from .cases import build_cases, load_patient
from .errors import InputError
from .io.case_json import read_case
from .io.openbf import load_openbf
from .io.network_json import read_network_spec
from .io.yamlfile import read_yaml


def load_case_any(path: Path, *, patient: Path | None = None, scenario: str | None = None,
                  calibration: Path | None = None):
    """A case from a case JSON, an openBF YAML, a patient.yaml, or a vessel table + patient.yaml.
    `calibration`: a calibration.json (`cow-pipeline calibrate`) whose outlet factors a patient's case
    takes, as `cow-pipeline cases --calibration` applies them."""
    path = Path(path)
    if not path.exists():
        raise InputError("file not found", source=str(path))
    suffix = path.suffix.lower()
    built = suffix in (".csv", ".tsv") or (suffix in (".yaml", ".yml") and not _is_openbf(path))
    if calibration is not None and not built:
        raise InputError(f"--calibration {calibration} applies to a patient.yaml or a vessel table, whose outlets "
                         "the case is built from; a case .json or an openBF model already has its outlets "
                         "(accepted: a patient.yaml or a vessel table with --calibration)", source=str(path))
    if suffix == ".json":
        return read_case(path)
    if suffix in (".yaml", ".yml"):
        if not built:
            return load_openbf(path)
        return _pick_scenario(path, None, scenario, calibration)
    if suffix in (".csv", ".tsv"):
        patient = patient or path.parent / "patient.yaml"
        if not patient.exists():
            raise InputError("a vessel table needs a patient.yaml (boundary conditions): give --patient",
                             source=str(path))
        return _pick_scenario(patient, read_network_spec(path, kind="vessel_table"), scenario, calibration)
    raise InputError(f"unknown case format '{suffix}'; accepted: case .json, openBF .yaml, patient.yaml, "
                     "vessel table .csv with patient.yaml", source=str(path))


def _is_openbf(path: Path) -> bool:
    d = read_yaml(path)
    return isinstance(d, dict) and "network" in d and "patient" not in d


def patient_calibration(patient_yaml: Path, calibration: Path | None) -> dict | None:
    """The calibration.json record to build `patient_yaml`'s cases with, or None; warns when the patient
    has a calibrate: block and no calibration was given (its cases then have the uncalibrated outlets)."""
    if calibration is not None:
        return read_calibration(Path(calibration))
    if load_patient(Path(patient_yaml))["calibrate"] is not None:
        warnings.warn(f"{patient_yaml} has a calibrate: block, but no --calibration was given: these cases have the "
                      "uncalibrated outlets (run `cow-pipeline calibrate` and pass its calibration.json)")
    return None


def _pick_scenario(patient_yaml: Path, network_spec, scenario, calibration: Path | None):
    cases = build_cases(patient_yaml, network_spec=network_spec,
                        calibration=patient_calibration(patient_yaml, calibration))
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
