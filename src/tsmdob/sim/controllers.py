"""The controllers and their registry, re-exported from the control layer where they live
(:mod:`tsmdob.control.controllers`, :mod:`tsmdob.control.registry`,
:mod:`tsmdob.control.discrete`), so that ``tsmdob.sim.controllers`` keeps working."""

from ..control.controllers import NOMINAL_MODELS, PDOB, PI, PIDOB, OpenLoop, check_dob_fields, dob_nominal_polys
from ..control.discrete import DISCRETISATION_METHODS, discretise, dob_blocks
from ..control.registry import (
    CONTROLLERS,
    ControllerEntry,
    as_state_space,
    controller_from_name,
    controller_label,
    register_controller,
    resolve_controller,
)

__all__ = ["OpenLoop", "PI", "PIDOB", "PDOB", "NOMINAL_MODELS", "controller_from_name", "as_state_space",
           "CONTROLLERS", "ControllerEntry", "register_controller", "controller_label", "resolve_controller",
           "discretise", "dob_blocks", "DISCRETISATION_METHODS", "check_dob_fields", "dob_nominal_polys"]
