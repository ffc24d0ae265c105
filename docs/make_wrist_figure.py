"""Joint-angle control of the 2-DOF planar wrist (issue 27): the three joint loops on a 30
degree, 1 Hz sine on each joint (the grip 90 degrees behind the pitch), and the pull-pull
TSM's hysteresis loop, joint angle against motor angle, uncompensated and compensated.

    python docs/make_wrist_figure.py      # writes docs/wrist_tracking.png (about 30 s)
"""

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from tsmdob.params.joints import planar_wrist  # noqa: E402
from tsmdob.routing import coupling_matrix  # noqa: E402
from tsmdob.sim.joint_control import JointSines, joint_tracking_metrics, simulate_joint_control  # noqa: E402

SINE = JointSines((math.radians(30.0),) * 2, (1.0, 1.0), (0.0, -math.pi / 2))
LABELS = {"joint_pid": "joint-encoder PID", "motor_pid": "motor PID",
          "motor_pid_hysteresis": "motor PID + inverse hysteresis"}


def main(out=Path(__file__).parent / "wrist_tracking.png"):
    wrist = planar_wrist()
    C = coupling_matrix(wrist)
    runs = {c: simulate_joint_control(wrist, c, SINE, 3.0) for c in LABELS}
    fig, axes = plt.subplots(2, 2, figsize=(11, 7.5))
    t0 = 1.0
    for k, name in enumerate(("pitch", "grip")):
        ax = axes[0, k]
        for c, res in runs.items():
            t = res.channels["time"]
            w = t >= t0
            e = np.degrees(res.channels["joint_angle"][:, k] - res.channels["joint_reference"][:, k])
            rms = math.degrees(joint_tracking_metrics(res, settle_s=t0)["rms_error_rad"][k])
            ax.plot(t[w], e[w], lw=0.9, label=f"{LABELS[c]}: rms {rms:.4f} deg")
        ref = runs["motor_pid"].channels["joint_reference"][:, k]
        t = runs["motor_pid"].channels["time"]
        ax2 = ax.twinx()
        ax2.plot(t[t >= t0], np.degrees(ref[t >= t0]), color="0.7", lw=0.8, ls="--")
        ax2.set_ylabel(f"{name} reference, deg (dashed)", color="0.5")
        ax.set_xlabel("time, s")
        ax.set_ylabel(f"{name} error q - q_r, deg")
        ax.set_title(f"{name}: tracking error (reference +/-30 deg, 1 Hz)")
        ax.legend(fontsize=7, loc="upper left")
    # the TSM's hysteresis: the joint's deviation from the stiff map C theta against the motor angle
    ax = axes[1, 0]
    for c in ("motor_pid", "motor_pid_hysteresis"):
        res = runs[c]
        w = res.channels["time"] >= t0
        th = res.channels["motor_angle"][w]
        q = res.channels["joint_angle"][w]
        dev = q[:, 0] - (th @ C.T)[:, 0]
        ax.plot(np.degrees(th[:, 0]), np.degrees(dev), lw=0.9, label=LABELS[c])
    ax.set_xlabel("pitch motor angle theta, deg")
    ax.set_ylabel("q_pitch - (C theta)_pitch, deg")
    ax.set_title("hysteresis loop: joint angle against motor angle")
    ax.legend(fontsize=8)
    ax = axes[1, 1]
    for c in ("motor_pid", "motor_pid_hysteresis"):
        res = runs[c]
        w = res.channels["time"] >= t0
        ax.plot(np.degrees(res.channels["joint_reference"][w, 0]),
                np.degrees(res.channels["joint_angle"][w, 0] - res.channels["joint_reference"][w, 0]), lw=0.9,
                label=LABELS[c])
    ax.set_xlabel("pitch reference q_r, deg")
    ax.set_ylabel("q_pitch - q_r, deg")
    ax.set_title("tracking hysteresis: joint error against reference")
    ax.legend(fontsize=8)
    fig.suptitle("planar wrist (Table 2's tendon and friction), 1 kHz sampled loops, 4096-count encoders")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
