"""The boundary conditions a patient.yaml asks for, each rule in one place: where the network's ends are and
which separate systems it falls into (ends.py), inlets (inlets.py: inflow blocks, inflow by anatomy),
outlets (outlets.py: outlet blocks, automatic outlets by Murray's law), territory demand (demand.py:
pressure sources at the inlets, outlets sized to their territory's share of the cerebral flow), and the
factors a calibration moves them by (factors.py). cases.py assembles them into the cases."""
