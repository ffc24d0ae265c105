"""Test configuration. hypothesis draws the same examples on every run (``derandomize``),
so a CI run is reproducible and a failure can be re-run as it was; set
``TSMDOB_HYPOTHESIS=explore`` to draw fresh examples (how the stick-slip corner of
``test_default_step_is_stable_over_the_admissible_range`` was found)."""

import os

# the tests draw into files: Agg, chosen here because the library never selects a backend
os.environ.setdefault("MPLBACKEND", "Agg")

from hypothesis import settings  # noqa: E402

settings.register_profile("reproducible", derandomize=True)
settings.register_profile("explore", derandomize=False)
settings.load_profile(os.environ.get("TSMDOB_HYPOTHESIS", "reproducible"))
