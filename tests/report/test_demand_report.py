"""The patient report says what the territory demand decided (report/demand.py): the circle's variant at a
glance, the territories outside the image, an outlet held at its lower limit with the vessel that limits it,
and the vessels too narrow for their flow. A synthetic circle (tests/data/networks/circle.csv) without its
left P2 and with the right MCA behind a 0.3 mm segment, Poiseuille friction; simulated and reported through
the command line as a user would."""

from __future__ import annotations

import re
from html import unescape
from pathlib import Path

import pytest

from cow_pipeline.cli import main

CIRCLE = Path(__file__).resolve().parents[1] / "data" / "networks" / "circle.csv"


@pytest.fixture(scope="module")
def report(tmp_path_factory) -> str:
    folder = tmp_path_factory.mktemp("patient")
    rows = [ln for ln in CIRCLE.read_text().splitlines() if ln.split(",")[0] not in ("L-P2", "R-MCA")]
    rows += ["R-MCA,R-MCA,j_r,k,5,0.3,0.3,x", "R-M1,R-MCA,k,o_rmca,10,1.5,1.5,x"]
    (folder / "vessels.csv").write_text("\n".join(rows) + "\n")
    (folder / "patient.yaml").write_text("patient: p\nvessel_table: vessels.csv\nsolver: {dz_cm: 0.1}\n"
                                         "friction: {profile: power_law, gamma: 2}\ndemand: {}\n")
    res = folder / "results"
    assert main(["simulate", str(folder / "patient.yaml"), "--scenario", "baseline", "--out",
                 str(res / "sim" / "baseline"), "--series-every", "0"]) == 0
    assert main(["analyse", str(res / "sim" / "baseline"), "--out", str(res / "analysis")]) == 0
    assert main(["report", str(res), "--out", str(res / "report.html"), "--patient-dir", str(folder)]) == 0
    return (res / "report.html").read_text()


def _glance(html: str) -> str:
    return unescape(re.search(r'<section id="glance">(.*?)</section>', html, re.S).group(1))


def test_the_report_names_the_variant_from_the_networks_labels(report):
    """No geometry stage: the variant comes from the vessel table's labels (both A1s, the AComm, both P1s and
    PComms: a complete circle, TopCoW's Var_Ant_1_1_0_1 Var_Pos_1_1_1_1)."""
    glance = _glance(report)
    assert "Var_Ant_1_1_0_1 Var_Pos_1_1_1_1" in glance and "the network's labels" in glance


def test_at_a_glance_the_missing_territory_and_the_limited_outlet(report):
    """The L-PCA has no outlet (it draws nothing); the R-MCA's outlet is held at its lower limit, with the
    0.3 mm segment named as what limits it."""
    glance = re.sub(r"\s+", " ", _glance(report))
    assert "territories outside the image, drawing nothing: L-PCA" in glance
    line = re.search(r"<li>R-M1 \(R-MCA\) draws ([0-9.]+) of its ([0-9.]+) ml/s: at its demand its pressure would be "
                     r"(-?[0-9]+) mmHg, below the 60 mmHg lower limit; R-MCA \(r 0.30 mm\)", glance)
    assert line, glance
    assert float(line.group(1)) < float(line.group(2)) and float(line.group(3)) < 60
    assert "would need a Poiseuille drop above 10 mmHg" in glance


def test_the_territory_demand_section_lists_every_territory_and_source(report):
    section = re.search(r'<section id="demand">(.*?)</section>', report, re.S).group(1)
    for t, status in (("R-MCA", "limited"), ("L-PCA", "missing"), ("R-ACA", "met")):
        assert re.search(rf">{t}</td>.*?>{status}</td>", section, re.S), t
    for trunk in ("R-ICA", "L-ICA", "BA"):
        assert f">{trunk}</td>" in section
    assert "Outlets at their lower limit" in section and "Vessels too narrow for their flow" in section
