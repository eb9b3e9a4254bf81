"""Solver settings: the one declared home of every numerical parameter, with unit and default."""

from __future__ import annotations

from dataclasses import dataclass, fields

from .errors import InputError
from .params import Param, parse_block

SOLVER_SPEC = (
    Param(name="dz_cm", unit="cm", default=0.1, check="positive",
          doc="target grid spacing; each vessel gets round(L/dz) cells, at least 4 (thesis: 0.1 cm)"),
    Param(name="max_area_change_per_cell", unit="-", default=0.05, check="positive",
          doc="a strongly tapered vessel gets more cells, so that |ln(A0(x+dx)/A0(x))| <= this: the "
              "scheme's O(dx^2) mass error grows with the area change per cell (2.6 % at 0.34, 0.06 % "
              "at 0.05 on a P1 that widens elevenfold in area over 7 mm)"),
    Param(name="dt_s", unit="s", default=None,
          doc="fixed time step; must satisfy the CFL bound (2.22); default: from the bound times `cfl`"),
    Param(name="cfl", unit="-", default=0.9, check="unit_interval",
          doc="safety factor on the CFL bound dt <= dz / max|u +- c| (2.22)"),
    Param(name="min_cycles", unit="-", default=2, kind=int, doc="cycles always run"),
    Param(name="max_cycles", unit="-", default=40, kind=int, doc="stop (not converged) after this many cycles"),
    Param(name="tol_p_mmHg", unit="mmHg", default=0.1, check="positive",
          doc="periodic state: max change of pressure at any probe between consecutive cycles"),
    Param(name="tol_q_rel", unit="-", default=1.0e-3, check="positive",
          doc="periodic state: max change of mean flow of any vessel between cycles, relative to "
              "max(|its mean flow|, 1 % of the total mean inflow)"),
    Param(name="start", unit="-", default="steady", kind=str, choices=("steady", "rest"),
          doc="initial state: 'steady' = mean-flow solution of the network with a linear periodic estimate "
              "of the Windkessel pressures; 'rest' = p = p0, q = 0"),
    Param(name="start_harmonics", unit="-", default=24, kind=int, doc="harmonics in the periodic start estimate"),
    Param(name="slow_mode_correction", unit="-", default=True, kind=bool,
          doc="after the first cycle from the steady start, add what the network's slow modes (its compliance "
              "discharging, low-frequency ringing) still had to change (solver/slow_modes.py); false: let them "
              "decay by themselves"),
    Param(name="store_dt_s", unit="s", default=1.0e-3, check="positive",
          doc="sampling interval of stored waveforms and fields (rounded to divide the period; samples are "
              "interpolated between time steps; for the solver's own resolution use probe_sampling: step)"),
    Param(name="probe_sampling", unit="-", default="store", kind=str, choices=("store", "step"),
          doc="how often the probe series are recorded: 'store' every store_dt_s (as the fields), 'step' at "
              "every solver step (what wave intensity analysis needs: differences over the solver's own dt); "
              "waveforms.csv stays at store_dt_s either way, fields.npz holds the full probe series"),
    Param(name="probe_spacing_cm", unit="cm", default=1.0, check="positive",
          doc="probes at inlet, quarter points, midpoint, outlet and every this many cm"),
    Param(name="junction_pressure", unit="-", default="total", kind=str, choices=("total", "static"),
          doc="what is continuous at a junction besides mass: 'total' p + rho u^2/2 (energy-consistent, "
              "Formaggia 2003, openBF) or 'static' p (thesis (5.2), (5.4)); static pressure makes energy where "
              "flow enters a much narrower vessel and can then go unstable"),
    Param(name="newton_tol_rel", unit="-", default=1.0e-10, check="positive",
          doc="junction/boundary Newton: residual relative to the pressure and flow scales"),
    Param(name="newton_max_iter", unit="-", default=40, kind=int, doc="Newton iterations before failing"),
    Param(name="cfl_check_every", unit="steps", default=50, kind=int,
          doc="how often the CFL bound is re-checked during the run"),
)


_DEFAULT = {p.name: p.default for p in SOLVER_SPEC}


@dataclass(frozen=True, kw_only=True)
class SolverSettings:
    """The solver's settings; each one's unit, default and meaning are in SOLVER_SPEC, their one home
    (docs/parameters.md is printed from it)."""

    dz_cm: float = _DEFAULT["dz_cm"]
    max_area_change_per_cell: float = _DEFAULT["max_area_change_per_cell"]
    dt_s: float | None = _DEFAULT["dt_s"]
    cfl: float = _DEFAULT["cfl"]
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
