"""From a real rig to a certified design: identify the model and its uncertainty from
measured data (``tsmdob identify``).

* :mod:`.log`: the log format (CSV, SI units in the column names) and its strict reader;
* :mod:`.estimate`: estimates with confidence intervals, the least-squares fit behind them;
* :mod:`.first_order`: the first-order model (8)-(9)/(17), output-error fit;
* :mod:`.capstan_fit`: lambda, T_0, k_e and xi_B of Appendix A from a pull-and-loosen log;
* :mod:`.identify`: every log's fits, pooled, mapped onto a parameter set, and the box;
* :mod:`.plan`: excitations to run on the rig (chirp, PRBS, staircase, pull-release).

* :mod:`.friction_fit`: the Dahl stiffness sigma from the plateaus after the reversals.

Not identified (yet): LuGre's parameters.
"""

from .capstan_fit import CapstanFit, fit_capstan
from .estimate import DEFAULT_CONFIDENCE, Estimate, IdentificationError, fit_least_squares
from .first_order import FirstOrderFit, StaticGainFit, first_order_response, fit_first_order, fit_static_gain
from .friction_fit import DahlFit, fit_dahl_stiffness
from .identify import (
    MODELS,
    SUMMARY_KEYS,
    Identification,
    LogIdentification,
    has_reversal_data,
    identified_box,
    identified_params,
    identify,
    identify_log,
)
from .log import LOG_COLUMNS, MIN_SAMPLES, LogError, RigLog, read_log, write_log
from .plan import PLAN_KINDS, peak_voltage, plan_excitation

__all__ = ["CapstanFit", "fit_capstan", "DEFAULT_CONFIDENCE", "Estimate", "IdentificationError", "fit_least_squares",
           "DahlFit", "fit_dahl_stiffness",
           "has_reversal_data", "FirstOrderFit", "StaticGainFit", "first_order_response", "fit_first_order",
           "fit_static_gain", "MODELS",
           "SUMMARY_KEYS", "Identification", "LogIdentification", "identified_box", "identified_params", "identify",
           "identify_log", "LOG_COLUMNS", "MIN_SAMPLES", "LogError", "RigLog", "read_log", "write_log", "PLAN_KINDS",
           "peak_voltage", "plan_excitation"]
