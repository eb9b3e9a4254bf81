"""The one network reader: a vessel table and a network.json give the same NetworkSpec (mm), and
`.to_network()` the CGS Network with the node coordinates."""

from __future__ import annotations

import json
import math

import pytest

from cow_pipeline.cases import build_cases
from cow_pipeline.errors import InputError
from cow_pipeline.io.network_json import network_dict, read_network_spec, write_network
from cow_pipeline.network import Friction, Wall

# a Y: 40 mm trunk, r 2.0 -> 1.8 mm, two 25 mm daughters of 1.2 mm (numbers of the test, not of the code)
TABLE = """name,label,from,to,length_mm,r_proximal_mm,r_distal_mm
trunk,ICA,a,j,40.0,2.0,1.8
d1,MCA,j,b,25.0,1.2,1.2
d2,ACA,j,c,25.0,1.2,1.2
"""
XYZ = {"a": (0.0, 0.0, -40.0), "j": (0.0, 0.0, 0.0), "b": (20.0, 0.0, 15.0), "c": (-20.0, 0.0, 15.0)}


def _json(tmp_path):
    spec = read_network_spec(_table(tmp_path))
    nodes, vessels = spec.network_rows()
    for n in nodes:
        n["xyz_mm"] = list(XYZ[n["id"]])
    write_network(network_dict(nodes, vessels, source="test"), tmp_path / "j")
    return tmp_path / "j" / "network.json"


def _table(tmp_path):
    p = tmp_path / "vessels.csv"
    p.write_text(TABLE)
    return p


def test_table_and_json_give_one_spec(tmp_path):
    a = read_network_spec(_table(tmp_path))
    b = read_network_spec(_json(tmp_path))
    assert a.vessels == b.vessels
    assert [(n.id, n.kind) for n in a.nodes] == [("a", "inlet"), ("j", "junction"), ("b", "outlet"),
                                                   ("c", "outlet")]
    assert [(n.id, n.kind) for n in b.nodes] == [(n.id, n.kind) for n in a.nodes]
    assert all(n.xyz_mm is None for n in a.nodes)
    assert {n.id: n.xyz_mm for n in b.nodes} == XYZ
    trunk = a.vessels[0]
    assert trunk.taper_k_per_cm == pytest.approx(math.log(2.0 / 1.8) / 4.0, rel=1e-12)


def test_to_network_is_cgs_with_coordinates(tmp_path):
    net = read_network_spec(_json(tmp_path)).to_network(wall=Wall(), friction=Friction())
    trunk = net.vessel("trunk")
    assert (trunk.from_node, trunk.to_node, trunk.label) == ("a", "j", "ICA")
    assert trunk.length_cm == pytest.approx(4.0, rel=1e-12)
    assert (trunk.r_proximal_cm, trunk.r_distal_cm) == (pytest.approx(0.2, rel=1e-12), pytest.approx(0.18, rel=1e-12))
    assert dict(net.node_xyz_mm) == XYZ
    assert read_network_spec(_table(tmp_path)).to_network(wall=Wall(), friction=Friction()).node_xyz_mm == {}


def test_kind_is_the_callers_not_the_suffix(tmp_path):
    """patient.yaml's `vessel_table:` naming a network.json is read as a table, and fails as one."""
    with pytest.raises(InputError, match="column"):
        read_network_spec(_json(tmp_path), kind="vessel_table")
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"nodes": []}))
    with pytest.raises(InputError, match="needs 'nodes' and 'vessels'"):
        read_network_spec(bad)


def test_a_patients_cases_keep_the_node_coordinates(tmp_path):
    """build_cases carries network.json's coordinates into every scenario's Network (network.vtp draws them)."""
    spec = read_network_spec(_json(tmp_path))
    (tmp_path / "patient.yaml").write_text(
        "patient: y\nnetwork_json: j/network.json\n"
        "inlets: [{node: a, fourier: {period_s: 1.0, a: [4.0, 1.0], b: [0.5]}}]\n"
        "outlets_auto: {kind: windkessel3, mean_pressure_mmHg: 85}\n"
        "scenarios: [{name: control}, {name: narrow, stenoses: [{vessel: d1, area_reduction: 0.5}]}]\n")
    cases = build_cases(tmp_path / "patient.yaml", network_spec=spec)
    assert [c.scenario for c in cases] == ["control", "narrow"]
    for c in cases:
        assert dict(c.network.node_xyz_mm) == XYZ
