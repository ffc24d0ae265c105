"""Where the first-order fit's extra time constant comes from (README, "From a rig to a
design"): the fitted alpha_1 of a noise-free staircase on the full stall plant against
the closed form L_a + L_s, with the tendon's mass, the Dahl stiffness, the mesh and the
engine step varied one at a time.

    python docs/make_identify_gap.py      # about a minute; prints one row per case

L_s (tsmdob.control.stretch_inductance_H) already uses the compliance the motor sees
while the tendon slides in the pulling direction, l (1 - exp(-lambda)) / (lambda E A)
of (A12), i.e. Kaneko's apparent stiffness, not the tendon's own E A / l.
"""

import dataclasses

import tsmdob
from tsmdob.control import stretch_inductance_H
from tsmdob.identify import RigLog, plan_excitation
from tsmdob.identify.first_order import fit_first_order
from tsmdob.sim import OpenLoop, PiecewiseLinear, simulate

BASE = tsmdob.load_preset("lee2025-real")
#: the README's rig (mu_c 0.12, efficiency 0.58, L_a 0.25 mH), without and with T_0 = 5 N
RIG = BASE.replace(friction=dataclasses.replace(BASE.friction, coulomb_coefficient=0.12),
                   motor=dataclasses.replace(BASE.motor, efficiency=0.58, inductance_H=0.25e-3), name="rig")


def excess(rig, coupling="stall", step_s=5e-7):
    """alpha_1 of the staircase fit over L_a + L_s, minus 1."""
    plan = plan_excitation("staircase", rig, duration_s=0.1)
    ref = PiecewiseLinear(tuple(plan.time), tuple(plan["voltage_V"]))
    run = simulate(rig, OpenLoop(), ref, plan.duration_s, coupling=coupling, step_s=step_s, output_dt_s=5e-5)
    fit = fit_first_order(RigLog({"time_s": run.time, "voltage_V": run.voltage, "force_N": run.force}),
                          rig.motor.resistance_ohm)
    return fit.alpha1.value / (rig.motor.inductance_H + stretch_inductance_H(rig)) - 1.0


def with_(rig, group, **kw):
    return rig.replace(**{group: dataclasses.replace(getattr(rig, group), **kw)})


def main():
    t, f = RIG.tendon, RIG.friction
    cases = []
    for label, rig in (("T_0 = 0", RIG), ("T_0 = 5 N", with_(RIG, "tendon", pretension_N=5.0))):
        cases += [(f"{label}, as built", rig, {}),
                  (f"{label}, step 1 us (one halving up)", rig, {"step_s": 1e-6}),
                  (f"{label}, tendon mass / 100", with_(rig, "tendon", mass_kg=t.mass_kg / 100), {}),
                  (f"{label}, Dahl stiffness x 16",
                   with_(rig, "friction", dahl_stiffness_per_m=16 * f.dahl_stiffness_per_m), {"step_s": 2.5e-7})]
    cases += [("T_0 = 0, 80 segments", with_(RIG, "tendon", segments=80), {}),
              ("T_0 = 0, reduced plant (massless, pure play)", RIG, {"coupling": "stall_reduced", "step_s": 1e-5})]
    for label, rig, kw in cases:
        print(f"{label:48s} alpha_1 / (L_a + L_s) - 1 = {100 * excess(rig, **kw):+6.1f} %", flush=True)


if __name__ == "__main__":
    main()
