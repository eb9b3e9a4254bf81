"""Healthy-adult reference bands of the circle of Willis's named vessels: the mean flow [ml/s] and the
peak speed [cm/s] a healthy adult's vessel of each class has, the check of a model's vessel against them,
the allowances the circle's common variants call for, and the likely cause when a vessel is outside.
docs/physiology.md tabulates every band with its sources.

Quantities (metrics.csv columns, analysis/metrics.py): `q_mean_ml_s`, the vessel's mean flow over the
cycle at its midpoint; `u_peak_cm_s`, its largest cross-sectional mean speed |q| / A over the cycle and
along the vessel.

Sources (every number below is one of theirs, converted as said where it is declared):

* Zarrinkoob L, Ambarki K, Wahlin A, Birgander R, Eklund A, Malm J. Blood flow distribution in cerebral
  arteries. J Cereb Blood Flow Metab 2015;35:648-654 (n = 94; 49 young, mean 25 y, 45 elderly, mean 71 y;
  2-D phase-contrast MRI): total cerebral blood flow 717 +- 123 ml/min; per side MCA 21 %, ACA 12 %
  (distal ACA 4 %), PCA 8 %, ophthalmic 2 %; basilar 20 %; the ICAs together 72 %, vertebro-basilar 28 %.
* Buijs PC, Krabbe-Hartkamp MJ, Bakker CJ, et al. Effect of age on cerebral blood flow: measurement with
  ungated two-dimensional phase-contrast MR angiography in 250 adults. Radiology 1998;209:667-674: total
  616 +- 143 ml/min; right ICA / left ICA / basilar 41 / 40 / 19 %.
* Enzmann DR, Ross MR, Marks MP, Pelc NJ. Blood flow in major cerebral arteries measured by phase-contrast
  cine MR. AJNR 1994;15:123-129 (n = 10): per cardiac cycle carotid 4.8 +- 0.4 ml, basilar 2.4 +- 0.2, MCA
  1.8 +- 0.2, distal ACA 0.6 +- 0.1, PCA 0.8 +- 0.1.
* MacDonald ME, Frayne R. Phase contrast MR imaging measurements of blood flow in healthy human cerebral
  vessel segments. Physiol Meas 2015;36:1517-1527 (n = 30, 26 segments): AComm 0.41 +- 0.58 ml/s (peak
  velocity 5.2 +- 7.1 cm/s); left ICA 7.6 +- 1.7 ml/s (73 +- 23 cm/s).
* Aaslid R, Markwalder TM, Nornes H. Noninvasive transcranial Doppler ultrasound recording of flow
  velocity in basal cerebral arteries. J Neurosurg 1982;57:769-774: time-averaged mean of the spectral
  maximum, MCA 62 +- 12, ACA 51 +- 12, PCA 44 +- 11 cm/s; basilar about 40 cm/s; the peak systolic
  velocity is about 1.5 times this mean.
* Amin-Hanjani S, Du X, Pandey DK, Thulborn KR, Charbel FT. Effect of age and vascular anatomy on blood
  flow in major cerebral vessels. J Cereb Blood Flow Metab 2015;35:312-318 (n = 325, 18-84 y, PC-MRA):
  total flow falls 2.6 ml/min per year; basilar flow is lower with one or two fetal PCAs; ICA flow is
  higher with a fetal PCA and lower with a hypoplastic ACA (the fetal-PCA allowances below).

How a band is made (`Measurement`, `_band`): each published mean m with its between-subject standard
deviation s gives the interval m +- N_SD s (95 % of a normal population); a band is the envelope of its
class's intervals over the sources (studies differ in method, age and the site along the vessel, and the
band should hold a healthy adult of any of them). A mean published without a spread (a share of the total
flow, the basilar's TCD velocity) is given s = RELATIVE_SD m. Intervals are cut at zero.

Allowances (`vessel_bands`): a hypoplastic A1 or P1 (radius below HYPOPLASTIC_RADIUS_CM) may carry almost
nothing; a fetal-type PCA (a PComm with no P1 beside it, or a P1 narrower than its PComm) takes the PCA's
flow through the PComm, its P1 may carry nearly nothing, its ICA more and the basilar less (Amin-Hanjani);
a missing A1 (an A2 and the AComm but no A1 on that side) makes the AComm carry that side's whole ACA flow
and the other A1 both sides'.
"""

from __future__ import annotations

import re
from collections import Counter
from dataclasses import dataclass, replace
from typing import Iterable, Mapping

from ..anatomy import canonical_label, side_of
from ..errors import InputError
from .population import INFLOW_SHARES, TERRITORY_SHARES, TOTAL_CEREBRAL_FLOW_ML_MIN

#: the quantities checked (metrics.csv columns) and their units
FLOW = "q_mean_ml_s"
SPEED = "u_peak_cm_s"
QUANTITY_UNITS = {FLOW: "ml/s", SPEED: "cm/s"}
QUANTITY_NAMES = {FLOW: "mean flow", SPEED: "peak speed"}

#: the vessel classes with a band, in the order they are listed (inflow trunks, then distal to proximal)
CLASSES = ("ICA", "VA", "BA", "MCA", "A1", "A2", "P1", "P2", "PComm", "AComm")
#: classes whose flow goes either way between healthy people: their flow band is of the mean's magnitude
COMMUNICATING = ("PComm", "AComm")
#: labels of the inflow trunks, the only vessels of a territory-labelled whole-brain tree given a class
TRUNK_LABELS = ("R-ICA", "L-ICA", "BA")

#: a band holds each source's mean +- N_SD standard deviations: 95 % of a normal population
N_SD = 2.0
#: the standard deviation given a mean published without one, as a fraction of it [-]: the measured
#: between-subject spreads of single flows lie between 17 and 23 % (Zarrinkoob's total 123/717 = 17 %,
#: MacDonald's ICA 1.7/7.6 = 22 %, Buijs's total 143/616 = 23 %), and a healthy MCA's 2.5 +- 0.5 ml/s is 20 %
RELATIVE_SD = 0.20
#: Enzmann's volumes per cardiac cycle [ml] become flows [ml/s] at a resting adult's heart rate [1/min]
HEART_RATE_PER_MIN = 70.0
#: a label on more vessels than this is a whole-brain tree's territory label, not a label in pieces (a
#: segmentation's gaps make a few: TopCoW MR 003 has R-ICA-1..3; BraVa BG0003's territories have 17-55)
TREE_LABEL_VESSELS = 4
#: a hypoplastic A1 or P1: diameter below 1 mm (radius below 0.05 cm), the usual definition
HYPOPLASTIC_RADIUS_CM = 0.05

#: Zarrinkoob et al. 2015: the between-subject standard deviation of the total cerebral flow [ml/min]
ZARRINKOOB_TOTAL_SD_ML_MIN = 123.0
#: Zarrinkoob et al. 2015: shares of the total cerebral flow of one vessel of each class (per side; the
#: basilar; VA: both vertebral arteries together, the vertebro-basilar 28 %)
ZARRINKOOB_SHARES = {"ICA": INFLOW_SHARES["ICA"] / 2, "VA": INFLOW_SHARES["VB"], "BA": 0.20,
                     "MCA": TERRITORY_SHARES["R-MCA"], "ACA": TERRITORY_SHARES["R-ACA"], "distal ACA": 0.04,
                     "PCA": TERRITORY_SHARES["R-PCA"]}
#: Buijs et al. 1998: total cerebral flow [ml/min] and the shares of the right ICA, left ICA and basilar
BUIJS_TOTAL_ML_MIN = 616.0
BUIJS_SHARES = {"R-ICA": 0.41, "L-ICA": 0.40, "BA": 0.19}
#: Enzmann et al. 1994: volume per cardiac cycle, mean and standard deviation [ml]
ENZMANN_ML_PER_CYCLE = {"ICA": (4.8, 0.4), "BA": (2.4, 0.2), "MCA": (1.8, 0.2), "distal ACA": (0.6, 0.1),
                        "PCA": (0.8, 0.1)}
#: MacDonald et al. 2015: mean flow [ml/s] and peak velocity [cm/s], mean and standard deviation
MACDONALD_FLOW_ML_S = {"AComm": (0.41, 0.58), "ICA": (7.6, 1.7)}
MACDONALD_PEAK_CM_S = {"AComm": (5.2, 7.1), "ICA": (73.0, 23.0)}
#: Aaslid et al. 1982: TCD time-averaged mean of the spectral maximum [cm/s], mean and standard deviation
#: (the basilar's without one)
AASLID_MEAN_CM_S = {"MCA": (62.0, 12.0), "ACA": (51.0, 12.0), "PCA": (44.0, 11.0), "BA": (40.0, None)}
#: Aaslid et al. 1982: peak systolic over time-averaged velocity of the spectral maximum [-]
TCD_PEAK_TO_MEAN = 1.5
#: the cross-sectional mean speed (the 1-D model's) over the largest speed in the section (what TCD's
#: spectral maximum and a PC-MRI peak velocity measure near the centreline), bounds for any profile from
#: Poiseuille's parabola (1/2) to a flat one (1) [-]
MEAN_TO_MAX_SPEED = (0.5, 1.0)


@dataclass(frozen=True)
class Measurement:
    """One source's mean and standard deviation of one class's quantity, in the quantity's unit; the band's
    interval is (mean - N_SD sd) x low_factor to (mean + N_SD sd) x high_factor."""

    vessel_class: str
    quantity: str
    mean: float
    sd: float
    source: str
    low_factor: float = 1.0
    high_factor: float = 1.0

    @property
    def interval(self) -> tuple[float, float]:
        return (max(0.0, (self.mean - N_SD * self.sd) * self.low_factor),
                (self.mean + N_SD * self.sd) * self.high_factor)


@dataclass(frozen=True)
class Band:
    """The healthy range of one class's quantity: [low, high] in the quantity's unit; `magnitude`: the
    flow's magnitude is compared (communicating arteries); `source`: the studies it comes from; `how`:
    how it was made from them."""

    vessel_class: str
    quantity: str
    low: float
    high: float
    magnitude: bool
    source: str
    how: str

    def contains(self, value: float) -> bool:
        v = abs(value) if self.magnitude else value
        return self.low <= v <= self.high


def _flow_measurements() -> list[Measurement]:
    """The published flows as Measurements [ml/s]; shares of a total become flows at that total."""
    z_total = TOTAL_CEREBRAL_FLOW_ML_MIN / 60.0
    b_total = BUIJS_TOTAL_ML_MIN / 60.0
    per_s = HEART_RATE_PER_MIN / 60.0
    z = "Zarrinkoob et al. 2015"
    out = []
    for cls, key in (("ICA", "ICA"), ("BA", "BA"), ("MCA", "MCA"), ("A1", "ACA"), ("A2", "ACA"),
                     ("A2", "distal ACA"), ("P1", "PCA"), ("P2", "PCA")):
        m = ZARRINKOOB_SHARES[key] * z_total
        out.append(Measurement(cls, FLOW, m, RELATIVE_SD * m, f"{z} ({key} {100 * ZARRINKOOB_SHARES[key]:g} %)"))
    # both vertebral arteries together; their split is not in these sources, and one is often dominant
    m = ZARRINKOOB_SHARES["VA"] * z_total
    out.append(Measurement("VA", FLOW, m, RELATIVE_SD * m, f"{z} (both VAs 28 %)", low_factor=0.0))
    for key, share in BUIJS_SHARES.items():
        m = share * b_total
        out.append(Measurement("BA" if key == "BA" else "ICA", FLOW, m, RELATIVE_SD * m,
                               f"Buijs et al. 1998 ({key} {100 * share:g} %)"))
    for key, (vol, sd) in ENZMANN_ML_PER_CYCLE.items():
        classes = {"ICA": ("ICA",), "BA": ("BA",), "MCA": ("MCA",), "distal ACA": ("A2",), "PCA": ("P1", "P2")}[key]
        out += [Measurement(cls, FLOW, vol * per_s, sd * per_s,
                            f"Enzmann et al. 1994 ({key} {vol:g} ml per cycle at {HEART_RATE_PER_MIN:g}/min)")
                for cls in classes]
    out += [Measurement(cls, FLOW, m, sd, f"MacDonald et al. 2015 ({cls} {m:g} ml/s)")
            for cls, (m, sd) in MACDONALD_FLOW_ML_S.items()]
    return out


def _speed_measurements() -> list[Measurement]:
    """The published velocities as Measurements of the model's peak cross-sectional mean speed [cm/s]: a
    TCD mean becomes the peak systolic spectral maximum (x TCD_PEAK_TO_MEAN), and a largest speed in the
    section becomes the section's mean (x MEAN_TO_MAX_SPEED, the low end by the smaller factor)."""
    lo, hi = MEAN_TO_MAX_SPEED
    out = []
    for key, (m, sd) in AASLID_MEAN_CM_S.items():
        spread = sd if sd is not None else RELATIVE_SD * m
        classes = {"MCA": ("MCA",), "ACA": ("A1",), "PCA": ("P1", "P2"), "BA": ("BA",)}[key]
        out += [Measurement(cls, SPEED, m, spread, f"Aaslid et al. 1982 (TCD {key} {m:g} cm/s)",
                            low_factor=TCD_PEAK_TO_MEAN * lo, high_factor=TCD_PEAK_TO_MEAN * hi)
                for cls in classes]
    out += [Measurement(cls, SPEED, m, sd, f"MacDonald et al. 2015 (PC-MRI {cls} peak {m:g} cm/s)",
                        low_factor=lo, high_factor=hi)
            for cls, (m, sd) in MACDONALD_PEAK_CM_S.items()]
    return out


#: every published value a band is made of
MEASUREMENTS = tuple(_flow_measurements() + _speed_measurements())

#: how the bands of each quantity are made (a class's own note follows it in Band.how)
HOW = {
    FLOW: "the envelope of each source's mean +- 2 SD (a share of the total, or a mean without a spread, "
          "with SD 20 % of it)",
    SPEED: "the envelope of each source's mean +- 2 SD, TCD means x 1.5 for the peak systolic velocity, then "
           "x 0.5 (low end: a parabolic profile's mean over its maximum) to x 1 (high end: a flat profile)",
}


def _band(cls: str, quantity: str) -> Band | None:
    """The envelope of the class's measurements' intervals, or None where no source measured it."""
    ms = [m for m in MEASUREMENTS if m.vessel_class == cls and m.quantity == quantity]
    if not ms:
        return None
    how = HOW[quantity] + ("; of the magnitude: its direction varies between people" if cls in COMMUNICATING
                            and quantity == FLOW else "")
    if cls == "VA":
        how += "; from 0: the two vertebral arteries share the vertebro-basilar flow unequally"
    return Band(cls, quantity, min(m.interval[0] for m in ms), max(m.interval[1] for m in ms),
                magnitude=quantity == FLOW and cls in COMMUNICATING,
                source="; ".join(m.source for m in ms), how=how)


def _pcomm_band() -> Band:
    """No source here measured the PComm. In a circle without a fetal PCA it carries the difference of the
    P1's and the P2's flows, which healthy bands of the PCA bound by their width."""
    pca = _band("P2", FLOW)
    return Band("PComm", FLOW, 0.0, pca.high - pca.low, magnitude=True, source=f"derived from the PCA's: {pca.source}",
                how="the width of the PCA's flow band: the most a PComm carries between a P1 and a P2 both in "
                    "it; of the magnitude: its direction varies between people")


def _bands() -> dict[tuple[str, str], Band]:
    out = {}
    for cls in CLASSES:
        for q in QUANTITY_UNITS:
            b = _pcomm_band() if (cls, q) == ("PComm", FLOW) else _band(cls, q)
            if b is not None:
                out[(cls, q)] = b
    return out


#: (class, quantity) -> Band: every band there is (no speed band for the VA, the A2 and the PComm: none of
#: the sources measured their velocity)
BANDS = _bands()


@dataclass(frozen=True)
class Classified:
    """A vessel of a network with a class: its name, class, side ('R', 'L' or None), the circle name it
    was classified by (R-A2, R-ACA, BA, ...) and its radius [cm] (mean of its ends)."""

    name: str
    vessel_class: str
    side: str | None
    circle_name: str
    radius_cm: float


# a canonical circle name without its side -> the class
_CLASS_OF = {"ICA": "ICA", "VA": "VA", "BA": "BA", "MCA": "MCA", "M1": "MCA", "A1": "A1", "A2": "A2", "ACA": "A2",
             "P1": "P1", "P2": "P2", "PCA": "P2", "PComm": "PComm", "AComm": "AComm"}


def vessel_class(name: str, label: str | None, territory: str | None = None, *,
                 crowded: bool = False) -> tuple[str, str | None, str] | None:
    """(class, side, circle name) of a vessel, or None.

    From its name without a piece number (R-ICA-2 -> R-ICA; the geometry stage's R-A1, R-P2, AComm, ...),
    else its label, each in one spelling (anatomy.canonical_label: R-Pcom -> R-PComm): an ACA not split by
    an AComm is an A2, a PCA not split by a PComm a P2. A name without a side (the thesis's ICA) takes its
    label's side. A whole-brain tree's branches have none, unless their label is an inflow trunk's
    (TRUNK_LABELS): a vessel with a `territory` (network.json's, R-MCA-17), and, where the network.json is
    not known, a vessel of a `crowded` label (more than TREE_LABEL_VESSELS vessels) unless its name is a
    circle name as it stands (the M1 named R-MCA at the root of a territory's tree)."""
    lab = canonical_label(label)
    branch = lab not in TRUNK_LABELS
    if branch and territory and territory.strip():
        return None
    # a crowded label's vessels by their name as it stands; the others by the name's root, then the label
    names = (name or "",) if branch and crowded else (re.sub(r"-\d+$", "", name or ""), lab)
    for text in names:
        c = canonical_label(text)
        side = side_of(c)
        cls = _CLASS_OF.get(c[2:] if side else c)
        if cls is not None:
            return cls, side or side_of(lab), c
    return None


def classify(vessels, territories: Mapping[str, str | None] | None = None) -> list[Classified]:
    """The vessels with a class, in the network's order. `vessels`: objects with name, label,
    r_proximal_cm and r_distal_cm (network.Vessel); `territories`: vessel name -> its network.json
    `territory` field (a whole-brain tree's)."""
    vessels = list(vessels)
    count = Counter(canonical_label(v.label) for v in vessels)
    out = []
    for v in vessels:
        c = vessel_class(v.name, v.label, (territories or {}).get(v.name),
                         crowded=count[canonical_label(v.label)] > TREE_LABEL_VESSELS)
        if c is not None:
            out.append(Classified(v.name, c[0], c[1], c[2], 0.5 * (v.r_proximal_cm + v.r_distal_cm)))
    return out


@dataclass(frozen=True)
class VesselBand:
    """The band one vessel is checked against: its class's Band with the allowances' limits."""

    band: Band
    low: float
    high: float
    allowance: str = ""

    def contains(self, value: float) -> bool:
        v = abs(value) if self.band.magnitude else value
        return self.low <= v <= self.high

    def allow(self, text: str, *, low: float | None = None, high: float | None = None) -> VesselBand:
        """This band with new limits and the allowance's text added."""
        return replace(self, low=self.low if low is None else low, high=self.high if high is None else high,
                       allowance="; ".join(t for t in (self.allowance, text) if t))


def _side_name(side: str) -> str:
    return {"R": "right", "L": "left"}[side]


def _of(vessels, cls: str, side: str | None = "any") -> list[Classified]:
    return [v for v in vessels if v.vessel_class == cls and (side == "any" or v.side == side)]


def _mm(r_cm: float) -> str:
    return f"{10 * max(r_cm, 0.0):.2f} mm"


def posterior_variants(vessels: list[Classified]) -> dict[str, tuple[str, str]]:
    """side -> (kind, text) of its PCA's variant: 'fetal' (a PComm and no P1 beside a P2), 'partial' (a P1
    narrower than its PComm: both fetal-type), 'hypoplastic' (a P1 of radius below HYPOPLASTIC_RADIUS_CM);
    sides without a variant are left out."""
    out = {}
    for s in "RL":
        p1, pcomm, p2 = _of(vessels, "P1", s), _of(vessels, "PComm", s), _of(vessels, "P2", s)
        r1 = max((v.radius_cm for v in p1), default=0.0)
        rc = max((v.radius_cm for v in pcomm), default=0.0)
        if pcomm and not p1 and p2:
            out[s] = ("fetal", f"fetal-type {_side_name(s)} PCA (no {_side_name(s)} P1)")
        elif pcomm and p1 and r1 < rc:
            out[s] = ("partial", f"fetal-type {_side_name(s)} PCA (P1 r {_mm(r1)} < PComm r {_mm(rc)})")
        elif p1 and r1 < HYPOPLASTIC_RADIUS_CM:
            out[s] = ("hypoplastic", f"hypoplastic {_side_name(s)} P1 (r {_mm(r1)})")
    return out


def anterior_variants(vessels: list[Classified]) -> dict[str, tuple[str, str]]:
    """side -> (kind, text) of its A1's variant, where the AComm exists: 'missing' (an A2 of the geometry
    stage's split, R-A2, and no A1), 'hypoplastic' (an A1 of radius below HYPOPLASTIC_RADIUS_CM)."""
    if not _of(vessels, "AComm", "any"):
        return {}
    out = {}
    for s in "RL":
        a1 = _of(vessels, "A1", s)
        split_a2 = [v for v in _of(vessels, "A2", s) if v.circle_name.endswith("-A2")]
        if not a1 and split_a2:
            out[s] = ("missing", f"no {_side_name(s)} A1")
        elif a1 and max(v.radius_cm for v in a1) < HYPOPLASTIC_RADIUS_CM:
            out[s] = ("hypoplastic", f"hypoplastic {_side_name(s)} A1 (r {_mm(max(v.radius_cm for v in a1))})")
    return out


def vessel_bands(vessels: list[Classified]) -> dict[tuple[str, str], VesselBand]:
    """(vessel name, quantity) -> the band it is checked against: its class's, with the allowances of the
    network's variants (module docstring). Vessels of classes without a band for a quantity are left out."""
    out = {(v.name, q): VesselBand(b, b.low, b.high) for v in vessels for q in QUANTITY_UNITS
           if (b := BANDS.get((v.vessel_class, q))) is not None}
    _posterior_allowances(vessels, out)
    _anterior_allowances(vessels, out)
    return out


def _posterior_allowances(vessels, out: dict) -> None:
    pca = BANDS[("P2", FLOW)]
    variants = posterior_variants(vessels)
    fetal = {s: text for s, (kind, text) in variants.items() if kind in ("fetal", "partial")}
    for s, (kind, text) in variants.items():
        for v in _of(vessels, "P1", s):  # a hypoplastic or fetal-type P1 may carry almost nothing
            for q in QUANTITY_UNITS:
                if (v.name, q) in out:
                    out[(v.name, q)] = out[(v.name, q)].allow(text, low=0.0)
        if kind == "hypoplastic":
            continue
        for v in _of(vessels, "PComm", s):  # the PComm carries the PCA's flow (all of it without a P1)
            out[(v.name, FLOW)] = out[(v.name, FLOW)].allow(text, low=pca.low if kind == "fetal" else 0.0,
                                                           high=pca.high)
        for v in _of(vessels, "ICA", s):  # the ICA feeds the PCA too (Amin-Hanjani: higher)
            b = out[(v.name, FLOW)]
            share = ZARRINKOOB_SHARES["ICA"]
            out[(v.name, FLOW)] = b.allow(text, high=b.high * (share + ZARRINKOOB_SHARES["PCA"]) / share)
    if fetal:  # the basilar feeds one PCA fewer per fetal side (Amin-Hanjani: lower)
        share = ZARRINKOOB_SHARES["BA"]
        factor = max(0.0, share - len(fetal) * ZARRINKOOB_SHARES["PCA"]) / share
        for v in _of(vessels, "BA"):
            b = out[(v.name, FLOW)]
            out[(v.name, FLOW)] = b.allow("; ".join(fetal.values()), low=b.low * factor)


def _anterior_allowances(vessels, out: dict) -> None:
    a1_speed, a2 = BANDS[("A1", SPEED)], BANDS[("A2", FLOW)]
    for s, (kind, text) in anterior_variants(vessels).items():
        for v in _of(vessels, "A1", s):  # a hypoplastic A1 may carry almost nothing
            for q in QUANTITY_UNITS:
                if (v.name, q) in out:
                    out[(v.name, q)] = out[(v.name, q)].allow(text, low=0.0)
        for v in _of(vessels, "AComm"):  # the AComm carries the side's ACA flow (all of it without an A1)
            out[(v.name, FLOW)] = out[(v.name, FLOW)].allow(text, low=a2.low if kind == "missing" else 0.0,
                                                           high=a2.high)
            out[(v.name, SPEED)] = out[(v.name, SPEED)].allow(text, high=a1_speed.high)
        other = "L" if s == "R" else "R"
        for v in _of(vessels, "A1", other):  # the other A1 feeds both A2s
            b = out[(v.name, FLOW)]
            out[(v.name, FLOW)] = b.allow(text, high=b.high + a2.high)


@dataclass(frozen=True)
class VesselFacts:
    """What the likely cause of a vessel outside its band is told from: its narrowest radius [cm], mean
    flow [ml/s], whether its speed is above the speed band of its class (or, without one, above every
    speed band), what its end is where it is an inlet ('flow': a prescribed inflow; 'source': a pressure
    source of the territory demand, with `nominal_ml_s`, its trunk's Murray share; '': no inlet), and the
    number of outlets it is the only path to (0: none; there are other paths, or inlets beyond it)."""

    radius_cm: float
    q_mean_ml_s: float
    fast: bool
    inlet: str
    only_path_to: int
    nominal_ml_s: float | None = None


#: where a speed is 'fast' for a class without a speed band: above every class's band [cm/s]
FASTEST_HEALTHY_CM_S = max(b.high for (_, q), b in BANDS.items() if q == SPEED)


def is_fast(vessel_class: str, u_peak_cm_s: float) -> bool:
    """Whether a vessel's peak speed is above its class's speed band (else above every class's)."""
    b = BANDS.get((vessel_class, SPEED))
    return u_peak_cm_s > (b.high if b is not None else FASTEST_HEALTHY_CM_S)


def likely_cause(quantity: str, value: float, vb: VesselBand, facts: VesselFacts) -> str:
    """Why a vessel's value is likely outside its band `vb` ('' where it is inside), from the facts."""
    if vb.contains(value):
        return ""
    q, r = facts.q_mean_ml_s, _mm(facts.radius_cm)
    v = abs(value) if vb.band.magnitude else value
    if v > vb.high:
        if quantity == SPEED or facts.fast:
            return f"too much flow through a narrow vessel: {r} radius carries {abs(q):.2f} ml/s"
        if facts.inlet:
            return _inlet_cause(facts, q)
        if facts.only_path_to:
            return f"the network's only path to the territory: {_beyond(facts.only_path_to)} its flow"
        if vb.band.vessel_class in COMMUNICATING:
            return f"a collateral carrying {abs(q):.2f} ml/s: the pressures at its two ends differ"
        return "more flow than healthy: a collateral or the outlets beyond draw more than their share"
    if quantity == FLOW and not vb.band.magnitude and q < 0:
        return f"reversed: fed from the other side ({q:.2f} ml/s against its direction)"
    if quantity == SPEED:
        return f"slow: {abs(q):.2f} ml/s through a lumen of {r} radius, wider than a healthy one for that flow"
    if facts.inlet:
        return _inlet_cause(facts, q)
    if facts.only_path_to:
        return f"the network's only path to the territory: {_beyond(facts.only_path_to)} little"
    return "less flow than healthy: the outlets beyond draw less than their share, or a parallel path carries it"


def _inlet_cause(facts: VesselFacts, q: float) -> str:
    if facts.inlet == "source":
        return (f"its trunk's share of the territories' demand: {abs(q):.2f} ml/s where its radius gives it "
                f"{facts.nominal_ml_s:.2f} ml/s (the demand's Murray share); the circle carries the rest")
    return f"the inflow prescribed at its inlet: {abs(q):.2f} ml/s (patient.yaml inlets)"


def _beyond(n_outlets: int) -> str:
    """Who sets the flow of a vessel that is the only path to `n_outlets` outlets (subject of a sentence)."""
    if n_outlets == 1:
        return "its outlet (its resistance: patient.yaml outlets) draws"
    return f"the {n_outlets} outlets beyond it (their resistances: patient.yaml outlets) draw"


def only_paths(network, inlet_nodes: Iterable[str], outlet_nodes: Iterable[str],
               names: Iterable[str]) -> dict[str, int]:
    """vessel name -> the number of outlets it is the only path to, for the vessels `names` of `network`
    (network.Network): removing the vessel cuts the network in two, and the part without an inlet holds
    that many outlets (0 where no part is without an inlet)."""
    inlets, outlets = set(inlet_nodes), set(outlet_nodes)
    at_node: dict[str, list] = {}
    for v in network.vessels:
        at_node.setdefault(v.from_node, []).append(v)
        at_node.setdefault(v.to_node, []).append(v)
    out = {}
    for name in names:
        cut = network.vessel(name)
        part = _reachable(cut.to_node, at_node, cut.name)
        if cut.from_node in part:  # not a bridge: another path joins its ends
            out[name] = 0
            continue
        beyond = part if not part & inlets else _reachable(cut.from_node, at_node, cut.name)
        out[name] = len(beyond & outlets) if not beyond & inlets else 0
    return out


def _reachable(start: str, at_node: Mapping[str, list], without: str) -> set[str]:
    """The nodes reached from `start` over every vessel but `without`."""
    seen, frontier = {start}, [start]
    while frontier:
        node = frontier.pop()
        for v in at_node.get(node, ()):
            if v.name == without:
                continue
            for m in (v.from_node, v.to_node):
                if m not in seen:
                    seen.add(m)
                    frontier.append(m)
    return seen


def unperfused(metadata: Mapping, *, source: str | None = None) -> dict[str, str]:
    """vessel name -> why it carries no flow in the model, from a case's metadata `demand.unperfused`
    ([{vessels: [names], reason: text}]: pieces cut off by a gap in the segmentation, which the cases stage
    marks); {} where the key is absent. InputError naming `source` and the field when it is malformed."""
    demand = metadata.get("demand")
    record = demand.get("unperfused") if isinstance(demand, Mapping) else None
    if record is None:
        return {}
    field = "metadata.demand.unperfused"
    if not isinstance(record, list):
        raise InputError("must be a list of {vessels: [names], reason: text}", source=source, field=field)
    out = {}
    for i, entry in enumerate(record):
        names = entry.get("vessels") if isinstance(entry, Mapping) else None
        reason = entry.get("reason", "") if isinstance(entry, Mapping) else None
        if not (isinstance(names, list) and all(isinstance(n, str) for n in names) and isinstance(reason, str)):
            raise InputError("must be {vessels: [names], reason: text}", source=source, field=f"{field}[{i}]")
        for n in names:
            out[n] = reason or "carries no flow in the model"
    return out
