"""Simulation: references, controllers, ``simulate()`` and results."""

from .batch import BatchResult, simulate_batch
from .controllers import PI, PIDOB, OpenLoop, controller_from_name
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
from .simulate import DEFAULT_STEP_S, simulate

__all__ = ["simulate", "simulate_batch", "BatchResult", "DEFAULT_STEP_S", "SimulationResult",
           "SimulationError", "OpenLoop", "PI",
           "PIDOB", "controller_from_name", "Reference", "Step", "Ramp", "Sine", "MultiSine",
           "Chirp", "PiecewiseLinear", "CsvReference", "Sum", "paper_demo_reference",
           "reference_from_dict"]
