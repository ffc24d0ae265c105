"""The joint loops' stability checks and the joint torque loop on the planar wrist (issue 27,
third part): the numbers of the README's "Joint loops: stability checks and C export" and
"Joint torque control against an environment".

    python benchmarks/wrist_loops.py          # about 2 minutes

* the sampled check (:func:`tsmdob.robust.joints.certify_joint_loop`) of each loop at its
  default and at its robust bandwidth, on the 8192 vertices of the wrist's 13 factors and 500
  draws; the gain margin in K_t on the design wrist;
* ``joint_torque``'s sampled check (the environments' stiffness one more factor) at a few
  torque bandwidths with the sensor at the joint and at the motors;
* the checks' batched ZOH exponential against scipy's on the same 2000 models;
* ``joint_torque`` on the wrist with a 1000 N/m spring at 2 cm on each joint: a hold of
  (10, -8) mN m and a 1 Hz sine of 4 mN m about it, with the sensor at the joint or at the
  motors, metrics of the joint's torque over t >= 0.5 s of 1.5 s.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from tsmdob.control.joint_control import joint_controller
from tsmdob.params.groups import Environment
from tsmdob.params.joints import planar_wrist
from tsmdob.robust.joints import LINEARISATIONS, certify_joint_loop, closed_loop_radius
from tsmdob.sim.joint_control import JointHold, JointSines, simulate_joint_control
from tsmdob.sim.metrics import limit_cycle


def gain_margin(ctrl, params, step=1.01):
    """The factor on K_t at which the design wrist's loop first has abs(z) >= 1 (either linearisation)."""
    g = 1.0
    while all(closed_loop_radius(ctrl, params, {"torque_constant_Nm_per_A": g}, lin) < 1.0
              for lin in LINEARISATIONS) and g < 10.0:
        g *= step
    return g


def wrist_env(stiffness_N_per_m=1000.0):
    w = planar_wrist()
    joints = tuple(dataclasses.replace(j, environment=Environment(stiffness_N_per_m, 1.0), contact_length_m=0.02)
                   for j in w.chain.joints)
    return w.replace(chain=dataclasses.replace(w.chain, joints=joints))


def main():
    print(f"# {time.strftime('%Y-%m-%d')}")
    p = planar_wrist()
    print("## sampled checks (8192 vertices + 500 draws, frictionless and sticking); defaults: joint_pid "
          f"{joint_controller('joint_pid', p).bandwidth_rad_s:g}, motor loops "
          f"{joint_controller('motor_pid', p).bandwidth_rad_s:g} rad/s")
    for name, bw in (("joint_pid", 150.0), ("joint_pid", 125.0), ("joint_pid", 100.0), ("motor_pid", 250.0),
                     ("motor_pid", 200.0), ("motor_pid", 190.0), ("motor_pid", 150.0)):
        ctrl = joint_controller(name, p, 1e-3, bandwidth_rad_s=bw)
        c = certify_joint_loop(ctrl, p)
        print(f"{name} {bw:g} rad/s: {c.status}; {c.conditions}; gain margin {gain_margin(ctrl, p):.2f}")
        print(f"    {c.message}")
    print("\n## joint_torque, 1000 N/m at 2 cm per joint; joint torque error over t >= 0.5 s, mN m (pitch, grip)")
    tau = (0.01, -0.008)
    refs = {"hold": JointHold(tau, 0.1), "sine": JointSines((0.004, 0.004), (1.0, 1.0), (0.0, -np.pi / 2), tau)}
    for rk, ref in refs.items():
        for sensor, wt in (("distal", 30.0), ("proximal", 30.0), ("proximal", 10.0)):
            res = simulate_joint_control(wrist_env(), "joint_torque", ref, 1.5,
                                         controller_options={"torque_sensor": sensor, "torque_bandwidth_rad_s": wt})
            t = res.channels["time"]
            w = t >= 0.5
            e = (res.channels["joint_torque"] - res.channels["joint_reference"])[w]
            amp, _ = limit_cycle(t[w], e.T, tail_fraction=1.0)
            print(f"{rk} {sensor} w_t = {wt:g}: rms {np.round(np.sqrt((e ** 2).mean(0)) * 1e3, 4)}, worst "
                  f"{np.round(np.abs(e).max(0) * 1e3, 3)}, half peak-to-peak {np.round(np.asarray(amp) * 1e3, 3)}")
    print("\n## joint_torque's sampled check (16384 vertices with the environments' stiffness + 500 draws)")
    for sensor, wt in (("distal", 10.0), ("distal", 30.0), ("distal", 60.0), ("distal", 100.0), ("proximal", 10.0),
                       ("proximal", 30.0)):
        c = certify_joint_loop("joint_torque", wrist_env(), torque_sensor=sensor, torque_bandwidth_rad_s=wt)
        print(f"{sensor} w_t = {wt:g} rad/s: {c.conditions}\n    {c.message}")
    print("\n## the checks' ZOH: the batched exponential against scipy.linalg.expm, same stack, same process")
    import scipy.linalg as sl

    from tsmdob.robust.discretise import expm_batch
    from tsmdob.robust.joints import joint_linear_model, joint_plants, joint_uncertainty

    sets = joint_plants(joint_uncertainty(), 500)[:2000]
    n = joint_linear_model(p)[0].shape[0]
    M = np.zeros((len(sets), n + 2, n + 2))
    for j, f in enumerate(sets):
        A, B, _, _ = joint_linear_model(p, f, "sticking")
        M[j, :n, :n], M[j, :n, n:] = A * 1e-3, B * 1e-3
    t0 = time.perf_counter()
    E1 = expm_batch(M)
    t1 = time.perf_counter()
    E2 = sl.expm(M)
    t2 = time.perf_counter()
    err = (np.abs(E1 - E2).max(axis=(1, 2)) / np.abs(E2).max(axis=(1, 2))).max()
    print(f"{len(sets)} sticking models ({n + 2} x {n + 2}): batched {(t1 - t0) / len(sets) * 1e6:.1f} us each, "
          f"scipy {(t2 - t1) / len(sets) * 1e6:.1f} us each: {(t2 - t1) / (t1 - t0):.1f}x; largest difference "
          f"{err:.2g} of the largest entry")


if __name__ == "__main__":
    main()
