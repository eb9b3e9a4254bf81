"""Outlets and inflows changed by factors: what a calibration (calibration.py) moves, and what the cases
stage applies to every scenario of a calibrated patient (cases.build_cases, `calibration=`).

A resistance factor f multiplies an outlet's zero-frequency resistance (its total resistance, the one
that sets the mean pressure for a given flow):

* windkessel3, R = R1 + R2: growing it (f >= 1) adds to R2 only, R1 (the proximal resistance, which sets
  how the incident wave is reflected: Alastruey et al. 2007) is kept; shrinking it (f < 1) scales R1 and
  R2 alike, so that R2 never becomes negative. R1 + R2 is f R either way, and the rule is continuous at 1.
* resistance: R -> f R.

A compliance factor g multiplies a Windkessel's C (C -> g C). An inflow scale s multiplies every flow
inlet's waveform (its mean and its pulse alike). Structured trees are not moved (their resistance is set
by their geometry; give the outlet a windkessel3 or resistance to calibrate it).
"""

from __future__ import annotations

from dataclasses import replace

from ..physics.boundary import FlowInlet, ResistanceOutlet, Windkessel3

#: the outlet models a resistance factor applies to, and those a compliance factor applies to
RESISTANCE_KINDS = ("windkessel3", "resistance")
COMPLIANCE_KINDS = ("windkessel3",)


def scaled_outlet(b, resistance_factor: float = 1.0, compliance_factor: float = 1.0):
    """Outlet `b` with its total resistance times `resistance_factor` and its compliance times
    `compliance_factor` (the module docstring's rule). Factors of 1 return `b` itself."""
    if resistance_factor == 1.0 and compliance_factor == 1.0:
        return b
    if isinstance(b, Windkessel3):
        f = resistance_factor
        R = b.R1_dyn_s_cm5 + b.R2_dyn_s_cm5
        R1 = b.R1_dyn_s_cm5 if f >= 1.0 else f * b.R1_dyn_s_cm5
        return replace(b, R1_dyn_s_cm5=R1, R2_dyn_s_cm5=f * R - R1, C_cm5_dyn=compliance_factor * b.C_cm5_dyn)
    if isinstance(b, ResistanceOutlet) and compliance_factor == 1.0:
        return replace(b, R_dyn_s_cm5=resistance_factor * b.R_dyn_s_cm5)
    raise ValueError(f"no {'compliance' if compliance_factor != 1.0 else 'resistance'} factor for a {b.kind} "
                     f"outlet (node {b.node})")


def scaled_boundaries(boundaries, factors: dict, inflow_scale: float = 1.0) -> tuple:
    """The boundaries with each outlet node's (resistance_factor, compliance_factor) of `factors` applied
    and every flow inlet's waveform times `inflow_scale`."""
    out = []
    for b in boundaries:
        if isinstance(b, FlowInlet):
            out.append(b if inflow_scale == 1.0 else
                       replace(b, waveform=b.waveform.scaled_to_mean(inflow_scale * b.waveform.mean())))
        elif b.node in factors:
            out.append(scaled_outlet(b, *factors[b.node]))
        else:
            out.append(b)
    return tuple(out)
