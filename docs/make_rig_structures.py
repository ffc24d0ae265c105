"""The structures of issue 23 item 4 on the rig as docs/make_rig_cascade.py runs cascade_pi:
dynamic coupling, sampled at 10 kHz, a 4096-count motor-shaft encoder, 0.5 ms speed filter
(for the cascades), 0.02 N of force-sensor noise. Writes docs/rig_structures_table.md and
prints it.

    python docs/make_rig_structures.py                  # the table (about 20 minutes on one core)
    python docs/make_rig_structures.py --plants 200 --ids 0-3 --only lqg   # a few plants, one structure
    python docs/make_rig_structures.py --search       # the searches on the nominal preset below

The tests are docs/make_rig_cascade.py's ``evaluate`` (tracking on the reproduce reference
with noise, the hold limit cycle without noise, the voltage noise std on a noisy hold), at
the engine step h = 1 us and again at h/2; a metric is marked converged when halving the
step moves it by at most 10 % or by at most 2 mN / 0.02 V (a limit cycle or noise std that
small is below what the tests resolve).

The designs, each chosen on the *nominal* preset only (the real one is not used to tune),
by ``--search`` (h = 1 us; the lowest rms tracking error plus hold limit cycle with a
voltage noise std of at most 1 V):

* ``cascade_pi``: docs/make_rig_cascade.py's design (the baseline);
* ``lqg``: :data:`tsmdob.control.lqg.LQG_DEFAULTS`, (q_I, rho, w) = (1e7, 1e-3, 0.1 V), of
  ten weight sets. rms / limit cycle / noise (N, N, V) on the nominal preset:
  (1e4, 1e-4, 0.3) 0.255 / 0.059 / 0.64, (1e5, 1e-4, 0.3) 0.122 / 0.045 / 0.79,
  (1e6, 1e-4, 0.3) 0.064 / 0.027 / 0.89, (1e6, 1e-4, 3) 0.067 / 0.061 / 2.23,
  (1e6, 1e-3, 1) 0.076 / 0.033 / 1.03, (1e7, 1e-4, 0.3) 0.045 / 0.025 / 1.25,
  (1e6, 1e-4, 0.1) 0.068 / 0.020 / 0.69, (3e6, 3e-4, 0.3) 0.057 / 0.023 / 0.84,
  (3e6, 3e-4, 0.1) 0.060 / 0.014 / 0.59, (1e7, 1e-3, 0.1) 0.058 / 0.014 / 0.75;
* ``cascade_pi_dob``: cascade_pi's gains with Q = 1/(tau s + 1): tau = 1 ms diverges
  (t = 0.016 s), 5 ms 0.071 / 0.144 / 0.90, 10 ms 0.090 / 0.133 / 0.86, 20 ms 0.094 / 0.094
  / 0.83, 50 ms 0.104 / 0.067 / 0.86; a binomial Q of order 2, relative degree 1: 5 ms 0.131
  / 0.216 / 1.90, 20 ms 0.098 / 0.167 / 0.86. None beats cascade_pi (0.114 / 0.040 / 0.86);
  the table has 5 ms (the lowest rms) and 50 ms (the lowest rms + limit cycle);
* ``hinf``: :data:`tsmdob.control.hinf.HINF_DEFAULTS`, (w_b, k_max) = (1500 rad/s, 20 V/N)
  with M_s = 2 and A = 1e-4, of seven pairs: (60, 50) 0.711 / 0.007 / 0.31, (300, 50) 0.265 /
  0.000 / 0.85, (500, 30) 0.218 / 0.000 / 0.77, (800, 30) 0.172 / 0.000 / 0.89, (600, 100)
  0.156 / 0.004 / 1.36, (1000, 50) 0.141 / 0.003 / 1.23, (1500, 20) 0.151 / 0.000 / 0.95.
"""

from __future__ import annotations

import argparse
import importlib.util
from pathlib import Path

from tsmdob.control.cascade_dob import CascadePIDOB
from tsmdob.control.hinf import HinfMixsyn, slycot_available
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
    if slycot_available():  # the [hinf] extra
        out["hinf"] = HinfMixsyn.from_params(NOM)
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


#: the grids of ``--search``
LQG_GRID = [(1e4, 1e-4, 0.3), (1e5, 1e-4, 0.3), (1e6, 1e-4, 0.3), (1e6, 1e-4, 3.0), (1e6, 1e-3, 1.0),
            (1e7, 1e-4, 0.3), (1e6, 1e-4, 0.1), (3e6, 3e-4, 0.3), (3e6, 3e-4, 0.1), (1e7, 1e-3, 0.1)]
DOB_GRID = [(1, 1e-3), (1, 5e-3), (1, 1e-2), (1, 2e-2), (1, 5e-2), (2, 5e-3), (2, 2e-2)]
HINF_GRID = [(60.0, 50.0), (300.0, 50.0), (500.0, 30.0), (800.0, 30.0), (600.0, 100.0), (1000.0, 50.0),
             (1500.0, 20.0)]


def search():
    """The three searches on the nominal preset (h = 1 us), printed."""
    def show(label, ctrl):
        m = rig.evaluate(NOM, ctrl, TAU_W)
        print(label, {a: round(b, 4) if isinstance(b, float) else b for a, b in m.items()}, flush=True)

    for qi, rho, w in LQG_GRID:
        show(f"lqg q_I={qi:g} rho={rho:g} w={w:g}", LQGServo(NOM, qi, rho, w))
    base = rig.design_controller()
    for order, tau in DOB_GRID:
        show(f"cascade_pi_dob order={order} tau={tau:g}", CascadePIDOB(base, NOM, QFilter.binomial(order, 1, tau)))
    if not slycot_available():
        return
    for wb, k in HINF_GRID:
        show(f"hinf w_b={wb:g} k_max={k:g}", HinfMixsyn(NOM, bandwidth_rad_s=wb, gain_limit_V_per_N=k))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--search", action="store_true")
    ap.add_argument("--plants", type=int, default=200, help="the size of the set the --ids are drawn from")
    ap.add_argument("--ids", default="0-3", help="a range a-b of plant ids of the default uncertainty set")
    ap.add_argument("--only", default=None, help="one structure's name")
    ap.add_argument("--no-write", action="store_true")
    args = ap.parse_args()
    if args.search:
        search()
        return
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
