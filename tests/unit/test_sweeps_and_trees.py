"""Sweeps expand into exactly the expected scenarios, and bad sweep or tree input is refused at the CLI
with the key named, exit status 2 and nothing written (issue 7)."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml

from cow_pipeline.analysis.tables import scenario_order
from cow_pipeline.boundaries.outlets import auto_outlets
from cow_pipeline.cases import build_cases
from cow_pipeline.settings import SolverSettings
from cow_pipeline.cli import main
from cow_pipeline.io.vessel_table import NetworkSpec, VesselSpec
from cow_pipeline.network import Blood, Friction, Wall
from cow_pipeline.physics.boundary import BoundaryContext, FlowInlet
from cow_pipeline.physics.inflow import PeriodicWaveform

ROOT = Path(__file__).resolve().parents[2]
THREE = ROOT / "data" / "patients" / "kang2023_three_daughter"
TAPERED = ROOT / "data" / "patients" / "kang2023_tapered_vessel"


def patient_copy(tmp_path, src=THREE, edit=None) -> Path:
    dst = tmp_path / src.name
    shutil.copytree(src, dst)
    if edit is not None:
        y = dst / "patient.yaml"
        d = yaml.safe_load(y.read_text())
        edit(d)
        y.write_text(yaml.safe_dump(d, sort_keys=False))
    return dst / "patient.yaml"


def test_thesis_compliance_sweep_expands_to_the_product():
    cases = build_cases(THREE / "patient.yaml")
    names = [c.scenario for c in cases]
    sweep = [n for n in names if n.startswith("csens_")]
    expected = [f"csens_MCA-ar{a}_Cx{f}" for a in ("0", "0.25", "0.5", "0.75", "0.9") for f in ("0.8", "1.2")]
    assert sweep == expected
    by = {c.scenario: c for c in cases}
    base = by["mca_stenosis_00"]
    c = by["csens_MCA-ar0.75_Cx1.2"]
    # every outlet compliance x 1.2, resistances untouched; the MCA lesion as the hand-written 75 % one
    for b0, b1 in zip(base.boundaries, c.boundaries):
        if b0.kind == "windkessel3":
            assert b1.C_cm5_dyn == pytest.approx(1.2 * b0.C_cm5_dyn, rel=1e-15)
            assert (b1.R1_dyn_s_cm5, b1.R2_dyn_s_cm5) == (b0.R1_dyn_s_cm5, b0.R2_dyn_s_cm5)
    assert c.network.vessel("MCA").stenoses == by["mca_stenosis_75"].network.vessel("MCA").stenoses
    assert by["csens_MCA-ar0_Cx0.8"].network.vessel("MCA").stenoses == ()


def test_scenario_order_puts_the_control_first():
    """The control of a report and of sweep.csv: the least stenosed hand-written scenario, the first of
    equals in patient.yaml (not by name: the tapered vessel's trees sort before its Windkessel), sweeps
    after the hand-written scenarios."""
    tapered = sorted(build_cases(TAPERED / "patient.yaml"), key=scenario_order)
    written = [c.scenario for c in build_cases(TAPERED / "patient.yaml")]
    assert [c.scenario for c in tapered] == written
    assert written[0] == "windkessel" and sorted(written)[0] != "windkessel"
    three = [c.scenario for c in sorted(reversed(build_cases(THREE / "patient.yaml")), key=scenario_order)]
    assert three[0] == "mca_stenosis_00"
    first_sweep = min(i for i, n in enumerate(three) if n.startswith("csens_"))
    assert all(not n.startswith("csens_") for n in three[:first_sweep])
    assert all(n.startswith("csens_") for n in three[first_sweep:])


def test_lists_and_products_of_several_sweeps(tmp_path):
    def edit(d):
        d["sweeps"] = [
            {"name": "stiff", "axes": [{"wall": "all", "parameter": "stiffness", "factors": [0.5, 2]}]},
            {"name": "tree", "axes": [{"outlet": "MCA", "parameter": "R2_dyn_s_cm5", "factors": [0.9, 1.1]},
                                      {"stenosis": {"vessel": "MCA", "area_reduction": 0.5}, "parameter": "length_fraction",
                                       "values": [0.1, 0.2, 0.3], "label": "Ls"}]}]
    cases = build_cases(patient_copy(tmp_path, edit=edit))
    names = [c.scenario for c in cases if "sweep" in c.metadata]
    assert names == ["stiff_stiffnessx0.5", "stiff_stiffnessx2"] + [
        f"tree_R2_dyn_s_cm5x{f}_Ls{ls}" for f in ("0.9", "1.1") for ls in ("0.1", "0.2", "0.3")]
    by = {c.scenario: c for c in cases}
    v0, v1 = by["mca_stenosis_00"].network.vessel("ICA"), by["stiff_stiffnessx2"].network.vessel("ICA")
    r = v0.r_proximal_cm
    assert v1.wall.f_dyn_cm2(r) == pytest.approx(2 * v0.wall.f_dyn_cm2(r), rel=1e-12)
    s = by["tree_R2_dyn_s_cm5x1.1_Ls0.3"].network.vessel("MCA").stenoses[0]
    assert (s.area_reduction, s.length_fraction) == (0.5, 0.3)


def run_cases(capsys, patient_yaml, out):
    code = main(["cases", str(patient_yaml), "--out", str(out)])
    return code, capsys.readouterr().err


@pytest.mark.parametrize("edit,words", [
    (lambda d: d.update(sweeps=[{"name": "s", "axes": [{"outlet": "all", "parameter": "C_cm5", "factors": [2]}]}]),
     ["sweeps[0].axes[0].parameter", "C_cm5"]),
    (lambda d: d.update(sweeps=[{"name": "s", "axes": [{"stenosis": {"vessel": "MCA", "area_reduction": 0.5},
                                                         "parameter": "severity", "values": [1]}]}]),
     ["severity", "area_reduction"]),
    (lambda d: d.update(sweeps=[{"name": "s", "axes": [{"wall": "BA", "parameter": "stiffness", "factors": [2]}]}]),
     ["sweeps[0].axes[0].wall", "BA"]),
    (lambda d: d.update(sweeps=[{"name": "s", "axis": []}]), ["axis"]),
    (lambda d: d.update(sweeps=[{"name": "big", "axes": [
        {"outlet": "all", "parameter": "C_cm5_dyn", "factors": [1 + i / 100 for i in range(40)]},
        {"outlet": "all", "parameter": "R1_dyn_s_cm5", "factors": [1 + i / 100 for i in range(30)]}]}]),
     ["max_scenarios", "1200"]),
])
def test_bad_sweeps_are_refused(tmp_path, capsys, edit, words):
    y = patient_copy(tmp_path, edit=edit)
    code, err = run_cases(capsys, y, tmp_path / "out")
    assert code == 2, err
    for w in words:
        assert w in err, err
    assert "Traceback" not in err and not (tmp_path / "out").exists()


def test_a_large_sweep_runs_when_max_scenarios_is_raised(tmp_path):
    def edit(d):
        d["max_scenarios"] = 1200
        d["sweeps"] = [{"name": "big", "axes": [
            {"outlet": "all", "parameter": "C_cm5_dyn", "factors": [1 + i / 100 for i in range(40)]},
            {"outlet": "all", "parameter": "R1_dyn_s_cm5", "factors": [1 + i / 100 for i in range(30)]}]}]
    cases = build_cases(patient_copy(tmp_path, edit=edit))
    assert sum("sweep" in c.metadata for c in cases) == 1200
    assert len(cases) == 1200 + len(yaml.safe_load((THREE / "patient.yaml").read_text())["scenarios"])


@pytest.mark.parametrize("tree,words", [
    ({"alpha": 1.2}, ["alpha", "0 < alpha < 1"]),
    ({"beta": 0.0}, ["beta", "0 < beta < 1"]),
    ({"r_min_cm": 0.3}, ["r_min_cm", "root radius"]),
    ({"lrr": -5.0}, ["lrr", "positive"]),
    ({"lrr": 50.0, "gamma": 2}, ["gamma"]),
])
def test_bad_trees_are_refused(tmp_path, capsys, tree, words):
    def edit(d):
        d["scenarios"][1]["outlets"][0]["tree"] = tree
    y = patient_copy(tmp_path, src=TAPERED, edit=edit)
    code, err = run_cases(capsys, y, tmp_path / "out")
    assert code == 2, err
    for w in words:
        assert w in err, err
    assert "scenarios[1].outlets[0].tree" in err
    assert "Traceback" not in err and not (tmp_path / "out").exists()


def test_outlets_auto_splits_a_total_resistance_and_compliance(tmp_path):
    """Trees or Windkessels from a total peripheral R and C: in parallel they give back R_total and C_total."""
    spec = NetworkSpec.from_vessels(
        VesselSpec(name=f"v{i}", from_node="in" if i == 0 else "j", to_node="j" if i == 0 else f"out{i}",
                   length_mm=20.0, r_proximal_mm=r, r_distal_mm=r) for i, r in enumerate((3.0, 2.0, 1.5, 1.0)))
    net = spec.to_network(wall=Wall(), friction=Friction(), source="test")
    inlet = FlowInlet(node="in", waveform=PeriodicWaveform.fourier(1.0, [5.0], []))
    ctx = BoundaryContext(rho_g_cm3=1.06, mu_g_cm_s=0.0488, period_s=1.0)
    R_total, C_total = 2.0e4, 1.0e-4
    for kind, extra in (("windkessel3", {"total_compliance_cm5_dyn": C_total}), ("structured_tree", {})):
        out = auto_outlets(net, [inlet], {"kind": kind, "total_resistance_dyn_s_cm5": R_total, **extra},
                           blood=Blood(), settings=SolverSettings(), src="test")
        R = [b.mean_relation(ctx)[0] for b in out]
        assert 1.0 / sum(1.0 / x for x in R) == pytest.approx(R_total, rel=1e-9)
        # shares r^3: R_k r_k^3 is the same for every outlet
        r3 = [0.2**3, 0.15**3, 0.1**3]
        assert np.allclose(np.array(R) * np.array(r3), R[0] * r3[0], rtol=1e-9)
        if kind == "windkessel3":
            assert sum(b.C_cm5_dyn for b in out) == pytest.approx(C_total, rel=1e-12)


def test_outlets_auto_splits_each_separate_system_by_its_own_inflow():
    """Two separate systems (a segmentation in pieces): each system's outlets carry its own inflow, so every
    outlet sits at the target mean pressure."""
    spec = NetworkSpec.from_vessels([VesselSpec("a", "in1", "j1", 20.0, 2.0, 2.0),
                                     VesselSpec("a1", "j1", "o1", 20.0, 1.5, 1.5),
                                     VesselSpec("a2", "j1", "o2", 20.0, 1.0, 1.0),
                                     VesselSpec("b", "in2", "o3", 20.0, 2.0, 2.0)])
    net = spec.to_network(wall=Wall(), friction=Friction(), source="test")
    inlets = [FlowInlet(node="in1", waveform=PeriodicWaveform.fourier(1.0, [4.0], [])),
              FlowInlet(node="in2", waveform=PeriodicWaveform.fourier(1.0, [1.0], []))]
    ctx = BoundaryContext(rho_g_cm3=1.06, mu_g_cm_s=0.0488, period_s=1.0)
    out = {b.node: b for b in auto_outlets(net, inlets, {"mean_pressure_mmHg": 80.0}, blood=Blood(),
                                           settings=SolverSettings(), src="test")}
    dp = 80.0 * 1333.22
    q = {n: dp / b.mean_relation(ctx)[0] for n, b in out.items()}
    assert q["o1"] + q["o2"] == pytest.approx(4.0, rel=1e-12) and q["o3"] == pytest.approx(1.0, rel=1e-12)
    assert q["o1"] / q["o2"] == pytest.approx((0.15 / 0.1) ** 3, rel=1e-12)
