"""Test configuration. hypothesis draws the same examples on every run (``derandomize``),
so a CI run is reproducible and a failure can be re-run as it was; set
``TSMDOB_HYPOTHESIS=explore`` to draw fresh examples (how the stick-slip corner of
``test_default_step_is_stable_over_the_admissible_range`` was found)."""

import os
import pathlib
import shutil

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


@pytest.fixture
def seeded_numba_cache(tmp_path):
    """A private numba cache (``NUMBA_CACHE_DIR``) for a subprocess that compiles kernels for
    a type the package does not know (the "add a ..." examples), seeded with a copy of what
    the package has compiled so far: the subprocess compiles only its own variants, and they
    never enter the package's cache (where another process could not unpickle them). The
    copy is laid out as numba's ``UserProvidedCacheLocator`` looks for it."""
    from numba.core.caching import UserProvidedCacheLocator

    cache = tmp_path / "numba-cache"
    src = pathlib.Path(__file__).parents[1] / "src" / "tsmdob"
    for pycache in src.rglob("__pycache__"):
        files = [f for f in pycache.iterdir() if f.suffix in (".nbi", ".nbc")]
        if not files:
            continue
        dest = cache / UserProvidedCacheLocator.get_suitable_cache_subpath(str(pycache.parent / "x.py"))
        dest.mkdir(parents=True, exist_ok=True)
        for f in files:  # numba writes each file whole (a temporary, then a rename)
            shutil.copy2(f, dest / f.name)
    return cache
