"""Plants as python-control blocks with block-prefixed parameters."""

from .examples import CSTR_DEFAULTS, cstr, third_order
from .perturbations import (Perturbation, input_saturation,
                            measurement_noise)
from .pure_feedback import (MissingParameterError, PureFeedbackPlant,
                            pure_feedback)
from .shafting import (Friction, LoadDrop, PropellerLoad, ShaftingPlant,
                       marine_line, shafting)

__all__ = ["pure_feedback", "PureFeedbackPlant", "MissingParameterError",
           "third_order", "cstr",
           "CSTR_DEFAULTS", "shafting", "marine_line", "ShaftingPlant",
           "PropellerLoad",
           "Friction", "LoadDrop", "input_saturation", "measurement_noise",
           "Perturbation"]
