"""`cow-pipeline new-patient INPUT --out FOLDER`, then `snakemake --cores 2` inside FOLDER with no edit: each
input kind the geometry stage reads runs through the workflow to a report, with the inflow the defaults
promise; bad input stops with exit status 2 and writes nothing.

The expected inflow comes from outside the code: 717 ml/min of total cerebral blood flow, 72 % of it
through the internal carotids and 28 % through the vertebro-basilar system (Zarrinkoob et al. 2015, J Cereb
Blood Flow Metab 35:648); the labels at the inlets are the TopCoW classes of the label map.
"""

from __future__ import annotations

import hashlib
import json
import re
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from cow_pipeline.boundaries.demand import CAROTID_PRESSURE_CSV

from .conftest import PATIENTS, ROOT, SNAKEMAKE

pytestmark = pytest.mark.skipif(not SNAKEMAKE.exists(), reason="snakemake is not installed in this environment")

TOTAL_ML_S = 717.0 / 60.0  # Zarrinkoob et al. 2015
ICA_SHARE = 0.72
WAVEFORM = PATIENTS / "kang2023_three_daughter" / "inflow_ica.csv"
GEOMETRY_DATA = ROOT / "tests" / "data" / "geometry"

# kind -> (input, the inlet labels the network must have: TopCoW classes, or one unlabelled inlet)
#: the kinds whose vessels name their territories get flows that follow demand, the others inflow by anatomy
DEMAND_KINDS = {"labelmap", "vessel_table"}
KINDS = {
    "labelmap": (PATIENTS / "topcow_ct_roi_003" / "topcow_ct_roi_003.nii.gz", {"R-ICA", "L-ICA", "BA"}),
    "surface": (PATIENTS / "vmtk_carotid_surface" / "carotid_surface.stl", None),
    "vessel_table": (PATIENTS / "kang2023_two_daughter" / "vessels.csv", {"R-ICA"}),
    "centerlines": (GEOMETRY_DATA / "aorta-centerline-branches.vtp", None),
    "markups": ("markups", None),  # Slicer curves, a folder of .mrk.json written from the VMTK centerlines
    "swc": ("tree.swc", None),  # a synthetic Y-shaped tree
}


def cow(*args, cwd=None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "cow_pipeline", *map(str, args)], capture_output=True, text=True,
                          timeout=300, cwd=cwd)


def snakemake_in(folder: Path, *args, timeout: float = 600) -> subprocess.CompletedProcess:
    """Snakemake as a user runs it in the patient folder: no --snakefile, no --directory."""
    return subprocess.run([str(SNAKEMAKE), *args], capture_output=True, text=True, timeout=timeout, cwd=folder)


def write_markups(folder: Path) -> Path:
    """The VMTK carotid centerlines as 3D Slicer curve markups (RAS, with a Radius measurement)."""
    from cow_pipeline.io.centerlines import read_centerline_polydata

    folder.mkdir()
    for i, pth in enumerate(read_centerline_polydata(GEOMETRY_DATA / "aorta-centerline-branches.vtp")):
        ras = pth.xyz.copy()
        ras[:, :2] *= -1
        d = {"markups": [{"type": "Curve", "coordinateSystem": "RAS",
                          "controlPoints": [{"id": str(k + 1), "position": list(map(float, x))}
                                            for k, x in enumerate(ras)],
                          "measurements": [{"name": "Radius", "enabled": False,
                                            "controlPointValues": list(map(float, pth.r))}]}]}
        (folder / f"Centerline curve ({i}).mrk.json").write_text(json.dumps(d))
    return folder


def write_swc(path: Path) -> Path:
    """A trunk 30 mm long (r 1.5 mm) rising in +z (superior, LPS) into two 25 mm branches (r 1.0 mm),
    points every 5 mm; `n type x y z r parent`, mm."""
    rows, n = [], 0

    def add(xyz, r, parent):
        nonlocal n
        n += 1
        rows.append(f"{n} 0 {xyz[0]:.3f} {xyz[1]:.3f} {xyz[2]:.3f} {r} {parent}")
        return n

    last = -1
    for k in range(7):
        last = add((0.0, 0.0, 5.0 * k), 1.5, last)
    fork = last
    for side in (-1, 1):
        p = fork
        for k in range(1, 6):
            p = add((side * 3.0 * k, 0.0, 30.0 + 4.0 * k), 1.0, p)
    path.write_text("# synthetic tree for tests/workflow/test_new_patient.py\n" + "\n".join(rows) + "\n")
    return path


def reads_swc() -> bool:
    from cow_pipeline.errors import InputError
    from cow_pipeline.geometry import extract

    import tempfile

    with tempfile.TemporaryDirectory() as d:
        try:
            extract(write_swc(Path(d) / "probe.swc"))
        except InputError:
            return False
    return True


def input_of(kind: str, tmp: Path) -> Path:
    src = KINDS[kind][0]
    if kind == "markups":
        return write_markups(tmp / "Slicer curves")
    if kind == "swc":
        if not reads_swc():
            pytest.skip("the geometry stage does not read SWC yet")
        return write_swc(tmp / "tree.swc")
    return src


@pytest.fixture(scope="module", params=sorted(KINDS))
def run(request, tmp_path_factory):
    """new-patient on one input kind, then `snakemake --cores 2` in the folder: (kind, input, folder, process)."""
    kind = request.param
    tmp = tmp_path_factory.mktemp(kind)
    src = input_of(kind, tmp)
    folder = tmp / f"p_{kind}"
    made = cow("new-patient", src, "--out", folder)
    assert made.returncode == 0, made.stderr
    proc = snakemake_in(folder, "--cores", "2")
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return kind, src, folder, proc


def vessels_of(folder: Path, pid: str) -> list[dict]:
    """The vessels of the case that ran."""
    return json.loads((folder / "results" / pid / "sim" / "baseline" / "case.json").read_text())["vessels"]


def test_the_folder_runs_to_a_report_naming_its_vessels(run):
    kind, src, folder, proc = run
    pid = folder.name
    res = folder / "results" / pid
    html = (res / "report.html").read_text()
    vessels = vessels_of(folder, pid)
    names = [v["name"] for v in vessels]
    if kind == "vessel_table":
        assert names == [line.split(",")[0] for line in src.read_text().splitlines()[1:]]
    else:
        net = json.loads((res / "geometry" / "network.json").read_text())
        assert names == [v["name"] for v in net["vessels"]] and len(names) >= 3
    for name in names:
        assert re.search(rf">\s*{re.escape(name)}\s*<", html), f"{name} not in the report"
    summary = json.loads((res / "sim" / "baseline" / "summary.json").read_text())
    assert summary["converged"]
    assert f"{pid}: 1 case(s) simulated, 0 failed; report results/{pid}/report.html" in proc.stdout + proc.stderr


def check_inflow_drawn_by_the_territories(kind, folder):
    """A folder whose vessels name their territories (a TopCoW label map, the thesis's labelled table): each
    territory draws Zarrinkoob et al. 2015's share of 717 ml/min (per side MCA 21 %, ACA 12 %, PCA 8 %) and
    the pressure sources at the trunks supply the sum, within 1 % in the periodic state."""
    pid = folder.name
    summary = json.loads((folder / "results" / pid / "sim" / "baseline" / "summary.json").read_text())
    case = json.loads((folder / "results" / pid / "sim" / "baseline" / "case.json").read_text())
    share = {"MCA": 0.21, "ACA": 0.12, "PCA": 0.08}
    present = [t["territory"] for t in case["metadata"]["demand"]["territories"] if t["outlets"]]
    want = sum(share[t[2:]] for t in present) * TOTAL_ML_S
    inflow = -sum(b["q_mean_out_ml_s"] for b in summary["boundaries"].values() if b["kind"] == "pressure_source")
    assert inflow == pytest.approx(want, rel=0.01)
    every = sorted(f"{side}-{a}" for side in "RL" for a in share)
    assert sorted(present) == (["R-ACA", "R-MCA"] if kind == "vessel_table" else every)


def test_the_inflow_follows_the_folders_default(run):
    """Flows that follow demand where the vessels name their territories, else Zarrinkoob's total shared by
    anatomy (72 % through the carotids) at the inlets."""
    kind, _, folder, _ = run
    if kind in DEMAND_KINDS:
        check_inflow_drawn_by_the_territories(kind, folder)
        return
    pid = folder.name
    summary = json.loads((folder / "results" / pid / "sim" / "baseline" / "summary.json").read_text())
    vessels = vessels_of(folder, pid)
    label_at = {v["from"]: v.get("label") or v["name"] for v in vessels}
    bounds = summary["boundaries"]
    inflow = {n: -b["q_mean_out_ml_s"] for n, b in bounds.items() if b["kind"] == "flow"}
    # a label in pieces (R-ICA-1, R-ICA-2 of one ICA) carries one label's flow at each piece: count it once
    per_label: dict[str, set] = {}
    for n, q in inflow.items():
        per_label.setdefault(label_at[n], set()).add(round(q, 6))
    assert all(len(qs) == 1 for qs in per_label.values()), per_label
    q = {label: qs.pop() for label, qs in per_label.items()}
    expected_labels = KINDS[kind][1]
    if expected_labels is not None:
        assert set(q) == expected_labels
    else:
        assert len(q) == 1  # one inlet (the widest end), the whole total
    assert sum(q.values()) == pytest.approx(TOTAL_ML_S, rel=1e-6)
    if {"BA"} < set(q):
        assert q["R-ICA"] + q["L-ICA"] == pytest.approx(ICA_SHARE * TOTAL_ML_S, rel=1e-6)
        assert q["BA"] == pytest.approx((1 - ICA_SHARE) * TOTAL_ML_S, rel=1e-6)
    # what enters leaves through the automatic outlets (the periodic state conserves mass)
    outflow = sum(b["q_mean_out_ml_s"] for b in bounds.values() if b["kind"] != "flow")
    assert outflow == pytest.approx(sum(inflow.values()), rel=1e-3)


def test_the_folder_holds_the_input_the_waveform_and_documented_defaults(run):
    kind, src, folder, _ = run
    p = yaml.safe_load((folder / "patient.yaml").read_text())
    key = {"vessel_table": "vessel_table"}.get(kind, "geometry")
    copied = folder / p[key]
    if src.is_dir():
        assert sorted(f.name for f in copied.iterdir()) == sorted(f.name for f in src.glob("*.mrk.json"))
        assert copied.name == "Slicer_curves"  # a plain name: the workflow's commands take it unquoted
    else:
        assert copied.read_bytes() == src.read_bytes()
    readme = (folder / "README.md").read_text()
    if kind in DEMAND_KINDS:
        assert (folder / "pressure.csv").read_bytes() == CAROTID_PRESSURE_CSV.read_bytes()
        assert p["demand"] == {"inlets": {"waveform_csv": "pressure.csv", "period_s": 1.1}}
        blocks = ("demand",)
        sources = ("Zarrinkoob et al. 2015", "717 ml/min", "Boileau et al. 2015", "Amin-Hanjani et al. 2015",
                   "Kang 2023", "Table 5.1", "Olufsen et al. 2000")
    else:
        assert (folder / "inflow.csv").read_bytes() == WAVEFORM.read_bytes()
        assert p["inlets_auto"]["waveform_csv"] == "inflow.csv" and p["inlets_auto"]["period_s"] == 1.1
        assert p["outlets_auto"] == {"kind": "windkessel3", "mean_pressure_mmHg": 85, "p_out_mmHg": 10,
                                     "pressure_at": "inlets", "flow_split_exponent": 3, "time_constant_s": 1.0}
        blocks = ("inlets_auto", "outlets_auto")
        sources = ("Zarrinkoob et al. 2015", "717 ml/min", "kang2023_three_daughter/inflow_ica.csv",
                   "tools/make_ica_inflow.py", "Reymond et al. 2009", "Alastruey et al. 2007", "Olufsen et al. 2000")
    assert [s["name"] for s in p["scenarios"]] == ["baseline"] and "inlets" not in p and "outlets" not in p
    lines = (folder / "patient.yaml").read_text().splitlines()
    for k in (key, "blood", "wall", *blocks, "solver", "scenarios"):  # each block explained
        i = next(i for i, line in enumerate(lines) if line.startswith(f"{k}:"))
        assert lines[i - 1].startswith("# "), k
    for source in sources:
        assert source in readme, source


def test_a_second_run_does_nothing_and_only_the_inputs_are_hashed(run):
    kind, src, folder, _ = run
    pid = folder.name
    dry = snakemake_in(folder, "--dry-run")
    assert dry.returncode == 0 and "Nothing to be done" in dry.stdout + dry.stderr, dry.stdout[-2000:]
    prov = json.loads((folder / "results" / pid / "provenance.json").read_text())
    # paths as the workflow gives them, relative to the folder it runs in (the patient folder)
    hashed = {(folder / i["path"]).resolve().relative_to(folder.resolve()).as_posix(): i["sha256"]
              for i in prov["inputs"]}
    p = yaml.safe_load((folder / "patient.yaml").read_text())
    name = p.get("geometry") or p.get("vessel_table")
    inputs = [f"{name}/{f.name}" for f in src.glob("*.mrk.json")] if src.is_dir() else [name]
    waveform = "pressure.csv" if kind in DEMAND_KINDS else "inflow.csv"
    assert sorted(hashed) == sorted(["patient.yaml", waveform, *inputs])  # no Snakefile, README, results/
    assert all(hashed[f] == hashlib.sha256((folder / f).read_bytes()).hexdigest() for f in hashed)
    # editing what is not an input reruns nothing
    (folder / "README.md").write_text((folder / "README.md").read_text() + "\nnotes\n")
    (folder / "run.log").write_text("a user's log of the run\n")
    dry = snakemake_in(folder, "--dry-run")
    assert "Nothing to be done" in dry.stdout + dry.stderr, dry.stdout[-2000:]


# ------------------------------------------------------------------------------------------------ bad input
def nothing_written(parent: Path, before: set) -> bool:
    return {p.name for p in parent.iterdir()} == before


@pytest.mark.parametrize("case", ["missing", "unknown_kind", "empty_file", "bad_table", "no_curves", "bad_name",
                                  "not_empty"])
def test_bad_input_exits_2_naming_it_and_writes_nothing(tmp_path, case):
    out = tmp_path / "patient"
    src = PATIENTS / "kang2023_two_daughter" / "vessels.csv"
    words = []
    if case == "missing":
        src, words = tmp_path / "scan.nii.gz", ["scan.nii.gz", "file not found", "accepted:"]
    elif case == "unknown_kind":
        src = tmp_path / "scan.docx"
        src.write_text("not an image")
        words = ["scan.docx", "unknown input kind '.docx'", "accepted:", ".nii.gz", ".stl", ".swc", "vessel table"]
    elif case == "empty_file":
        src = tmp_path / "lumen.stl"
        src.write_bytes(b"")
        words = ["lumen.stl", "empty"]
    elif case == "bad_table":
        src = tmp_path / "vessels.csv"
        src.write_text("name,from,to,length_mm,r_proximal_mm\nICA,a,b,50,-2\n")
        words = ["vessels.csv", "r_proximal_mm", "positive"]
    elif case == "no_curves":
        src = tmp_path / "Slicer scene"
        src.mkdir()
        (src / "scene.mrml").write_text("<MRML></MRML>\n")
        words = ["Slicer scene", "no *.mrk.json curve", "accepted:"]
    elif case == "bad_name":
        out = tmp_path / "cohort"
        words = ["cohort", "patient id", "accepted:"]
    elif case == "not_empty":
        out.mkdir()
        (out / "notes.txt").write_text("mine\n")
        words = [str(out), "not an empty folder", "accepted:"]
    before = {p.name for p in tmp_path.iterdir()}
    proc = cow("new-patient", src, "--out", out)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    msg = proc.stderr.strip()
    assert msg.startswith("cow-pipeline new-patient: bad input: ") and "Traceback" not in msg and len(msg.splitlines()) == 1
    for w in words:
        assert w in msg, msg
    assert nothing_written(tmp_path, before)  # no folder, no temporary left beside it
    if case == "not_empty":
        assert [p.name for p in out.iterdir()] == ["notes.txt"]


def test_an_existing_empty_folder_is_filled(tmp_path):
    out = tmp_path / "p1"
    out.mkdir()
    proc = cow("new-patient", PATIENTS / "kang2023_two_daughter" / "vessels.csv", "--out", out)
    assert proc.returncode == 0, proc.stderr
    # the thesis table's labels name its territories (R-MCA, R-ACA): flows that follow demand
    assert sorted(p.name for p in out.iterdir()) == ["README.md", "Snakefile", "patient.yaml", "pressure.csv",
                                                     "vessels.csv"]
    assert [p.name for p in tmp_path.iterdir()] == ["p1"]


def test_a_folder_made_inside_patients_dir_runs_with_the_cohort(tmp_path):
    """The project-level workflow takes a new-patient folder as one more patient (its Snakefile unused)."""
    from .conftest import make_cohort, planned_jobs

    wd = make_cohort(tmp_path, {"kang": "kang2023_two_daughter"}, scenarios=[])
    proc = cow("new-patient", PATIENTS / "kang2023_two_daughter" / "vessels.csv", "--out", wd / "patients" / "fresh")
    assert proc.returncode == 0, proc.stderr
    jobs = planned_jobs(wd)
    assert ("report", "fresh") in jobs and ("report", "kang") in jobs and ("cohort", None) in jobs


@pytest.mark.parametrize("suffix, data", [(".mhd", ".zraw"), (".nhdr", ".raw.gz")])
def test_a_detached_label_map_header_is_copied_with_its_data_file(tmp_path, suffix, data):
    import numpy as np
    import SimpleITK as sitk

    from cow_pipeline.io.labelmap import read_labelmap

    original = PATIENTS / "topcow_ct_roi_003" / "topcow_ct_roi_003.nii.gz"
    header = tmp_path / "scans" / f"ct{suffix}"
    header.parent.mkdir()
    sitk.WriteImage(sitk.ReadImage(str(original)), str(header), True)
    proc = cow("new-patient", header, "--out", tmp_path / "p")
    assert proc.returncode == 0, proc.stderr
    assert sorted(p.name for p in (tmp_path / "p").iterdir()) == sorted(
        ["README.md", "Snakefile", "patient.yaml", "pressure.csv", f"ct{suffix}", f"ct{data}"])
    copy, ref = read_labelmap(tmp_path / "p" / f"ct{suffix}"), read_labelmap(original)
    assert np.array_equal(copy.labels, ref.labels)
    assert np.allclose(copy.spacing, ref.spacing) and np.allclose(copy.origin, ref.origin)
    assert np.allclose(copy.direction, ref.direction)


def test_input_files_are_the_patients_and_not_the_runs(tmp_path):
    """A patient folder run on its own holds its results and Snakemake's state: neither is an input."""
    from cow_pipeline.patient_folder import input_files

    folder = tmp_path / "p"
    (folder / "curves").mkdir(parents=True)
    for name in ("patient.yaml", "inflow.csv", "Snakefile", "README.md", "run.log", ".hidden", "curves/a.mrk.json",
                 "curves/.b.mrk.json", "results/p/provenance.json", ".snakemake/log/x.log", "other/notes.txt"):
        (folder / name).parent.mkdir(parents=True, exist_ok=True)
        (folder / name).write_text("geometry: curves\n" if name == "patient.yaml" else "x\n")
    assert [p.relative_to(folder).as_posix() for p in input_files(folder)] == [
        "curves/a.mrk.json", "inflow.csv", "patient.yaml"]
    (folder / "patient.yaml").write_text("geometry: ..\n")  # a geometry outside the folder names no sub-folder
    assert [p.name for p in input_files(folder)] == ["inflow.csv", "patient.yaml"]


def test_without_the_workflow_nothing_is_written(tmp_path):
    import os

    env = {**os.environ, "COW_PIPELINE_SNAKEFILE": str(tmp_path / "nowhere" / "Snakefile")}
    proc = subprocess.run([sys.executable, "-m", "cow_pipeline", "new-patient",
                           str(PATIENTS / "kang2023_two_daughter" / "vessels.csv"), "--out", str(tmp_path / "p")],
                          capture_output=True, text=True, timeout=120, env=env)
    assert proc.returncode == 2
    assert "COW_PIPELINE_SNAKEFILE" in proc.stderr and "pip install -e" in proc.stderr
    assert [p.name for p in tmp_path.iterdir()] == []
