"""Simulation: references, ``simulate()``, batches, sampled-data control, reference runs
and results. The controllers and their registry live in the control layer
(:mod:`tsmdob.control`) and are re-exported here.

Drivers go through :mod:`tsmdob.sim.engine` (``prepare``, ``run``, ``check_status``,
``to_result``)."""

from ..control import (
    CONTROLLERS,
    PDOB,
    PI,
    PIDOB,
    OpenLoop,
    as_state_space,
    controller_from_name,
    register_controller,
)
from .batch import BatchResult, simulate_batch
from .disturbance import Disturbance, disturbance_from_dict
from .engine import DEFAULT_OUTPUT_DT_S, DEFAULT_STEP_S
from .options import Adaptive, FixedStep, Recording
from .references import (
    Chirp,
    CsvReference,
    MultiSine,
    PiecewiseLinear,
    Ramp,
    Reference,
    Sine,
    Step,
    Sum,
    paper_demo_reference,
    reference_from_dict,
)
from .result import SimulationError, SimulationResult
from .simulate import simulate

__all__ = ["simulate", "simulate_batch", "Disturbance", "disturbance_from_dict", "BatchResult", "DEFAULT_STEP_S",
           "DEFAULT_OUTPUT_DT_S", "SimulationResult", "SimulationError", "OpenLoop", "PI", "PIDOB", "PDOB",
           "controller_from_name", "as_state_space", "CONTROLLERS", "register_controller", "Reference", "Step", "Ramp",
           "Sine", "MultiSine", "Chirp", "PiecewiseLinear", "CsvReference", "Sum", "paper_demo_reference",
           "reference_from_dict", "FixedStep", "Adaptive", "Recording"]
