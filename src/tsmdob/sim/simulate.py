"""``simulate()``: a plant model under a controller, advanced by the trapezoidal engine
through :mod:`tsmdob.sim.engine`."""

from __future__ import annotations

import numpy as np

from ..control.joint_control import JOINT_CONTROLLERS, JointLoopBase
from ..params.groups import TSMParams
from ..params.joints import JointChainParams
from .engine import (
    DEFAULT_ERROR_TOL_N,
    DEFAULT_OUTPUT_DT_S,
    DEFAULT_STEP_S,
    initial_state_for,
    prepare,
    simulate_prepared,
)
from .joint_control import simulate_joint_control
from .joints import simulate_joint_chain
from .options import Adaptive, FixedStep, Recording, engine_keywords, recording_keywords
from .result import SimulationResult

__all__ = ["simulate", "DEFAULT_STEP_S", "DEFAULT_OUTPUT_DT_S"]


def simulate(params: TSMParams, controller="pi", reference=None, duration_s: float = 1.0, *,
             coupling: str = "stall", step_s: float = DEFAULT_STEP_S,
             output_dt_s: float | None = None, nominal: TSMParams | None = None,
             record_states: bool = False, error_estimate: bool = False,
             force_tol_N: float = 1e-9, tension_limit_N: float | None = None,
             disturbance=None, initial_state=None, check_full: bool = False, adaptive: bool = False,
             error_tol_N: float = DEFAULT_ERROR_TOL_N, max_step_s: float | None = None,
             engine: FixedStep | Adaptive | None = None, recording: Recording | None = None) -> SimulationResult:
    """Simulate the motor-driven TSM of eqs. (1), (21)-(24) in closed loop.

    Parameters
    ----------
    params : TSMParams or PlantModel or JointChainParams
        The real plant: its parameters (Tables 2-3), or a :class:`~tsmdob.plant.PlantModel`;
        or a joint chain (``[joints]``, :mod:`tsmdob.params.joints`), which runs open loop
        under ``solve_ivp`` (:func:`~tsmdob.sim.joints.simulate_joint_chain`) with
        ``reference`` the motors' input (angles or voltages), ``coupling`` ``"joint_angle"``
        or ``"joint_dynamic"`` and ``controller = "open_loop"``; or, with ``controller`` a joint
        loop (``"joint_pid"``, ``"motor_pid"``, ``"motor_pid_hysteresis"``), in the sampled joint
        loop (:func:`~tsmdob.sim.joint_control.simulate_joint_control`, its defaults) with
        ``reference`` the joints' (a ``JointSines``, ``JointHold`` or angles, rad).
    controller : str or object, default "pi"
        A registered name (``"open_loop"``: reference read as volts, ``"pi"``: eq. (18),
        ``"pi_dob"``: Figure 2 with Q of (20); see ``tsmdob.sim.CONTROLLERS``), or any
        object with ``state_space()`` (:class:`OpenLoop`, :class:`PI`, :class:`PIDOB`,
        :class:`~tsmdob.control.ControllerSS`, ...). Named controllers take their gains and
        P_n from ``nominal``.
    reference : Reference, callable or float, optional
        The force reference r(t), N: a :mod:`~tsmdob.sim.references` signal, any vectorised
        ``r(t)``, or a number (a step). Default: :func:`paper_demo_reference`.
    duration_s : float, default 1.0
        Simulated time, s.
    coupling : str, default "stall"
        The plant model's name, ``"stall"`` (paper) or ``"dynamic"`` (see
        :mod:`tsmdob.plant.model`; ``tsmdob.plant.PLANT_MODELS`` lists them).
    step_s : float, default 1e-6
        The engine's fixed step, s (with ``adaptive``, the smallest step).
    output_dt_s : float, optional
        Spacing of recorded samples, s: a whole multiple of the step (another value is
        refused), or below the step (every step is recorded). Default: 50 us, rounded to a
        whole number of steps, or the step if larger.
    nominal : TSMParams, optional
        The nominal plant that named controllers are designed on (P_n of eq. (9)).
        Default: ``params`` itself.
    record_states : bool, default False
        Also record the segments' positions and velocities.
    error_estimate : bool, default False
        Also run at twice the step and report, in ``meta``, the largest and the rms
        difference of F_ext between the two (``error_estimate_N``, ``error_estimate_rms_N``),
        at half again the cost. For a run in the asymptotic regime this bounds the error for
        any order of convergence >= 1; friction runs with stick-slip are sensitive to
        perturbations (pointwise differences of ~0.1 % of the peak after a few ms at any
        step), and there it is an indicator only.
    force_tol_N : float, default 1e-9
        Newton tolerance on each segment's force balance, N.
    tension_limit_N : float, optional
        abs(T_in) or abs(T_out) beyond this, N, stops the run as diverged. Default: 0.05 E A
        (5 % strain, ten times the yield strain of steel).
    disturbance : Disturbance, optional
        A :class:`~tsmdob.sim.disturbance.Disturbance`: d added to the plant's input
        voltage, v (a signal and/or seeded noise) added to the measured force. The result
        then has the channels ``input_disturbance`` and ``measurement`` and
        ``meta["disturbance"]``; ``voltage`` is the plant's input (controller output + d).
    initial_state : numpy.ndarray or SimulationResult, optional
        Start from this state instead of rest: an array in the engine's layout
        ([q, v, z] per segment, i_a, theta_l, omega_l, controller states), or a result whose
        ``final_state`` to continue from (the new run's time and reference start again at 0).
    check_full : bool, default False
        For a reduced plant model (``coupling="stall_reduced"``), also run the full model it
        stands for at the default step and report the difference in ``meta``:
        ``full_check_rms_N``, ``full_check_max_N`` (F_ext, N) and the limit cycles of both
        (``full_check_limit_cycle``: amplitude in N and frequency in Hz, reduced then full).
    adaptive : bool, default False
        Choose each step among ``step_s`` 2^l up to ``max_step_s`` by the trapezoidal rule's
        local error estimate (h^3/12 times the segments' v'', in N on every spring's
        tension), bounded by ``error_tol_N``: small steps around break-loose, reversal and
        input jumps, large ones while the chain sticks or slides smoothly
        (:func:`tsmdob.kernels.run_adaptive`). ``meta`` gives ``steps`` and
        ``steps_rejected``; recorded samples that fall inside a step are interpolated
        linearly between its ends. Every plant model has it (the segment plants, the pull-pull
        pair, the reduced plant: :func:`tsmdob.kernels.loop.run_engine`).
    error_tol_N : float, default 1e-3
        The adaptive step's local error tolerance per step, N.
    max_step_s : float, optional
        The adaptive step's largest step, s (rounded down to ``step_s`` 2^l). Default 512 us.
    engine : FixedStep or Adaptive, optional
        The engine as one object (:mod:`tsmdob.sim.options`): ``FixedStep(step_s)`` or
        ``Adaptive(step_s, error_tol_N, max_step_s)``, instead of the keywords ``step_s``,
        ``adaptive``, ``error_tol_N`` and ``max_step_s`` (giving both raises).
    recording : Recording, optional
        What the run records as one object, ``Recording(every_s, level)``: instead of
        ``output_dt_s`` and ``record_states`` (level 2 is ``record_states=True``; level 0
        records the fixed channels only; giving both raises).

    Returns
    -------
    SimulationResult
        The recorded channels (``time`` s, ``reference`` and ``force`` = F_ext N,
        ``voltage`` and ``d_hat`` V, ``current`` A, ``tension_in``, ``tension`` and
        ``friction`` N, ...) and ``meta``.

    Raises
    ------
    SimulationError
        If the run diverges (a tension beyond ``tension_limit_N`` or Newton failing); it
        carries the time and the state.
    ValueError
        If an input is invalid, or ``check_full`` is given for a model that is not reduced.

    Examples
    --------
    A 5 N step under PI+DOB, designed on the nominal preset, for 10 ms:

    >>> from tsmdob.params import load_preset
    >>> res = simulate(load_preset("lee2025-real"), "pi_dob", 5.0, 0.01,
    ...                nominal=load_preset("lee2025-nominal"))
    >>> res.time.shape
    (201,)
    """
    if isinstance(params, JointChainParams):  # a [joints] chain: its own plant models (tsmdob.plant.joints)
        if isinstance(controller, JointLoopBase) or (isinstance(controller, str) and controller in JOINT_CONTROLLERS):
            return simulate_joint_control(params, controller, reference, duration_s)
        if controller not in ("open_loop", None):
            raise ValueError(f"a joint chain runs open loop (controller = 'open_loop') or under a joint loop "
                             f"({', '.join(JOINT_CONTROLLERS)}), got {controller!r}")
        return simulate_joint_chain(params, reference, duration_s, coupling=coupling,
                                    output_dt_s=DEFAULT_OUTPUT_DT_S if output_dt_s is None else output_dt_s)
    eng = engine_keywords(engine, step_s=step_s, adaptive=adaptive, error_tol_N=error_tol_N, max_step_s=max_step_s)
    step_s, adaptive, error_tol_N, max_step_s = eng["step_s"], eng["adaptive"], eng["error_tol_N"], eng["max_step_s"]
    output_dt_s, record_level = recording_keywords(recording, output_dt_s, record_states)
    kw = dict(coupling=coupling, nominal=nominal, force_tol_N=force_tol_N, tension_limit_N=tension_limit_N,
              disturbance=disturbance, adaptive=adaptive, error_tol_N=error_tol_N, max_step_s=max_step_s)
    prep = prepare(params, controller, reference, duration_s, step_s=step_s, output_dt_s=output_dt_s, **kw)
    state = initial_state_for(prep, initial_state)
    res = simulate_prepared(prep, record_level, state=state, disturbance=disturbance)
    if check_full:
        res = _check_against_full(res, prep, params, controller, reference, duration_s, output_dt_s, kw)
    if not error_estimate:
        return res
    # the coarse run covers the whole number of double steps in the run
    coarse_T = max(1, prep.n_steps // 2) * 2 * step_s
    coarse = simulate_prepared(prepare(params, controller, reference, coarse_T, step_s=2 * step_s,
                                       output_dt_s=min(max(1, round(prep.every / 2)) * 2 * step_s, coarse_T), **kw), 0,
                                       state=state)
    m = res.time <= coarse.time[-1] + 0.5 * step_s
    diff = res.force[m] - np.interp(res.time[m], coarse.time, coarse.force)
    return res.replace(meta={"error_estimate_N": float(np.max(np.abs(diff))),
                             "error_estimate_rms_N": float(np.sqrt(np.mean(diff**2)))})


def _check_against_full(res, prep, params, controller, reference, duration_s, output_dt_s, kw):
    from .metrics import limit_cycle

    full_name = prep.model.full_model
    if full_name is None:
        raise ValueError(f"check_full needs a reduced plant model (e.g. coupling='stall_reduced'), got "
                         f"{prep.model.name!r}")
    base = params if isinstance(params, TSMParams) else params.params
    full = simulate_prepared(prepare(base, controller, reference, duration_s, step_s=DEFAULT_STEP_S,
                                     output_dt_s=output_dt_s,
                                     **{**kw, "coupling": full_name, "adaptive": False, "max_step_s": None}), 1,
                             disturbance=kw.get("disturbance"))
    diff = res.force - np.interp(res.time, full.time, full.force)
    cycles = [list(map(float, limit_cycle(r.time, r.force - r.reference))) for r in (res, full)]
    return res.replace(meta={"full_check_model": full_name, "full_check_rms_N": float(np.sqrt(np.mean(diff**2))),
                             "full_check_max_N": float(np.max(np.abs(diff))), "full_check_limit_cycle": cycles})
