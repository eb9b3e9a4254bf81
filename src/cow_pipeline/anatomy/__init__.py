"""Cerebral anatomy shared by every stage: vessel labels (labels.py: the TopCoW names, one spelling each, the
inflow trunks) and vascular territories (territories.py). The healthy population's flows are
physiology/'s. This package is the one home of these tables: the label-map reader (io/labelmap.py), the
geometry stage, the cases stage and the reports import them from here. variant.py names the circle's
variant in TopCoW's schema (imported as anatomy.variant, not from here: it needs scipy.ndimage, which the
label tables do not)."""

from .labels import (COMMUNICATING_NAMES, TOPCOW_COMMUNICATING, TOPCOW_INLETS, TOPCOW_LABELS, TOPCOW_SEGMENTS,
                     canonical_label, inflow_class, side_of, topcow_name)
from .territories import TERRITORIES, territory_of, vessel_territories

__all__ = ["COMMUNICATING_NAMES", "TERRITORIES", "TOPCOW_COMMUNICATING", "TOPCOW_INLETS", "TOPCOW_LABELS",
           "TOPCOW_SEGMENTS", "canonical_label", "inflow_class", "side_of", "territory_of", "topcow_name",
           "vessel_territories"]
