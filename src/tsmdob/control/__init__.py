"""The control layer: linear control theory on python-control objects (the first-order
plant (7)-(9), PI (18), Q-filters (13)/(20), the DOB loop of Figure 2) and the control
objects the engine runs: the controllers and feedforwards of the controller contract,
their registry (:data:`CONTROLLERS`) and the discrete (sampled-data) runtime
(:mod:`tsmdob.control.discrete`).

Nothing here imports the simulation engine; :mod:`tsmdob.sim` imports this layer and
re-exports the controllers under their old names.
"""

from .cascade import CascadePI
from .cascade_dob import CascadePIDOB
from .contract import MEASUREMENTS, Capabilities, Controller, LoopParts, MeasurementLoop, capabilities_of, loop_of
from .controllers import NOMINAL_MODELS, PDOB, PI, PIDOB, OpenLoop
from .discrete import METHODS, DiscreteController, SampledSettings, discretise, sampled_controller
from .dob import (
    ControllerSS,
    dob_controller,
    dob_equivalent,
    nominal_closed_loop,
    open_loop_controller,
    pi_controller_ss,
)
from .feedforward import CapstanFeedforward, HysteresisInverse, branch_state
from .hinf import HinfMixsyn
from .lqg import LQGServo
from .plant_tf import (
    FirstOrderCoefficients,
    compliance_aware_coefficients,
    compliance_aware_plant,
    dynamic_model_polys,
    first_order_coefficients,
    first_order_plant,
    stretch_inductance_H,
)
from .proximal import ProximalTensionPI
from .proximal_cascade import ProximalCascade
from .qfilter import QFilter, pi_controller
from .registry import (
    CONTROLLERS,
    ControllerEntry,
    as_state_space,
    controller_from_name,
    controller_label,
    register_controller,
    resolve_controller,
)

__all__ = ["FirstOrderCoefficients", "first_order_coefficients", "first_order_plant", "compliance_aware_plant",
           "compliance_aware_coefficients", "stretch_inductance_H", "dynamic_model_polys",
           "QFilter", "pi_controller", "ControllerSS", "dob_controller", "dob_equivalent", "pi_controller_ss",
           "open_loop_controller", "nominal_closed_loop",
           "OpenLoop", "PI", "PIDOB", "PDOB", "NOMINAL_MODELS", "CapstanFeedforward", "HysteresisInverse",
           "branch_state", "CONTROLLERS", "ControllerEntry", "register_controller", "controller_label",
           "controller_from_name", "resolve_controller", "as_state_space",
           "SampledSettings", "DiscreteController", "METHODS", "discretise", "sampled_controller",
           "Controller", "Capabilities", "MEASUREMENTS", "CascadePI", "LoopParts", "MeasurementLoop", "capabilities_of",
           "loop_of", "LQGServo", "CascadePIDOB", "HinfMixsyn", "ProximalTensionPI",
           "ProximalCascade"]
