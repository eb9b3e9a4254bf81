"""Analysis of simulation results: wave intensity, haemodynamic metrics, sweep summaries.

Pure functions over results (`cow_pipeline.result.SimulationResult`, written by the solver's run or read
back from a result folder; the functions' `rec` and `records`); nothing here plots, runs the solver or
writes files. analysis/ does not import result.py: result.py imports analysis/metrics.py for the midpoint
statistics it writes to summary.json, and an import back would be a cycle between the two.
"""
