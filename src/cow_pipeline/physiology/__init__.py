"""The healthy adult population the pipeline's defaults come from and its results are checked against:
published flows and pressures (population.py) and the reference bands of the named vessels' mean flow and
peak speed, with the allowances for the circle's variants (bands.py; docs/physiology.md).

`carotid_pressure.csv` (columns t_s, p_mmHg; one period of 1.1 s, 1 ms steps): the 3-D fluid-structure
reference pressure at the midpoint of the common carotid artery of benchmark 2 of Boileau et al. 2015, "A
benchmark study of numerical schemes for one-dimensional arterial blood flow modelling", Int J Numer Meth
Biomed Eng 31:e02732 (the paper's supplementary data as committed in INSIGNEO/openBF, commit 9e37b38,
validation/: B3D_commoncarotid.txt, its P column converted from kPa to mmHg, 82-125 mmHg). The territory
demand uses its shape for the pressure sources at the circle's inlets (boundaries/demand.py)."""
