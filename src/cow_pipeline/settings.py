"""Solver settings: the one declared home of every numerical parameter, with unit and default."""

from __future__ import annotations

from dataclasses import dataclass, fields

from .errors import InputError
from .params import Param, parse_block

CYCLES_WHY = "a case not periodic after 1000 cycles will not become so"

SOLVER_SPEC = (
    Param(name="dz_cm", unit="cm", default=0.1, check="positive", range=(1.0e-3, 10.0),
          why="10 um cells resolve nothing a 1-D model describes; above 10 cm every cerebral vessel gets its minimum "
              "of 4 cells",
          doc="target grid spacing; each vessel gets round(L/dz) cells, at least 4 (thesis: 0.1 cm)"),
    Param(name="max_area_change_per_cell", unit="-", default=0.05, check="positive", range=(1.0e-3, 1.0),
          why="0.05 keeps the mass error at 0.06 %; a change of ln A of 1 per cell is no longer resolved",
          doc="a strongly tapered vessel gets more cells, so that |ln(A0(x+dx)/A0(x))| <= this: the "
              "scheme's O(dx^2) mass error grows with the area change per cell (2.6 % at 0.34, 0.06 % "
              "at 0.05 on a P1 that widens elevenfold in area over 7 mm)"),
    Param(name="fit_short_vessels", unit="-", default=True, kind=bool,
          doc="a vessel whose own CFL step would be below short_vessel_step_ratio times the rest of the "
              "network's gets fewer cells (down to 3), or, if still too short and internal, is merged into one "
              "junction, so no short vessel sets the whole network's step (short_vessels.py; the case's "
              "metadata lists what was changed)"),
    Param(name="short_vessel_step_ratio", unit="-", default=0.8, check="unit_interval",
          doc="fit_short_vessels: the share of the rest of the network's step below which a vessel is fitted"),
    Param(name="short_vessel_max_drop_mmHg", unit="mmHg", default=0.1, check="nonnegative", range=(0.0, 10.0),
          why="merging a vessel loses its mean pressure drop everywhere downstream: 0.1 mmHg is 0.1-0.2 % of "
              "cerebral arterial pressures, within the 0.5 % the grid is held to",
          doc="fit_short_vessels: a vessel too short even for three cells is merged into one junction only "
              "where its steady mean pressure drop is below this; otherwise it keeps three cells"),
    Param(name="short_vessel_area_change", unit="-", default=0.07, check="positive", range=(0.01, 1.0),
          why="the scheme's error in a tapered vessel grows as (d ln A0)^2 per cell: 0.06 % at 0.05, 2.6 % at 0.34",
          doc="fit_short_vessels: the most |ln(A0(x+dx)/A0(x))| per cell a fitted vessel may have. On BraVa "
              "BG0003 (dz 1 mm) 0.07 keeps every vessel's mean pressure within 0.22 % and mean flow within "
              "0.44 % of a grid twice as fine; 0.085 and 0.1 give 0.78 % and 1.25 % in a circle vessel that "
              "carries 2 % of the inflow (docs/solver.md)"),
    Param(name="dt_s", unit="s", default=None, check="positive", range=(1.0e-9, 0.1),
          why="the CFL bound of any artery is below 0.1 s, a 10 cm cell at 100 cm/s; below 1 ns a cycle takes more "
              "steps than max_steps_per_cycle allows",
          doc="fixed time step; must satisfy the CFL bound (2.22); default: from the bound times `cfl`"),
    Param(name="cfl", unit="-", default=0.9, check="unit_interval",
          doc="safety factor on the CFL bound dt <= dz / max|u +- c| (2.22)"),
    Param(name="subcycle", unit="-", default=True, kind=bool,
          doc="local time stepping: the vessels whose own CFL bound is below the network's step take "
              "`substeps` equal substeps per step (solver/substeps.py), where that cuts the cell updates per "
              "cycle by at least subcycle_min_gain; the others keep one step. Only with the automatic step "
              "(no dt_s)"),
    Param(name="subcycle_min_gain", unit="-", default=1.5, range=(1.0, 1000.0),
          why="below 1.5 the saving does not pay for the coupling error a substep boundary adds (O(dt^2) at "
              "the substepped vessels' junctions)",
          doc="subcycle only where the cell updates per cycle fall by at least this factor"),
    Param(name="min_cycles", unit="-", default=2, kind=int, range=(1, 1000), why=CYCLES_WHY, doc="cycles always run"),
    Param(name="max_cycles", unit="-", default=40, kind=int, range=(1, 1000), why=CYCLES_WHY,
          doc="stop (not converged) after this many cycles"),
    Param(name="tol_p_mmHg", unit="mmHg", default=0.1, check="positive", range=(1.0e-8, 100.0),
          why="a change of 1e-8 mmHg is round-off; 100 mmHg accepts any state",
          doc="periodic state: max change of pressure at any probe between consecutive cycles"),
    Param(name="tol_q_rel", unit="-", default=1.0e-3, check="positive", range=(1.0e-12, 1.0),
          why="relative: 1e-12 is round-off, 1 accepts any state",
          doc="periodic state: max change of mean flow of any vessel between cycles, relative to "
              "max(|its mean flow|, 1 % of the total mean inflow)"),
    Param(name="start", unit="-", default="steady", kind=str, choices=("steady", "rest"),
          doc="initial state: 'steady' = mean-flow solution of the network with a linear periodic estimate "
              "of the Windkessel pressures; 'rest' = p = p0, q = 0"),
    Param(name="start_harmonics", unit="-", default=24, kind=int, range=(1, 512),
          why="the start's periodic estimate samples the waveform at 2048 points; 512 harmonics use them all",
          doc="harmonics in the periodic start estimate"),
    Param(name="slow_mode_correction", unit="-", default=True, kind=bool,
          doc="after the first cycle from the steady start, add what the network's slow modes (its compliance "
              "discharging, low-frequency ringing) still had to change (solver/slow_modes.py); false: let them "
              "decay by themselves"),
    Param(name="store_dt_s", unit="s", default=1.0e-3, check="positive", range=(1.0e-6, 0.1),
          why="1 us is finer than any solver step of a cerebral network; above 0.1 s a waveform has less than ten "
              "samples per beat",
          doc="sampling interval of stored waveforms and fields (rounded to divide the period; samples are "
              "interpolated between time steps; for the solver's own resolution use probe_sampling: step)"),
    Param(name="probe_sampling", unit="-", default="store", kind=str, choices=("store", "step"),
          doc="how often the probe series are recorded: 'store' every store_dt_s (as the fields), 'step' at "
              "every solver step (what wave intensity analysis needs: differences over the solver's own dt); "
              "waveforms.csv stays at store_dt_s either way, fields.npz holds the full probe series"),
    Param(name="probe_spacing_cm", unit="cm", default=1.0, check="positive", range=(0.01, 1000.0),
          why="probes closer than 0.1 mm are closer than any cell; above 10 m only the fixed probes remain",
          doc="probes at inlet, quarter points, midpoint, outlet and every this many cm"),
    Param(name="junction_pressure", unit="-", default="total", kind=str, choices=("total", "static"),
          doc="what is continuous at a junction besides mass: 'total' p + rho u^2/2 (energy-consistent, "
              "Formaggia 2003, openBF) or 'static' p (thesis (5.2), (5.4)); static pressure makes energy where "
              "flow enters a much narrower vessel and can then go unstable"),
    Param(name="newton_tol_rel", unit="-", default=1.0e-10, check="positive", range=(1.0e-15, 1.0e-2),
          why="1e-15 is double-precision round-off; above 1 % the junctions lose mass",
          doc="junction/boundary Newton: residual relative to the pressure and flow scales"),
    Param(name="newton_max_iter", unit="-", default=40, kind=int, range=(1, 1000),
          why="Newton converges in 2-5 iterations or not at all", doc="Newton iterations before failing"),
    Param(name="cfl_check_every", unit="steps", default=50, kind=int, range=(1, 100000),
          why="a wave crosses a cell in about one step, so a violation grows within some tens of steps",
          doc="how often the CFL bound is re-checked during the run"),
    # Resource limits, checked before the solver allocates its per-step and stored arrays (solver/budget.py)
    Param(name="max_steps_per_cycle", unit="steps", default=2_000_000, kind=int, range=(1, 10**10),
          why="the limit itself: any number of steps, if it is meant",
          doc="a case whose time step would need more steps per cycle stops as bad input naming the vessel that "
              "sets the step (its length, radius, cell size and stable step). The bundled patients and openBF "
              "networks take 8e3-7e4 steps per cycle, the BraVa trees 4e4-2e5; before short vessels were merged, a "
              "226-vessel tree with a 0.68 mm vessel took 2.7e5 (dt 4.1 us). 2e6 steps (dt 0.55 us at 1.1 s) is 7 "
              "times that, and at the solver's 2-4e-8 s per node and step a 1,000-node network then takes 40-80 s "
              "per cycle"),
    Param(name="max_memory_gib", unit="GiB", default=8.0, range=(0.001, 4096.0),
          why="the limit itself: from 1 MiB to 4 TiB",
          doc="a case whose solver arrays (grid, per-step boundary samples, probe series, stored fields; "
              "solver/budget.py) are estimated above this stops as bad input before they are allocated. The "
              "bundled circle-of-Willis patients and openBF networks need at most 0.11 GiB, the whole-brain BraVa "
              "trees 0.4-0.5 GiB; 8 GiB lets the workflow's two parallel simulations (one per core) share the "
              "24 GiB development machine with room for everything else"),
)


_DEFAULT = {p.name: p.default for p in SOLVER_SPEC}


@dataclass(frozen=True, kw_only=True)
class SolverSettings:
    """The solver's settings; each one's unit, default and meaning are in SOLVER_SPEC, their one home
    (docs/parameters.md is printed from it)."""

    dz_cm: float = _DEFAULT["dz_cm"]
    max_area_change_per_cell: float = _DEFAULT["max_area_change_per_cell"]
    fit_short_vessels: bool = _DEFAULT["fit_short_vessels"]
    short_vessel_step_ratio: float = _DEFAULT["short_vessel_step_ratio"]
    short_vessel_area_change: float = _DEFAULT["short_vessel_area_change"]
    short_vessel_max_drop_mmHg: float = _DEFAULT["short_vessel_max_drop_mmHg"]
    dt_s: float | None = _DEFAULT["dt_s"]
    cfl: float = _DEFAULT["cfl"]
    subcycle: bool = _DEFAULT["subcycle"]
    subcycle_min_gain: float = _DEFAULT["subcycle_min_gain"]
    min_cycles: int = _DEFAULT["min_cycles"]
    max_cycles: int = _DEFAULT["max_cycles"]
    tol_p_mmHg: float = _DEFAULT["tol_p_mmHg"]
    tol_q_rel: float = _DEFAULT["tol_q_rel"]
    start: str = _DEFAULT["start"]
    start_harmonics: int = _DEFAULT["start_harmonics"]
    slow_mode_correction: bool = _DEFAULT["slow_mode_correction"]
    store_dt_s: float = _DEFAULT["store_dt_s"]
    probe_sampling: str = _DEFAULT["probe_sampling"]
    probe_spacing_cm: float = _DEFAULT["probe_spacing_cm"]
    junction_pressure: str = _DEFAULT["junction_pressure"]
    newton_tol_rel: float = _DEFAULT["newton_tol_rel"]
    newton_max_iter: int = _DEFAULT["newton_max_iter"]
    cfl_check_every: int = _DEFAULT["cfl_check_every"]
    max_steps_per_cycle: int = _DEFAULT["max_steps_per_cycle"]
    max_memory_gib: float = _DEFAULT["max_memory_gib"]

    @classmethod
    def from_dict(cls, d, *, source=None) -> "SolverSettings":
        v = parse_block("solver", SOLVER_SPEC, d or {}, source=source)
        if v["dt_s"] is not None and not v["dt_s"] > 0:
            raise InputError("must be positive (s)", source=source, field="solver.dt_s")
        for k in ("min_cycles", "max_cycles", "newton_max_iter", "cfl_check_every", "start_harmonics"):
            if v[k] < 1:
                raise InputError("must be at least 1", source=source, field=f"solver.{k}")
        if v["max_cycles"] < v["min_cycles"]:
            raise InputError("must be >= min_cycles", source=source, field="solver.max_cycles")
        return cls(**v)

    def to_dict(self) -> dict:
        return {f.name: getattr(self, f.name) for f in fields(self)}

    def replace(self, **kw) -> "SolverSettings":
        d = self.to_dict()
        d.update(kw)
        return SolverSettings(**d)
