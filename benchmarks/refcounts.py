"""numba's reference counts per engine step: the count that decides whether a step loop
through workspace tuples runs as fast as one with its arrays as local variables.

    python benchmarks/refcounts.py                  # this checkout's tsmdob
    PYTHONPATH=/path/to/old/src python benchmarks/refcounts.py

Each engine runs the default scenario (stall plant, PI+DOB, fixed 1 us steps) in a
subprocess with ``NUMBA_DEBUG_NRT=1`` (numba then prints every NRT_Incref and
NRT_Decref) and an empty ``NUMBA_CACHE_DIR`` (that flag acts at compile time, so this
compiles every engine afresh: a few minutes on two cores). The count per step is the
difference between a run of 2n and one of n steps, divided by n: the start and the end
of a run cancel. Each count is an atomic operation on the array's header; at about 10 ns
each, 100 of them per step make a 1 us step about twice as slow. Where the default
engine is a written-out loop (``trapezoid.run_segment_plant``), it is counted beside
``loop.run_engine`` run with the segment hooks.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile

CHILD = r"""
import sys
import tsmdob
from tsmdob.sim import PIDOB, paper_demo_reference
from tsmdob.kernels.layout import DIAG
from tsmdob.sim.engine import prepare
import importlib

mod, fn = sys.argv[1].rsplit(".", 1)
engine = getattr(importlib.import_module(mod), fn)
real, nominal = tsmdob.load_preset("lee2025-real"), tsmdob.load_preset("lee2025-nominal")
prep = prepare(real, PIDOB.from_params(nominal), paper_demo_reference(), 1e-3)
kc = prep.kernel_controller
nc = kc.M1.shape[-1]
M1, M2 = kc.M1.reshape((-1, nc, nc)), kc.M2.reshape((-1, nc, 2))
for n_steps in (int(sys.argv[2]), 2 * int(sys.argv[2])):
    state, rec, diag = prep.initial_state(), prep.record_buffer(1), prep.diag_buffer()
    print("=== run", n_steps, flush=True)
    engine(prep.kernel_plant, prep.phi, M1, M2, kc.C, kc.D, prep.inputs, state, prep.settings, n_steps, prep.every,
           rec, 1, diag)
    print("=== newton", diag[DIAG.newton_total] / diag[DIAG.steps], flush=True)
"""


def counts(engine: str, n_steps: int = 200) -> tuple[float, float]:
    """(reference counts per step, Newton iterations per step) of ``engine`` (a dotted name)."""
    env = dict(os.environ, NUMBA_DEBUG_NRT="1", NUMBA_CACHE_DIR=tempfile.mkdtemp(prefix="tsmdob-nrt-"))
    out = subprocess.run([sys.executable, "-c", CHILD, engine, str(n_steps)], env=env, capture_output=True,
                         text=True, check=True).stdout
    runs = out.split("=== run")[1:]
    increfs = [part.count("NRT_Incref") for part in runs]
    newton = float(runs[-1].split("=== newton")[1].split()[0])
    return (increfs[1] - increfs[0]) / n_steps, newton


def main():
    import tsmdob.kernels.trapezoid as trapezoid

    engines = ["tsmdob.kernels.loop.run_engine"]
    if hasattr(trapezoid, "run_segment_plant"):
        engines.insert(0, "tsmdob.kernels.trapezoid.run_segment_plant")
    print(f"# tsmdob from {trapezoid.__file__}")
    for engine in engines:
        per_step, newton = counts(engine)
        print(f"{engine:46s} {per_step:7.1f} reference counts per step ({newton:.1f} Newton iterations per step)")


if __name__ == "__main__":
    main()
