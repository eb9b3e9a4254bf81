"""Periodic waveforms for prescribed inflow (or pressure): a table or a Fourier series.

A table is (t_i, v_i) over one period T; it is evaluated by periodic linear interpolation, and
its last time is the period unless `period_s` is given (openBF's convention). A Fourier series is
v(t) = a0 + sum_n (a_n cos(2 pi n t / T) + b_n sin(2 pi n t / T)).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..params import Param

# The declarations every waveform is read with (patient.yaml inlets, case files, openBF inlet files)
PERIOD_S = Param(name="period_s", unit="s", default=None, check="positive", range=(0.2, 5.0),
                 why="a heart rate of 12-300 beats per minute; adults beat 50-100 times a minute at rest, at most "
                     "about 220",
                 doc="period of the waveform (table: default its last time)")
TIME_S = Param(name="t_s", unit="s", default=None, kind=list, range=(0.0, 5.0),
               why="times within one period, and a period is at most 5 s", doc="table times")
FLOW_ML_S = Param(name="q_ml_s", unit="ml/s", default=None, kind=list, range=(-5000.0, 5000.0),
                  why="peak aortic flow is about 500 ml/s and a cerebral artery's 2-20 ml/s; backflow allowed",
                  doc="flow at the table times")


def check_period(T: float) -> float:
    """The period, finite and within PERIOD_S's range, else a ValueError saying so."""
    lo, hi = PERIOD_S.range
    if not (math.isfinite(T) and lo <= T <= hi):
        raise ValueError(f"the period must be within {PERIOD_S.accepted()}, got {T!r} s")
    return T


@dataclass(frozen=True, kw_only=True)
class PeriodicWaveform:
    """v(t) periodic with period_s. `kind` is 'table' or 'fourier'."""

    kind: str
    period_s: float
    t_s: tuple[float, ...] = ()
    values: tuple[float, ...] = ()
    a: tuple[float, ...] = ()
    b: tuple[float, ...] = ()

    @classmethod
    def table(cls, t_s, values, period_s: float | None = None) -> "PeriodicWaveform":
        t = np.asarray(t_s, dtype=float)
        v = np.asarray(values, dtype=float)
        if t.ndim != 1 or t.shape != v.shape or t.size < 2:
            raise ValueError("a waveform table needs at least two (t, value) rows")
        for name, col in (("time", t), ("value", v)):
            bad = np.flatnonzero(~np.isfinite(col))
            if bad.size:
                raise ValueError(f"waveform {name} number {bad[0] + 1} is {col[bad[0]]!r}; accepted: finite numbers")
        if np.any(np.diff(t) <= 0):
            raise ValueError("waveform times must increase strictly")
        T = check_period(float(period_s) if period_s is not None else float(t[-1]))
        if T <= t[0] or t[-1] > T * (1 + 1e-12) + 1e-15 or t[0] < 0:
            raise ValueError("waveform times must lie in [0, period]")
        return cls(kind="table", period_s=T, t_s=tuple(t), values=tuple(v))

    @classmethod
    def fourier(cls, period_s: float, a, b) -> "PeriodicWaveform":
        a = tuple(float(x) for x in a)
        b = tuple(float(x) for x in b)
        if len(a) < 1 or len(b) != len(a) - 1:
            raise ValueError("a Fourier waveform needs a0..aN and b1..bN")
        if not all(math.isfinite(x) for x in a + b):
            raise ValueError("Fourier coefficients must be finite numbers")
        return cls(kind="fourier", period_s=check_period(float(period_s)), a=a, b=b)

    @classmethod
    def constant(cls, value: float, period_s: float = 1.0) -> "PeriodicWaveform":
        return cls.fourier(period_s, [value], [])

    def __call__(self, t):
        t = np.asarray(t, dtype=float)
        T = self.period_s
        if self.kind == "table":
            tt = np.asarray(self.t_s)
            vv = np.asarray(self.values)
            # close the period: the value at T equals the value at 0
            if tt[-1] < T:
                tt = np.append(tt, T)
                vv = np.append(vv, vv[0])
            if tt[0] > 0:
                tt = np.insert(tt, 0, 0.0)
                vv = np.insert(vv, 0, vv[-1])
            return np.interp(np.mod(t, T), tt, vv)
        w = 2.0 * np.pi / T
        out = np.full_like(t, self.a[0], dtype=float)
        for n, (an, bn) in enumerate(zip(self.a[1:], self.b), start=1):
            out = out + an * np.cos(n * w * t) + bn * np.sin(n * w * t)
        return out

    def mean(self) -> float:
        if self.kind == "fourier":
            return self.a[0]
        t = np.linspace(0.0, self.period_s, 20001)
        return float(np.trapezoid(self(t), t) / self.period_s)

    def scaled_to_mean(self, mean: float) -> "PeriodicWaveform":
        m = self.mean()
        if m == 0:
            raise ValueError("cannot scale a waveform with zero mean")
        k = mean / m
        if self.kind == "table":
            return PeriodicWaveform(kind="table", period_s=self.period_s, t_s=self.t_s,
                                    values=tuple(k * v for v in self.values))
        return PeriodicWaveform(kind="fourier", period_s=self.period_s, a=tuple(k * x for x in self.a),
                                b=tuple(k * x for x in self.b))

    def harmonics(self, n_harmonics: int):
        """Complex amplitudes V_n, n = 0..N, with v(t) = Re sum V_n exp(i n w t) (V_0 the mean)."""
        n_samples = max(4 * n_harmonics + 4, 2048)
        t = np.arange(n_samples) * self.period_s / n_samples
        c = np.fft.rfft(self(t)) / n_samples
        out = np.zeros(n_harmonics + 1, dtype=complex)
        out[0] = c[0].real
        out[1:] = 2.0 * c[1:n_harmonics + 1]
        return out

    def to_dict(self) -> dict:
        if self.kind == "table":
            return {"kind": "table", "period_s": self.period_s, "t_s": list(self.t_s), "values": list(self.values)}
        return {"kind": "fourier", "period_s": self.period_s, "a": list(self.a), "b": list(self.b)}
