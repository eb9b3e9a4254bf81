"""The network spec every vessel network is read into (network.json, vessel tables), and the vessel-table reader.

A `NetworkSpec` is a network as the files give it, in mm: vessels (`VesselSpec`: name, label, end
nodes, length and end radii) and nodes (`NodeSpec`: id, kind, LPS mm position where the file has
one). `NetworkSpec.to_network()` gives the CGS `network.Network` the solver takes, with the node
positions. The one reader of both file kinds is `io.network_json.read_network_spec`.

Vessel tables (CSV/TSV), the `vessels.csv` contract of docs/contracts.md, one row per vessel.
Columns: name, label, from, to, length_mm, r_proximal_mm, r_distal_mm; optional taper_k_per_cm
(checked against the radii), source, territory (a territory name of anatomy.TERRITORIES, as the geometry
stage writes for an SWC tree; used by the territory demand), and the geometry stage's descriptive columns
(tortuosity, r_mean_mm, r_median_mm, r_inscribed_mean_mm, qc_flags), which are accepted and not used.
Labels are read in this project's spelling (anatomy.canonical_label: R-Pcom -> R-PComm, Acom -> AComm).
"""

from __future__ import annotations

import csv
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from ..anatomy import canonical_label
from ..errors import InputError
from ..network import VESSEL_SPEC, Friction, Network, Vessel, Wall
from ..params import check_number
from ..units import MM_CM

# the mm columns are checked against VESSEL_SPEC's declarations (range and reason), converted to mm
_CM = {p.name: p for p in VESSEL_SPEC}
MM_COLUMNS = {"length_mm": _CM["length_cm"].in_unit("length_mm", "mm", 1.0 / MM_CM),
              "r_proximal_mm": _CM["r_proximal_cm"].in_unit("r_proximal_mm", "mm", 1.0 / MM_CM),
              "r_distal_mm": _CM["r_distal_cm"].in_unit("r_distal_mm", "mm", 1.0 / MM_CM)}

REQUIRED = ("name", "from", "to", "length_mm", "r_proximal_mm")
OPTIONAL = ("label", "r_distal_mm", "taper_k_per_cm", "source", "tortuosity", "r_mean_mm", "r_median_mm",
            "r_inscribed_mean_mm", "qc_flags", "territory")


@dataclass(frozen=True)
class VesselSpec:
    """A vessel as a network file gives it: length_mm (mm), r_proximal_mm and r_distal_mm (mm, the
    radii at x = 0 and x = L of r(x) = r_p exp(-k x), thesis eq. 2.11), from `from_node` to `to_node`."""

    name: str
    from_node: str
    to_node: str
    length_mm: float
    r_proximal_mm: float
    r_distal_mm: float
    label: str = ""
    source: str = ""
    territory: str = ""  # an SWC tree's territory (anatomy.TERRITORIES), where the file gives one

    @property
    def taper_k_per_cm(self) -> float:
        """k = ln(r_p / r_d) / L (1/cm), thesis eq. 2.11b."""
        return math.log(self.r_proximal_mm / self.r_distal_mm) / (self.length_mm * MM_CM)


@dataclass(frozen=True)
class NodeSpec:
    """A node: id, kind (inlet, outlet, junction) and its position xyz_mm (LPS mm; None where unknown)."""

    id: str
    kind: str
    xyz_mm: tuple[float, float, float] | None = None


@dataclass(frozen=True)
class NetworkSpec:
    """A vessel network in mm as read from a file (`source`), before any set-up."""

    vessels: tuple[VesselSpec, ...]
    nodes: tuple[NodeSpec, ...]
    source: str = ""

    @classmethod
    def from_vessels(cls, vessels, *, source: str = "") -> "NetworkSpec":
        """The spec of these vessels, node kinds from the topology (a node only leaving = inlet, only
        entering = outlet, more than one vessel = junction), positions unknown."""
        vessels = tuple(vessels)
        ins: dict[str, int] = {}
        outs: dict[str, int] = {}
        for v in vessels:
            outs[v.from_node] = outs.get(v.from_node, 0) + 1
            ins[v.to_node] = ins.get(v.to_node, 0) + 1
        nodes = []
        for n in dict.fromkeys(x for v in vessels for x in (v.from_node, v.to_node)):
            deg = ins.get(n, 0) + outs.get(n, 0)
            nodes.append(NodeSpec(id=n, kind="junction" if deg > 1 else ("inlet" if outs.get(n) else "outlet")))
        return cls(vessels=vessels, nodes=tuple(nodes), source=source)

    @classmethod
    def from_network_dict(cls, net: Mapping, *, source: str = "") -> "NetworkSpec":
        """The spec of a checked network.json dict (io/network_json.read_network); r_distal_mm defaults to
        r_proximal_mm; node positions kept."""
        vessels = tuple(VesselSpec(name=v["name"], label=canonical_label(v.get("label", "")), from_node=str(v["from"]),
                                   to_node=str(v["to"]), length_mm=float(v["length_mm"]),
                                   r_proximal_mm=float(v["r_proximal_mm"]),
                                   r_distal_mm=float(v.get("r_distal_mm") or v["r_proximal_mm"]),
                                   source=v.get("source", ""), territory=v.get("territory") or "")
                        for v in net["vessels"])
        nodes = tuple(NodeSpec(id=str(n["id"]), kind=n["kind"],
                               xyz_mm=None if n.get("xyz_mm") is None else tuple(float(c) for c in n["xyz_mm"]))
                      for n in net["nodes"])
        return cls(vessels=vessels, nodes=nodes, source=source)

    def territory_record(self) -> dict:
        """The vessels' given territories as a network dict's `vessels` (anatomy.vessel_territories reads it)."""
        return {"vessels": [{"name": v.name, "territory": v.territory} for v in self.vessels if v.territory]}

    def node_xyz_mm(self) -> dict[str, tuple[float, float, float]]:
        return {n.id: n.xyz_mm for n in self.nodes if n.xyz_mm is not None}

    def to_network(self, *, wall: Wall, friction: Friction, source=None) -> Network:
        """The CGS Network (lengths and radii mm -> cm), every vessel with the default wall and friction,
        node positions kept; `source` names the set-up in messages (default: the spec's file)."""
        vessels = []
        for v in self.vessels:
            d = {"name": v.name, "from": v.from_node, "to": v.to_node, "length_cm": v.length_mm * MM_CM,
                 "r_proximal_cm": v.r_proximal_mm * MM_CM, "r_distal_cm": v.r_distal_mm * MM_CM, "label": v.label}
            vessels.append(Vessel.from_dict(d, default_wall=wall, default_friction=friction,
                                            source=source or self.source))
        return Network(vessels=tuple(vessels), node_xyz_mm=self.node_xyz_mm())

    def network_rows(self) -> tuple[list[dict], list[dict]]:
        """(nodes, vessels) as io/network_json.network_dict takes them (the vessel-table fields only)."""
        nodes = [{"id": n.id, "kind": n.kind, "xyz_mm": None if n.xyz_mm is None else list(n.xyz_mm)}
                 for n in self.nodes]
        vessels = [{"name": v.name, "label": v.label, "from": v.from_node, "to": v.to_node, "length_mm": v.length_mm,
                    "r_proximal_mm": v.r_proximal_mm, "r_distal_mm": v.r_distal_mm,
                    "taper_k_per_cm": v.taper_k_per_cm, "source": v.source} for v in self.vessels]
        return nodes, vessels


def read_vessel_table(path) -> NetworkSpec:
    """A vessel table (CSV/TSV, columns as vessels.csv) -> NetworkSpec (mm); node kinds from the
    topology, no positions. InputError names the file, row and column of anything not accepted."""
    path = Path(path)
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise InputError("file not found", source=str(path)) from None
    except UnicodeDecodeError:
        raise InputError("not a text CSV file", source=str(path)) from None
    if not text.strip():
        raise InputError("the vessel table is empty", source=str(path))
    dialect = "excel-tab" if "\t" in text.splitlines()[0] else "excel"
    rows = list(csv.DictReader(text.splitlines(), dialect=dialect))
    if not rows:
        raise InputError(f"no vessel rows; expected a CSV header with {', '.join(REQUIRED)}", source=str(path))
    cols = set(rows[0].keys())
    missing = [c for c in REQUIRED if c not in cols]
    if missing:
        raise InputError(f"missing column '{missing[0]}'; required: {', '.join(REQUIRED)}", source=str(path),
                         field=missing[0])
    unknown = [c for c in cols if c not in REQUIRED + OPTIONAL]
    if unknown:
        raise InputError(f"unknown column '{unknown[0]}'; accepted: {', '.join(REQUIRED + OPTIONAL)}",
                         source=str(path), field=unknown[0])
    out = []
    for i, r in enumerate(rows, start=2):
        def num(key, default=None):
            v = (r.get(key) or "").strip()
            if v == "":
                if default is not None:
                    return default
                raise InputError(f"row {i}: empty value", source=str(path), field=key)
            try:
                x = float(v)
            except ValueError:
                raise InputError(f"row {i}: expected a number, got {v!r}", source=str(path), field=key) from None
            return check_number(MM_COLUMNS[key], x, source=str(path), field=key,
                                where=f"row {i} (vessel '{r['name']}'): ")

        L = num("length_mm")
        rp = num("r_proximal_mm")
        rd = num("r_distal_mm", default=rp)
        k = (r.get("taper_k_per_cm") or "").strip()
        if k:
            k_expected = math.log(rp / rd) / (L * MM_CM)
            try:
                k_given = float(k)
            except ValueError:
                raise InputError(f"row {i}: expected a number, got {k!r}", source=str(path),
                                 field="taper_k_per_cm") from None
            if not abs(k_given - k_expected) <= 1e-3 * max(1.0, abs(k_expected)):  # NaN disagrees too
                raise InputError(f"row {i} (vessel '{r['name']}'): taper_k_per_cm {k} disagrees with "
                                 f"ln(r_proximal/r_distal)/L = {k_expected:.5g}", source=str(path),
                                 field="taper_k_per_cm")
        for key in ("name", "from", "to"):
            if not (r.get(key) or "").strip():
                raise InputError(f"row {i}: empty value", source=str(path), field=key)
        if r["from"].strip() == r["to"].strip():
            raise InputError(f"row {i} (vessel '{r['name']}'): starts and ends at node '{r['from']}'",
                             source=str(path), field="to")
        out.append(VesselSpec(name=r["name"].strip(), label=canonical_label(r.get("label")),
                              from_node=r["from"].strip(), to_node=r["to"].strip(), length_mm=L, r_proximal_mm=rp,
                              r_distal_mm=rd, source=(r.get("source") or "").strip() or "table",
                              territory=(r.get("territory") or "").strip()))
    return NetworkSpec.from_vessels(out, source=str(path))
