"""The slow modes of the lumped network (solver/slow_modes.py) against the nonlinear solver.

Left to itself (no correction), a run from the linear periodic start approaches its periodic state with
the per-cycle change shrinking by one constant factor from the third cycle on: the slowest mode's decay
per cycle. The lumped model, built only from the grid's compliances, inertances and resistances at the
mean state and the outlets' elements, must predict that factor; and the correction it makes after the
first cycle must remove that mode: the change between the second and third cycles falls by more than ten
times. On ADAN56 what is left after the second cycle is a ringing of the aorta and legs at 1.8 Hz; the
solver's change between cycles 2 and 3 at the femoral midpoint oscillates at the model's frequency, and
correcting that mode as well takes the legs' mean-flow change below 0.1 %.
"""

from __future__ import annotations

import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from cow_pipeline.io.openbf import load_openbf
from cow_pipeline.network import Network
from cow_pipeline.solver.periodic import Simulation
from cow_pipeline.solver import slow_modes as slow_modes_module
from cow_pipeline.solver.slow_modes import slow_modes
from cow_pipeline.solver.start import mean_state

OPENBF = Path(__file__).resolve().parents[1] / "data" / "openbf"


def openbf_at_1mm(name):
    """An openBF file at the solver's 1 mm spacing and CFL step, probes at the stored times."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        case = load_openbf(OPENBF / name)
    vessels = tuple(replace(v, n_nodes=None) for v in case.network.vessels)
    return case.with_changes(network=Network(vessels=vessels),
                             solver=case.solver.replace(dz_cm=0.1, dt_s=None, probe_sampling="store"))


@pytest.fixture(scope="module")
def circle_of_willis():
    return openbf_at_1mm("circle_of_willis.yaml")


def _changes(case, *, correction, cycles):
    sim = Simulation(case.with_changes(solver=case.solver.replace(
        slow_mode_correction=correction, min_cycles=cycles, max_cycles=cycles)))
    r = sim.run(store_fields=False)
    return sim, np.array([dp for dp, _ in r.history])


def test_slowest_decay_predicted(circle_of_willis):
    sim, dp = _changes(circle_of_willis, correction=False, cycles=6)
    modes = slow_modes(sim.grid, *mean_state(sim.grid, circle_of_willis.solver.start_harmonics))
    observed = dp[2:] / dp[1:-1]  # cycles 3..6 against the one before
    print(f"predicted {modes.lam}, observed {np.round(observed, 4)}")
    assert len(modes.lam) == 1  # one mode slower than 0.05 per cycle
    assert np.ptp(observed) < 0.01  # a single geometric decay
    assert modes.lam[0].imag == 0.0
    assert modes.lam[0].real == pytest.approx(observed.mean(), rel=0.01)


def test_correction_removes_the_slow_mode(circle_of_willis):
    _, without = _changes(circle_of_willis, correction=False, cycles=3)
    _, with_correction = _changes(circle_of_willis, correction=True, cycles=3)
    print(f"change between cycles 2 and 3: {without[1]:.4f} mmHg without, {with_correction[1]:.4f} mmHg with")
    assert with_correction[1] < without[1] / 10


@pytest.fixture(scope="module")
def adan56():
    return openbf_at_1mm("adan56.yaml")


def _femoral(case, cycles):
    sim = Simulation(case.with_changes(solver=case.solver.replace(min_cycles=cycles, max_cycles=cycles)))
    r = sim.run(store_fields=False)
    return sim, r, r.probe_q[r.midpoint("femoral_R_II")]


def test_adan56_ringing_mode(adan56, monkeypatch):
    # without the ringing mode in the correction, what changes between cycles 2 and 3 is that mode
    with monkeypatch.context() as m:
        m.setattr(slow_modes_module, "MAX_TURNS", 0.0)
        _, r2, q2 = _femoral(adan56, 2)
        _, r3_slow_only, q3 = _femoral(adan56, 3)
    sim, r3, _ = _femoral(adan56, 3)
    ringing = [(s, lam) for s, lam in zip(sim.slow_modes.s, sim.slow_modes.lam) if s.imag > 0]
    assert len(ringing) == 1
    s, lam = ringing[0]
    f_model = s.imag / (2 * np.pi)
    # the change less its cycle mean; its frequency: the best least-squares fit of a cosine decaying at the
    # model's rate, over trial frequencies
    d = q3 - q2
    d = d - d.mean()
    t = r3.t_s - r3.t_s[0]
    trial = np.linspace(1.0, 3.0, 201)
    resid = []
    for f in trial:
        basis = np.exp(s.real * t)[:, None] * np.stack([np.cos(2 * np.pi * f * t), np.sin(2 * np.pi * f * t)], 1)
        coef, *_ = np.linalg.lstsq(basis, d, rcond=None)
        resid.append(np.sum((d - basis @ coef) ** 2))
    f_observed = trial[int(np.argmin(resid))]
    print(f"ringing mode: model {f_model:.3f} Hz, |lambda| {abs(lam):.3f}; observed {f_observed:.3f} Hz; "
          f"the fit leaves {min(resid) / np.sum(d**2):.2f} of the variance")
    assert f_observed == pytest.approx(f_model, rel=0.05)
    assert min(resid) < 0.5 * np.sum(d**2)
    print(f"cycle 2 -> 3 mean-flow change: {r3.history[-1][1]:.2e} with the ringing mode corrected, "
          f"{r3_slow_only.history[-1][1]:.2e} without")
    assert r3_slow_only.history[-1][1] > 1e-3  # 0.1 %: a fourth cycle
    assert r3.history[-1][1] < r3_slow_only.history[-1][1] / 3


def test_sparse_and_dense_modes_agree(adan56, monkeypatch):
    """ADAN56's 706 states take the shift-invert path; it must find the same kept modes, and project a
    state change onto them the same way, as the dense decomposition."""
    sim = Simulation(adan56)
    args = mean_state(sim.grid, adan56.solver.start_harmonics)
    sparse = slow_modes(sim.grid, *args)
    monkeypatch.setattr(slow_modes_module, "DENSE_STATES", 10**6)
    dense = slow_modes(sim.grid, *args)
    assert sparse.vectors.shape[0] > 400
    np.testing.assert_allclose(np.sort_complex(sparse.s), np.sort_complex(dense.s), rtol=1e-9)
    dz = np.random.default_rng(1).normal(size=sparse.vectors.shape[0])
    np.testing.assert_allclose(np.real(sparse.vectors @ (sparse.left @ dz)), np.real(dense.vectors @ (dense.left @ dz)),
                               rtol=1e-6, atol=1e-9)
