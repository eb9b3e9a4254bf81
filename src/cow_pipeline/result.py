"""One simulation's result: what the solver returns (`Simulation.run`) and what a result folder holds.

`SimulationResult` is the one class for both. The solver builds it in memory (it never writes files);
`write(out_dir)` writes the folder `sim/<scenario>/` (docs/formats.md, "Results"), and
`SimulationResult.read(sim_dir)` reads a folder back with its checks, so that analysis and reports work
from files only and never rerun the solver. The file formats are io/results.py's; the midpoint statistics
of summary.json are analysis/metrics.py's.

Probes: probe k is at `probe_x_cm[k]` cm from the from-node of vessel `probe_vessel[k]`; its series
`probe_p[k]` [dyn/cm^2], `probe_q[k]` [ml/s], `probe_a[k]` [cm^2] are sampled at `t_s` within the last
cycle (every solver step with `solver.probe_sampling: step`, else every `store_dt_s`). A vessel's
midpoint is the probe nearest L/2 (`midpoint`; the grid puts one at L/2 exactly).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .analysis.metrics import midpoint_statistics
from .case import Case
from .io.results import read_result_folder, summary_dict, write_results
from .io.vtk_network import SERIES_EVERY, VTP_NAME, result_network, write_network_vtp, write_series


def nearest_probe(probe_vessel, probe_x_cm, vessel: str, x_cm: float) -> int:
    """The index of the probe on `vessel` nearest `x_cm` (the first of equals from the from-node);
    KeyError if the vessel has no probe. The one rule for "the probe at x", the midpoint included."""
    ks = [k for k, v in enumerate(probe_vessel) if v == vessel]
    if not ks:
        raise KeyError(vessel)
    ks.sort(key=lambda k: probe_x_cm[k])
    return min(ks, key=lambda k: abs(probe_x_cm[k] - x_cm))


@dataclass
class SimulationResult:
    """The last cycle at the stored resolution, plus the run's figures (CGS unless named otherwise)."""

    case: Case  # the case that ran (read back: case.json)
    t_s: np.ndarray  # (n_probe_samples,) times of the probe samples within the last cycle, from 0 [s]
    probe_vessel: tuple  # (n_probes,) vessel names
    probe_x_cm: np.ndarray  # (n_probes,) cm from the vessel's from-node
    probe_p: np.ndarray  # (n_probes, n_probe_samples) dyn/cm^2
    probe_q: np.ndarray  # ml/s
    probe_a: np.ndarray  # cm^2
    field_t_s: np.ndarray  # (n_store,) times of the stored samples (every store_dt_s, interpolated in time)
    node_vessel: np.ndarray  # vessel index of every grid node
    node_x_cm: np.ndarray  # position of every grid node along its vessel
    converged: bool
    cycles: int
    dt_s: float  # the solver's time step
    dx_cm: dict  # vessel -> cell length
    n_cells: int
    wall_time_s: float
    mass_balance_error: float  # |inflow - outflow| / inflow over the last cycle
    boundary_mean_flow: dict  # node -> mean flow out of the network [ml/s] (inflow negative)
    boundary_mean_pressure: dict  # node -> mean pressure at the boundary end [dyn/cm^2]
    boundary_info: dict = field(default_factory=dict)  # node -> the model's description (kind, fit error, ...)
    history: list = field(default_factory=list)  # per cycle: (max dp mmHg, max rel dq)
    dt_reductions: int = 0  # times the automatic step was lowered after a CFL violation
    cell_updates: int = 0  # node updates over the run (a substepped segment's nodes once per substep); not
    #                        stored in the folder (0 when read back)
    substeps: int = 1  # substeps per step of the substepped vessels (solver/substeps.py)
    cell_updates_per_cycle: int = 0  # cells times their steps or substeps in one cycle
    substepped_vessels: list = field(default_factory=list)
    field_A: np.ndarray | None = None  # (n_store, n_nodes) cm^2; None: not stored, or read without fields
    field_Q: np.ndarray | None = None  # ml/s
    field_p: np.ndarray | None = None  # dyn/cm^2
    sim_dir: Path | None = None  # the folder it was read from (None: in memory, from the solver)

    # ---- derived ------------------------------------------------------------------------------
    @property
    def scenario(self) -> str:
        """The scenario's name: the case's, else the result folder's, else the case's name."""
        return self.case.scenario or (self.sim_dir.name if self.sim_dir is not None else self.case.name)

    @property
    def period_s(self) -> float:
        return self.case.period_s

    @property
    def sample_dt_s(self) -> float:
        """The probe sampling interval [s]."""
        return float(self.t_s[1] - self.t_s[0]) if len(self.t_s) > 1 else self.dt_s

    @property
    def vessel_names(self) -> list[str]:
        return [v.name for v in self.case.network.vessels]

    # ---- probes -------------------------------------------------------------------------------
    def probes_of(self, vessel: str) -> list[int]:
        """Probe indices on `vessel`, from its from-node to its to-node."""
        ks = [k for k, v in enumerate(self.probe_vessel) if v == vessel]
        return sorted(ks, key=lambda k: self.probe_x_cm[k])

    def nearest_probe(self, vessel: str, x_cm: float) -> int:
        return nearest_probe(self.probe_vessel, self.probe_x_cm, vessel, x_cm)

    def midpoint(self, vessel: str) -> int:
        """The probe nearest the middle of `vessel` (at L/2 exactly: the grid places one there)."""
        return self.nearest_probe(vessel, 0.5 * self.case.network.vessel(vessel).length_cm)

    def probe_index(self, vessel: str, x_cm: float) -> int:
        """The probe at exactly `x_cm` (to 1e-9 cm) on `vessel`; KeyError if there is none."""
        k = self.nearest_probe(vessel, x_cm)
        if abs(self.probe_x_cm[k] - x_cm) >= 1e-9:
            raise KeyError((vessel, x_cm))
        return k

    # ---- files --------------------------------------------------------------------------------
    def summary(self) -> dict:
        """summary.json: the run's figures and each vessel's midpoint statistics (analysis/metrics.py)."""
        vessels = {}
        for name in self.vessel_names:
            k = self.midpoint(name)
            vessels[name] = {**midpoint_statistics(self.probe_p[k], self.probe_q[k]),
                             "x_cm": float(self.probe_x_cm[k])}
        return summary_dict(self, vessels)

    def write(self, out_dir, *, network: dict | None = None, series_every: int = SERIES_EVERY) -> None:
        """Write the result folder `out_dir` (waveforms.csv, summary.json, fields.npz, case.json,
        network.vtp and, unless `series_every` is 0, the time series network_series.pvd with a frame every
        `series_every` stored times); it appears complete or not at all. `network`: the patient's
        network.json dict for network.vtp's coordinates (default: the results folder's,
        io/vtk_network.result_network)."""
        write_results(Path(out_dir), self, self.summary(), midpoint_statistics, network, series_every=series_every)

    def write_vtk(self, out_dir, *, series_every: int = SERIES_EVERY, network: dict | None = None) -> None:
        """(Re)write network.vtp in `out_dir` and, unless `series_every` is 0, the last cycle's time series
        network_series.pvd (+ network_series/, replacing an earlier one), from the stored fields where the
        result has them, else from the probes (io/vtk_network.py). Each file appears whole."""
        out_dir = Path(out_dir)
        network = network if network is not None else result_network(out_dir)
        write_network_vtp(out_dir / VTP_NAME, self, network, midpoint_statistics)
        if series_every:
            write_series(out_dir, self, network, midpoint_statistics, every=series_every)

    @classmethod
    def read(cls, sim_dir, *, fields: bool = False) -> "SimulationResult":
        """Read and check one result folder (InputError naming the file if it is not a complete result).
        `fields`: also read the full fields (field_A, field_Q, field_p; float32 on disk)."""
        return cls(**read_result_folder(Path(sim_dir), fields=fields))
