"""The healthy adult population the pipeline's defaults come from and its results are checked against:
published flows and pressures (population.py) and the reference bands of the named vessels' mean flow and
peak speed, with the allowances for the circle's variants (bands.py; docs/physiology.md)."""
