"""Monte Carlo robustness sweeps: plants drawn from an uncertainty set over the
physical parameters, each simulated under the scenario's controllers (default: PI and
PI+DOB), results kept chunk by chunk.

* :mod:`.sampling`: the uncertainty set and the seeded draws;
* :mod:`.executors`: serial, process pool or Dask, all through ``concurrent.futures``;
* :mod:`.store`: the Parquet chunk store and the settings file;
* :mod:`.runner`: one chunk's simulations, and :func:`sweep` itself;
* :mod:`.summary`: the summary table; :mod:`.replay`: one sample again, with plots;
* :mod:`.compare`: ``tsmdob compare``, the controllers in three tests on the same plants.

Sample i's parameters come from the i-th child of ``numpy.random.SeedSequence(seed)
.spawn(n)`` (uniform), or from row i of one Latin hypercube drawn from the root seed
(``method="lhs"``), so the same seed gives bit-identical rows under every executor.

Store: one Parquet file per chunk (``data/chunk-00000.parquet``, ...), written to a
temporary name and renamed, plus ``sweep.json`` with the settings at the top. Parquet
because it is columnar and typed, appends by adding files, and pandas and Dask read the
``data/`` subfolder directly (``pandas.read_parquet("tsmdob-sweep/data")``); ``--resume`` skips chunks whose file
exists, so a crash or Ctrl-C loses at
most the chunks in flight and never duplicates a row.
"""

from .compare import compare, compare_summary, format_compare
from .replay import replay
from .runner import METRICS, SWEEP_DEFAULTS, sweep
from .store import load_sweep
from .summary import summarize


def sweep_plots(df, out_dir=None):
    """The CDF and parameter figures of :func:`tsmdob.plots.sweep.sweep_plots` (matplotlib
    is imported only when plotting): (cdf figure, parameter figure, saved paths)."""
    from ..plots.sweep import sweep_plots as plots

    return plots(df, out_dir)


__all__ = ["sweep", "load_sweep", "summarize", "replay", "sweep_plots", "SWEEP_DEFAULTS", "METRICS", "compare",
           "compare_summary", "format_compare"]
