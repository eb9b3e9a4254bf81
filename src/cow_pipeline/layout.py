"""Where everything lives under the workflow's results folder (docs/contracts.md, "Results layout").

`ResultsLayout(results/<patient>)` names every file and folder of one patient's results and what each
stage's job removes when it starts (the same patient's outputs of the later stages, `invalidated`);
`CohortLayout(results)` names the cohort's. The workflow rules (workflow/rules/*.smk), the reports and
`cow-pipeline status` take their paths from here, so a name changes in one place.

    results/<patient>/
        provenance.json                       check
        geometry/{network.json, vessels.csv, variant.json, qc.png}      geometry (segmentation patients only)
        calibration/calibration.json          calibrate (patients with a calibrate: block only)
        cases/<scenario>.json                 cases
        sim/<scenario>/{waveforms.csv, summary.json, fields.npz, case.json, network.vtp}, sim/batch_<k>.json   simulate
        analysis/{metrics.csv, sweep.csv, territories.csv, bands.csv, <scenario>/{wia,wia_series}.csv}   analyse
        report.html, figures/*.png            report
        logs/<job>.log, benchmarks/<job>.tsv, status/<job>.json   every job (<job>: the stage, simulate_<k>)
    results/cohort/{summary.csv, report.html}, results/logs/cohort.log, results/benchmarks/cohort.tsv

The paths are built from strings, so a Snakemake pattern (`ResultsLayout.of(RESULTS, "{patient}")`,
`batch="{batch}"`) gives the rule's wildcard path. Nothing here reads or imports anything heavy.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

#: the per-patient stages in the order they run
STAGES = ("check", "geometry", "calibrate", "cases", "simulate", "analyse", "report")
#: the name of the cohort folder under the results folder (never a patient's name)
COHORT = "cohort"
#: the calibrate stage's record in its folder (calibration.py)
CALIBRATION_FILE = "calibration.json"
#: the geometry stage's circle-of-Willis variant in its folder (anatomy/variant.py, io/variant_json.py)
VARIANT_FILE = "variant.json"


@dataclass(frozen=True)
class ResultsLayout:
    """The paths of one patient's results folder `root` (results/<patient>/)."""

    root: Path

    @classmethod
    def of(cls, results_dir, patient: str) -> ResultsLayout:
        return cls(Path(results_dir) / patient)

    def __post_init__(self):
        object.__setattr__(self, "root", Path(self.root))

    @classmethod
    def of_scenario_dir(cls, scenario_dir) -> ResultsLayout | None:
        """The layout whose `scenario_dir(name)` is `scenario_dir` (results/<patient>/sim/<name>/), or None
        for a result folder outside a results layout (a `cow-pipeline simulate --out` anywhere)."""
        scenario_dir = Path(scenario_dir)
        layout = cls(scenario_dir.parent.parent)
        return layout if layout.scenario_dir(scenario_dir.name) == scenario_dir else None

    @property
    def patient(self) -> str:
        return self.root.name

    # check
    @property
    def provenance(self) -> Path:
        """The check stage's output: the patient's provenance record."""
        return self.root / "provenance.json"

    # geometry
    @property
    def geometry_dir(self) -> Path:
        return self.root / "geometry"

    @property
    def geometry_network(self) -> Path:
        return self.geometry_dir / "network.json"

    @property
    def geometry_vessels(self) -> Path:
        return self.geometry_dir / "vessels.csv"

    @property
    def geometry_variant(self) -> Path:
        """The circle of Willis's variant in TopCoW's schema (io/variant_json.read_variant reads it)."""
        return self.geometry_dir / VARIANT_FILE

    @property
    def geometry_qc(self) -> Path:
        return self.geometry_dir / "qc.png"

    # calibrate
    @property
    def calibration_dir(self) -> Path:
        return self.root / "calibration"

    @property
    def calibration(self) -> Path:
        """The calibrate stage's record: the factors the patient's cases are built with."""
        return self.calibration_dir / CALIBRATION_FILE

    # cases
    @property
    def cases_dir(self) -> Path:
        return self.root / "cases"

    def case_file(self, scenario: str) -> Path:
        return self.cases_dir / f"{scenario}.json"

    # simulate
    @property
    def sim_dir(self) -> Path:
        return self.root / "sim"

    def scenario_dir(self, scenario: str) -> Path:
        """sim/<scenario>/: one case's results (waveforms.csv, summary.json, fields.npz, case.json,
        network.vtp)."""
        return self.sim_dir / scenario

    def batch_manifest(self, batch) -> Path:
        """sim/batch_<k>.json: the simulation job k's output, written last when all its cases ran."""
        return self.sim_dir / f"batch_{batch}.json"

    def simulations(self) -> list[Path]:
        """The result folders sim/<scenario>/ present, sorted by name (not the temporaries .NAME.*)."""
        if not self.sim_dir.is_dir():
            return []
        return sorted(d for d in self.sim_dir.iterdir() if d.is_dir() and not d.name.startswith("."))

    # analyse
    @property
    def analysis_dir(self) -> Path:
        return self.root / "analysis"

    @property
    def analysis(self) -> AnalysisLayout:
        return AnalysisLayout(self.analysis_dir)

    # report
    @property
    def report_html(self) -> Path:
        return self.root / "report.html"

    @property
    def figures_dir(self) -> Path:
        return self.root / "figures"

    # every job
    @property
    def logs_dir(self) -> Path:
        return self.root / "logs"

    @property
    def status_dir(self) -> Path:
        return self.root / "status"

    def log(self, stage: str, batch=None) -> Path:
        return self.logs_dir / f"{job_name(stage, batch)}.log"

    def benchmark(self, stage: str, batch=None) -> Path:
        return self.root / "benchmarks" / f"{job_name(stage, batch)}.tsv"

    def status(self, stage: str, batch=None) -> Path:
        """status/<job>.json: how the job ended (stage_status.py); a log of the job, never an output."""
        return self.status_dir / f"{job_name(stage, batch)}.json"

    def outputs(self, stage: str) -> list[Path]:
        """What a stage writes (files or folders), without its logs, benchmarks and status."""
        return {
            "check": [self.provenance],
            "geometry": [self.geometry_dir],
            "calibrate": [self.calibration_dir],
            "cases": [self.cases_dir],
            "simulate": [self.sim_dir],
            "analyse": [self.analysis_dir],
            "report": [self.report_html, self.figures_dir],
        }[_stage(stage)]

    def invalidated(self, stage: str) -> list[Path]:
        """What a stage's job removes when it starts: the outputs and status files of the later stages.
        Snakemake does not redo a missing intermediate file while the files after it look up to date, so
        a run killed mid-way must not leave those behind (they were built from what is being redone); and
        a later stage's status must not describe outputs that are gone. The simulation jobs' status files
        are given as one shell pattern, status/simulate_*.json (the number of batches may have changed)."""
        later = STAGES[STAGES.index(_stage(stage)) + 1:]
        return ([p for s in later for p in self.outputs(s)]
                + [self.status(s, "*" if s == "simulate" else None) for s in later])

    def job_of_status(self, status_file) -> tuple[str, int | None]:
        """(stage, batch) of a status file status/<job>.json."""
        return parse_job(Path(status_file).stem)


@dataclass(frozen=True)
class AnalysisLayout:
    """The files of an analysis folder `folder` (results/<patient>/analysis/, or any `cow-pipeline analyse
    --out`): docs/formats.md, "Analysis"."""

    folder: Path

    def __post_init__(self):
        object.__setattr__(self, "folder", Path(self.folder))

    @property
    def metrics_csv(self) -> Path:
        return self.folder / "metrics.csv"

    @property
    def sweep_csv(self) -> Path:
        return self.folder / "sweep.csv"

    @property
    def territories_csv(self) -> Path:
        return self.folder / "territories.csv"

    @property
    def bands_csv(self) -> Path:
        """Every classified vessel against the healthy population's bands (analysis/bands.py)."""
        return self.folder / "bands.csv"

    def scenario_dir(self, scenario: str) -> Path:
        return self.folder / scenario

    def wia_csv(self, scenario: str) -> Path:
        return self.scenario_dir(scenario) / "wia.csv"

    def wia_series_csv(self, scenario: str) -> Path:
        return self.scenario_dir(scenario) / "wia_series.csv"


@dataclass(frozen=True)
class CohortLayout:
    """The cohort's paths under the results folder `results_dir`."""

    results_dir: Path

    def __post_init__(self):
        object.__setattr__(self, "results_dir", Path(self.results_dir))

    @property
    def cohort_dir(self) -> Path:
        return self.results_dir / COHORT

    @property
    def summary_csv(self) -> Path:
        return self.cohort_dir / "summary.csv"

    @property
    def report_html(self) -> Path:
        return self.cohort_dir / "report.html"

    @property
    def log(self) -> Path:
        return self.results_dir / "logs" / "cohort.log"

    @property
    def benchmark(self) -> Path:
        return self.results_dir / "benchmarks" / "cohort.tsv"

    def patient(self, pid: str) -> ResultsLayout:
        return ResultsLayout.of(self.results_dir, pid)

    def patients(self, exclude: Path | None = None) -> list[str]:
        """Every patient folder present: not hidden, not the cohort's own folders (cohort/, and logs/ and
        benchmarks/, where its job's log and benchmark go), nor `exclude`."""
        skip = Path(exclude).resolve() if exclude is not None else None
        own = {COHORT, self.log.parent.name, self.benchmark.parent.name}
        return sorted(d.name for d in self.results_dir.iterdir()
                      if d.is_dir() and not d.name.startswith(".") and d.name not in own and d.resolve() != skip)


def job_name(stage: str, batch=None) -> str:
    """A job's name in logs/, benchmarks/ and status/: the stage, with `_<k>` for simulation batch k."""
    if _stage(stage) != "simulate":
        return stage
    if batch is None:
        raise ValueError("a simulation job's name needs its batch number")
    return f"simulate_{batch}"


def parse_job(job: str) -> tuple[str, int | None]:
    """(stage, batch) of a job name: 'check' -> ('check', None), 'simulate_2' -> ('simulate', 2)."""
    stage, _, batch = job.partition("_")
    _stage(stage)
    return stage, int(batch) if batch.isdigit() else None


def _stage(stage: str) -> str:
    if stage not in STAGES:
        raise ValueError(f"stage '{stage}'; accepted: {', '.join(STAGES)}")
    return stage
