"""Scenarios: a plant, controllers, a reference and run settings, from TOML, and the
runs behind ``tsmdob reproduce``, ``tsmdob simulate`` and ``tsmdob export-c``.

* :mod:`.model`: the :class:`Scenario` object and the paper's scenario;
* :mod:`.config`: TOML tables in and out (strict keys; the nominal plant by value);
* :mod:`.runner`: running every controller of a scenario and writing the outputs;
* :mod:`.report`: the metrics table printed by the CLI;
* :mod:`.export`: the scenario's controller as C99, and as an FMI 2.0 co-simulation FMU;
* :mod:`.pil`: processor-in-the-loop, the exported controller on an emulated Cortex-M4F.

A scenario file has the parameter sections of :mod:`tsmdob.params.toml_io` (or
``simulation.plant = "<preset>"`` instead of them), a ``[simulation]`` table, a
``[reference]`` table, optionally a ``[disturbance]`` table (``input_V`` and
``measurement_N`` signal tables of the kinds of ``[reference]``, ``noise_std_N``,
``noise_seed``), an ``[analysis]`` table (``operating_point_N`` for the limit-cycle
prediction of ``tsmdob analyze``), a ``[nominal]`` table (the nominal plant's parameter
sections and ``name``; or ``simulation.nominal = "<preset>"``), an ``[uncertainty]`` table
(``name = [lower, upper]`` for names of ``tsmdob.robust.PHYSICAL_PARAMETERS`` and
``PLANT_PARAMETERS``: the box ``tsmdob analyze`` and ``tsmdob sweep`` use instead of the
plant-nominal span widened by the margin; ``tsmdob identify --scenario`` writes one), a
``[pil]`` table (``clock_mhz``, default 168, and ``cycles_per_instruction``, default 2: the
instruction budget of ``tsmdob pil``) and a ``[sampling]`` table::

    [simulation]
    controller = "compare"     # a registered controller (open_loop | pi | pi_dob), a list
                               # of them, or compare (= ["pi", "pi_dob"])
    coupling = "stall"         # a registered plant model: stall | dynamic
    duration_s = 1.0
    step_s = 1e-6              # engine step (the smallest one if adaptive)
    adaptive = false           # true: steps chosen by the local error estimate ...
    error_tol_N = 1e-3         # ... each step's error on every tension below this, N ...
    max_step_s = 5.12e-4       # ... up to this step, s
    output_dt_s = 5e-5         # recorded sample spacing
    nominal = "lee2025-nominal"  # P_n for the DOB: a preset name, or "self"
    q_order = 1                # Q-filter (13): binomial, (tau s + 1)^q_order ...
    q_relative_degree = 1
    nominal_model = "first_order"  # the DOB's P_n: first_order (9) or compliance_aware

    [reference]
    kind = "step"
    amplitude = 5.0

PI gains and tau come from the plant's ``[controller]`` table.
"""

from ..params.toml_io import ConfigError
from .analysis import analyze_scenario
from .config import load_scenario, new_scenario_toml, scenario_from_dict, scenario_to_dict
from .export import export_controller_c, export_controller_fmu
from .model import COMPARE, Scenario, paper_scenario
from .pil import format_pil, run_pil
from .report import format_metrics
from .runner import reproduce, run_controllers, run_scenario, simulate_config, write_outputs

__all__ = ["analyze_scenario", "new_scenario_toml",
           "Scenario", "paper_scenario", "COMPARE", "scenario_from_dict", "scenario_to_dict",
           "load_scenario", "run_scenario", "run_controllers", "write_outputs", "reproduce", "simulate_config",
           "export_controller_c", "format_metrics", "ConfigError", "run_pil", "format_pil", "export_controller_fmu"]
