"""Start-up benchmark of the ``tsmdob`` command (issue 28's targets).

    python benchmarks/startup.py            # 7 runs of each, median wall time

Each command is run in a fresh interpreter, as a user types it, and timed from the outside.
The peers run in the same benchmark: ``python -c pass`` (the interpreter's own start-up, the
floor) and ``python -c "import numpy"`` (what any numerical command pays at least). The
targets are ``tsmdob --help`` within 0.5 s and ``tsmdob presets`` within 1 s; the table
also gives each as a multiple of the peers, which is what stays comparable across machines.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time

CASES = {
    "python -c pass (peer)": [sys.executable, "-c", "pass"],
    "python -c 'import numpy' (peer)": [sys.executable, "-c", "import numpy"],
    "tsmdob --help": [sys.executable, "-m", "tsmdob.cli", "--help"],
    "tsmdob presets": [sys.executable, "-m", "tsmdob.cli", "presets"],
    "tsmdob controllers": [sys.executable, "-m", "tsmdob.cli", "controllers"],
}
TARGETS_S = {"tsmdob --help": 0.5, "tsmdob presets": 1.0}


def wall(cmd: list[str], runs: int) -> float:
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=7)
    args = ap.parse_args(argv)
    res = {name: wall(cmd, args.runs) for name, cmd in CASES.items()}
    floor, numpy_s = res["python -c pass (peer)"], res["python -c 'import numpy' (peer)"]
    print(f"{'command':34s} {'median s':>9s} {'x pass':>7s} {'x numpy':>8s}  target")
    failed = False
    for name, t in res.items():
        target = TARGETS_S.get(name)
        verdict = "" if target is None else (f"<= {target:g} s: " + ("met" if t <= target else "MISSED"))
        failed |= target is not None and t > target
        print(f"{name:34s} {t:9.3f} {t / floor:7.1f} {t / numpy_s:8.2f}  {verdict}")
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
