"""geometry/variant.json (io/variant.py): a missing file is None, a good one is read, a malformed one is refused
with the file and the field named."""

from __future__ import annotations

import json

import pytest

from cow_pipeline.errors import InputError
from cow_pipeline.io.variant import read_variant

GOOD = {"format": "cow_pipeline.variant/1", "source": "labelmap",
        "anterior": {"L-A1": 0, "Acom": 1, "3rd-A2": 0, "R-A1": 1},
        "posterior": {"L-Pcom": 1, "L-P1": 1, "R-P1": 1, "R-Pcom": None},
        "anterior_variant": "Var_Ant_0_1_0_1", "posterior_variant": None, "description": "no left A1"}


def write(tmp_path, d) -> str:
    path = tmp_path / "variant.json"
    path.write_text(json.dumps(d))
    return path


def test_missing_file_is_none(tmp_path):
    assert read_variant(tmp_path / "variant.json") is None


def test_a_good_file(tmp_path):
    v = read_variant(write(tmp_path, GOOD))
    assert (v.anterior_variant, v.posterior_variant, v.description) == ("Var_Ant_0_1_0_1", None, "no left A1")
    assert v.anterior == {"L-A1": 0, "Acom": 1, "3rd-A2": 0, "R-A1": 1} and v.posterior["R-Pcom"] is None
    assert read_variant(write(tmp_path, {**GOOD, "added_later": 3})).source == "labelmap"  # fields may be added


@pytest.mark.parametrize("change, field", [
    ({"format": "cow_pipeline.variant/2"}, "format"), ({"source": "guess"}, "source"),
    ({"anterior": [0, 1, 0, 1]}, "anterior"), ({"anterior": {**GOOD["anterior"], "L-A1": 2}}, "anterior.L-A1"),
    ({"posterior": {k: v for k, v in GOOD["posterior"].items() if k != "L-P1"}}, "posterior.L-P1"),
    ({"posterior": {**GOOD["posterior"], "R-P1": True}}, "posterior.R-P1"),
    ({"anterior_variant": "Var_Ant_0_1_0"}, "anterior_variant"), ({"posterior_variant": 1111}, "posterior_variant"),
    ({"description": ["no left A1"]}, "description"),
])
def test_a_malformed_file_names_the_field(tmp_path, change, field):
    path = write(tmp_path, {**GOOD, **change})
    with pytest.raises(InputError) as e:
        read_variant(path)
    assert str(path) in str(e.value) and f"field '{field}'" in str(e.value)


def test_not_json(tmp_path):
    path = tmp_path / "variant.json"
    path.write_text("{")
    with pytest.raises(InputError, match="not valid JSON"):
        read_variant(path)
