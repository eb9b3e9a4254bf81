"""cow_pipeline: patient-specific 1-D blood flow in the circle of Willis.

Stages: geometry -> network -> cases -> simulate -> analyse -> report (see docs/contracts.md).
Core modules (network, physics, solver, analysis) are CGS inside and never import plotting or
workflow packages.
"""

__version__ = "0.1.0"
