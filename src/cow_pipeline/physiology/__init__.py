"""The healthy adult population the pipeline's defaults come from and its results are checked against:
published flows and pressures (population.py)."""
