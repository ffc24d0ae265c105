"""The controller contract, written down: :class:`Controller` (a ``typing.Protocol``) and
the capabilities a controller declares (:class:`Capabilities`), so that the tools that
simulate, certify, tune and export a controller ask it what it can do instead of
probing it for methods or checking its class.

A controller has

* ``kind`` (a short name for results and tables) and ``state_space()`` (a
  :class:`~tsmdob.control.ControllerSS`, the continuous engine's form), and
* ``capabilities``, a :class:`Capabilities`: whether the continuous engine can run it,
  whether it gives ``discrete_blocks(T_s, method)`` or its own
  ``sampled_controller(settings)`` for the sampled loop, whether it adds a
  ``feedforward_voltage(t, r)``, whether its loop has a DOB (the certificate is then
  Theorem 1's), whether ``export-c`` can write it as C99, and the ``[controller]``
  parameters ``tsmdob design`` may tune, and the measurements its sampled form reads
  (:data:`MEASUREMENTS`; default the distal force alone);
* ``loop()``: the loop the certificates need (:class:`LoopParts`: the outer controller
  C(s), and with a DOB its Q and P_n), or None for a controller without a loop to certify
  (open loop, a feedforward alone). A controller that reads more than the force gives
  ``loop(settings)`` instead, a :class:`MeasurementLoop` (its feedback from each measured
  output of the plant's design model, for the sampled loop's ``settings``: the speed
  estimator's filter, the sample time).

:func:`capabilities_of` and :func:`loop_of` answer for any controller; an object that
declares nothing (a controller written before the contract had capabilities, with only
``kind`` and ``state_space()`` and perhaps ``discrete_blocks``) is read from the methods it
has, here and nowhere else.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, NamedTuple, Protocol, runtime_checkable

from .dob import ControllerSS

__all__ = ["Capabilities", "LoopParts", "MeasurementLoop", "Controller", "capabilities_of", "loop_of",
           "MEASUREMENTS"]

#: What the sampled-data loop can measure at each sample (:func:`tsmdob.sim.simulate_sampled`):
#: ``force_N`` the distal load cell's F_ext (delayed, noisy, quantised as ``[sampling]`` says);
#: ``motor_angle_rad`` theta_l, the motor pulley's angle (load side of the gearbox) read from the
#: motor-shaft encoder (``sampling.encoder_counts_per_rev``, quantised at the sample instants);
#: ``motor_speed_rad_per_s`` omega_l estimated from that encoder (a filtered difference,
#: :class:`tsmdob.control.sensors.SpeedEstimator`; never the simulator's true speed);
#: ``current_A`` the armature current i_a (an ideal sensor); ``proximal_tension_N`` T_in, the
#: tendon's tension where it leaves the motor pulley, from a load cell at the motor end
#: (``sampling.proximal_noise_std_N``, ``sampling.proximal_bias_N``).
MEASUREMENTS = ("force_N", "motor_angle_rad", "motor_speed_rad_per_s", "current_A", "proximal_tension_N")


@dataclass(frozen=True)
class Capabilities:
    """What a controller can do.

    Attributes
    ----------
    continuous : bool
        ``state_space()`` runs in the continuous engine (``simulate``, batches, sweeps).
    discrete : bool
        It gives ``discrete_blocks(sample_time_s, method)`` (the sampled loop's
        :class:`~tsmdob.control.discrete.DiscreteController`).
    sampled : bool
        It gives its own ``sampled_controller(settings)`` (a controller that is not linear).
    feedforward : bool
        It gives ``feedforward_voltage(t, r)``, added at the plant input by the continuous engine.
    dob : bool
        Its loop has a disturbance observer (certified by Theorem 1, not the Edge Theorem).
    exportable : bool
        ``export-c`` can write it as C99: a force-only controller with discrete blocks, or
        one that reads the motor's encoder and gives ``export_form(settings, gear_ratio)``
        (the speed estimator with the controller on the raw force and encoder angle,
        :class:`tsmdob.control.cascade.EncoderCascade`).
    tunable : tuple of str
        The :class:`tsmdob.params.Controller` fields ``tsmdob design`` may tune.
    measurements : tuple of str
        What its sampled form reads, in this order, from :data:`MEASUREMENTS` (default
        ``("force_N",)``). A force-only controller's ``step(r, y)`` gets the force as a float;
        any other gets ``y`` as a numpy array of these measurements in this order.

    Raises
    ------
    ValueError
        If ``measurements`` is empty, repeats a name or names one not in :data:`MEASUREMENTS`.
    """

    continuous: bool = True
    discrete: bool = False
    sampled: bool = False
    feedforward: bool = False
    dob: bool = False
    exportable: bool = False
    tunable: tuple[str, ...] = ()
    measurements: tuple[str, ...] = ("force_N",)

    def __post_init__(self):
        m = self.measurements
        if isinstance(m, str) or not isinstance(m, tuple | list) or not m:
            raise ValueError(f"capabilities.measurements must be a non-empty tuple of {', '.join(MEASUREMENTS)}, "
                             f"got {m!r}")
        for name in m:
            if name not in MEASUREMENTS:
                raise ValueError(f"capabilities.measurements: unknown measurement {name!r} "
                                 f"(known: {', '.join(MEASUREMENTS)})")
        if len(set(m)) != len(m):
            raise ValueError(f"capabilities.measurements must not repeat a measurement, got {m!r}")
        object.__setattr__(self, "measurements", tuple(m))

    @property
    def force_only(self) -> bool:
        """Whether the sampled form reads the distal force alone (``step(r, y)`` with a float y)."""
        return self.measurements == ("force_N",)


class LoopParts(NamedTuple):
    """The loop a certificate is decided on: the outer controller ``C`` (a python-control
    transfer function, V/N), and with a DOB its Q-filter ``Q`` and nominal model ``Pn``
    (None without one)."""

    C: Any
    Q: Any = None
    Pn: Any = None


class MeasurementLoop(NamedTuple):
    """The loop of a controller that reads several outputs of the plant (the certificates of
    :mod:`tsmdob.robust.certify` decide it on the dynamic design model, one input to the
    outputs ``force_N``, ``motor_angle_rad``, ``current_A`` over one denominator).

    The controller's command (the voltage, or the current command of a current-mode drive)
    is, in its feedback part,

        u = -(sum_j N_j(s) y_j) / D_K(s)

    over the measured outputs y_j (``outputs``); a speed estimated from the encoder is read as
    the angle, its estimator written into N_j. D_K is the characteristic polynomial of the
    controller's own realisation (its integrators, the estimator's filter, the DOB's blocks),
    so the closed loop's is D D_K + sum_j N_Pj N_j exactly.

    Attributes
    ----------
    outputs : tuple of str
        The plant outputs K reads (names of :data:`MEASUREMENTS`; the angle for the speed too).
    numerators : tuple of ndarray or None
        N_j, highest power first, one per output (None for a discrete controller).
    denominator : ndarray or None
        D_K, highest power first (None for a discrete controller).
    discrete : python-control StateSpace or None
        A discrete controller instead (sample time dt, inputs ``outputs``, output u, the
        feedback's sign included: u = K(z) y); it is checked on sampled plants, never certified.
    dob : LoopParts or None
        The DOB's part (its outer C, Q, and the P_n it was designed on), for Theorem 1.
    dob_family : callable or None
        ``dob_family(p) -> (N, D)``: P_n's form on the plant ``p`` (the family Theorem 1 is decided on).
    equivalent : str
        What the certified loop stands for, and what it leaves out (a continuous
        equivalent of a sampled controller says so).
    """

    outputs: tuple
    numerators: Any = None
    denominator: Any = None
    discrete: Any = None
    dob: Any = None
    dob_family: Any = None
    equivalent: str = ""


@runtime_checkable
class Controller(Protocol):
    """A controller of the contract (see the module's docstring)."""

    kind: str

    @property
    def capabilities(self) -> Capabilities:
        """What the controller can do."""
        ...

    def state_space(self) -> ControllerSS:
        """x' = A x + B [r, y], [u, d_hat] = C x + D [r, y]."""
        ...

    def loop(self) -> LoopParts | None:
        """The loop the certificates need, or None without one."""
        ...


def capabilities_of(controller) -> Capabilities:
    """The controller's declared :class:`Capabilities`; for an object that declares none,
    those its methods show (``state_space``, ``discrete_blocks``, ``sampled_controller``,
    ``feedforward_voltage``; never a DOB, nothing to tune or export)."""
    declared = getattr(controller, "capabilities", None)
    if isinstance(declared, Capabilities):
        return declared
    if declared is not None:
        raise ValueError(f"controller.capabilities must be a tsmdob.control.Capabilities, got {declared!r}")
    return Capabilities(continuous=hasattr(controller, "state_space"),
                        discrete=hasattr(controller, "discrete_blocks"),
                        sampled=hasattr(controller, "sampled_controller"),
                        feedforward=hasattr(controller, "feedforward_voltage"))


def loop_of(controller, settings=None) -> LoopParts | MeasurementLoop | None:
    """The controller's :meth:`Controller.loop`, or None for one that declares no loop; a
    controller that reads more than the force (its ``capabilities.measurements``) gets the
    sampled loop's ``settings`` (None: its defaults) and gives a :class:`MeasurementLoop`."""
    loop = getattr(controller, "loop", None)
    if loop is None:
        return None
    return loop() if capabilities_of(controller).force_only else loop(settings)
