"""How a workflow job ended: `results/<patient>/status/<job>.json` (docs/contracts.md, "Status files").

Each stage command run with `--status FILE` removes FILE when it starts and writes it when it ends, ok or
failed, with its one-paragraph reason and the SHA-256 of the inputs it was given (`--status-inputs`):

    {"format": "cow_pipeline.status/1", "stage": "simulate", "job": "simulate_1", "status": "failed",
     "reason": "cow-pipeline simulate-batch: numerical failure: 1 of 2 cases failed, ...",
     "inputs": {"results/kang/cases/mca_stenosis_00.json": "<sha256>", ...},
     "cases": [{"name": "kang/mca_stenosis_00", "status": "converged", ...}, ...], "written": "<UTC time>"}

(`cases` for a simulation job only.) The workflow declares the file as a log of the job, not an output:
Snakemake removes a failed job's outputs but keeps its logs, so a failed stage's status survives
(`--keep-going` runs the other patients on). `cow-pipeline status` and the cohort report read these
files, not the logs' text.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path

from .io.atomic import atomic_write_text
from .layout import ResultsLayout
from .provenance import now_utc, sha256_file

STATUS_FORMAT = "cow_pipeline.status/1"
OK, FAILED = "ok", "failed"


@dataclass(frozen=True)
class StageStatus:
    """One status file read back. `mtime`: the file's modification time (s since the epoch)."""

    path: Path
    stage: str
    status: str
    reason: str
    inputs: dict = field(default_factory=dict, repr=False)
    cases: list = field(default_factory=list, repr=False)
    mtime: float = 0.0

    @property
    def job(self) -> str:
        return self.path.stem

    @property
    def failed(self) -> bool:
        return self.status != OK

    def describe(self) -> str:
        """'<job>.log: <reason>': the job's log (where the details are) and the reason."""
        return f"{self.job}.log: {self.reason}"

    def failed_cases(self) -> list[str]:
        return [c.get("name", "?") for c in self.cases if c.get("status") == FAILED]


def input_hashes(paths) -> dict[str, str]:
    """path -> SHA-256 of every input file; a folder stands for its files (sorted; temporaries .NAME skipped)."""
    out = {}
    for given in paths or ():
        p = Path(given)
        if p.is_dir():
            for root, dirs, files in os.walk(p):
                dirs[:] = sorted(d for d in dirs if not d.startswith("."))
                for name in sorted(f for f in files if not f.startswith(".")):
                    out[os.path.join(root, name)] = sha256_file(Path(root) / name)
        elif p.is_file():
            out[str(given)] = sha256_file(p)
    return out


def write_status(path: Path, *, stage: str, status: str, reason: str, inputs: dict,
                 cases: list | None = None) -> None:
    """Write a status file (atomically)."""
    record = {"format": STATUS_FORMAT, "stage": stage, "job": Path(path).stem, "status": status,
              "reason": reason, "inputs": inputs}
    if cases is not None:
        record["cases"] = cases
    record["written"] = now_utc()
    atomic_write_text(Path(path), json.dumps(record, indent=1) + "\n")


def read_status(path: Path) -> StageStatus:
    """A status file; one that cannot be read counts as a failed job, the reason saying why."""
    path = Path(path)
    try:
        d = json.loads(path.read_text())
        return StageStatus(path=path, stage=str(d["stage"]), status=str(d["status"]), reason=str(d["reason"]),
                           inputs=dict(d.get("inputs") or {}), cases=list(d.get("cases") or []),
                           mtime=path.stat().st_mtime)
    except (OSError, ValueError, KeyError, TypeError) as e:
        return StageStatus(path=path, stage=path.stem.partition("_")[0], status=FAILED,
                           reason=f"{path}: not a readable status file ({type(e).__name__}: {e})",
                           mtime=path.stat().st_mtime if path.exists() else 0.0)


def read_statuses(layout: ResultsLayout) -> list[StageStatus]:
    """Every status file of a patient, the newest first."""
    d = layout.status_dir
    found = [read_status(p) for p in d.glob("*.json") if not p.name.startswith(".")] if d.is_dir() else []
    return sorted(found, key=lambda s: (-s.mtime, s.job))


def latest_failure(layout: ResultsLayout, since: float = 0.0) -> StageStatus | None:
    """The failed job written last among the status files written at or after `since` (a file time), or
    None. A failure newer than a stage's output means that output is out of date."""
    return next((s for s in read_statuses(layout) if s.mtime >= since and s.failed), None)
