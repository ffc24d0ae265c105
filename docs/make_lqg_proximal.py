"""Can a proximal tension sensor shrink ``lqg``'s hold limit cycle? An experiment on the rig of
``docs/examples/rig_lqg_tuned.toml`` (dynamic coupling, 10 kHz, a 4096-count encoder), kept
because its answer is no (README, "200 plants on the sampled loop", the hold's limit cycle).

The README found that the rig's ``lqg`` hunts at the hold at 13-23 mN, a sawtooth of about one
encoder count's force, and that only sub-count information would shrink it. The sampled loop
has a proximal load cell (``[sampling] proximal_noise_std_N``; the measurement
``proximal_tension_N``, T_in where the tendon leaves the motor pulley). This script gives the
Kalman filter of :mod:`tsmdob.control.lqg` that third reading: the design model's third output
is T_in = k (q_1 + rho_l theta_l) of the linear frictionless dynamic model (the same model,
the same modal truncation), with a measurement noise std ``design_N`` in ``dlqe``; optionally
a random-walk bias state on that reading (std ``bias_N`` per sample), so the filter can take
the capstan's band as a slow offset. The regulator (``dlqr``), the integrator and the
reference input are the default ``lqg``'s.

It runs compare's disturbance test (a ramp to the hold, the limit cycle over 0.25-0.5 s, no
force noise; the proximal cell with ``run_N`` of white noise) on plants of the 200-plant
comparison (``tsmdob compare docs/examples/rig_lqg_tuned.toml --samples 200``; default 77, 40
and 141, the README's) and prints each variant's hold cycle amplitude and frequency.

    python docs/make_lqg_proximal.py                 # 2 us, about a minute per variant on one core
    python docs/make_lqg_proximal.py --step 5e-6 --ids 77
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import time
from pathlib import Path

import numpy as np

from tsmdob.control.contract import Capabilities
from tsmdob.control.lqg import LQGSampled, LQGServo, modal_truncation
from tsmdob.control.sensors import encoder_resolution_rad
from tsmdob.plant import plant_model
from tsmdob.sweep.compare import compared_scenario, evaluate_controller, noise_seed
from tsmdob.sweep.runner import spec_engine, sweep_spec
from tsmdob.sweep.sampling import draw_samples, sample_plant

HERE = Path(__file__).parent
MEASURED = ("force_N", "motor_angle_rad", "proximal_tension_N")


def design_model(nominal, cutoff_rad_s):
    """lqg's design model with T_in as a third output (continuous; input v_m)."""
    import control

    model = plant_model(nominal, "dynamic")
    P = model.linear_frictionless()
    g = model.param_dict
    f = nominal.tendon.segments
    C = np.zeros((3, P.nstates))
    C[0] = np.asarray(P.C)[0] * math.exp(-nominal.friction_exponent)
    C[1, 2 * f + 1] = 1.0  # theta_l
    C[2, 0], C[2, 2 * f + 1] = g["k"], g["k"] * g["rho_l"]  # T_in = k (q_1 + rho_l theta_l)
    return modal_truncation(control.ss(P.A, P.B, C, np.zeros((3, 1))), cutoff_rad_s)


def design(model, Ts, servo, angle_noise_rad, design_N, bias_N):
    """lqg's servo (its regulator, integrator and reference input: :meth:`LQGServo.design`)
    with a Kalman filter on the three readings of ``model`` (and the bias state when bias_N >
    0). The truncation's modal coordinates come from A alone, so ``model``'s A and B are
    those of lqg's own design model, and its first two outputs are lqg's."""
    import control

    base = servo.design(Ts, angle_noise_rad)
    A, B = base.A, base.B
    C = np.asarray(model.C, float)  # ZOH leaves C as it is
    np.testing.assert_array_equal(C[:2], base.C)
    n = A.shape[0]
    G, W, Kx, Nx = B, np.array([[servo.process_noise_V ** 2]]), base.K_x, base.N_x
    if bias_N > 0:  # b[k+1] = b[k] + w_b, read on T_in only; the regulator ignores it
        A = np.block([[A, np.zeros((n, 1))], [np.zeros((1, n)), np.ones((1, 1))]])
        B = np.vstack([B, [[0.0]]])
        C = np.hstack([C, [[0.0], [0.0], [1.0]]])
        G = np.block([[G, np.zeros((n, 1))], [np.zeros((1, 1)), np.ones((1, 1))]])
        W = np.diag([servo.process_noise_V ** 2, bias_N ** 2])
        Kx, Nx = np.r_[Kx, 0.0], np.r_[Nx, 0.0]
    L, _, Eo = control.dlqe(A, G, C, W, np.diag([servo.force_noise_N ** 2, angle_noise_rad ** 2, design_N ** 2]))
    M = np.linalg.solve(A, np.asarray(L, float))
    return dataclasses.replace(base, A=A, B=B, C=C, K_x=Kx, M=M, N_x=Nx, observer_poles=np.asarray(Eo))


class ProximalSampled(LQGSampled):
    """LQGSampled reading T_in too (its step is generic in the number of readings)."""

    measurements = MEASURED


@dataclasses.dataclass(frozen=True)
class ProximalLQG(LQGServo):
    """The default lqg with T_in in its Kalman filter (this experiment only; not registered)."""

    design_N: float = 0.02
    bias_N: float = 0.0
    capabilities = Capabilities(continuous=False, sampled=True, exportable=False, measurements=MEASURED, tunable=())

    def sampled_controller(self, settings):
        res = encoder_resolution_rad(settings.encoder_counts_per_rev, self.nominal.motor.gear_ratio)
        d = design(design_model(self.nominal, self.cutoff_rad_s), settings.sample_time_s, self, res / math.sqrt(12.0),
                   self.design_N, self.bias_N)
        return ProximalSampled(d, settings.v_max_V, settings.anti_windup, self.kind,
                               capstan_exponent=self.capstan_ff_fraction * self.nominal.friction_exponent)


#: (label, design_N, bias_N, run_N): None is the default lqg (no proximal reading)
VARIANTS = [("lqg (encoder and load cell)", None, 0.0, 0.0),
            ("+ T_in, trusted as the cell's 0.02 N", 0.02, 0.0, 0.02),
            ("+ T_in, a noise-free cell", 0.05, 0.0, 0.0),
            ("+ T_in, trusted as 0.05 N", 0.05, 0.0, 0.02),
            ("+ T_in, trusted as 0.2 N", 0.2, 0.0, 0.02),
            ("+ T_in with a bias state (1e-3 N per sample)", 0.02, 1e-3, 0.02),
            ("+ T_in with a bias state (1e-2 N per sample)", 0.02, 1e-2, 0.02)]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--step", type=float, default=2e-6)
    ap.add_argument("--ids", default="77,40,141")
    args = ap.parse_args()
    scn, opts, settings = compared_scenario(HERE / "examples" / "rig_lqg_tuned.toml", "lqg")
    spec = sweep_spec(scn, opts, 200, 0, default_engine="fixed", sampled=True, step_s=args.step)
    ids = [int(x) for x in args.ids.split(",")]
    plants = [sample_plant(scn.params, vals) for _, vals, _ in draw_samples(spec, ids)]
    base = scn.controllers()["lqg"]
    print(f"plants {ids} of the 200, step {args.step:g} s; hold limit cycle amplitude [mN] and frequency [Hz]")
    print("| variant | amplitude [mN] | frequency [Hz] | wall [s] |\n|---|---|---|---|")
    for label, design_N, bias_N, run_N in VARIANTS:
        ctrl = base if design_N is None else ProximalLQG(
            **{f.name: getattr(base, f.name) for f in dataclasses.fields(LQGServo)}, design_N=design_N, bias_N=bias_N)
        s = dataclasses.replace(scn, sampling=dataclasses.replace(scn.sampling, proximal_noise_std_N=run_N))
        t0 = time.perf_counter()
        status, _, m = evaluate_controller(s, ctrl, plants, settings, engine=spec_engine(spec, s.coupling),
                                           noise_seed=noise_seed(spec), tests=("disturbance",))["disturbance"]
        runs = list(zip(status, m["limit_cycle_amplitude_N"], strict=True))
        amp = ", ".join("diverged" if st else f"{1e3 * a:.1f}" for st, a in runs)
        freq = ", ".join("" if st else f"{x:.1f}" for st, x in zip(status, m["limit_cycle_frequency_Hz"], strict=True))
        print(f"| {label} | {amp} | {freq} | {time.perf_counter() - t0:.0f} |", flush=True)


if __name__ == "__main__":
    main()
