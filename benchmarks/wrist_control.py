"""Issue 27's joint-tracking targets on the 2-DOF planar wrist (``planar_wrist()``: Table 2's
tendon and friction, Table 3's motor), for the three joint loops of
:mod:`tsmdob.control.joint_control` in the sampled loop (1 kHz, ZOH, 4096-count encoders on
the joints and on each motor shaft) of :func:`tsmdob.sim.joint_control.simulate_joint_control`.

    python benchmarks/wrist_control.py --plants 20 --pulley-draw  # the saved run (about 20 minutes)
    python benchmarks/wrist_control.py --plants 0   # the nominal wrist only

* tracking: a 30 degree sine at 1 Hz on each joint, the grip's 90 degrees behind the
  pitch's (both joints move all the time), 3 s; rms and worst joint error over t >= 1 s;
* hold: a smoothstep in 0.2 s to (20, -15) degrees, then hold, 2.5 s; over t >= 1.5 s the
  half peak-to-peak of the error after its mean (``sim.metrics.limit_cycle``) and the mean;
* convergence: the tracking case again with solve_ivp's rtol and atol halved;
* plants of the default uncertainty set: ``PhysicalUncertainty.around(lee2025-real,
  lee2025-nominal)`` (+-10 % margin), drawn uniformly (seed 27), mapped onto the wrist:
  its motor (K_t, n_g, eta, R_a, L_a), friction (mu_c) and route (the wrap); the loops stay
  designed on the nominal wrist. The box's pulley radii (the rig's, +-10 % from the margin
  alone) are the wrist's geometry, left at their values; one more run (``--pulley-draw``)
  scales the wrist's pulleys by one draw's factors to show what a miscalibrated routing does
  to the motor-side loops.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import time

import numpy as np

from tsmdob.control.joint_control import backlash_half_width_m, joint_controller
from tsmdob.params.joints import planar_wrist
from tsmdob.params.presets import load_preset
from tsmdob.robust.uncertainty import PhysicalUncertainty
from tsmdob.sim.joint_control import JointHold, JointSines, joint_tracking_metrics, simulate_joint_control

CONTROLLERS = ("joint_pid", "motor_pid", "motor_pid_hysteresis")
SINE = JointSines((math.radians(30.0),) * 2, (1.0, 1.0), (0.0, -math.pi / 2))
HOLD = JointHold((math.radians(20.0), math.radians(-15.0)), 0.2)


def wrist_on(p, base=None, pulleys=False):
    """The planar wrist with a TSMParams draw's motor, friction and route; with ``pulleys``
    its motor and joint pulleys scaled by the draw's factors of the rig's pulleys."""
    base = base or planar_wrist()
    nom = load_preset("lee2025-real").link
    fm = p.link.motor_pulley_radius_m / nom.motor_pulley_radius_m if pulleys else 1.0
    fj = p.link.joint_pulley_radius_m / nom.joint_pulley_radius_m if pulleys else 1.0
    ch = base.chain
    joints = tuple(dataclasses.replace(j, pulley_radius_m=j.pulley_radius_m * fj,
                                       idler_radii_m=tuple(r * fj for r in j.idler_radii_m)) for j in ch.joints)
    motors = tuple(dataclasses.replace(m, pulley_radius_m=m.pulley_radius_m * fm) for m in ch.motors)
    chain = dataclasses.replace(ch, joints=joints, motors=motors)
    return base.replace(chain=chain, motor=p.motor, friction=p.friction, route=p.route, name="draw")


def run(plant, ctrl, ref, duration, settle, **kw):
    t0 = time.perf_counter()
    res = simulate_joint_control(plant, ctrl, ref, duration, **kw)
    m = joint_tracking_metrics(res, settle_s=settle)
    e = res.channels["joint_angle"] - res.channels["joint_reference"]
    m["mean_error_rad"] = e[res.channels["time"] >= settle].mean(axis=0)
    m["wall_s"] = time.perf_counter() - t0
    return m


def deg(x):
    return " ".join(f"{math.degrees(v):8.4f}" for v in np.atleast_1d(x))


def main():
    import platform

    import numpy
    import scipy

    print(f"# {time.strftime('%Y-%m-%d')}; Python {platform.python_version()}, numpy {numpy.__version__}, scipy "
          f"{scipy.__version__}, {platform.machine()}")
    ap = argparse.ArgumentParser()
    ap.add_argument("--plants", type=int, default=6)
    ap.add_argument("--pulley-draw", action="store_true")
    args = ap.parse_args()
    nominal = planar_wrist()
    lam = nominal.friction.coulomb_coefficient * nominal.route.wrap_rad
    k = nominal.tendon.axial_stiffness_N / nominal.tendon.length_m
    d = backlash_half_width_m(nominal.tendon.pretension_N, k, lam)
    print(f"lambda = {lam:.4f}; backlash half-width per tendon (T0/k) tanh(lambda/2) = {d * 1e6:.3f} um: "
          f"pitch {math.degrees(d / 0.004):.4f} deg, grip {math.degrees(d / 0.003):.4f} deg of joint")
    bw = {c: joint_controller(c, nominal, 1e-3).bandwidth_rad_s for c in CONTROLLERS}
    print("loops at their default bandwidths (stable over the box, benchmarks/wrist_loops.py):",
          ", ".join(f"{c} {w:g} rad/s" for c, w in bw.items()))
    print("\n## nominal wrist, 30 deg 1 Hz sines (grip 90 deg behind), rtol 1e-7, atol 1e-10; joints pitch, grip")
    print(f"{'controller':44s} {'rms deg':>17s} {'max deg':>17s}   wall s")
    base = {}
    # the bandwidths that track best on the design wrist but are unstable on part of the box
    extra = [("motor_pid_hysteresis", {"load_compensation": False}), ("joint_pid", {"bandwidth_rad_s": 150.0}),
             ("motor_pid", {"bandwidth_rad_s": 250.0}), ("motor_pid_hysteresis", {"bandwidth_rad_s": 250.0})]
    for c, opts in [(c, {}) for c in CONTROLLERS] + extra:
        ctrl = joint_controller(c, nominal, 1e-3, **opts)
        m = run(nominal, ctrl, SINE, 3.0, 1.0)
        label = c + (" (backlash only)" if "load_compensation" in opts else "")
        if "bandwidth_rad_s" in opts:
            label += f" at {opts['bandwidth_rad_s']:g} rad/s (unstable on part of the box)"
        base[label] = m
        print(f"{label:44s} {deg(m['rms_error_rad'])} {deg(m['max_error_rad'])}   {m['wall_s']:.1f}")
    a, b, cc = (base[c]["rms_error_rad"] for c in CONTROLLERS)
    print(f"c / b = {np.round(cc / b, 3)} (target <= 1/3); c / a = {np.round(cc / a, 3)} (target <= 1)")
    print("\n## convergence: the same with rtol 5e-8, atol 5e-11 (rms deg, change)")
    for c in CONTROLLERS:
        m = run(nominal, c, SINE, 3.0, 1.0, rtol=5e-8, atol=5e-11)
        change = np.degrees(m["rms_error_rad"] - base[c]["rms_error_rad"])
        print(f"{c:34s} {deg(m['rms_error_rad'])}  change {change[0]:+.1e} {change[1]:+.1e}")
    print("\n## nominal wrist, hold at (20, -15) deg after a 0.2 s smoothstep; t >= 1.5 s of 2.5 s")
    print(f"{'controller':34s} {'half p-p deg':>17s} {'mean err deg':>17s} {'max deg':>17s}")
    for c in CONTROLLERS:
        m = run(nominal, c, HOLD, 2.5, 1.5)
        print(f"{c:34s} {deg(m['limit_cycle_rad'])} {deg(m['mean_error_rad'])} {deg(m['max_error_rad'])}")
    if args.plants <= 0:
        return
    unc = PhysicalUncertainty.around(load_preset("lee2025-real"), load_preset("lee2025-nominal"), margin=0.1)
    draws = unc.sample_params(np.random.default_rng(27), args.plants)
    print(f"\n## {args.plants} plants of the default uncertainty set (seed 27); loops designed on the nominal wrist")
    print(f"{'plant':6s} {'controller':22s} {'rms deg':>17s} {'hold half p-p deg':>17s}")
    worst = {c: 0.0 for c in CONTROLLERS}
    ratios = []
    for i, p in enumerate(draws):
        plant = wrist_on(p, nominal)
        print(f"draw {i}: K_t {p.motor.torque_constant_Nm_per_A:.5f}, n_g {p.motor.gear_ratio:.2f}, eta "
              f"{p.motor.efficiency:.3f}, R_a {p.motor.resistance_ohm:.3f}, L_a {p.motor.inductance_H:.2e}, mu_c "
              f"{p.friction.coulomb_coefficient:.4f}, wrap {p.route.wrap_rad:.4f} rad")
        rms = {}
        for c in CONTROLLERS:
            ctrl = joint_controller(c, nominal, 1e-3)
            try:
                m = run(plant, ctrl, SINE, 3.0, 1.0)
                h = run(plant, joint_controller(c, nominal, 1e-3), HOLD, 2.5, 1.5)
            except Exception as exc:  # report a diverged run and go on
                print(f"{i:<6d} {c:22s} failed: {exc}")
                continue
            rms[c] = m["rms_error_rad"]
            worst[c] = max(worst[c], float(np.max(h["limit_cycle_rad"])))
            print(f"{i:<6d} {c:22s} {deg(m['rms_error_rad'])} {deg(h['limit_cycle_rad'])}")
        if len(rms) == 3:
            c_ = rms["motor_pid_hysteresis"]
            ratios.append((c_ / rms["motor_pid"], c_ / rms["joint_pid"]))
    r = np.array(ratios)
    if r.size:
        print(f"worst c/b per joint {r[:, 0].max(axis=0)}; worst c/a per joint {r[:, 1].max(axis=0)}")
    print("worst hold half peak-to-peak, deg:", {c: round(math.degrees(w), 4) for c, w in worst.items()})
    if args.pulley_draw:
        p = draws[0]
        plant = wrist_on(p, nominal, pulleys=True)
        print(f"\n## draw 0 with the wrist's pulleys scaled: motor x{p.link.motor_pulley_radius_m / 0.01:.4f}, "
              f"joint x{p.link.joint_pulley_radius_m / 0.01:.4f}")
        for c in CONTROLLERS:
            m = run(plant, joint_controller(c, nominal, 1e-3), SINE, 3.0, 1.0)
            print(f"{c:34s} rms {deg(m['rms_error_rad'])}")


if __name__ == "__main__":
    main()
