"""Linear control theory on python-control objects: the first-order plant (7)-(9),
PI (18), Q-filters (13)/(20) and the DOB loop of Figure 2."""

from .dob import (
           ControllerSS,
           dob_controller,
           dob_equivalent,
           nominal_closed_loop,
           open_loop_controller,
           pi_controller_ss,
)
from .plant_tf import (
    FirstOrderCoefficients,
    compliance_aware_coefficients,
    compliance_aware_plant,
    first_order_coefficients,
    first_order_plant,
    stretch_inductance_H,
)
from .qfilter import QFilter, pi_controller

__all__ = ["FirstOrderCoefficients", "first_order_coefficients", "first_order_plant", "compliance_aware_plant",
           "compliance_aware_coefficients", "stretch_inductance_H",
           "QFilter", "pi_controller", "ControllerSS", "dob_controller", "dob_equivalent", "pi_controller_ss",
           "open_loop_controller", "nominal_closed_loop"]
