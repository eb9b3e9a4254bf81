"""One YAML loader (io/yamlfile.py): a key written twice in one mapping is bad input wherever the project
reads YAML (patient.yaml for cases, check and the workflow's plan, the geometry stage's --patient, an openBF
input), naming the key and both lines; PyYAML alone would keep the second and say nothing."""

from __future__ import annotations

import shutil
import subprocess
import sys

import pytest

from cow_pipeline import patient_folder
from cow_pipeline.cases import build_cases
from cow_pipeline.errors import InputError
from cow_pipeline.io.yamlfile import parse_yaml, read_yaml
from tests.conftest import PATIENTS

TWO = PATIENTS / "kang2023_two_daughter"


def _patient_with_two_solver_blocks(tmp_path):
    folder = tmp_path / "two"
    shutil.copytree(TWO, folder)
    text = (folder / "patient.yaml").read_text()
    line_first = next(i for i, ln in enumerate(text.splitlines(), 1) if ln.startswith("solver:"))
    text += "solver: {dz_cm: 0.05}\n"
    (folder / "patient.yaml").write_text(text)
    return folder, line_first, len(text.splitlines())


def test_parse_yaml_names_the_key_and_both_lines():
    with pytest.raises(InputError) as e:
        parse_yaml("a: 1\nb:\n  c: 2\n  c: 3\n", source="x.yaml")
    msg = str(e.value)
    assert "x.yaml" in msg and "key 'c' appears twice" in msg and "lines 3 and 4" in msg
    assert parse_yaml("a: 1\nb: {c: 2, d: 3}\n", source="x.yaml") == {"a": 1, "b": {"c": 2, "d": 3}}
    with pytest.raises(InputError, match="expected a mapping"):
        parse_yaml("- 1\n- 2\n", source="x.yaml", mapping=True)
    with pytest.raises(InputError, match="not valid YAML"):
        parse_yaml("a: [1, 2\n", source="x.yaml")


def test_read_yaml_missing_file(tmp_path):
    with pytest.raises(InputError, match="file not found"):
        read_yaml(tmp_path / "nothing.yaml")


def test_every_reader_of_patient_yaml_refuses_a_duplicate_block(tmp_path):
    folder, first, second = _patient_with_two_solver_blocks(tmp_path)
    expected = f"key 'solver' appears twice in one mapping (lines {first} and {second})"
    with pytest.raises(InputError, match=expected.replace("(", r"\(").replace(")", r"\)")):
        build_cases(folder / "patient.yaml")
    with pytest.raises(InputError, match="key 'solver' appears twice"):
        patient_folder.plan_patient(folder)


@pytest.mark.parametrize("stage", ["cases", "geometry"])
def test_the_stages_exit_2_and_write_nothing(tmp_path, stage):
    folder, _, _ = _patient_with_two_solver_blocks(tmp_path)
    out = tmp_path / "out"
    args = ([stage, folder / "patient.yaml", "--out", out] if stage == "cases" else
            [stage, folder / "vessels.csv", "--out", out, "--patient", folder / "patient.yaml"])
    proc = subprocess.run([sys.executable, "-m", "cow_pipeline", *map(str, args)], capture_output=True, text=True)
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr
    assert "patient.yaml" in proc.stderr and "key 'solver' appears twice" in proc.stderr
    assert not out.exists()
