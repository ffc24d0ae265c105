"""The structures of issue 23 item 4 on the rig as docs/make_rig_cascade.py runs cascade_pi:
dynamic coupling, sampled at 10 kHz, a 4096-count motor-shaft encoder, 0.5 ms speed filter
(for the cascades), 0.02 N of force-sensor noise. Writes docs/rig_structures_table.md and
prints it.

    python docs/make_rig_structures.py                  # the table (about 20 minutes on one core)
    python docs/make_rig_structures.py --plants 200 --ids 0-3 --only lqg   # a few plants, one structure

The tests are docs/make_rig_cascade.py's ``evaluate`` (tracking on the reproduce reference
with noise, the hold limit cycle without noise, the voltage noise std on a noisy hold), at
the engine step h = 1 us and again at h/2; a metric is marked converged when halving the
step moves it by at most 10 % or by at most 2 mN / 0.02 V (a limit cycle or noise std that
small is below what the tests resolve).

The designs, each chosen on the *nominal* preset only (the real one is not used to tune):

* ``cascade_pi``: docs/make_rig_cascade.py's design (the baseline);
* ``lqg``: :data:`tsmdob.control.lqg.LQG_DEFAULTS` (a search of nine weight sets: the
  lowest rms + limit cycle with a voltage noise std of at most 1 V);
* ``cascade_pi_dob``: cascade_pi's gains with Q = 1/(tau s + 1); tau = 5 ms gives the
  lowest rms and 50 ms the lowest rms + limit cycle of tau in {1, 5, 10, 20, 50} ms on the
  nominal preset (1 ms diverges; a second-order Q at 5 and 20 ms was worse).
"""

from __future__ import annotations

import argparse
import importlib.util
from pathlib import Path

from tsmdob.control.cascade_dob import CascadePIDOB
from tsmdob.control.lqg import LQGServo
from tsmdob.control.qfilter import QFilter

HERE = Path(__file__).parent
_spec = importlib.util.spec_from_file_location("make_rig_cascade", HERE / "make_rig_cascade.py")
rig = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(rig)
REAL, NOM = rig.REAL, rig.NOM
TAU_W = rig.DESIGN["speed_filter_time_constant_s"]


def structures() -> dict:
    """name -> controller, each designed on the nominal preset."""
    base = rig.design_controller()
    out = {"cascade_pi": base, "lqg": LQGServo.from_params(NOM)}
    for tau in (5e-3, 5e-2):
        out[f"cascade_pi_dob (Q {1e3 * tau:g} ms)"] = CascadePIDOB(base, NOM, QFilter.first_order(tau))
    try:
        from tsmdob.control.hinf import HinfMixsyn

        out["hinf"] = HinfMixsyn.from_params(NOM)
    except ImportError:  # slycot (the [hinf] extra) is not installed
        pass
    return out


def converged(a: float, b: float, floor: float) -> bool:
    """Whether halving the step moved the metric by at most 10 % or ``floor``."""
    return abs(a - b) <= max(0.1 * max(abs(a), abs(b)), floor)


def row(name, plant, ctrl) -> str:
    m1 = rig.evaluate(plant, ctrl, TAU_W, 1e-6)
    m2 = rig.evaluate(plant, ctrl, TAU_W, 5e-7)
    if "diverged" in m1 or "diverged" in m2:
        return (f"| {plant.name} | {name} | diverged (h: {m1.get('diverged', 'no')}, h/2: {m2.get('diverged', 'no')})"
                " | | |")
    cells = []
    for key, floor, fmt in (("rms_N", 2e-3, "{:.3f}"), ("limit_cycle_N", 2e-3, "{:.3f}"),
                            ("voltage_noise_V", 0.02, "{:.2f}")):
        a, b = m1[key], m2[key]
        mark = "" if converged(a, b, floor) else " (not converged)"
        cells.append(f"{fmt.format(a)} / {fmt.format(b)}{mark}")
    return f"| {plant.name} | {name} | " + " | ".join(cells) + " |"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--plants", type=int, default=200, help="the size of the set the --ids are drawn from")
    ap.add_argument("--ids", default="0-3", help="a range a-b of plant ids of the default uncertainty set")
    ap.add_argument("--only", default=None, help="one structure's name")
    ap.add_argument("--no-write", action="store_true")
    args = ap.parse_args()
    a, b = map(int, args.ids.split("-"))
    plants = [REAL, NOM] + [p.replace(name=f"set #{i}") for i, p in rig.plant_set(args.plants, range(a, b + 1))]
    lines = ["| plant | structure | rms tracking [N], h / h/2 | hold limit cycle [N], h / h/2 "
             "| voltage noise std [V], h / h/2 |", "|---|---|---|---|---|"]
    ctrls = structures()
    for plant in plants:
        for name, ctrl in ctrls.items():
            if args.only and not name.startswith(args.only):
                continue
            lines.append(row(name, plant, ctrl))
            print(lines[-1], flush=True)
    head = ("Issue 23's structures on the dynamic coupling: 10 kHz, ZOH, 4096-count encoder, 0.02 N force noise, "
            f"speed filter tau_w = {1e3 * TAU_W:g} ms (the cascades); engine step h = 1 us and h/2. Plants: the two "
            f"presets and draws {a}-{b} of {args.plants} from the default uncertainty set (seed 0). Written by "
            "docs/make_rig_structures.py.\n\n")
    if not args.no_write:
        (HERE / "rig_structures_table.md").write_text(head + "\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
