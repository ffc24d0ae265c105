"""The discrete (sampled-data) runtime of a controller: its blocks discretised at T_s and
run once per sample, with voltage saturation and anti-windup.

Discretisation is per block, with python-control's ``sample_system``: the outer
controller C(s), Q P_n^-1 (input y) and Q (input u). ``method`` is ``"zoh"``,
``"tustin"`` or ``"backward_euler"``. For Tustin and backward Euler this equals
discretising the whole controller (both are substitutions for s); for ZOH it is the
per-block hold equivalent.

Anti-windup (applied only while the voltage saturates):

* the DOB's Q filter is fed with the *applied*, saturated voltage, so that
  d_hat = Q P_n^-1 y - Q u_applied keeps estimating what the plant really saw and
  does not wind up;
* the PI state is held (conditional integration) on a sample where the output is
  saturated and the error would drive it further into saturation.

With Tustin, Q has a direct feedthrough D_2; the loop u = u_c - d_hat(u) is then
solved exactly: u_lin = (u_c - a + C_2 x_2)/(1 - D_2) and u = clip(u_lin).

The loop that drives the plant with these controllers (measurement path, zero-order
hold, the engine) is :func:`tsmdob.sim.sampled.simulate_sampled`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..params import validate as v
from .contract import capabilities_of
from .dob import ss_matrices
from .registry import controller_from_name

__all__ = ["SampledSettings", "DiscreteController", "METHODS", "DISCRETISATION_METHODS", "sampled_controller",
           "discretise", "dob_blocks"]

#: Discretisation methods: tsmdob's name -> python-control's ``sample_system`` name.
DISCRETISATION_METHODS = {"zoh": "zoh", "tustin": "tustin", "backward_euler": "backward_diff"}
METHODS = DISCRETISATION_METHODS


def discretise(num, den, sample_time_s: float, method: str):
    """(A, B, C, D) of num/den discretised at T_s by ``method`` (python-control)."""
    import control

    G = control.sample_system(control.tf(num, den), sample_time_s, method=DISCRETISATION_METHODS[method])
    return tuple(np.atleast_2d(np.asarray(x, float)) for x in ss_matrices(G))


def modal_block(block) -> tuple:
    """The discrete block (A, B, C, D) in its real modal form: the same input-output map by a
    similarity transform, A block-diagonal (a real pole per 1x1 block, a complex pair per
    2x2 block [[sigma, omega], [-omega, sigma]]), each real mode scaled so its entry of B is 1.

    Why: python-control's realisations are companion forms, whose coefficients lose the
    poles near z = 1 (and a zero there) when rounded to float: the cascade DOB's Q P_n^-1 at
    10 kHz, poles 0.998 and 0.953 and a zero at 1, moves by 1.6 % of its output in float as
    a companion form. A block whose A is defective (a repeated pole) is returned as it is."""
    A, B, C, D = (np.atleast_2d(np.asarray(x, float)) for x in block)
    n = A.shape[0]
    if n < 2:
        return A, B, C, D
    lam, V = np.linalg.eig(A)
    if np.linalg.cond(V) > 1e8:
        return A, B, C, D
    order = np.argsort(-np.abs(lam), kind="stable")
    lam, V = lam[order], V[:, order]
    cols, real, i = [], [], 0
    while i < n:
        if abs(lam[i].imag) <= 1e-12 * max(1.0, abs(lam[i])):
            cols.append(V[:, i].real)
            real.append(True)
            i += 1
        else:  # a conjugate pair: its real and imaginary parts
            cols += [V[:, i].real, V[:, i].imag]
            real += [False, False]
            i += 2
    T = np.column_stack(cols)
    Bm = np.linalg.solve(T, B)[:, 0]
    T = T * np.where(np.array(real) & (Bm != 0.0), Bm, 1.0)
    Am = np.linalg.solve(T, A @ T)
    Am[np.abs(Am) < 1e-14 * np.abs(Am).max()] = 0.0
    return Am, np.linalg.solve(T, B), C @ T, D


def dob_blocks(polys, q, sample_time_s: float, method: str) -> dict:
    """The DOB's discrete blocks: "F1" = Q P_n^-1 on y, "F2" = Q on the applied voltage
    (``polys`` = (N_n, D_n) of P_n)."""
    NQ, DQ = q.polynomials()
    Nn, Dn = polys
    return {"F1": discretise(np.polymul(NQ, Dn), np.polymul(DQ, Nn), sample_time_s, method),
            "F2": discretise(NQ, DQ, sample_time_s, method)}


@dataclass(frozen=True)
class SampledSettings:
    """How the controller meets the hardware. Defaults: 10 kHz, ZOH, no delay, no force
    noise, no force quantisation, no voltage limit; a 4096-count motor-shaft encoder and
    the bare difference for the speed (read only by controllers that declare the motor
    measurements, :data:`tsmdob.control.contract.MEASUREMENTS`); a voltage drive.

    ``drive = "current"``: the controller's output is a current command [A], clipped at
    +/-``current_limit_A``, that a servo amplifier follows with its own PI current loop
    (``current_loop_bandwidth_Hz``, run every ``current_loop_sample_time_s``; ``v_max_V``
    is then its supply; :mod:`tsmdob.control.amplifier`).

    ``encoder_counts_per_rev`` counts per revolution of the motor shaft (before the
    gearbox; 0: an ideal angle sensor) and ``speed_filter_time_constant_s`` is tau_w of the
    speed estimator's low-pass (:mod:`tsmdob.control.sensors`; 0: none). The proximal load
    cell (read by controllers that declare ``proximal_tension_N``) has
    ``proximal_noise_std_N`` of white noise and an offset ``proximal_bias_N``.
    ``delay_samples`` delays every measurement alike."""

    sample_time_s: float = 1e-4
    method: str = "zoh"
    delay_samples: int = 0
    noise_std_N: float = 0.0
    noise_seed: int = 0
    adc_resolution_N: float = 0.0  # 0: no quantisation
    v_max_V: float = math.inf
    anti_windup: bool = True
    encoder_counts_per_rev: int = 4096  # 0: an ideal angle sensor
    speed_filter_time_constant_s: float = 0.0  # tau_w; 0: the bare difference
    drive: str = "voltage"  # "current": the controller commands a current (tsmdob.control.amplifier)
    current_loop_bandwidth_Hz: float = 2000.0
    current_loop_sample_time_s: float = 1e-5
    current_limit_A: float = math.inf
    proximal_noise_std_N: float = 0.0  # the proximal load cell's white noise (its own stream of noise_seed)
    proximal_bias_N: float = 0.0  # and its offset

    def __post_init__(self):
        object.__setattr__(self, "sample_time_s", v.positive("sampling.sample_time_s", self.sample_time_s))
        v.choice("sampling.method", self.method, tuple(METHODS))
        object.__setattr__(self, "delay_samples", v.whole("sampling.delay_samples", self.delay_samples, 0))
        object.__setattr__(self, "noise_std_N", v.nonnegative("sampling.noise_std_N", self.noise_std_N))
        object.__setattr__(self, "noise_seed", v.whole("sampling.noise_seed", self.noise_seed, 0))
        object.__setattr__(self, "adc_resolution_N", v.nonnegative("sampling.adc_resolution_N",
                                                                   self.adc_resolution_N))
        vm = v.positive("sampling.v_max_V", self.v_max_V, allow_inf=True)
        object.__setattr__(self, "v_max_V", vm)
        if not isinstance(self.anti_windup, bool):
            raise ValueError(f"sampling.anti_windup must be true or false, got {self.anti_windup!r}")
        object.__setattr__(self, "encoder_counts_per_rev",
                           v.whole("sampling.encoder_counts_per_rev", self.encoder_counts_per_rev, 0))
        object.__setattr__(self, "speed_filter_time_constant_s",
                           v.nonnegative("sampling.speed_filter_time_constant_s", self.speed_filter_time_constant_s))
        v.choice("sampling.drive", self.drive, ("voltage", "current"))
        object.__setattr__(self, "current_loop_bandwidth_Hz",
                           v.positive("sampling.current_loop_bandwidth_Hz", self.current_loop_bandwidth_Hz))
        object.__setattr__(self, "current_loop_sample_time_s",
                           v.positive("sampling.current_loop_sample_time_s", self.current_loop_sample_time_s))
        object.__setattr__(self, "current_limit_A",
                           v.positive("sampling.current_limit_A", self.current_limit_A, allow_inf=True))
        object.__setattr__(self, "proximal_noise_std_N",
                           v.nonnegative("sampling.proximal_noise_std_N", self.proximal_noise_std_N))
        object.__setattr__(self, "proximal_bias_N", v.real("sampling.proximal_bias_N", self.proximal_bias_N))


@dataclass
class DiscreteController:
    """u[k] = controller(r[k], y[k]); state kept on the object, :meth:`reset` clears it.

    Blocks (each x+ = A x + B w, out = C x + D w): ``C`` the outer controller on e = r - y;
    ``F1`` = Q P_n^-1 on y; ``F2`` = Q on the applied u (absent without DOB).
    """

    blocks: dict
    sample_time_s: float
    v_max_V: float
    anti_windup: bool
    kind: str
    state: dict = field(default_factory=dict)

    @classmethod
    def build(cls, controller, settings: SampledSettings, params=None, nominal=None) -> DiscreteController:
        """From any controller of the contract that gives ``discrete_blocks`` (PI, PIDOB)."""
        if isinstance(controller, str):
            controller = controller_from_name(controller, params, nominal)
        if not capabilities_of(controller).discrete:
            raise ValueError(f"sampled-data control needs a controller with discrete blocks (pi, pi_dob) or a "
                             f"sampled_controller(settings) method, got {controller!r}")
        blocks = controller.discrete_blocks(settings.sample_time_s, settings.method)
        if "C" not in blocks or ("F1" in blocks) != ("F2" in blocks) or set(blocks) - {"C", "R", "F1", "F2"}:
            raise ValueError(f"discrete_blocks must give 'C', optionally 'R' (a gain on r), and either both or none "
                             f"of 'F1', 'F2', got {sorted(blocks)}")
        if "R" in blocks and blocks["R"][0].shape[0] != 0:
            raise ValueError("discrete block 'R' must be a static gain (no states)")
        out = cls(blocks, settings.sample_time_s, settings.v_max_V, settings.anti_windup, controller.kind)
        out.reset()
        return out

    def reset(self):
        """Set every block's state to zero."""
        self.state = {k: np.zeros(b[0].shape[0]) for k, b in self.blocks.items()}

    def step(self, r: float, y: float, u_extra: float = 0.0) -> tuple[float, float]:
        """One sample: returns (applied voltage, d_hat). ``u_extra`` (V) is added to the
        commanded voltage before the DOB and the saturation, so a DOB sees a feedforward
        as part of the voltage it applies (and does not estimate it as a disturbance)."""
        st = self.state
        Ac, Bc, Cc, Dc = self.blocks["C"]
        e = r - y
        uc = float((Cc @ st["C"])[0] + Dc[0, 0] * e) + u_extra
        if "R" in self.blocks:  # a static feedforward of the reference
            uc += float(self.blocks["R"][3][0, 0]) * r
        if "F1" in self.blocks:
            A1, B1, C1, D1 = self.blocks["F1"]
            A2, B2, C2, D2 = self.blocks["F2"]
            a = float((C1 @ st["F1"])[0] + D1[0, 0] * y)
            c2x = float((C2 @ st["F2"])[0])
            u_lin = (uc - a + c2x) / (1.0 - D2[0, 0])
        else:
            u_lin = uc
        u = min(max(u_lin, -self.v_max_V), self.v_max_V)
        saturated = u != u_lin
        if "F1" in self.blocks:
            fed = u if (self.anti_windup or not saturated) else u_lin  # Q sees the applied voltage
            d_hat = a - c2x - D2[0, 0] * fed
            st["F1"] = A1 @ st["F1"] + B1[:, 0] * y
            st["F2"] = A2 @ st["F2"] + B2[:, 0] * fed
        else:
            d_hat = 0.0
        hold = self.anti_windup and saturated and np.sign(e) == np.sign(u_lin - u)
        if not hold:
            st["C"] = Ac @ st["C"] + Bc[:, 0] * e
        return u, d_hat


def sampled_controller(controller, settings: SampledSettings, params=None, nominal=None):
    """The object the sampled-data loop calls once per sample (``step(r, y) -> (u, d_hat)``,
    ``reset()``, ``kind``): the controller's own ``sampled_controller(settings)`` if it has
    one (a controller that is not linear), else a :class:`DiscreteController` of its blocks."""
    if isinstance(controller, str):
        controller = controller_from_name(controller, params, nominal)
    if capabilities_of(controller).sampled:
        return controller.sampled_controller(settings)
    return DiscreteController.build(controller, settings)
