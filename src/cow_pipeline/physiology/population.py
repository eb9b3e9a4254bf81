"""Published flows of the healthy adult cerebral circulation: the defaults of territory demand and of the
inflow by anatomy.

Zarrinkoob L, Ambarki K, Wahlin A, Birgander R, Eklund A, Malm J. Blood flow distribution in cerebral
arteries. J Cereb Blood Flow Metab 2015;35:648-654: 2-D phase-contrast MRI of 21 arteries in 94 healthy
adults (49 young, mean age 25; 45 elderly, mean age 71): total cerebral blood flow 717 +- 123 ml/min; the
two ICAs carry 72 % of it and the vertebro-basilar system 28 %; per side the MCA 21 %, the ACA 12 % and
the PCA 8 %.
"""

from __future__ import annotations

#: Zarrinkoob et al. 2015: total cerebral blood flow [ml/min]
TOTAL_CEREBRAL_FLOW_ML_MIN = 717.0
#: Zarrinkoob et al. 2015: share of the total cerebral flow by inflow trunk class
INFLOW_SHARES = {"ICA": 0.72, "VB": 0.28}
#: Zarrinkoob et al. 2015: share of the total cerebral flow by territory (per side)
TERRITORY_SHARES = {"R-MCA": 0.21, "L-MCA": 0.21, "R-ACA": 0.12, "L-ACA": 0.12, "R-PCA": 0.08, "L-PCA": 0.08}
