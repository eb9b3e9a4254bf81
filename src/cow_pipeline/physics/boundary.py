"""Inlet and outlet models, behind one small interface; `BOUNDARY_KINDS` maps each kind to its class.

Every model is a frozen dataclass attached to a boundary node (a node with exactly one vessel end). It
declares its parameters (`SPEC`, units and defaults; unknown keys rejected naming the model) and gives
the solver:

* ``role``: "flow" (prescribed q), "pressure" (prescribed p) or "impedance" (an outlet p = p_out + z * q);
* ``code`` and ``pack(ctx)``: a kernel branch and its parameters, a row of any length (the grid pads
  the rows into one table), and ``n_state(ctx)``, the length of its state row;
* ``mean_relation(ctx)``: how it enters the steady (mean-flow) start: p = p_out + R q;
* ``impedance(omega, ctx)``: its linear input impedance Z(omega), for the periodic start;
* ``initial_state(q_harmonics, omegas, ctx)``: its state row at t = 0 from the outflow's harmonics.

`ctx` is a `BoundaryContext` (blood and period), which the tree's impedance needs.

Every impedance outlet is one kernel path: its impedance is (or is fitted as)
Z(omega) = R_inf + sum_m R_m / (1 + i omega tau_m), so p = p_out + R_inf q + sum_m y_m with
tau_m y_m' = R_m q - y_m, each y_m advanced by the trapezoidal rule coupled implicitly to the vessel end
(`relaxation_terms`). The three-element Windkessel is the case M = 1 (R_inf = R1, R_1 = R2,
tau_1 = R2 C); a resistance has M = 0.
The structured tree (physics/structured_tree.py) adds complex-conjugate pairs (`pair_terms`):
R'_j / (1 + i omega tau'_j) + conjugate, R'_j and tau'_j complex, one complex state each.
To add an outlet model: a class here with `relaxation_terms(ctx)` and an entry in `BOUNDARY_KINDS`.

Two kinds are neither a prescribed inflow nor an outlet: `PressureSource`, an inlet whose inflow follows
from the network (a source pressure p_s(t) behind a resistance: an impedance boundary whose outflow
pressure is p_s(t), sampled each step like a prescribed waveform), and `ClosedEnd`, a vessel end with no
flow through it (a prescribed flow of zero).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import ClassVar

import numpy as np

from ..errors import InputError
from ..params import Param, parse_block
from ..units import MMHG_DYN_CM2
from . import structured_tree as st
from .inflow import FLOW_ML_S, PERIOD_S, TIME_S, PeriodicWaveform
from .wall import EH_WHY, OLUFSEN_K1_DYN_CM2, OLUFSEN_K2_PER_CM, OLUFSEN_K3_DYN_CM2, RADIUS_CM, RADIUS_WHY

# Physical ranges shared by the outlet declarations here and in patient.yaml (cases.OUTLET_SPEC)
R_RANGE = (0.0, 1.0e12)  # dyn s/cm^5
R_WHY = ("cerebral outlets are 1e4-1e7 dyn s/cm^5, thesis Table 5.1's 1.2e4-6.6e4, a 0.3 mm artery's "
         "characteristic impedance about 1e6; 1e12 is a closed end")
C_RANGE = (0.0, 0.1)  # cm^5/dyn
C_WHY = ("the whole systemic arterial compliance is about 1.5 ml/mmHg = 1.1e-3 cm^5/dyn; 0.1 is ninety times "
         "that")
P_OUT_MMHG = (-50.0, 200.0)
P_OUT_WHY = ("venous and intracranial pressures are 0-20 mmHg; -50 is where a vessel collapses, 200 allows set-ups "
             "referred to another pressure")
P_OUT_DYN_CM2 = (P_OUT_MMHG[0] * MMHG_DYN_CM2, P_OUT_MMHG[1] * MMHG_DYN_CM2)
P_OUT_DYN_WHY = f"{P_OUT_MMHG[0]:g} to {P_OUT_MMHG[1]:g} mmHg: {P_OUT_WHY}"
# a prescribed pressure (a pressure boundary's value, table or Fourier coefficient)
PRESSURE_DYN_CM2 = Param(name="p_dyn_cm2", unit="dyn/cm^2", default=None, kind=list,
                         range=(-50.0 * MMHG_DYN_CM2, 300.0 * MMHG_DYN_CM2),
                         why="-50 to 300 mmHg: arterial pressures are 60-140 mmHg, 300 above a hypertensive "
                             "crisis; wave tests put a pulse of a few dyn/cm^2 on zero",
                         doc="pressure at the table times")

CODE_FLOW, CODE_PRESSURE, CODE_IMPEDANCE = 1, 2, 3


@dataclass(frozen=True)
class BoundaryContext:
    """What a boundary model may need beyond its own parameters."""

    rho_g_cm3: float
    mu_g_cm_s: float
    period_s: float


class _Prescribed:
    """Shared behaviour of prescribed-flow and prescribed-pressure boundaries (no parameters, no state)."""

    def pack(self, ctx):
        return np.zeros(0)

    def pair_terms(self, ctx):
        """No complex-conjugate pairs (`_ImpedanceOutlet.pair_terms`)."""
        return (), ()

    def n_state(self, ctx) -> int:
        return 0

    def initial_state(self, q_harmonics, omegas, ctx):
        return np.zeros(0)

    def samples(self, t_s):
        return self.waveform(t_s)

    def describe(self, ctx) -> dict:
        return {"kind": self.kind}


class _ImpedanceOutlet:
    """Shared behaviour of outlets p = p_out + z * q given by `relaxation_terms(ctx)` (real terms) and
    `pair_terms(ctx)` (complex-conjugate pairs; none but for the structured tree).

    Kernel parameters (solver/kernels.py, `_impedance_affine`):
        [R_inf, p_out, M, R_1, tau_1, ..., R_M, tau_M, N, Re R'_1, Im R'_1, Re tau'_1, Im tau'_1, ...]
    the M real terms R_m / (1 + i w tau_m), then the N pairs R'_j / (1 + i w tau'_j) + conjugate;
    state: [q_prev, y_1, ..., y_M, Re y'_1, Im y'_1, ..., Re y'_N, Im y'_N] (a pair adds 2 Re y'_j to p)."""

    role: ClassVar[str] = "impedance"
    code: ClassVar[int] = CODE_IMPEDANCE

    def pair_terms(self, ctx):
        """(R'_j, tau'_j) of the complex-conjugate pairs [dyn s/cm^5, s], complex: none here."""
        return (), ()

    def pack(self, ctx):
        r_inf, p_out, R, tau = self.relaxation_terms(ctx)
        R_pair, tau_pair = self.pair_terms(ctx)
        row = [r_inf, p_out, float(len(R))]
        for r, t in zip(R, tau):
            row += [r, t]
        row.append(float(len(R_pair)))
        for r, t in zip(R_pair, tau_pair):
            row += [r.real, r.imag, t.real, t.imag]
        return np.array(row)

    def n_state(self, ctx) -> int:
        return 1 + len(self.relaxation_terms(ctx)[2]) + 2 * len(self.pair_terms(ctx)[0])

    def impedance(self, omega, ctx):
        r_inf, _, R, tau = self.relaxation_terms(ctx)
        z = r_inf + sum(r / (1.0 + 1j * omega * t) for r, t in zip(R, tau))
        for r, t in zip(*self.pair_terms(ctx)):
            z = z + r / (1.0 + 1j * omega * t) + np.conj(r) / (1.0 + 1j * omega * np.conj(t))
        return z

    def mean_relation(self, ctx):
        r_inf, p_out, R, _ = self.relaxation_terms(ctx)
        R_pair, _ = self.pair_terms(ctx)
        if R_pair:
            return r_inf + sum(R) + 2.0 * sum(r.real for r in R_pair), p_out
        return r_inf + sum(R), p_out

    def describe(self, ctx) -> dict:
        """What summary.json reports of the outlet: its kind, zero-frequency resistance and relaxation terms."""
        r_inf, p_out, R, tau = self.relaxation_terms(ctx)
        return {"kind": self.kind, "R_total_dyn_s_cm5": self.mean_relation(ctx)[0], "relaxation_terms": len(R)}

    def initial_state(self, q_harmonics, omegas, ctx):
        """[q(0), y_m(0), Re y'_j(0), Im y'_j(0)] with, for q = Re sum_k Q_k e^{i w_k t}, y_m = Re sum_k
        R_m / (1 + i w_k tau_m) Q_k (w = 0: R_m Q_0) and, a pair's y' being complex though q is real,
        y'_j = sum_k [H_j(w_k) Q_k + H_j(-w_k) conj(Q_k)] / 2, H_j(w) = R'_j / (1 + i w tau'_j)."""
        _, _, R, tau = self.relaxation_terms(ctx)
        q0 = float(sum(np.real(q) for q in q_harmonics))
        ys = [float(sum(np.real(r / (1.0 + 1j * w * t) * q) for w, q in zip(omegas, q_harmonics)))
              for r, t in zip(R, tau)]
        for r, t in zip(*self.pair_terms(ctx)):
            y = sum(0.5 * (r / (1.0 + 1j * w * t) * q + r / (1.0 - 1j * w * t) * np.conj(q))
                    for w, q in zip(omegas, q_harmonics))
            ys += [float(np.real(y)), float(np.imag(y))]
        return np.array([q0, *ys])


def _waveform_from_dict(d, *, source, block, value_key) -> PeriodicWaveform:
    values = {"q_ml_s": FLOW_ML_S, "p_dyn_cm2": PRESSURE_DYN_CM2}[value_key]
    spec = (
        Param(name="kind", unit="-", kind=str, choices=("table", "fourier"), doc="table or fourier"),
        PERIOD_S,
        TIME_S,
        values,
        replace(values, name="a", doc="Fourier cosine coefficients a0..aN"),
        replace(values, name="b", doc="Fourier sine coefficients b1..bN"),
    )
    v = parse_block(block, spec, d, source=source)
    try:
        if v["kind"] == "table":
            if v["t_s"] is None or v[value_key] is None:
                raise ValueError(f"a table needs t_s and {value_key}")
            return PeriodicWaveform.table(v["t_s"], v[value_key], v["period_s"])
        if v["period_s"] is None or v["a"] is None:
            raise ValueError("a Fourier series needs period_s, a and b")
        return PeriodicWaveform.fourier(v["period_s"], v["a"], v["b"] or [])
    except (ValueError, TypeError) as e:
        raise InputError(str(e), source=source, field=block) from None


@dataclass(frozen=True, kw_only=True)
class FlowInlet(_Prescribed):
    """Prescribed volume flow into the network, q(t) [ml/s], periodic."""

    kind: ClassVar[str] = "flow"
    role: ClassVar[str] = "flow"
    code: ClassVar[int] = CODE_FLOW
    node: str
    waveform: PeriodicWaveform

    @classmethod
    def from_dict(cls, d, *, source=None, block="inlet"):
        spec = (Param(name="kind", unit="-", kind=str, doc="'flow'"),
                Param(name="node", unit="-", kind=str, doc="boundary node id"),
                Param(name="waveform", unit="-", kind=dict, doc="q(t) in ml/s: table (t_s, q_ml_s) or fourier"))
        v = parse_block(block, spec, d, source=source)
        return cls(node=v["node"], waveform=_waveform_from_dict(v["waveform"], source=source,
                                                                block=f"{block}.waveform", value_key="q_ml_s"))

    def to_dict(self):
        w = self.waveform.to_dict()
        if "values" in w:
            w["q_ml_s"] = w.pop("values")
        return {"kind": self.kind, "node": self.node, "waveform": w}

    def mean_flow(self) -> float:
        return self.waveform.mean()


@dataclass(frozen=True, kw_only=True)
class PressureBoundary(_Prescribed):
    """Prescribed pressure p(t) [dyn/cm^2] at an inlet or outlet (periodic; constant if one value)."""

    kind: ClassVar[str] = "pressure"
    role: ClassVar[str] = "pressure"
    code: ClassVar[int] = CODE_PRESSURE
    node: str
    waveform: PeriodicWaveform

    @classmethod
    def from_dict(cls, d, *, source=None, block="boundary"):
        spec = (Param(name="kind", unit="-", kind=str, doc="'pressure'"),
                Param(name="node", unit="-", kind=str, doc="boundary node id"),
                replace(PRESSURE_DYN_CM2, kind=float, doc="constant pressure"),
                Param(name="waveform", unit="-", default=None, kind=dict,
                      doc="p(t): table (t_s, p_dyn_cm2) or fourier"))
        v = parse_block(block, spec, d, source=source)
        if (v["p_dyn_cm2"] is None) == (v["waveform"] is None):
            raise InputError("give exactly one of p_dyn_cm2 or waveform", source=source, field=block)
        if v["waveform"] is None:
            wf = PeriodicWaveform.constant(v["p_dyn_cm2"])
        else:
            wf = _waveform_from_dict(v["waveform"], source=source, block=f"{block}.waveform", value_key="p_dyn_cm2")
        return cls(node=v["node"], waveform=wf)

    def to_dict(self):
        w = self.waveform.to_dict()
        if "values" in w:
            w["p_dyn_cm2"] = w.pop("values")
        return {"kind": self.kind, "node": self.node, "waveform": w}

    def mean_pressure(self):
        return self.waveform.mean()


WINDKESSEL_SPEC = (
    Param(name="kind", unit="-", kind=str, doc="'windkessel3'"),
    Param(name="node", unit="-", kind=str, doc="boundary node id"),
    Param(name="R1_dyn_s_cm5", unit="dyn s/cm^5 (= g/(cm^4 s))", check="nonnegative", range=R_RANGE, why=R_WHY,
          doc="proximal resistance"),
    Param(name="R2_dyn_s_cm5", unit="dyn s/cm^5", check="positive", range=R_RANGE, why=R_WHY, doc="distal resistance"),
    Param(name="C_cm5_dyn", unit="cm^5/dyn (= cm^4 s^2/g)", check="nonnegative", range=C_RANGE, why=C_WHY,
          doc="compliance"),
    Param(name="p_out_dyn_cm2", unit="dyn/cm^2", default=0.0, range=P_OUT_DYN_CM2, why=P_OUT_DYN_WHY,
          doc="outflow (venous) pressure"),
)


@dataclass(frozen=True, kw_only=True)
class Windkessel3(_ImpedanceOutlet):
    """Three-element Windkessel outlet (thesis 3.2, (3.1)-(3.5)).

    Z(w) = R1 + R2 / (1 + i w R2 C);  in time: p = P_c + R1 q,  C dP_c/dt = q - (P_c - p_out)/R2,
    q the outflow [ml/s], p the vessel-end pressure. P_c is advanced by the trapezoidal rule coupled
    implicitly to the vessel end (Newton with a residual test), so that at the periodic state the mean
    pressure equals p_out + (R1 + R2) mean(q) exactly. Parameters in order: R1, R2 [dyn s/cm^5],
    C [cm^5/dyn], p_out [dyn/cm^2].
    """

    kind: ClassVar[str] = "windkessel3"
    node: str
    R1_dyn_s_cm5: float
    R2_dyn_s_cm5: float
    C_cm5_dyn: float
    p_out_dyn_cm2: float = 0.0

    @classmethod
    def from_dict(cls, d, *, source=None, block="outlet"):
        return cls(**{k: v for k, v in parse_block(block, WINDKESSEL_SPEC, d, source=source).items() if k != "kind"})

    def to_dict(self):
        return {"kind": self.kind, "node": self.node, "R1_dyn_s_cm5": self.R1_dyn_s_cm5,
                "R2_dyn_s_cm5": self.R2_dyn_s_cm5, "C_cm5_dyn": self.C_cm5_dyn, "p_out_dyn_cm2": self.p_out_dyn_cm2}

    def relaxation_terms(self, ctx=None):
        """R_inf = R1 and one term R2 with tau = R2 C (C = 0: R1 + R2 in series, no term)."""
        if self.C_cm5_dyn > 0:
            return (self.R1_dyn_s_cm5, self.p_out_dyn_cm2, (self.R2_dyn_s_cm5,),
                    (self.R2_dyn_s_cm5 * self.C_cm5_dyn,))
        return self.R1_dyn_s_cm5 + self.R2_dyn_s_cm5, self.p_out_dyn_cm2, (), ()


RESISTANCE_SPEC = (
    Param(name="kind", unit="-", kind=str, doc="'resistance'"),
    Param(name="node", unit="-", kind=str, doc="boundary node id"),
    Param(name="R_dyn_s_cm5", unit="dyn s/cm^5", check="positive", range=R_RANGE, why=R_WHY, doc="resistance"),
    Param(name="p_out_dyn_cm2", unit="dyn/cm^2", default=0.0, range=P_OUT_DYN_CM2, why=P_OUT_DYN_WHY,
          doc="outflow pressure"),
)


@dataclass(frozen=True, kw_only=True)
class ResistanceOutlet(_ImpedanceOutlet):
    """Pure resistance outlet: p - p_out = R q. Parameters: R [dyn s/cm^5], p_out [dyn/cm^2]."""

    kind: ClassVar[str] = "resistance"
    node: str
    R_dyn_s_cm5: float
    p_out_dyn_cm2: float = 0.0

    @classmethod
    def from_dict(cls, d, *, source=None, block="outlet"):
        return cls(**{k: v for k, v in parse_block(block, RESISTANCE_SPEC, d, source=source).items() if k != "kind"})

    def to_dict(self):
        return {"kind": self.kind, "node": self.node, "R_dyn_s_cm5": self.R_dyn_s_cm5,
                "p_out_dyn_cm2": self.p_out_dyn_cm2}

    def relaxation_terms(self, ctx=None):
        return self.R_dyn_s_cm5, self.p_out_dyn_cm2, (), ()


TREE_SPEC = (
    Param(name="kind", unit="-", kind=str, doc="'structured_tree'"),
    Param(name="node", unit="-", kind=str, doc="boundary node id"),
    Param(name="r_root_cm", unit="cm", check="positive", range=RADIUS_CM, why=RADIUS_WHY,
          doc="radius of the tree's root vessel (patient.yaml: default the outlet vessel's distal radius)"),
    Param(name="alpha", unit="-", default=0.91, doc="radius scaling of the larger daughter (thesis (3.6a))"),
    Param(name="beta", unit="-", default=0.58, doc="radius scaling of the smaller daughter (thesis (3.6b))"),
    Param(name="lrr", unit="-", default=50.0, check="positive", range=(1.0, 1000.0),
          why="Olufsen et al. 2000 use 50, the bundled automatic trees 45-53; a tree vessel is at least as long as "
              "it is wide",
          doc="length-to-radius ratio of every tree vessel"),
    Param(name="r_min_cm", unit="cm", default=0.01, check="positive", range=(2.0e-4, 1.0),
          why="a capillary's radius is 2-5 um; 1 cm is above any cerebral outlet's root",
          doc="vessels narrower than this are terminal (Z_L = 0); 0.01 cm = 100 um, the arteriolar end of "
              "Olufsen et al. 2000's trees"),
    Param(name="k1_dyn_cm2", unit="dyn/cm^2", default=OLUFSEN_K1_DYN_CM2, range=(0.0, 1.0e9), why=EH_WHY,
          doc="tree wall: E h / r = k1 exp(k2 r) + k3 (Olufsen)"),
    Param(name="k2_per_cm", unit="1/cm", default=OLUFSEN_K2_PER_CM, range=(-1000.0, 0.0),
          why="E h / r0 falls with the radius, Olufsen 2000: -22.53", doc="tree wall, Olufsen's k2"),
    Param(name="k3_dyn_cm2", unit="dyn/cm^2", default=OLUFSEN_K3_DYN_CM2, range=(0.0, 1.0e9), why=EH_WHY,
          doc="tree wall, Olufsen's k3"),
    Param(name="p_out_dyn_cm2", unit="dyn/cm^2", default=0.0, range=P_OUT_DYN_CM2, why=P_OUT_DYN_WHY,
          doc="pressure at the tree's terminal vessels"),
)


@dataclass(frozen=True, kw_only=True)
class StructuredTreeOutlet(_ImpedanceOutlet):
    """Olufsen's structured tree (thesis 3.3; physics/structured_tree.py): the root impedance of an
    asymmetric binary tree, fitted for the step by a passive rational function (vector fitting: real
    terms and complex-conjugate pairs, Z(0) exact, within 0.1 % at harmonics 1-32 of the period; the fit
    is cached per tree, blood and period)."""

    kind: ClassVar[str] = "structured_tree"
    node: str
    r_root_cm: float
    alpha: float = 0.91
    beta: float = 0.58
    lrr: float = 50.0
    r_min_cm: float = 0.01
    k1_dyn_cm2: float = 2.0e7
    k2_per_cm: float = -22.53
    k3_dyn_cm2: float = 8.65e5
    p_out_dyn_cm2: float = 0.0

    @classmethod
    def from_dict(cls, d, *, source=None, block="outlet"):
        v = {k: x for k, x in parse_block(block, TREE_SPEC, d, source=source).items() if k != "kind"}
        for k in ("alpha", "beta"):
            if not 0.0 < v[k] < 1.0:
                raise InputError(f"must satisfy 0 < {k} < 1 (a daughter is narrower than its parent), got {v[k]!r}",
                                 source=source, field=f"{block}.{k}")
        if not v["r_min_cm"] < v["r_root_cm"]:
            raise InputError(f"must be below the root radius r_root_cm = {v['r_root_cm']:g} cm, got "
                             f"{v['r_min_cm']!r}", source=source, field=f"{block}.r_min_cm")
        return cls(**v)

    def to_dict(self):
        return {"kind": self.kind, **{p.name: getattr(self, p.name) for p in TREE_SPEC[1:]}}

    @property
    def geometry(self):
        return st.TreeGeometry(r_root_cm=self.r_root_cm, alpha=self.alpha, beta=self.beta, lrr=self.lrr,
                               r_min_cm=self.r_min_cm, k1_dyn_cm2=self.k1_dyn_cm2, k2_per_cm=self.k2_per_cm,
                               k3_dyn_cm2=self.k3_dyn_cm2)

    def fit(self, ctx) -> "st.RationalFit":
        return st.tree_impedance_fit(self.geometry, ctx.period_s, ctx.rho_g_cm3, ctx.mu_g_cm_s)

    def relaxation_terms(self, ctx):
        f = self.fit(ctx)
        return f.r_inf, self.p_out_dyn_cm2, f.R, f.tau

    def pair_terms(self, ctx):
        f = self.fit(ctx)
        return f.R_pair, f.tau_pair

    def describe(self, ctx) -> dict:
        """As every impedance outlet's, and the fit: `fit_error` (largest |Z_fit - Z| / |Z| at harmonics
        1..fit_harmonics), its conjugate pairs, the smallest Re Z_fit / Z(0) from 0 to 1e8 rad/s
        (`fit_min_re_z`, >= 0: passive), and the tree."""
        f = self.fit(ctx)
        g = self.geometry
        return {**super().describe(ctx), "fit_error": f.fit_error, "fit_harmonics": st.CHECKED_HARMONICS,
                "conjugate_pair_terms": len(f.R_pair), "fit_min_re_z": f.min_re_z, "r_root_cm": self.r_root_cm,
                "r_min_cm": self.r_min_cm, "lrr": self.lrr, "tree_vessels": g.vessel_count()}

    def exact_impedance(self, omega, ctx):
        """The tree's own Z(omega) (the recursion, not the fit)."""
        return st.root_impedance(self.geometry, omega, rho=ctx.rho_g_cm3, mu=ctx.mu_g_cm_s)


@dataclass(frozen=True, kw_only=True)
class ClosedEnd(_Prescribed):
    """A closed vessel end: no flow through the node, q = 0 (a prescribed flow of zero). The cases stage
    closes the ends of a piece of artery that a segmentation cut off from its territory (its blood crosses
    the gap into another piece, which has its own inlet), so that the piece adds no flow."""

    kind: ClassVar[str] = "closed"
    role: ClassVar[str] = "flow"
    code: ClassVar[int] = CODE_FLOW
    node: str

    @classmethod
    def from_dict(cls, d, *, source=None, block="boundary"):
        spec = (Param(name="kind", unit="-", kind=str, doc="'closed'"),
                Param(name="node", unit="-", kind=str, doc="boundary node id"))
        return cls(node=parse_block(block, spec, d, source=source)["node"])

    def to_dict(self):
        return {"kind": self.kind, "node": self.node}

    @property
    def waveform(self) -> PeriodicWaveform:
        return PeriodicWaveform.constant(0.0)

    def mean_flow(self) -> float:
        return 0.0


SOURCE_SPEC = (
    Param(name="kind", unit="-", kind=str, doc="'pressure_source'"),
    Param(name="node", unit="-", kind=str, doc="boundary node id (an inlet)"),
    Param(name="R_dyn_s_cm5", unit="dyn s/cm^5", check="positive", range=R_RANGE, why=R_WHY,
          doc="the source's resistance: the arteries between the source and the inlet"),
    Param(name="waveform", unit="-", kind=dict, doc="the source pressure p_s(t): table (t_s, p_dyn_cm2) or fourier"),
)


@dataclass(frozen=True, kw_only=True)
class PressureSource(_ImpedanceOutlet):
    """A pressure source behind a resistance (a Thevenin source) at an inlet: the inflow trunk's upstream,
    the arteries between the heart and the network that the network does not hold.

    p = p_s(t) - R q_in  (q_in the flow into the network at the node; p the vessel-end pressure), so that
    the inflow is not prescribed but follows from what the network downstream draws, q_in = (p_s - p) / R.
    p_s(t) [dyn/cm^2] is periodic, R [dyn s/cm^5] constant. In the kernel it is an impedance boundary
    p = p_out + R x (x = -q_in the outflow) with no relaxation terms whose outflow pressure is p_s(t): the
    pressure is sampled into the boundary waveforms each step, as a prescribed one is. Its input impedance
    is R at every frequency; the start takes its mean and harmonics as a prescribed pressure's."""

    kind: ClassVar[str] = "pressure_source"
    node: str
    waveform: PeriodicWaveform
    R_dyn_s_cm5: float

    @classmethod
    def from_dict(cls, d, *, source=None, block="boundary"):
        v = parse_block(block, SOURCE_SPEC, d, source=source)
        wf = _waveform_from_dict(v["waveform"], source=source, block=f"{block}.waveform", value_key="p_dyn_cm2")
        return cls(node=v["node"], waveform=wf, R_dyn_s_cm5=v["R_dyn_s_cm5"])

    def to_dict(self):
        w = self.waveform.to_dict()
        if "values" in w:
            w["p_dyn_cm2"] = w.pop("values")
        return {"kind": self.kind, "node": self.node, "R_dyn_s_cm5": self.R_dyn_s_cm5, "waveform": w}

    def relaxation_terms(self, ctx=None):
        """R_inf = R, no terms; the outflow pressure is p_s(t), carried by the boundary waveform (0 here)."""
        return self.R_dyn_s_cm5, 0.0, (), ()

    def mean_relation(self, ctx=None):
        """p = mean(p_s) + R x in the mean."""
        return self.R_dyn_s_cm5, self.waveform.mean()

    def samples(self, t_s):
        return self.waveform(t_s)

    def describe(self, ctx) -> dict:
        return {"kind": self.kind, "R_dyn_s_cm5": self.R_dyn_s_cm5, "p_source_mean_dyn_cm2": self.waveform.mean()}


BOUNDARY_KINDS = {c.kind: c for c in (FlowInlet, PressureBoundary, PressureSource, ClosedEnd, Windkessel3,
                                      ResistanceOutlet, StructuredTreeOutlet)}


def boundary_from_dict(d, *, source=None, block="boundary"):
    if not isinstance(d, dict) or "kind" not in d:
        raise InputError(f"a boundary condition needs 'kind', one of {', '.join(BOUNDARY_KINDS)}",
                         source=source, field=block)
    cls = BOUNDARY_KINDS.get(d["kind"])
    if cls is None:
        raise InputError(f"unknown kind {d['kind']!r}; accepted: {', '.join(BOUNDARY_KINDS)}",
                         source=source, field=f"{block}.kind")
    return cls.from_dict(d, source=source, block=block)
