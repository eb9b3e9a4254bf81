"""cow_pipeline: patient-specific 1-D blood flow in the circle of Willis.

Stages: geometry -> network -> cases -> simulate -> analyse -> report (see docs/contracts.md).
Core modules (network, physics, solver, analysis) are CGS inside and never import plotting or
workflow packages.
"""

import os
from pathlib import Path

from .errors import InputError

__version__ = "0.1.0"


def workflow_snakefile():
    """The Snakefile of the installed workflow (a patient folder's own Snakefile uses it as a module).

    The workflow (Snakefile, workflow/) lives in the repository beside src/, so an editable install
    (`pip install -e .`, what `make venv` does) finds it there. A non-editable install does not carry it:
    set COW_PIPELINE_SNAKEFILE to the Snakefile of a checkout of the same version (docs/contracts.md).
    """
    given = os.environ.get("COW_PIPELINE_SNAKEFILE")
    path = Path(given) if given else Path(__file__).resolve().parents[2] / "Snakefile"
    if not path.is_file():
        where = "COW_PIPELINE_SNAKEFILE" if given else "the repository beside the installed package"
        raise InputError(f"the cow_pipeline workflow is not there ({where}); accepted: an editable install "
                         "(pip install -e <checkout>) or COW_PIPELINE_SNAKEFILE=<checkout>/Snakefile",
                         source=str(path))
    return path
