"""Short vessels given fewer cells or merged into their junctions (issue 13, short_vessels.py): the
network's step is no longer set by a vessel a few cells long, and the mean pressures and flows stay within
0.5 % of a fine grid that keeps every vessel whole (the issue's bound)."""

from __future__ import annotations

import numpy as np
import pytest

from cow_pipeline.cases import build_cases
from cow_pipeline.solver import simulate

# branch points 0.8 mm and 2.2 mm apart, as BraVa BG0003 has them (vessels of 0.92 mm, r 1.1 mm, and 1.8 mm,
# r 0.6 mm, between two branch points): at dz 1 mm the short vessels' four cells are 0.2 and 0.55 mm long.
# T gets three cells (0.73 mm, enough); S, too short even so, is merged
TABLE = """name,label,from,to,length_mm,r_proximal_mm,r_distal_mm
ICA,,in,j1,60,2.0,1.9
A,,j1,o1,50,1.2,1.1
S,,j1,j2,0.8,1.5,1.5
B,,j2,o2,50,1.1,1.0
T,,j2,j3,2.2,1.0,1.0
C,,j3,o3,40,0.9,0.8
D,,j3,o4,30,0.8,0.8
"""


def _case(tmp_path, *, dz, merge):
    (tmp_path / "vessels.csv").write_text(TABLE)
    (tmp_path / "patient.yaml").write_text(
        "patient: short\nvessel_table: vessels.csv\n"
        "inlets: [{node: in, fourier: {period_s: 1.0, a: [4.0, 1.5, 0.6], b: [1.2, 0.3]}}]\n"
        "outlets_auto: {kind: windkessel3, mean_pressure_mmHg: 85, p_out_mmHg: 10}\n"
        # one step everywhere: the grid fit alone (substeps are tests/accuracy/test_substeps.py)
        f"solver: {{dz_cm: {dz}, fit_short_vessels: {str(merge).lower()}, subcycle: false}}\n")
    return build_cases(tmp_path / "patient.yaml")[0]


def _means(case, result):
    out = {}
    for v in case.network.vessels:
        k = result.midpoint(v.name)
        out[v.name] = (float(result.probe_p[k].mean()), float(result.probe_q[k].mean()))
    return out


def test_merged_grid_keeps_means_within_half_a_percent_of_a_fine_grid(tmp_path):
    with pytest.warns(UserWarning, match="merged into their junctions.*S .*merged"):
        merged_case = _case(tmp_path, dz=0.1, merge=True)
    assert [v.name for v in merged_case.network.vessels] == ["ICA", "A", "B", "T", "C", "D"]
    assert {m["name"]: (m["action"], m["cells"]) for m in merged_case.metadata["short_vessels"]} == {
        "S": ("merged", 0), "T": ("cells", 3)}
    assert next(v for v in merged_case.network.vessels if v.name == "T").n_nodes == 4
    fine_case = _case(tmp_path, dz=0.025, merge=False)
    kept_case = _case(tmp_path, dz=0.1, merge=False)
    merged = simulate(merged_case, store_fields=False)
    fine = simulate(fine_case, store_fields=False)
    kept = simulate(kept_case, store_fields=False)
    assert merged.converged and fine.converged and kept.converged
    # the short vessels set the step of the whole network; fitted, the step is the rest's (more than twice)
    assert merged.dt_s > 2.0 * kept.dt_s
    assert merged.cell_updates < 0.5 * kept.cell_updates
    m, f = _means(merged_case, merged), _means(fine_case, fine)
    q_in = 4.0
    for name in m:
        p_m, q_m = m[name]
        p_f, q_f = f[name]
        assert p_m == pytest.approx(p_f, rel=5e-3), name
        # flows relative to the vessel's own flow (each is at least 10 % of the inflow here)
        assert abs(q_m - q_f) <= 5e-3 * max(abs(q_f), 0.1 * q_in), name
    # and the merged run's error is of the order of the kept run's: merging costs no accuracy that matters
    k = _means(kept_case, kept)
    err_m = max(abs(m[n][0] - f[n][0]) / f[n][0] for n in m)
    err_k = max(abs(k[n][0] - f[n][0]) / f[n][0] for n in m)
    assert err_m < max(3 * err_k, 1e-3)
    assert np.isfinite(err_m)


def test_a_stenosed_short_vessel_is_kept(tmp_path):
    (tmp_path / "vessels.csv").write_text(TABLE)
    (tmp_path / "patient.yaml").write_text(
        "patient: short\nvessel_table: vessels.csv\n"
        "inlets: [{node: in, fourier: {period_s: 1.0, a: [4.0]}}]\n"
        "outlets_auto: {kind: windkessel3, mean_pressure_mmHg: 85, p_out_mmHg: 10}\n"
        "scenarios: [{name: s50, stenoses: [{vessel: S, at: inlet, area_reduction: 0.5, length_fraction: 0.5}]}]\n")
    with pytest.warns(UserWarning, match="T .*3 cells"):
        case = build_cases(tmp_path / "patient.yaml")[0]
    s = next(v for v in case.network.vessels if v.name == "S")
    assert s.n_nodes is None  # neither merged nor given fewer cells: the stenosis sits on it as written
    assert [m["name"] for m in case.metadata["short_vessels"]] == ["T"]
