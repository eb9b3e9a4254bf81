"""Analysis of simulation results: wave intensity, haemodynamic metrics, sweep summaries.

Pure functions over result records (io/results.py); nothing here plots, runs the solver or writes files.
"""
