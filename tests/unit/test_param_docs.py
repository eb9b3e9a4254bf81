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
