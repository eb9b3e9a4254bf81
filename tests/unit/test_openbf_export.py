"""openBF YAML out (openbf_export.py, `cow-pipeline export-openbf`): every bundled openBF model exported
and imported again is the same case; each thesis patient's cases, exported with --approximate, read back
into cases that openBF expresses exactly (exporting them again needs no approximation and writes the same
model); without --approximate a thesis case stops with a message naming what openBF cannot express; and
(slow) an approximated case simulates within the tolerances docs/openbf.md explains."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from cow_pipeline.case import Case
from cow_pipeline.cases import build_cases
from cow_pipeline.cli import main
from cow_pipeline.errors import InputError
from cow_pipeline.io.openbf import OpenBFWarning, load_openbf
from cow_pipeline.openbf_export import export_openbf
from cow_pipeline.solver import simulate
from cow_pipeline.units import MMHG_DYN_CM2
from tests.conftest import PATIENTS, ROOT, tube_case

OPENBF_MODELS = sorted((ROOT / "tests" / "data" / "openbf").glob("*.yaml"))
THESIS = ("kang2023_two_daughter", "kang2023_three_daughter", "kang2023_tapered_vessel")


def load(path):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", OpenBFWarning)  # the Alastruey file's 'gamma profile'
        return load_openbf(path)


def physics(case, node_ids=None) -> dict:
    """case.to_dict() without what openBF has no place for: the metadata (provenance) and the anatomical
    labels; node ids renamed as the export numbers them."""
    rename = {k: str(v) for k, v in (node_ids or {}).items()}
    d = case.to_dict()
    d.pop("metadata")
    for v in d["vessels"]:
        v.pop("label")
        v["from"], v["to"] = rename.get(v["from"], v["from"]), rename.get(v["to"], v["to"])
    for b in d["boundaries"]:
        b["node"] = rename.get(b["node"], b["node"])
    return d


def max_relative_difference(a, b, where="") -> float:
    """The largest |x - y| / max(|x|, |y|) over the numbers of two equal-shaped structures; anything
    else (keys, strings, lengths) must be equal."""
    if isinstance(a, dict):
        assert isinstance(b, dict) and a.keys() == b.keys(), (where, sorted(set(a) ^ set(b)))
        return max((max_relative_difference(a[k], b[k], f"{where}.{k}") for k in a), default=0.0)
    if isinstance(a, (list, tuple)):
        assert isinstance(b, (list, tuple)) and len(a) == len(b), where
        return max((max_relative_difference(x, y, f"{where}[{i}]") for i, (x, y) in enumerate(zip(a, b))),
                   default=0.0)
    if isinstance(a, float) or isinstance(b, float):
        if a == b:
            return 0.0
        return abs(a - b) / max(abs(a), abs(b))
    assert a == b, (where, a, b)
    return 0.0


@pytest.mark.parametrize("path", OPENBF_MODELS, ids=lambda p: p.stem)
def test_every_bundled_openbf_model_exports_and_imports_to_the_same_case(path, tmp_path):
    case = load(path)
    model = export_openbf(case, tmp_path / "model.yaml")
    assert model.approximations == [] and model.impossible == []
    back = load(tmp_path / "model.yaml")
    # the numbers go through SI and back (x 1e-2, 1e-1, 1e-5, ...): the last bit may move
    assert max_relative_difference(physics(case), physics(back)) < 1e-14


@pytest.mark.parametrize("patient", THESIS)
def test_thesis_cases_round_trip_with_approximate(patient, tmp_path):
    for case in build_cases(PATIENTS / patient / "patient.yaml"):
        out = tmp_path / f"{case.scenario}.yaml"
        model = export_openbf(case, out, approximate=True)
        assert model.approximations, case.scenario  # Olufsen walls at least
        text = out.read_text()
        assert "# APPROXIMATIONS" in text and "Olufsen's tube law" in text
        back = load(out)
        again = export_openbf(back, tmp_path / "again.yaml")  # exact now: nothing left to approximate
        assert again.approximations == [], (case.scenario, again.approximations)
        assert max_relative_difference(physics(back), physics(load(tmp_path / "again.yaml"))) < 1e-14
        # the network openBF was given: the case's vessels (a stenosed one in pieces) and boundaries
        assert len(back.boundaries) == len(case.boundaries)
        assert len(back.network.vessels) == len(case.network.vessels) + sum(
            2 if s.at == "interior" else 1 for v in case.network.vessels for s in v.stenoses if s.area_reduction > 0)


def test_exact_parts_of_an_approximated_case_are_written_exactly(tmp_path):
    """The three-daughter patient's control case: the inflow, the blood, the Windkessels and the vessel
    lengths and radii read back unchanged (node ids renamed). The inflow table gains the row t = T with
    q(0), which the case's periodic interpolation already had (physics/inflow.py)."""
    case = build_cases(PATIENTS / "kang2023_three_daughter" / "patient.yaml")[0]
    model = export_openbf(case, tmp_path / "m.yaml", approximate=True)
    back = load(tmp_path / "m.yaml")
    a, b = physics(case, model.node_ids), physics(back)
    t = np.linspace(0.0, 2.0 * case.period_s, 4001)
    np.testing.assert_allclose(back.inlets[0].waveform(t), case.inlets[0].waveform(t), rtol=1e-14, atol=1e-14)
    assert len(back.inlets[0].waveform.t_s) == len(case.inlets[0].waveform.t_s) + 1
    assert max_relative_difference(a["boundaries"][1:], b["boundaries"][1:]) < 1e-14
    assert max_relative_difference(a["blood"], b["blood"]) < 1e-14
    for va, vb in zip(a["vessels"], b["vessels"]):
        for key in ("name", "from", "to", "length_cm", "r_proximal_cm", "r_distal_cm", "p0_dyn_cm2"):
            assert max_relative_difference(va[key], vb[key]) < 1e-14, key


def test_a_thesis_case_without_approximate_stops_naming_what_openbf_cannot_express(tmp_path, capsys):
    case = next(c for c in build_cases(PATIENTS / "kang2023_three_daughter" / "patient.yaml")
                if c.scenario == "trees_mca_stenosis_90")
    with pytest.raises(InputError) as e:
        export_openbf(case, tmp_path / "m.yaml")
    msg = str(e.value)
    for what in ("olufsen law", "olufsen fit", "boundary layer", "stenosis (vessel 'MCA'", "structured tree",
                 "static junctions", "--approximate"):
        assert what in msg, what
    assert list(tmp_path.iterdir()) == []  # nothing written
    patient = PATIENTS / "kang2023_two_daughter" / "patient.yaml"
    out = tmp_path / "cli.yaml"
    assert main(["export-openbf", str(patient), "--scenario", "mca_stenosis_50", "--out", str(out)]) == 2
    assert "openBF cannot express exactly" in capsys.readouterr().err and not out.exists()
    assert main(["export-openbf", str(patient), "--scenario", "mca_stenosis_50", "--out", str(out),
                 "--approximate"]) == 0
    assert out.is_file() and (tmp_path / "cli_inlet.dat").is_file()


def test_what_openbf_cannot_express_at_all_stops_even_with_approximate(tmp_path):
    """Two inlets: openBF has one, node 1."""
    d = tube_case()
    d["boundaries"][1] = dict(d["boundaries"][0], node="b")
    with pytest.raises(InputError, match="2 flow inlets"):
        export_openbf(Case.from_dict(d), tmp_path / "m.yaml", approximate=True)
    assert list(tmp_path.iterdir()) == []


# ---- the approximations' effect ------------------------------------------------------------------
#: (patient, scenario): each approximation at least once (Olufsen walls, boundary-layer friction, static
#: junctions, a stenosis, structured trees, an exponential taper)
APPROXIMATED = (
    ("kang2023_two_daughter", "mca_stenosis_00"),
    ("kang2023_two_daughter", "mca_stenosis_50"),
    ("kang2023_three_daughter", "trees_mca_stenosis_00"),
    ("kang2023_tapered_vessel", "windkessel"),
    ("kang2023_tapered_vessel", "structured_tree"),
)
#: the boundaries' mean pressures within 3 % and their mean flows within 1.5 % of the inflow: measured up to
#: 2.2 % and 0.8 %, the sum of the approximations measured one at a time in the project's own solver
#: (docs/openbf.md, "Export": the friction's gamma held at 1 in the cerebral vessels up to 1.5 %, static
#: against total junction pressure up to 0.9 %, the tapered aorta's tube law and stiffness fit 2.6 % and
#: 1.5 % at its inlet)
TOL_P_REL, TOL_Q_OF_INFLOW = 0.03, 0.015


def short(case, cycles=2):
    return case.with_changes(solver=case.solver.replace(min_cycles=cycles, max_cycles=cycles))


@pytest.mark.slow  # ten two-cycle simulations of one- to five-vessel networks (about 30 s)
@pytest.mark.parametrize("patient,scenario", APPROXIMATED)
def test_an_approximated_case_simulates_close_to_the_original(patient, scenario, tmp_path):
    case = next(c for c in build_cases(PATIENTS / patient / "patient.yaml") if c.scenario == scenario)
    model = export_openbf(case, tmp_path / "m.yaml", approximate=True)
    original, approx = simulate(short(case)), simulate(short(load(tmp_path / "m.yaml")))
    rename = {k: str(v) for k, v in model.node_ids.items()}
    inflow = sum(-q for q in original.boundary_mean_flow.values() if q < 0)
    worst_p = worst_q = 0.0
    for node, p in original.boundary_mean_pressure.items():
        p2, q, q2 = (approx.boundary_mean_pressure[rename[node]], original.boundary_mean_flow[node],
                     approx.boundary_mean_flow[rename[node]])
        worst_p = max(worst_p, abs(p2 - p) / p)
        worst_q = max(worst_q, abs(q2 - q) / inflow)  # outlet flows relative to the inflow
    print(f"{patient}/{scenario}: mean pressures within {100 * worst_p:.3g} %, mean flows within "
          f"{100 * worst_q:.3g} % of the inflow (boundaries); inlet pressure "
          f"{original.boundary_mean_pressure[case.inlets[0].node] / MMHG_DYN_CM2:.4g} -> "
          f"{approx.boundary_mean_pressure['1'] / MMHG_DYN_CM2:.4g} mmHg")
    assert math.isfinite(worst_p) and worst_p < TOL_P_REL
    assert worst_q < TOL_Q_OF_INFLOW


def openbf_tube(**solver):
    """The tube of tests/conftest.py in openBF's terms: sqrt law with constant E h, power-law friction, linear
    taper, a resistance outlet to the vessel's reference pressure, its inlet at node 1."""
    d = tube_case(solver=solver)
    d["vessels"][0].update({"from": "1", "to": "2", "taper": "linear", "n_nodes": 101, "p0_dyn_cm2": 5000.0,
                            "wall": {"law": "sqrt", "stiffness": "constant_Eh", "E_dyn_cm2": 4.0e6, "h_cm": 0.03},
                            "friction": {"profile": "power_law", "gamma": 9.0}})
    d["boundaries"][0]["node"] = "1"
    d["boundaries"][1] = {"kind": "resistance", "node": "2", "R_dyn_s_cm5": 3.0e4, "p_out_dyn_cm2": 5000.0}
    return Case.from_dict(d)


def test_a_case_openbf_expresses_round_trips_exactly(tmp_path):
    """Resistance outlet (as openBF's Rt), every cycle run (convergence_tolerance -1), a Fourier inflow with
    its constant only (a two-row table), cfl and the storage interval."""
    case = openbf_tube(cfl=0.5, min_cycles=7, max_cycles=7, store_dt_s=1.0 / 250)
    case = case.with_changes(boundaries=(case.boundaries[0].__class__(
        node="1", waveform=case.boundaries[0].waveform.constant(5.0, 1.0)), case.boundaries[1]))
    model = export_openbf(case, tmp_path / "m.yaml")
    assert model.approximations == []
    text = (tmp_path / "m.yaml").read_text()
    assert "Rt: " in text and "convergence_tolerance: -1.0" in text and "jump: 250" in text
    back = load(tmp_path / "m.yaml")
    a, b = physics(case), physics(back)
    assert a["boundaries"][0]["waveform"]["kind"] == "fourier" and b["boundaries"][0]["waveform"]["kind"] == "table"
    assert back.inlets[0].waveform(np.linspace(0, 1, 11)).tolist() == [5.0] * 11
    a["boundaries"][0] = b["boundaries"][0]
    assert max_relative_difference(a, b) < 1e-14


def test_solver_settings_openbf_has_no_key_for_are_approximations(tmp_path):
    """Besides the tube's Fourier inflow (harmonics: sampled), a storage interval that does not divide the
    period, a fixed time step and static-pressure junctions."""
    case = openbf_tube(store_dt_s=0.003, dt_s=1e-5, junction_pressure="static")
    with pytest.raises(InputError) as e:
        export_openbf(case, tmp_path / "m.yaml")
    msg = str(e.value)
    for what in ("fourier inflow", "store dt (store_dt_s = 0.003", "dt_s = 1e-05", "static junctions"):
        assert what in msg, what
    model = export_openbf(case, tmp_path / "m.yaml", approximate=True)
    assert "jump: 333" in (tmp_path / "m.yaml").read_text() and len(model.messages()) == 4
