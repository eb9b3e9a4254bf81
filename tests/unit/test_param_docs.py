"""docs/parameters.md is printed from the declarations (tools/param_docs.py), so that the documented units,
defaults and accepted ranges are the ones the code checks: the file must be what the tool prints today."""

from __future__ import annotations

import subprocess
import sys

from tests.conftest import ROOT


def test_parameters_md_is_generated_from_the_declarations():
    printed = subprocess.run([sys.executable, str(ROOT / "tools" / "param_docs.py")], capture_output=True, text=True,
                             check=True).stdout
    assert (ROOT / "docs" / "parameters.md").read_text() == printed, (
        "docs/parameters.md is out of date: run `python tools/param_docs.py > docs/parameters.md`")
    # every declared range is stated with its reason, e.g. the blood density's
    assert "| `density_g_cm3` | g/cm^3 | 1.06 | [0.9, 1.2] g/cm^3 (plasma 1.025" in printed


def test_each_block_takes_its_defaults_from_its_declaration():
    """A block's dataclass and its SPEC give the same default for every key (one declared home: the SPEC;
    the dataclasses read theirs from it), so a changed default cannot reach one and not the other."""
    import dataclasses

    from cow_pipeline import network, settings

    pairs = [(network.BLOOD_SPEC, network.Blood), (network.WALL_SPEC, network.Wall),
             (network.FRICTION_SPEC, network.Friction), (network.STENOSIS_SPEC, network.Stenosis),
             (settings.SOLVER_SPEC, settings.SolverSettings)]
    for spec, cls in pairs:
        fields = {f.name: f.default for f in dataclasses.fields(cls)}
        for p in spec:
            if p.name in fields and fields[p.name] is not dataclasses.MISSING:
                assert fields[p.name] == p.default, (cls.__name__, p.name)
