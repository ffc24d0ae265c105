"""The reduced plants: the stall-coupled segment plant with massless segments.

* :class:`ReducedStallPlant` (``stall_reduced``, :mod:`tsmdob.kernels.play`): the pure
  play limit of the friction. It keeps what the loop sees (the capstan hysteresis segment
  by segment, the stretch and its back-EMF, the motor's electrics) and drops the chain's
  modes (11 kHz and up) and Dahl's pre-sliding (nanometres), so one step is a scalar
  equation instead of a Newton solve over the chain.
* :class:`DahlReducedStallPlant` (``stall_dahl_reduced``,
  :mod:`tsmdob.kernels.dahl_massless`): the same massless chain with each segment's Dahl
  friction state kept, so its pre-sliding springs (the stick the play limit misses) stay;
  still one scalar equation per step. Its numpy references: :meth:`~DahlReducedStallPlant.chain_np`
  (the kernel's sweep (B1)-(B3)) and :meth:`~DahlReducedStallPlant.monotone_rhs_np` (the
  continuous model while every segment moves one way, for ``solve_ivp``).

Both stand for the full plant ``stall`` (``full_model``); the engine paths ``reduced`` and
``reduced_dahl`` (:mod:`tsmdob.sim.paths`) pick them by ``reduced_path``.
"""

from __future__ import annotations

from typing import ClassVar, final

import numpy as np

from ..kernels.dahl_massless import MasslessDahlStallPlant
from ..kernels.play import PlayStallPlant
from .model import COMMON_CHANNELS, SingleTendonPlant, StallDrive, register_plant_model

__all__ = ["ReducedStallPlant", "DahlReducedStallPlant"]


def _paper_tendon_only(model, name):
    t, fr = model.params.tendon, model.params.friction
    for field, value, want in (("friction.model", fr.model, "dahl"), ("tendon.slack", t.slack, False),
                               ("tendon.pretension_N", t.pretension_N, 0.0),
                               ("environment", model.params.environment, None)):
        if value != want:
            raise ValueError(f"the reduced plant (coupling {name!r}) models the paper's tendon only: "
                             f"{field} must be {want!r}, got {value!r}; use coupling = 'stall'")


@register_plant_model
@final
class ReducedStallPlant(StallDrive, SingleTendonPlant):
    """Stall coupling, massless segments, pure-play friction: the fast reduced plant. It is
    quasi-static, with play elements, so it has no smooth right-hand side
    (``ode_reference`` is False): check it against the full plant, coupling 'stall'."""

    name = "stall_reduced"
    channels = COMMON_CHANNELS
    full_model = "stall"
    reduced_path: ClassVar[str] = "reduced"
    kernel_type = PlayStallPlant

    def __init__(self, params):
        super().__init__(params)
        _paper_tendon_only(self, self.name)


@register_plant_model
@final
class DahlReducedStallPlant(StallDrive, SingleTendonPlant):
    """Stall coupling, massless segments with their Dahl friction states: each segment's
    quasi-static balance T_i - T_(i-1) = z_i N_i (the module docstring of
    :mod:`tsmdob.kernels.dahl_massless`, (B1)-(B4)). Quasi-static and non-smooth at
    every reversal, so it has no right-hand side for ``simulate_ivp`` (``ode_reference``
    is False; :meth:`monotone_rhs_np` holds between reversals): check it against the full
    plant, coupling 'stall'."""

    name = "stall_dahl_reduced"
    channels = COMMON_CHANNELS
    full_model = "stall"
    reduced_path: ClassVar[str] = "reduced_dahl"
    kernel_type = MasslessDahlStallPlant

    def __init__(self, params):
        super().__init__(params)
        _paper_tendon_only(self, self.name)

    def _g(self):
        return self.param_dict

    def chain_np(self, q, z, tension_out_N):
        """numpy reference of the kernel's sweep: the chain at a step's end from its output
        tension, the start positions q and Dahl states z (shape (f,)): (B2) q_i = q_(i+1) -
        T_i/k, (B3) the exact Dahl update over dq_i = q_i(n+1) - q_i, (B1) T_(i-1) = T_i (1 -
        a_i)/(1 + a_i), a_i = z_i phi_i/2. Returns (T_in, T, q_end, z_end)."""
        g = self._g()
        k, mu, sigma = g["k"], g["mu_c"], g["sigma"]
        q, z = np.asarray(q, float), np.asarray(z, float)
        f = self.f
        T, q1, z1 = np.empty(f), np.empty(f), np.empty(f)
        Tj, qn = float(tension_out_N), 0.0
        for j in range(f - 1, -1, -1):
            T[j] = Tj
            q1[j] = qn - Tj / k
            dq = q1[j] - q[j]
            s = np.sign(dq)
            z1[j] = s * mu + (z[j] - s * mu) * np.exp(-sigma * abs(dq) / mu)
            a = 0.5 * self.phi[j] * z1[j]
            Tj = Tj * (1.0 - a) / (1.0 + a)
            qn = q1[j]
        return Tj, T, q1, z1

    def monotone_rhs_np(self, voltage, direction: float):
        """The continuous model (B1)-(B4) while every segment moves in ``direction`` (-1:
        toward the motor, pulling; +1 loosening), open loop with the voltage ``voltage(t)``:
        ``rhs(t, y)`` for ``solve_ivp`` with y = [z_1..z_f, i_a], and ``outputs(y)`` ->
        (T_in, T, v) at a state. With T_j = T_in P_j, P_j = prod_(m<=j) (1 + a_m)/(1 - a_m),
        q_j = -(1/k) sum_(m>=j) T_m, the rates z' = sigma (1 - s z/mu_c) v (Dahl with sgn v =
        s) and i' = (u - R i + k_emf v_1)/L are linear in (z', i'), solved at each call."""
        g = self._g()
        k, mu, sigma, k_tq = g["k"], g["mu_c"], g["sigma"], g["k_torque"]
        L, R, k_emf = g["L"], g["R"], g["k_emf"]
        phi, f, s = self.phi, self.f, float(direction)
        upper = np.triu(np.ones((f, f)))  # (upper @ x)_j = sum_(m>=j) x_m

        def outputs(y):
            z, i_a = y[:f], y[f]
            a = 0.5 * phi * z
            P = np.cumprod((1.0 + a) / (1.0 - a))
            return k_tq * i_a, k_tq * i_a * P, P

        def rhs(t, y):
            z, i_a = y[:f], y[f]
            T_in, T, P = outputs(y)
            c = phi / (1.0 - (0.5 * phi * z) ** 2)  # d log p_l / d z_l
            # dT_m/dt = k_tq P_m i' + T_m sum_(l<=m) c_l z_l'; v = -(1/k) upper @ dT/dt
            dT_dz = T[:, None] * np.tril(np.ones((f, f))) * c[None, :]
            dT_di = k_tq * P
            v_dz, v_di = -(upper @ dT_dz) / k, -(upper @ dT_di) / k
            D = sigma * (1.0 - s * z / mu)
            M = np.zeros((f + 1, f + 1))
            M[:f, :f] = np.eye(f) - D[:, None] * v_dz
            M[:f, f] = -D * v_di
            M[f, :f] = -k_emf / L * v_dz[0]
            M[f, f] = 1.0 - k_emf / L * v_di[0]
            b = np.zeros(f + 1)
            b[f] = (voltage(t) - R * i_a) / L
            return np.linalg.solve(M, b)

        def velocities(t, y):
            w = rhs(t, y)
            T_in, T, P = outputs(y)
            c = phi / (1.0 - (0.5 * y[:f] * phi) ** 2)
            dT = k_tq * P * w[f] + T * np.cumsum(c * w[:f])
            return -(upper @ dT) / k

        rhs.outputs = outputs
        rhs.velocities = velocities
        return rhs
