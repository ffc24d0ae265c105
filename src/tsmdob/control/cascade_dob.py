"""The velocity cascade with a disturbance observer on the inner closed loop's nominal
model (``cascade_pi_dob``).

The cascade of :mod:`tsmdob.control.cascade` (inner PI on the encoder's speed estimate,
outer loop on the force) with the DOB of Figure 2 moved one level out: the outer loop's
"plant" is the inner closed loop, from the speed command omega_ref [rad/s] to the force F
[N], and the DOB estimates what the real inner loop and tendon do differently from its
nominal model P_n (the capstan's friction, the gain errors) as a speed-command disturbance:

    omega_c   = C_o(s) e_F + K_ff dr/dt,              e_F = r - F,
    d_hat     = Q P_n^-1 F - Q omega_ref,             omega_ref = omega_c - d_hat,
    v_m       = K_Pw e_w + K_Iw int e_w,              e_w = omega_ref - omega_hat.

The cascade-and-DOB arrangement is the motion-control DOB of Ohnishi, Shibata and Murakami
(IEEE/ASME Trans. Mechatronics 1(1), 1996) on a force loop, as in the series-elastic
actuators' force control of Kong, Bae and Tomizuka (IEEE/ASME Trans. Mechatronics 14(1),
2009: a DOB around an inner motion loop with its nominal model); the Q-filter is the
binomial one of :class:`tsmdob.control.qfilter.QFilter` and the DOB's blocks are
:func:`tsmdob.control.discrete.dob_blocks`.

**The nominal model** (:func:`inner_nominal_model`), low-order: the inner closed loop on the
shaft model of :func:`tsmdob.control.cascade.reduced_shaft_model` (J theta'' + c theta' +
K_th theta = b v_m, F = g theta) is

    F / omega_ref = g b (K_Pw s + K_Iw) / (s (J s^2 + (c + b K_Pw) s + K_th + b K_Iw));

with the shaft's inertia J neglected (the inner loop's fast pair, above the DOB's band) it is

    P_n(s) = g b (K_Pw s + K_Iw) / (s ((c + b K_Pw) s + K_th + b K_Iw))

(relative degree 1; for K_Iw = 0 the common s cancels: g b K_Pw / ((c + b K_Pw) s + K_th)).
Any Q of relative degree >= 1 makes Q P_n^-1 proper; its zero -K_Iw/K_Pw is in the left
half plane, so P_n^-1 is stable.

The DOB with a unity-DC Q gives the loop an integrator (1/(1 - Q)); the outer loop is best
proportional (K_If = 0, the ``p_pi`` structure), as for ``p_dob``. The controller reads
(``force_N``, ``motor_speed_rad_per_s``) and runs in the sampled-data loop only. ``export-c``,
``export-fmu`` and ``tsmdob pil`` write it as the plain cascade is written
(:meth:`CascadePIDOB.export_form`: the speed estimator, then the cascade with the DOB's
blocks, on the raw force and encoder angle).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from ..params.groups import TSMParams
from .cascade import (
    CONTINUOUS_EQUIVALENT,
    CascadePI,
    CascadeSampled,
    EncoderCascade,
    encoder_form,
    pi_polys,
    reduced_shaft_model,
)
from .contract import Capabilities, LoopParts, MeasurementLoop
from .discrete import discretise, dob_blocks, modal_block
from .qfilter import QFilter
from .registry import check_options

__all__ = ["CascadePIDOB", "CascadeDOBSampled", "inner_nominal_model", "cascade_dob_closed_loop",
           "cascade_dob_feedback"]


def inner_nominal_model(nominal: TSMParams, gains, drive: str = "voltage") -> tuple[np.ndarray, np.ndarray]:
    """(N_n, D_n) of the module's P_n (highest power first) for the cascade ``gains`` =
    (K_Pf, K_If, K_Pw, K_Iw) on the shaft model of ``nominal``."""
    M = reduced_shaft_model(nominal, drive)
    _, _, kpw, kiw = gains
    if kpw <= 0 and kiw <= 0:
        raise ValueError(f"the inner loop needs K_Pw > 0 or K_Iw > 0 for a nominal model, got {kpw}, {kiw}")
    if kiw == 0.0:
        return np.array([M.g * M.b * kpw]), np.array([M.c + M.b * kpw, M.K_th])
    return (np.array([M.g * M.b * kpw, M.g * M.b * kiw]),
            np.array([M.c + M.b * kpw, M.K_th + M.b * kiw, 0.0]))


def cascade_dob_feedback(gains, polys, q: QFilter, speed_filter_time_constant_s: float = 0.0):
    """((N_F, N_theta), D_K): the feedback of the cascade with the DOB on the force and the
    motor angle, u = -(N_F F + N_theta theta_l)/D_K (the reference's path left out), the
    speed as s/(tau_w s + 1) theta_l. From the module's loop, omega_ref = (C_o (r - F) -
    (Q/P_n) F)/(1 - Q) and u = C_i (omega_ref - H theta_l), with C_o = N_o/D_o, C_i =
    N_i/D_i (:func:`tsmdob.control.cascade.pi_polys`), P_n = N_n/D_n (``polys``), Q = N_Q/D_Q,
    H = s/D_H:

        D_K     = D_o D_i D_H (D_Q N_n) (D_Q - N_Q),
        N_F     = D_H N_i D_Q (N_o D_Q N_n + D_o N_Q D_n),
        N_theta = D_o D_Q N_n (D_Q - N_Q) N_i s,

    D_K the characteristic polynomial of the realisation: the PIs' integrators, the filter,
    the DOB's block F1 = Q P_n^-1 (D_Q N_n) and the loop of F2 = Q through omega_ref (D_Q - N_Q)."""
    kpf, kif, kpw, kiw = (float(g) for g in gains)
    tau = float(speed_filter_time_constant_s)
    if tau < 0:
        raise ValueError(f"sampling.speed_filter_time_constant_s must be >= 0, got {tau!r}")
    No, Do = pi_polys(kpf, kif)
    Ni, Di = pi_polys(kpw, kiw)
    DH = np.array([tau, 1.0]) if tau > 0 else np.array([1.0])
    Nn, Dn = (np.asarray(x, float) for x in polys)
    NQ, DQ = q.polynomials()
    one_minus_q = np.polysub(DQ, NQ)
    pm = np.polymul
    DK = pm(pm(pm(Do, Di), DH), pm(pm(DQ, Nn), one_minus_q))
    NF = pm(pm(pm(DH, Ni), DQ), np.polyadd(pm(pm(No, DQ), Nn), pm(pm(Do, NQ), Dn)))
    Nth = pm(pm(pm(pm(Do, DQ), Nn), one_minus_q), pm(Ni, [1.0, 0.0]))
    return (NF, Nth), DK


def cascade_dob_closed_loop(plant, gains, polys, q: QFilter, speed_filter_time_constant_s: float = 0.0):
    """The continuous closed loop (python-control ``interconnect``) of ``plant`` (a state
    space with input v_m and outputs F_ext and omega_l, in that order) with the cascade
    ``gains`` = (K_Pf, K_If, K_Pw, K_Iw) and the DOB of P_n = ``polys`` and ``q``; the speed
    through 1/(tau_w s + 1) (none for tau_w = 0); input r (N), outputs F_ext, v_m and d_hat."""
    import control

    kpf, kif, kpw, kiw = gains
    Nn, Dn = polys
    NQ, DQ = q.polynomials()
    P = control.ss(plant.A, plant.B, plant.C, plant.D, inputs=["v_m"], outputs=["F_ext", "omega_l"], name="P")

    def block(num, den, u, y, name):
        s = control.tf2ss(control.tf(num, den))
        return control.ss(s.A, s.B, s.C, s.D, inputs=[u], outputs=[y], name=name)

    tau = float(speed_filter_time_constant_s)
    blocks = [P,
              block([kpf, kif], [1.0, 0.0], "e_F", "w_c", "Co") if kif else
              control.ss([], [], [], [[kpf]], inputs=["e_F"], outputs=["w_c"], name="Co"),
              block([kpw, kiw], [1.0, 0.0], "e_w", "v_m", "Ci"),
              block(np.polymul(NQ, Dn), np.polymul(DQ, Nn), "F_ext", "a", "F1"),
              block(NQ, DQ, "w_ref", "b", "F2"),
              block([1.0], [tau, 1.0], "omega_l", "w_hat", "Fw") if tau > 0 else
              control.ss([], [], [], [[1.0]], inputs=["omega_l"], outputs=["w_hat"], name="Fw"),
              control.summing_junction(inputs=["r", "-F_ext"], output="e_F", name="sF"),
              control.summing_junction(inputs=["a", "-b"], output="d_hat", name="sd"),
              control.summing_junction(inputs=["w_c", "-d_hat"], output="w_ref", name="sr"),
              control.summing_junction(inputs=["w_ref", "-w_hat"], output="e_w", name="sw")]
    return control.interconnect(blocks, inputs=["r"], outputs=["F_ext", "v_m", "d_hat"])


@dataclass(frozen=True)
class CascadePIDOB:
    """The cascade with the DOB of the module's docstring (registered as ``cascade_pi_dob``).

    Parameters
    ----------
    cascade : CascadePI
        The cascade's gains and reference-rate feedforward.
    nominal : TSMParams
        The plant of the shaft model P_n is built from.
    q : QFilter, optional
        The DOB's Q-filter (relative degree >= 1). Default: Q of (20) with the nominal's tau.

    Raises
    ------
    ValueError
        If ``cascade`` is not a CascadePI, ``nominal`` not a TSMParams or ``q`` not a QFilter.

    Examples
    --------
    >>> from tsmdob.params import load_preset
    >>> c = CascadePIDOB(CascadePI(0.2, 0.0, 40.0, 2e4), load_preset("lee2025-nominal"))
    >>> c.capabilities.measurements, c.q.tau_s
    (('force_N', 'motor_speed_rad_per_s'), 0.001)
    """

    cascade: CascadePI
    nominal: TSMParams
    q: QFilter = field(default=None)
    kind = "cascade_pi_dob"
    #: the sampled loop only (it reads the estimated speed); exportable as the speed estimator
    #: and the cascade with its DOB on the raw force and angle (:meth:`export_form`);
    #: certified as its continuous equivalent (:meth:`loop`: Theorem 1 on the DOB's part, the
    #: whole loop on the dynamic model; ``dob`` is not declared, which means a force-only DOB
    #: loop); design may tune the outer gain, the inner gains and Q's tau
    capabilities = Capabilities(continuous=False, sampled=True, exportable=True,
                                measurements=("force_N", "motor_speed_rad_per_s"),
                                tunable=("force_to_speed_proportional_gain_rad_per_Ns",
                                         "speed_proportional_gain_Vs_per_rad", "speed_integral_gain_V_per_rad",
                                         "q_time_constant_s"))

    def __post_init__(self):
        if not isinstance(self.cascade, CascadePI):
            raise ValueError(f"controller.cascade must be a CascadePI, got {self.cascade!r}")
        if not isinstance(self.nominal, TSMParams):
            raise ValueError(f"controller.nominal must be a TSMParams (the plant of P_n), got {self.nominal!r}")
        if self.q is None:
            object.__setattr__(self, "q", QFilter.first_order(self.nominal.controller.q_time_constant_s))
        if not isinstance(self.q, QFilter):
            raise ValueError(f"controller.q must be a QFilter, got {self.q!r}")

    @classmethod
    def from_params(cls, p: TSMParams, q: QFilter | None = None, **options) -> CascadePIDOB:
        """The cascade's gains of ``p.controller`` (as ``cascade_pi``), P_n from ``p`` and the
        scenario's Q (``q``; default Q of (20) with ``p.controller.q_time_constant_s``); no options."""
        check_options("cascade_pi_dob", options, ())
        if not isinstance(p, TSMParams):
            raise ValueError(f"params must be a TSMParams, got {p!r}")
        return cls(CascadePI.from_params(p), p, q)

    def nominal_polys(self) -> tuple[np.ndarray, np.ndarray]:
        """(N_n, D_n) of :func:`inner_nominal_model`."""
        return inner_nominal_model(self.nominal, self.cascade.gains)

    def loop(self, settings=None) -> MeasurementLoop:
        """The loop of the certificate (:class:`~tsmdob.control.contract.MeasurementLoop`):
        :func:`cascade_dob_feedback` with the speed filter of ``settings`` (None: the bare
        difference), the DOB's part (:meth:`dob_parts`) and the family of P_n's form over the
        plants (:func:`inner_nominal_model` of each, the drive's), for Theorem 1."""
        tau = 0.0 if settings is None else settings.speed_filter_time_constant_s
        nums, den = cascade_dob_feedback(self.cascade.gains, self.nominal_polys(), self.q, tau)
        gains = self.cascade.gains

        def family(p, drive="voltage"):
            return inner_nominal_model(p, gains, drive)

        return MeasurementLoop(("force_N", "motor_angle_rad"), nums, den, dob=self.dob_parts(), dob_family=family,
                               equivalent=CONTINUOUS_EQUIVALENT + "; the DOB's blocks as continuous Q and Q P_n^-1")

    def dob_parts(self) -> LoopParts:
        """The DOB's parts: the outer C(s) (rad/(N s)), Q and P_n of the inner closed loop."""
        import control

        kpf, kif, _, _ = self.cascade.gains
        C = control.tf([kpf, kif], [1.0, 0.0]) if kif else control.tf([kpf], [1.0])
        return LoopParts(C, self.q, control.tf(*self.nominal_polys()))

    def state_space(self):
        """None: the controller reads the estimated speed, which the continuous engine does not pass."""
        raise ValueError("cascade_pi_dob reads the motor speed estimated from the encoder: it has no state-space "
                         "form on (r, F_ext) and runs in the sampled-data loop only (give a [sampling] table, "
                         "or call tsmdob.sim.simulate_sampled)")

    def sampled_controller(self, settings) -> CascadeSampled:
        """The cascade's PIs and the DOB's blocks discretised at ``settings.sample_time_s``."""
        kpf, kif, kpw, kiw = self.cascade.gains
        Ts, method = settings.sample_time_s, settings.method
        blocks = dob_blocks(self.nominal_polys(), self.q, Ts, method)
        outer = discretise([kpf, kif], [1.0, 0.0], Ts, method) if kif else discretise([kpf], [1.0], Ts, method)
        return CascadeSampled(outer, discretise([kpw, kiw], [1.0, 0.0], Ts, method), settings.v_max_V,
                              settings.anti_windup, self.kind, self.cascade.speed_feedforward_rad_per_N, Ts,
                              F1=blocks["F1"], F2=blocks["F2"])

    def export_form(self, settings, gear_ratio: float) -> EncoderCascade:
        """The controller ``export-c`` writes (:class:`~tsmdob.control.cascade.EncoderCascade`):
        the speed estimator of ``settings`` and :meth:`sampled_controller`, on the raw force
        and encoder angle; ``gear_ratio`` (the plant's n_g) gives the encoder's count in rad.
        The DOB's blocks are in their real modal form (:func:`~tsmdob.control.discrete.modal_block`:
        the same map, which keeps its poles near z = 1 in float; the sampled loop's companion
        form loses them)."""
        sc = self.sampled_controller(settings)
        return encoder_form(dataclasses.replace(sc, F1=modal_block(sc.F1), F2=modal_block(sc.F2)), settings,
                            gear_ratio)


#: the sampled cascade with the DOB is :class:`tsmdob.control.cascade.CascadeSampled` with
#: its blocks F1 and F2 (``step(r, [F, omega_hat]) -> (u, d_hat)``, d_hat in rad/s)
CascadeDOBSampled = CascadeSampled
