"""The report's "Geometry QC" table: the vessels `geometry/vessels.csv` flags (geometry/radius_qc.py)."""

from __future__ import annotations

import re

from cow_pipeline.cli import main

HEADER = ("name,label,from,to,length_mm,r_proximal_mm,r_distal_mm,taper_k_per_cm,source,r_mean_mm,r_median_mm,"
          "r_inscribed_mean_mm,tortuosity,qc_flags\n")


def _report(pres, tmp_path):
    out = tmp_path / "report.html"
    assert main(["report", str(pres), "--out", str(out)]) == 0
    return out.read_text()


def test_flagged_vessels_are_listed(patient_copy, tmp_path):
    (patient_copy / "geometry").mkdir()
    (patient_copy / "geometry" / "vessels.csv").write_text(
        HEADER
        + "BA,BA,n1,n2,16.4,1.55,1.12,0.196,labelmap+vmtk,1.35,1.32,1.26,0.1,\n"
        + "R-P1,R-PCA,n2,n3,6.9,0.8,0.8,0.0,labelmap+vmtk,0.75,0.8,0.71,0.12,profile_2x\n"
        + "AComm,AComm,n4,n5,3.5,1.82,1.82,0.0,labelmap+vmtk,1.82,1.82,1.51,0.05,above_parent;comm_wider\n")
    html = _report(patient_copy, tmp_path)
    section = html[html.index('<section id="geometry-qc">'):]
    section = section[:section.index("</section>")]
    assert "2 of 3 vessels have an implausible" in re.sub(r"\s+", " ", section)
    rows = re.findall(r"<tr>(.*?)</tr>", section)
    assert len(rows) == 3  # header and the two flagged vessels, not BA
    assert "R-P1" in rows[1] and "profile_2x" in rows[1] and "0.8" in rows[1]
    assert "AComm" in rows[2] and "above_parent;comm_wider" in rows[2] and "1.82" in rows[2]
    assert 'href="#geometry-qc"' in html


def test_no_flag_says_so_and_no_geometry_no_section(patient_copy, tmp_path):
    html = _report(patient_copy, tmp_path)
    assert "geometry-qc" not in html  # a vessel-table patient: no geometry stage, no section
    (patient_copy / "geometry").mkdir()
    (patient_copy / "geometry" / "vessels.csv").write_text(
        HEADER + "BA,BA,n1,n2,16.4,1.55,1.12,0.196,labelmap+vmtk,1.35,1.32,1.26,0.1,\n")
    html = _report(patient_copy, tmp_path)
    assert "1 vessel of the geometry stage passed the radius checks" in re.sub(r"\s+", " ", html)
