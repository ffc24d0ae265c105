"""Before/after benchmark of the engine loop: the wall time per simulated second of the
default engine paths, on the reproduce scenario (f = 20, PI+DOB, paper_demo_reference),
plus the other plants' engines.

    python benchmarks/engine_loop.py                 # this checkout's tsmdob
    PYTHONPATH=/path/to/old/src python benchmarks/engine_loop.py --label before

Run it for two checkouts alternately (``--repeat`` times each, same machine state) and
compare the minima: a refactor of the kernels must not slow the default engine (the
fixed-step stall plant) by more than 3 %. Each row also reports its ratio to a peer
measured in the same process (numpy's 20 x 20 matrix-vector product, repeated), so runs
made under different machine load can be compared too.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import tsmdob
from tsmdob.sim import PI, PIDOB, paper_demo_reference, simulate

REAL = tsmdob.load_preset("lee2025-real")
NOM = tsmdob.load_preset("lee2025-nominal")


def peer_s(reps: int = 200_000) -> float:
    """Wall time of ``reps`` 20 x 20 matrix-vector products (the in-process peer)."""
    a = np.random.default_rng(0).standard_normal((20, 20))
    x = np.ones(20)
    t0 = time.perf_counter()
    for _ in range(reps):
        x = a @ x
        x /= np.abs(x).max()
    return time.perf_counter() - t0


def cases():
    ref = paper_demo_reference()
    pidob = PIDOB.from_params(NOM)
    pi = PI.from_params(NOM)
    return [
        ("stall PI+DOB fixed 1 us (default)", dict(params=REAL, controller=pidob, reference=ref, duration_s=0.05,
                                                    step_s=1e-6)),
        ("stall PI+DOB adaptive 1e-3 N", dict(params=REAL, controller=pidob, reference=ref, duration_s=0.3,
                                              adaptive=True, error_tol_N=1e-3)),
        ("dynamic PI fixed 1 us", dict(params=REAL, controller=pi, reference=ref, duration_s=0.015, step_s=1e-6,
                                       coupling="dynamic")),
        ("reduced PI+DOB 100 us", dict(params=REAL, controller=pidob, reference=ref, duration_s=1.0, step_s=1e-4,
                                       coupling="stall_reduced")),
    ]


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--label", default="this checkout")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)
    print(f"# {args.label}: tsmdob from {tsmdob.__file__}")
    for name, kw in cases():
        short = dict(kw, duration_s=min(kw["duration_s"], 2e-3))
        simulate(**short)  # compile or load the cache outside the timing
        best = np.inf
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            simulate(**kw)
            best = min(best, (time.perf_counter() - t0) / kw["duration_s"])
        peer = min(peer_s() for _ in range(2))
        print(f"{name:36s} {best:9.4f} s per simulated s   {best / peer:8.3f} x peer")


if __name__ == "__main__":
    main()
