"""Named positions in the plain parameter and input vectors the kernels take.

A model declares the names of its parameters; :func:`index` turns them into integer
constants (an ``IntEnum``) that njit code indexes with (``pars[SEG.k]``), so no kernel
reads a parameter by a literal position."""

from __future__ import annotations

from collections import namedtuple
from enum import IntEnum


def index(name: str, names) -> type[IntEnum]:
    """An IntEnum ``name`` with members ``names`` numbered 0, 1, ..."""
    return IntEnum(name, tuple(names), start=0)


#: Parameters of the segment plant (21)-(24) with the motor (1)-(2), SI units:
#: segment mass m [kg], damping b [N s/m], stiffness k [N/m], Dahl sigma [1/m],
#: Coulomb mu_c [-], inductance L [H], resistance R [ohm], back-EMF gain k_emf and
#: torque gain k_torque (per coupling, see tsmdob.plant), pulley radius rho_l [m],
#: shaft inertia J [kg m^2] and damping B [N m s/rad], force per tension c_y [-],
#: pretension T0 [N] (the springs' tension at rest, A9), and the parameters of the other
#: friction laws (tsmdob.kernels.friction): static coefficient mu_s [-], Stribeck
#: velocity v_s [m/s], micro-damping sigma_1 [s/m], viscous coefficient sigma_2 [s/m],
#: regularisation velocity v_reg [m/s]; the robot joint (tsmdob.kernels.distal): joint pulley
#: radius rho_r [m], contact length h [m], joint inertia J_r [kg m^2] and damping B_r
#: [N m s/rad], the environment's stiffness K_env [N/m] and damping D_env [N s/m].
SEGMENT_PARAMS = ("m", "b", "k", "sigma", "mu_c", "L", "R", "k_emf", "k_torque", "rho_l", "J", "B", "c_y",
                  "T0", "mu_s", "v_s", "sigma_1", "sigma_2", "v_reg", "rho_r", "h_c", "J_r", "B_r", "K_env", "D_env")
SEG = index("SegmentParam", SEGMENT_PARAMS)

#: Engine settings: step h [s] (the smallest step of an adaptive run), Newton force tolerance
#: [N], Newton iteration cap, divergence limit on |T_in|, |T_out| [N], the adaptive step's
#: local error tolerance [N] and its largest step as a power of two of h (0: fixed step).
STEP_SETTINGS = ("h", "force_tol", "max_iter", "tension_limit", "error_tol", "max_level")
STEP = index("StepSetting", STEP_SETTINGS)

#: Exogenous inputs, one row per step: the reference r [N], a voltage added to the
#: controller's output at the plant input [V] (a held sampled-data voltage, or the input
#: disturbance d of Figure 2), and a force added to the measured F_ext that the
#: controller sees [N] (the sensor disturbance v of Figure 2).
INPUTS = ("reference", "voltage", "measurement")
INP = index("Input", INPUTS)

#: Fixed leading columns of a record row; then T_1..T_f, F_1..F_f, z_1..z_f, q_1..q_f, v_1..v_f.
#: The proximal displacement [m] is the tendon's at the motor pulley, positive when pulled
#: toward the motor; the distal one the contact's, positive toward the motor (0 at a fixed anchor).
#: ``tension_in_b`` is the second tendon's T_in of a pull-pull drive (0 otherwise).
RECORD_COLUMNS = ("time", "reference", "force", "voltage", "d_hat", "current", "tension_in", "tension_in_b", "theta",
                  "omega", "proximal_displacement", "distal_displacement")
COL = {name: j for j, name in enumerate(RECORD_COLUMNS)}
#: the same columns as integer constants for njit code (``rec[row, REC.force]``)
REC = index("RecordColumn", RECORD_COLUMNS)
NCOL_FIXED = len(RECORD_COLUMNS)
#: Per-segment blocks recorded at record_level 1 and 2.
SEGMENT_BLOCKS = (("tension", "friction", "dahl"), ("position", "velocity"))

#: Diagnostics the engine fills: first time a tension < 0 (or -1), minimum tension,
#: max and total Newton iterations (over all attempted steps), time of failure (or -1), steps
#: accepted and steps rejected (adaptive stepping; an engine without it counts no steps).
#: After these, one entry per segment spring T_1..T_f: the time it spent slack (a
#: tension-only spring at zero force) or pushing (a linear spring below zero), s.
DIAGNOSTICS = ("first_negative_tension_s", "min_tension_N", "newton_max", "newton_total", "failure_time_s", "steps",
               "steps_rejected")
DIAG = index("Diagnostic", DIAGNOSTICS)
N_DIAG = len(DIAGNOSTICS)


def diag_size(f: int) -> int:
    """Length of the diagnostics vector for f segments."""
    return N_DIAG + f

#: What an engine run returns as its status, by name (``STATUS.newton``): a named tuple of
#: plain ints, which njit code reads as constants and compares and takes the max of.
STATUS = namedtuple("Status", ("ok", "non_finite", "newton", "tension_limit"))(0, 1, 2, 3)
STATUS_MESSAGES = {
    STATUS.ok: "ok",
    STATUS.non_finite: "state became non-finite",
    STATUS.newton: "Newton iteration did not converge",
    STATUS.tension_limit: "a tension exceeded the divergence limit",
}

#: The engine's state vector, the one definition every engine and
#: :class:`tsmdob.plant.StateLayout` read: ``SEGMENT_STATES`` blocks of f entries (q [m],
#: v [m/s], z [-] per segment), then ``DRIVE_STATE_NAMES`` (i_a [A], theta_l [rad],
#: omega_l [rad/s]), then the controller's nc states, then the distal end's (theta_r,
#: omega_r of a moving joint; none at an anchor). In njit code the controller's states
#: start at ``SEGMENT_BLOCKS_IN_STATE * f + DRIVE_STATES``.
SEGMENT_STATES = ("q", "v", "z")
DRIVE_STATE_NAMES = ("i_a", "theta", "omega")
SEGMENT_BLOCKS_IN_STATE = len(SEGMENT_STATES)
DRIVE_STATES = len(DRIVE_STATE_NAMES)


def record_width(f: int, record_level: int) -> int:
    """Columns of a record row for f segments at a record level (0, 1 or 2)."""
    return NCOL_FIXED + f * sum(len(b) for b in SEGMENT_BLOCKS[:record_level])
