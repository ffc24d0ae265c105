"""Test configuration. hypothesis draws the same examples on every run (``derandomize``),
so a CI run is reproducible and a failure can be re-run as it was; set
``TSMDOB_HYPOTHESIS=explore`` to draw fresh examples (how the stick-slip corner of
``test_default_step_is_stable_over_the_admissible_range`` was found)."""

import os

# the tests draw into files: Agg, chosen here because the library never selects a backend
os.environ.setdefault("MPLBACKEND", "Agg")

import pytest  # noqa: E402
from hypothesis import settings  # noqa: E402

settings.register_profile("reproducible", derandomize=True)
settings.register_profile("explore", derandomize=False)
settings.load_profile(os.environ.get("TSMDOB_HYPOTHESIS", "reproducible"))


#: a short step scenario for tsmdob design's gate and objectives tests: a 0.2 s tracking
#: run, a 0.3 s hold (its limit cycle over 0.1-0.2 s), the search, re-scores and gate from
#: 10 us on the scenario's plant + 2 draws. Tests append [design] keys it does not set.
GATE_SCENARIO = """[simulation]
plant = "lee2025-real"
nominal = "lee2025-nominal"
duration_s = 0.2

[reference]
kind = "step"
amplitude = 3.0

[compare]
hold_duration_s = 0.3
disturbance_time_s = 0.2
noise_duration_s = 0.1

[design]
full_step_s = 1e-5
confirm_step_s = 1e-5
limit_cycle_N = 0.05
verify_samples = 2
verify_step_s = 1e-5
min_step_s = 2.5e-6
convergence_plants = 1
"""


@pytest.fixture
def gate_scenario():
    """The text of :data:`GATE_SCENARIO`."""
    return GATE_SCENARIO
