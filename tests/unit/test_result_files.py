"""One result class (cow_pipeline/result.py): the solver's result written to a folder and read back is the
same result (the same summary.json, byte for byte, and the same probe series); a vessel's midpoint is the
probe at exactly half its length; summary.json's per-vessel numbers are those of the analysis; a case's
scenario is a typed field that case files keep as `metadata.scenario`."""

from __future__ import annotations

import json

import numpy as np
import pytest

from cow_pipeline.analysis.scenario import scenario_metrics
from cow_pipeline.case import Case
from cow_pipeline.cases import build_cases
from cow_pipeline.errors import InputError
from cow_pipeline.result import SimulationResult
from cow_pipeline.solver import simulate
from tests.conftest import PATIENTS, tube_case

PATIENT = PATIENTS / "kang2023_two_daughter" / "patient.yaml"


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    """The patient's 75 % MCA stenosis, two cycles, written to a folder."""
    case = next(c for c in build_cases(PATIENT) if c.scenario == "mca_stenosis_75")
    case = case.with_changes(solver=case.solver.replace(min_cycles=2, max_cycles=2))
    result = simulate(case)
    out = tmp_path_factory.mktemp("sim") / case.scenario
    result.write(out)
    return case, result, out


def test_a_result_read_back_writes_the_same_summary(written):
    case, result, out = written
    back = SimulationResult.read(out, fields=True)
    assert json.dumps(back.summary(), indent=1) == (out / "summary.json").read_text()
    assert back.summary() == result.summary()
    for name in ("t_s", "field_t_s", "probe_x_cm", "probe_p", "probe_q", "probe_a", "node_vessel", "node_x_cm"):
        np.testing.assert_array_equal(getattr(back, name), getattr(result, name), err_msg=name)
    for name in ("field_A", "field_Q", "field_p"):  # stored as float32
        np.testing.assert_array_equal(getattr(back, name), getattr(result, name).astype(np.float32), err_msg=name)
    assert back.probe_vessel == result.probe_vessel
    assert back.case.to_dict() == case.to_dict() == json.loads((out / "case.json").read_text())
    assert back.scenario == case.scenario == out.name
    assert SimulationResult.read(out).field_A is None  # the fields only on request


def test_the_midpoint_is_the_probe_at_half_the_length(written):
    case, result, out = written
    back = SimulationResult.read(out)
    for v in case.network.vessels:
        assert result.probe_x_cm[result.midpoint(v.name)] == v.length_cm / 2
        assert back.midpoint(v.name) == result.midpoint(v.name)
        assert result.probe_vessel[result.midpoint(v.name)] == v.name
        assert result.probe_index(v.name, v.length_cm) == result.probes_of(v.name)[-1]
    with pytest.raises(KeyError):
        result.probe_index(case.network.vessels[0].name, 0.123456)


def test_summary_vessels_are_the_analysis_metrics(written):
    """summary.json and metrics.csv give a vessel's midpoint numbers from one computation: equal exactly."""
    _, _, out = written
    summary = json.loads((out / "summary.json").read_text())
    rows = scenario_metrics(SimulationResult.read(out))
    assert {r["vessel"] for r in rows} == set(summary["vessels"])
    for row in rows:
        for key, value in summary["vessels"][row["vessel"]].items():
            assert row[key] == value, (row["vessel"], key)


def test_a_result_without_a_scenario_is_named_by_its_folder(tmp_path):
    case = Case.from_dict(tube_case(solver={"dz_cm": 0.5, "max_cycles": 2}))
    assert case.scenario is None
    simulate(case, store_fields=False).write(tmp_path / "my_run")
    back = SimulationResult.read(tmp_path / "my_run")
    assert back.scenario == "my_run" and back.field_A is None
    assert "scenario" not in json.loads((tmp_path / "my_run" / "case.json").read_text())["metadata"]


def test_the_scenario_is_a_field_that_case_files_keep_in_metadata():
    built = build_cases(PATIENT)
    first = built[0]
    assert [c.scenario for c in built[:2]] == ["mca_stenosis_00", "mca_stenosis_25"]  # patient.yaml's names
    assert "scenario" not in first.metadata
    meta = first.to_dict()["metadata"]
    assert list(meta)[:2] == ["patient", "scenario"] and meta["scenario"] == first.scenario
    again = Case.from_dict(first.to_dict())
    assert again.scenario == first.scenario and again.to_dict() == first.to_dict()
    # a case file written by hand, with the scenario anywhere in its metadata, still loads
    d = tube_case(metadata={"note": "hand-written", "scenario": "s1"})
    case = Case.from_dict(d)
    assert case.scenario == "s1" and case.metadata == {"note": "hand-written"}
    assert Case.from_dict(case.to_dict()).scenario == "s1"


def test_a_scenario_that_is_not_a_name_is_bad_input():
    with pytest.raises(InputError) as e:
        Case.from_dict(tube_case(metadata={"scenario": 3}))
    assert e.value.field == "metadata.scenario"
    with pytest.raises(ValueError, match="Case.scenario"):
        Case.from_dict(tube_case()).with_changes(metadata={"scenario": "s"})
