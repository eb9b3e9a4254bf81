"""`cow-pipeline new-patient INPUT --out FOLDER`: a patient folder from one segmentation, ready to run.

The folder holds the input (copied), a documented patient.yaml whose defaults name no vessel, a README
giving the source of every default, and a Snakefile that runs the installed workflow on this one folder
(`cd FOLDER && snakemake --cores 2`,
results in FOLDER/results/<patient>/). Every input kind the geometry stage reads is accepted
(docs/geometry.md); a vessel table goes to `vessel_table:` and a network.json to `network_json:` (they
skip the geometry stage), everything else to `geometry:`.

The defaults: an input whose vessels can name their territories (a label map with TopCoW labels, an SWC
tree with territory codes, a vessel table or network.json with territory labels) gets flows that follow
each territory's demand (`demand:`, boundaries/demand.py) with the source pressure's shape in
`pressure.csv`; any other (a surface's or centerlines' V1, V2, ...) gets inflow by anatomy at every inlet
(`inlets_auto`, the shape in `inflow.csv`) and Windkessels at every outlet (`outlets_auto`). One baseline
scenario either way.

Everything is written into a temporary folder beside FOLDER and renamed onto it at the end: bad input
(a missing file, a kind no stage reads, a FOLDER that exists and is not empty) raises InputError and
leaves nothing behind.
"""

from __future__ import annotations

import os
import re
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import __version__, anatomy, workflow_snakefile
from .boundaries.demand import CAROTID_PRESSURE_CSV
from .physiology import population
from .errors import InputError
# the geometry stage's own tests of what a file is (geometry/__init__.py), so the two agree
from .geometry import _has_lines_only, _is_table
from .io.labelmap import is_labelmap_path, read_labelmap
from .io.swc import read_swc
from .io.network_json import read_network, read_network_spec
from .patient_folder import PATIENT_FILE

#: the bundled ICA waveform shape (its README: made by tools/make_ica_inflow.py after Kang 2023 5.2, 6.4)
WAVEFORM_SOURCE = Path("data") / "patients" / "kang2023_three_daughter" / "inflow_ica.csv"
WAVEFORM_FILE = "inflow.csv"
WAVEFORM_PERIOD_S = 1.1  # the bundled waveforms' period (their READMEs)
#: the source pressure's shape of a demand patient (boundaries/demand.py CAROTID_PRESSURE_CSV, Boileau et al. 2015)
PRESSURE_FILE = "pressure.csv"
#: Zarrinkoob et al. 2015: total cerebral blood flow, written out in ml/s so that patient.yaml shows it
TOTAL_ML_S = round(population.TOTAL_CEREBRAL_FLOW_ML_MIN / 60.0, 2)
#: TopCoW label ids of the territories' vessels (anatomy.TOPCOW_LABELS: the PCAs, MCAs and ACAs)
TERRITORY_LABEL_IDS = tuple(i for i, n in anatomy.TOPCOW_LABELS.items() if anatomy.territory_of(n))
#: an SWC tree's territory codes (BraVa: 2-7, docs/geometry.md "SWC"; 0 the trunks and the circle)
SWC_TERRITORY_CODES = (2, 3, 4, 5, 6, 7)
#: names the folder's own files take; an input file is never copied over one of them
RESERVED = (PATIENT_FILE, "README.md", "Snakefile", WAVEFORM_FILE, PRESSURE_FILE, "results")
# the folder name is the patient id: a path component of every result and of the workflow's shell commands
PATIENT_ID = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_.-]*$")
_UNSAFE = re.compile(r"[^A-Za-z0-9_.-]+")

SURFACE_SUFFIXES = (".stl", ".ply", ".obj")
POLYDATA_SUFFIXES = (".vtp", ".vtk")
TABLE_SUFFIXES = (".csv", ".tsv", ".txt")


@dataclass(frozen=True)
class InputKind:
    key: str  # the patient.yaml key that names it: geometry, vessel_table or network_json
    what: str  # for the README and the command's output


def input_kind(path: Path) -> InputKind:
    """What `path` is, as the geometry stage would read it (geometry.extract's order of tests)."""
    name = path.name.lower()
    if path.is_dir() and not any(path.glob("*.mrk.json")):
        raise InputError("the folder holds no *.mrk.json curve; accepted: a file, or a folder of 3D Slicer markups "
                         "curves", source=str(path))
    if path.is_dir() or name.endswith(".mrk.json"):
        return InputKind("geometry", "Slicer markups centerline curves (.mrk.json)")
    if path.stat().st_size == 0:
        raise InputError("the file is empty (0 bytes); accepted: a segmentation, centerline file or vessel table",
                         source=str(path))
    if is_labelmap_path(path):
        return InputKind("geometry", "a label map")
    if name.endswith(".json"):
        read_network(path)  # checked now: the folder must not be written around a broken network
        return InputKind("network_json", "a vessel network (network.json)")
    if name.endswith(".swc"):
        return InputKind("geometry", "SWC centerlines (a vessel tree)")
    if path.suffix.lower() in TABLE_SUFFIXES:
        if _is_table(path) == "vessel_table":
            read_network_spec(path, kind="vessel_table")
            return InputKind("vessel_table", "a vessel table")
        return InputKind("geometry", "a Slicer centerline properties table")
    if path.suffix.lower() in POLYDATA_SUFFIXES:
        if _has_lines_only(path):
            return InputKind("geometry", "centerlines (polylines with a radius array)")
        return InputKind("geometry", "a lumen surface")
    if path.suffix.lower() in SURFACE_SUFFIXES:
        return InputKind("geometry", "a lumen surface")
    raise InputError(f"unknown input kind '{path.suffix or path.name}'; accepted: a label map (.nii, .nii.gz, .nrrd, "
                     ".nhdr, .mha, .mhd), a surface (.stl, .vtp, .vtk, .ply, .obj), centerlines (.vtp, .vtk, .swc, "
                     "Slicer .mrk.json or a folder of them, a Slicer properties table .csv/.tsv), a network.json or "
                     "a vessel table (.csv; docs/geometry.md)", source=str(path))


def _detached_data(path: Path) -> list[Path]:
    """The data file a detached label-map header (.nhdr, .mhd) names: copied beside it, under its name."""
    if not path.name.lower().endswith((".nhdr", ".mhd")):
        return []
    key = "elementdatafile" if path.name.lower().endswith(".mhd") else "datafile"  # MetaImage; NRRD "data file:"
    for line in path.read_text(errors="replace").splitlines():
        k, sep, v = line.replace("=", ":", 1).partition(":")
        if sep and k.strip().lower().replace(" ", "") == key:
            v = v.strip()
            if v.upper() == "LOCAL":
                return []
            data = path.parent / v
            if " " in v or "%" in v or v.upper().startswith("LIST") or not data.is_file():
                raise InputError(f"the header's data file '{v}' is not one file beside it; accepted: a header naming "
                                 "one data file in its folder, or a single-file label map (.nrrd, .mha, .nii.gz)",
                                 source=str(path), field=k.strip())
            return [data]
    return []


def names_territories(path: Path, kind: InputKind) -> bool:
    """Whether the input's vessels can name the territories they feed (so that the default flows follow
    territory demand): a label map (TopCoW labels) or an SWC tree (territory codes) can; a vessel table or
    network.json can when a vessel's label or `territory` names one; a surface or centerlines cannot (their
    vessels are V1, V2, ... unless renamed)."""
    if kind.key == "geometry":
        if is_labelmap_path(path):  # a TopCoW map (a binary mask or other labels name no territory)
            lm = read_labelmap(path)
            return bool(lm.topcow and np.isin(lm.labels, TERRITORY_LABEL_IDS).any())
        if path.name.lower().endswith(".swc"):  # codes other than 0 and 1 (soma): the territory codes
            return bool(np.isin(read_swc(path).types, SWC_TERRITORY_CODES).any())
        return False
    spec = read_network_spec(path, kind=kind.key)
    return any(t for t in anatomy.vessel_territories(spec.vessels, spec.territory_record()).values())


def safe_name(name: str) -> str:
    """A file name usable unquoted in the workflow's shell commands: anything but letters, digits, '_', '.'
    and '-' becomes '_' (Slicer's "Centerline model.vtp" -> Centerline_model.vtp)."""
    return _UNSAFE.sub("_", name).lstrip(".") or "input"


def new_patient(input_path, out) -> Path:
    """Write the patient folder `out` for the segmentation (or table) `input_path`; return `out`."""
    src = Path(input_path)
    out = Path(out)
    if not src.exists():
        raise InputError("file not found; accepted: a segmentation, centerline file, network.json or vessel table",
                         source=str(src))
    pid = out.resolve().name
    if not PATIENT_ID.match(pid) or pid in ("cohort", "logs", "benchmarks"):
        raise InputError(f"the folder's name '{pid}' is the patient id; accepted: letters, digits, '_', '.', '-', "
                         "not starting with '.', and not 'cohort', 'logs' or 'benchmarks' (the results folder's own "
                         "folders)", source=str(out))
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise InputError("exists and is not an empty folder; accepted: a new folder name (nothing is overwritten)",
                         source=str(out))
    kind = input_kind(src)
    copied = safe_name(src.name)
    if copied in RESERVED:
        raise InputError(f"the input's name '{src.name}' is one the patient folder's own files take "
                         f"({', '.join(RESERVED)}); accepted: any other name (rename the file)", source=str(src))
    extra = _detached_data(src)
    snakefile = workflow_snakefile()  # the folder's Snakefile needs it: checked before anything is written
    demand = names_territories(src, kind)
    waveform = CAROTID_PRESSURE_CSV if demand else snakefile.parent / WAVEFORM_SOURCE
    if not waveform.is_file():
        raise InputError("the default waveform is missing from the installation", source=str(waveform))

    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
    try:
        os.chmod(tmp, 0o755)
        if src.is_dir():  # a folder of Slicer curves: the curves are what the geometry stage reads
            (tmp / copied).mkdir()
            for c in sorted(src.glob("*.mrk.json")):
                shutil.copy2(c, tmp / copied / c.name)
        else:
            shutil.copy2(src, tmp / copied)
            for f in extra:
                shutil.copy2(f, tmp / f.name)
        shutil.copy2(waveform, tmp / (PRESSURE_FILE if demand else WAVEFORM_FILE))
        (tmp / PATIENT_FILE).write_text(patient_yaml(pid, copied, kind, src.name, demand=demand))
        (tmp / "README.md").write_text(readme(pid, copied, kind, src, [f.name for f in extra], demand=demand))
        (tmp / "Snakefile").write_text(SNAKEFILE)
        if out.exists():
            out.rmdir()  # empty (checked above): the finished folder takes its place
        os.replace(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return out


DEFAULTS_IN_WORDS = {True: "flows that follow each territory's demand",
                     False: "inflow by anatomy at every inlet, automatic Windkessel outlets"}
REFERENCES_DEMAND = """\
  - "Zarrinkoob et al. 2015, J Cereb Blood Flow Metab 35:648 (total cerebral blood flow 717 ml/min; per side MCA 21 %, ACA 12 %, PCA 8 %)"
  - "Amin-Hanjani et al. 2015, J Cereb Blood Flow Metab 35:312 (the total falls 2.6 ml/min per year of age)"
  - "Boileau et al. 2015, Int J Numer Meth Biomed Eng 31:e02732 (carotid pressure waveform, benchmark 2)"
  - "Kang 2023 (UCLA dissertation), Table 5.1 (Windkessel R1 / (R1 + R2) = 0.49, R2 C = 0.97 s)"
  - "Olufsen et al. 2000, Ann Biomed Eng 28:1281 (wall stiffness fit; nu = 0.046 cm^2/s)"
"""
REFERENCES_ANATOMY = """\
  - "Zarrinkoob et al. 2015, J Cereb Blood Flow Metab 35:648 (total cerebral blood flow 717 ml/min; ICAs 72 %, vertebro-basilar 28 %)"
  - "Kang 2023 (UCLA dissertation), 5.2, 6.4 (ICA waveform shape) and Table 5.1 (Windkessel time constant R2 C = 0.97 s)"
  - "Alastruey et al. 2007, J Biomech 40:1794 (Windkessel R1 = rho c0 / A0)"
  - "Olufsen et al. 2000, Ann Biomed Eng 28:1281 (wall stiffness fit; nu = 0.046 cm^2/s)"
"""
BOUNDARIES_DEMAND = f"""\
# Flows that follow each territory's demand (docs/physiology.md, "Territory demand"). Every outlet belongs to
# a territory (the MCA, ACA or PCA of a side: from the labels, or a tree's territory codes); each territory
# draws its share of the total cerebral blood flow, 717 ml/min (Zarrinkoob et al. 2015: per side MCA 21 %, ACA
# 12 %, PCA 8 %), its outlets sharing it by Murray's law (r^3); a branch of the circle itself draws what a
# territory branch of its size draws; a territory outside the image draws nothing. The inlets (ICAs, basilar)
# are pressure sources with the shape of {PRESSURE_FILE} (a carotid pressure, Boileau et al. 2015), 93 mmHg
# mean at a trunk's inlet, behind the resistance of the arteries upstream: the inflow is what the
# territories draw. A piece the segmentation cut off from every territory carries no flow. Each outlet is a
# Windkessel sized on the solver's mean model (R1 = 0.49 of its resistance, Kang 2023 Table 5.1; R2 C = 1 s).
# Every key is optional; for example:
#   demand: {{age_years: 65, inlets: {{waveform_csv: {PRESSURE_FILE}, mean_pressure_mmHg: 100}}}}
#   demand: {{total_ml_s: 12.5, shares: {{R-MCA: 0.25, L-MCA: 0.25}}}}   # territories left out draw nothing
# Your own measurements go in a calibrate: block (docs/formats.md); they take precedence.
demand: {{inlets: {{waveform_csv: {PRESSURE_FILE}, period_s: {WAVEFORM_PERIOD_S}}}}}

"""
BOUNDARIES_ANATOMY = f"""\
# Inflow, by anatomy: a flow inlet at every inlet node of the network (no vessel named), each with the
# shape of {WAVEFORM_FILE} (one period of {WAVEFORM_PERIOD_S} s; only its shape is used) scaled to its mean flow.
# The inlets share total_ml_s = 717 ml/min (Zarrinkoob et al. 2015): 72 % to the internal carotids and
# 28 % to the vertebro-basilar inlets when both are there, else in proportion to the inlet areas. That
# total is a whole circle of Willis's inflow: for a part of it (one carotid bifurcation, one ICA) lower
# total_ml_s, or give flows_ml_s: {{<label or vessel>: ml/s}} for the inlets you know.
inlets_auto: {{waveform_csv: {WAVEFORM_FILE}, period_s: {WAVEFORM_PERIOD_S}, total_ml_s: {TOTAL_ML_S}}}

# Outlets: a three-element Windkessel at every other boundary node. Outlet k takes r_k^3 / sum r^3 of the
# inflow (Murray's law, flow_split_exponent 3) with R1 + R2 = (mean_pressure - drop_k - p_out) / q_k, drop_k
# the network's own mean pressure drop from the inlets to outlet k (pressure_at: inlets), so the inlets'
# mean pressure is about 85 mmHg over an outflow pressure of 10 mmHg and no vessel goes above it, however
# large the network; R1 = rho c0 / A0 of the outlet vessel (Alastruey et al. 2007); C = time_constant /
# (R1 + R2) (Kang 2023 Table 5.1: R2 C = 0.97 s). pressure_at: outlets puts every outlet at 85 mmHg instead.
outlets_auto: {{kind: windkessel3, mean_pressure_mmHg: 85, p_out_mmHg: 10, pressure_at: inlets, flow_split_exponent: 3,
               time_constant_s: 1.0}}

"""


def patient_yaml(pid: str, copied: str, kind: InputKind, original: str, *, demand: bool) -> str:
    network = {
        "geometry": ("# The network: the geometry stage turns this file into vessels, nodes and radii\n"
                     "# (results/<patient>/geometry/network.json, vessels.csv, qc.png; docs/geometry.md). Its options, all\n"
                     "# optional: geometry_options: {inlets: [R-ICA, L-ICA, BA] or [[x, y, z], ...] (LPS mm),\n"
                     "# names: {V1: CCA, ...}, implausible_radius: keep | median}. Without them the inlets are the\n"
                     "# ICA and basilar ends of a TopCoW label map, else the widest end of each separate system.\n"),
        "vessel_table": ("# The network: a vessel table (one row per vessel, mm; docs/formats.md). It skips the\n"
                         "# geometry stage; its inlets are the boundary nodes where a vessel starts.\n"),
        "network_json": ("# The network: a geometry stage's network.json (docs/contracts.md). It skips the geometry\n"
                         "# stage; its inlets are the boundary nodes where a vessel starts.\n"),
    }[kind.key]
    boundaries = BOUNDARIES_DEMAND if demand else BOUNDARIES_ANATOMY
    return f"""\
# patient.yaml written by `cow-pipeline new-patient` (cow_pipeline {__version__}) from {original}.
# Every value below is a default that names no vessel, so the folder runs as it is:
#   cd <this folder> && snakemake --cores 2      (results in results/{pid}/, report results/{pid}/report.html)
# Edit any block; docs/formats.md lists every key, docs/parameters.md every parameter with unit and default.
# README.md says where each default comes from.
patient: {pid}
description: >-
  {copied}: {kind.what}, with the pipeline's defaults: {DEFAULTS_IN_WORDS[demand]}, one baseline
  scenario.
references:
{REFERENCES_DEMAND if demand else REFERENCES_ANATOMY}
{network}{kind.key}: {copied}

# Blood: density and viscosity (nu = mu / rho = 0.046 cm^2/s, Olufsen et al. 2000).
blood: {{density_g_cm3: 1.06, viscosity_g_cm_s: 0.0488}}
# Wall: Olufsen's tube law with the stiffness fit E h / r0 = k1 exp(k2 r0) + k3 (Olufsen et al. 2000);
# friction: the boundary-layer velocity profile (Kang 2023 (2.7)-(2.9)).
wall: {{law: olufsen, stiffness: olufsen_fit}}
friction: {{profile: boundary_layer}}

{boundaries}# Solver: grid spacing 1 mm (the thesis's dz = 0.1 cm), the time step from the CFL bound; runs to the
# periodic state (settings.py: every option, docs/parameters.md).
solver: {{dz_cm: 0.1}}

# Scenarios: one per case. Add stenoses, outlet changes or sweeps here (docs/formats.md), e.g.
#   - {{name: r_mca_50, stenoses: [{{vessel: R-MCA, at: inlet, area_reduction: 0.5, length_fraction: 0.25}}]}}
scenarios:
  - {{name: baseline, description: "the anatomy as given, with the default boundary conditions"}}
"""


SOURCES_ANATOMY = f"""\
* **Inflow shape** (`{WAVEFORM_FILE}`): a copy of the bundled `data/patients/kang2023_three_daughter/inflow_ica.csv`,
  made by `tools/make_ica_inflow.py`. Kang 2023 (UCLA dissertation, 5.2 and 6.4) scales an ICA waveform of
  Reymond et al. 2009 that it describes as a sharp systolic peak followed by a smaller second peak at the
  start of diastole; no digitised copy is public, so the file is a smooth waveform of that shape (two
  periodic Gaussian peaks on a falling diastolic baseline), period {WAVEFORM_PERIOD_S} s, pulsatility index about 1.
  Its own mean (5.18 ml/s, Tanaka et al. 2006, AJNR 27:1770) is not used: `inlets_auto` scales the shape
  to each inlet's mean flow. The basilar and vertebral inlets get the same shape (no separate one is bundled).
* **Inflow means** (`inlets_auto`): a total of 717 ml/min = {TOTAL_ML_S} ml/s, the total cerebral blood flow
  Zarrinkoob et al. 2015 (J Cereb Blood Flow Metab 35:648; phase-contrast MRI, 49 healthy elderly subjects)
  measured; the internal carotids take 72 % and the vertebro-basilar system 28 % of it when the network
  has inlets of both, and within a class (or when the inlets carry no such label, as a surface's `V1`) the
  inlets share in proportion to their area (equal mean velocity). A label in pieces (a gap in a label map)
  gives each piece the label's flow. The inlets are the nodes where the network's vessels start: for a
  segmentation the geometry stage's choice (docs/geometry.md: the ICA and basilar ends of a TopCoW label
  map, else the widest end of each separate system). The total is that of a whole circle of Willis: a
  model of one part of it (a carotid bifurcation, one ICA) should lower `total_ml_s` or give `flows_ml_s`.
* **Outlets** (`outlets_auto`): a three-element Windkessel at every outlet; outlet k takes r_k^3 / sum r^3
  of the inflow (Murray's law), R1 + R2 = (85 mmHg - drop_k - 10 mmHg) / q_k with drop_k the network's own
  steady pressure drop from the inlets to it (`pressure_at: inlets`: a mean arterial pressure of about
  85 mmHg where blood enters, outflow pressure 10 mmHg; a whole-brain tree's own resistance then lowers
  the pressures along it instead of raising those upstream; docs/formats.md), R1 = rho c0 / A0 of the
  outlet vessel (Alastruey et al. 2007, J Biomech 40:1794), C = 1 s / (R1 + R2) (the thesis's MCA
  Windkessel, Kang 2023 Table 5.1, has R2 C = 0.97 s).
"""
SOURCES_DEMAND = f"""\
* **Flows that follow demand** (`demand:`; docs/physiology.md, "Territory demand"): every outlet belongs to a
  territory, from the vessel's label (TopCoW: R-MCA; R-ACA, R-A1, R-A2; R-PCA, R-P1, R-P2) or a whole-brain
  tree's territory codes. Territory T draws its share s_T of the total cerebral blood flow Q = 717 ml/min =
  {TOTAL_ML_S} ml/s (Zarrinkoob et al. 2015, J Cereb Blood Flow Metab 35:648; phase-contrast MRI of 94 healthy
  adults: per side MCA 21 %, ACA 12 %, PCA 8 %; the other 18 % leaves the carotids and the basilar before
  them); its outlets share it in proportion to r^3 (Murray's law). `age_years` gives Q = 717 - 2.6 (age -
  47) ml/min (the cohort's mean age 47; -2.6 ml/min per year: Amin-Hanjani et al. 2015, J Cereb Blood Flow
  Metab 35:312). A branch with no territory (a cerebellar artery of a tree) draws what a territory branch
  of its radius draws; a territory not in the image draws nothing, and the report says which are missing.
* **Inlets**: a pressure source at every inflow trunk (ICA, basilar, vertebral): the shape of
  `{PRESSURE_FILE}`, the 3-D reference pressure in the common carotid of Boileau et al. 2015's benchmark 2
  (Int J Numer Meth Biomed Eng 31:e02732; 82-125 mmHg, period 1.1 s), scaled to a mean of 98 mmHg, behind
  a resistance that drops 5 mmHg at the trunk's Murray share (r^3) of the demand: a trunk carrying it has
  its inlet at 93 mmHg, the mean arterial pressure of 120/80 mmHg. So the inflow is what the territories
  draw, and each trunk carries what the network lets it. A piece of a trunk that the segmentation cut off
  from every territory (a gap in a label) has closed ends and carries no flow.
* **Outlets**: a three-element Windkessel at every outlet with R1 + R2 sized on the solver's own mean model
  so that the outlet draws its demand (over an outflow pressure of 10 mmHg); R1 = 0.49 (R1 + R2) (Kang 2023
  Table 5.1: MCA 0.485, ACA and PComm 0.52; it gives the healthy MCA pulsatility index of 0.8-0.9),
  C = 1 s / (R1 + R2) (R2 C = 0.97 s in Table 5.1). An outlet whose mean pressure would fall below 60 mmHg
  at its demand (the lower limit of autoregulation) is held at its fully dilated resistance, draws less,
  and the report names the vessel that limits it with its radius and the radius it would need.
"""


def readme(pid: str, copied: str, kind: InputKind, src: Path, data_files=(), *, demand: bool) -> str:
    copy_note = (f"the `*.mrk.json` curves of the folder `{src.resolve()}`, copied into `{copied}/`" if src.is_dir()
                 else f"`{src.resolve()}`, copied" + (f" (renamed from `{src.name}`: the workflow's commands take plain names)"
                                            if copied != src.name else ""))
    copy_note += "".join(f"; its data file `{f}` beside it" for f in data_files)
    waveform = (f"* `{PRESSURE_FILE}`: the source pressure's shape at the inlets (a carotid pressure)." if demand
                else f"* `{WAVEFORM_FILE}`: the default inflow waveform shape.")
    return f"""\
# {pid}

A patient folder written by `cow-pipeline new-patient` (cow_pipeline {__version__}).

* `{copied}`: {kind.what}; {copy_note}. patient.yaml names it under `{kind.key}:`.
* `patient.yaml`: the simulation set-up, every block commented; the defaults below name no vessel.
{waveform}
* `Snakefile`: runs this folder with the installed cow_pipeline workflow (a Snakemake module; nothing of the
  workflow is copied here). `snakemake --cores 2` in this folder writes `results/{pid}/` (geometry, cases,
  simulations, analysis, `report.html`) and `results/cohort/`. It needs `cow_pipeline` installed editable
  (`pip install -e <checkout>`) or `COW_PIPELINE_SNAKEFILE=<checkout>/Snakefile` (docs/contracts.md).
  From the project's own workflow the folder is one patient among the others in `patients_dir`.

This README, the Snakefile, `*.log` files and anything hidden are not inputs: editing them reruns nothing
(`provenance.json` lists the inputs with their SHA-256).

## Where each default comes from
{SOURCES_DEMAND if demand else SOURCES_ANATOMY}* **Blood**: rho = 1.06 g/cm^3 (Kang 2023), mu = 0.0488 g/(cm s), i.e. nu = 0.046 cm^2/s (Olufsen et al.
  2000, Ann Biomed Eng 28:1281). **Wall**: Olufsen's law and stiffness fit (Olufsen et al. 2000).
  **Friction**: the boundary-layer profile (Kang 2023 (2.7)-(2.9)).
* **Solver**: dz = 0.1 cm (Kang 2023 5.5), the time step from the CFL bound, run to the periodic state.
* **Scenario**: one, `baseline`: the anatomy as given.
"""


SNAKEFILE = '''\
# This patient folder's workflow: `snakemake --cores 2` here runs the installed cow_pipeline workflow on this
# folder alone (config patient_dir: the folder is the patient, its name the patient id) and writes the
# results into it: results/<patient>/report.html and the rest as docs/contracts.md lists, results/cohort/.
# The workflow is used as a Snakemake module from where cow_pipeline is installed
# (cow_pipeline.workflow_snakefile()), so nothing of it is copied here. `--config key=value` overrides the
# module's configuration (workflow/schemas/config.schema.yaml), e.g. --config scenarios='[baseline]'.
from cow_pipeline import workflow_snakefile


# results/ is this folder's even when snakemake is started elsewhere (snakemake -s <folder>/Snakefile)
workdir: workflow.basedir


module cow:
    snakefile: str(workflow_snakefile())
    config: {"patient_dir": ".", "results_dir": "results", **config}


use rule * from cow


# a module's onsuccess/onerror handlers are not run by Snakemake: these run the workflow's (one line per
# patient at the end; the report of what failed)
onsuccess:
    cow.onsuccess()


onerror:
    cow.onerror()
'''
