"""Motor-side sensors of the sampled-data loop: the motor-shaft encoder and the speed
estimated from it.

The encoder sits on the motor shaft, before the gearbox of ratio n_g, and counts
``counts_per_rev`` per motor revolution (a quadrature encoder's edge count). The engine's
angle is theta_l, the motor pulley's (load side), so one count is

    delta_theta_l = 2 pi / (counts_per_rev n_g)  rad of theta_l,

and the count read at a sample instant is floor(theta_l / delta_theta_l) (an incremental
encoder changes its count when the shaft crosses an edge; the count is 0 at rest at
theta_l = 0). ``counts_per_rev = 0`` is an ideal angle sensor (no quantisation).

The speed omega_l is never read from the simulator: :class:`SpeedEstimator` is a filtered
backward difference of the quantised angle,

    w_raw[k] = (theta_m[k] - theta_m[k-1]) / T_s,
    w_hat[k] = a w_hat[k-1] + (1 - a) w_raw[k],   a = exp(-T_s / tau_w),

i.e. the difference through the first-order low-pass 1/(tau_w s + 1) discretised with a
zero-order hold (``tau_w = 0``: the bare difference). On a constant acceleration alpha it
lags the true speed by T_s / 2 + T_s a / (1 - a) (about T_s/2 + tau_w) once settled; one
encoder count per sample is delta_theta_l / T_s of speed, the estimator's resolution.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from ..params import validate as v

__all__ = ["encoder_resolution_rad", "quantise_angle", "SpeedEstimator"]


def encoder_resolution_rad(counts_per_rev: int, gear_ratio: float) -> float:
    """One count of a motor-shaft encoder as an angle of the motor pulley, theta_l [rad]:
    2 pi / (counts_per_rev n_g); 0 for an ideal sensor (``counts_per_rev = 0``)."""
    counts = v.whole("sampling.encoder_counts_per_rev", counts_per_rev, 0)
    n_g = v.positive("motor.gear_ratio", gear_ratio)
    return 0.0 if counts == 0 else 2.0 * math.pi / (counts * n_g)


def quantise_angle(theta_rad: float, resolution_rad: float) -> float:
    """The encoder's reading of theta_l [rad]: resolution x floor(theta_l / resolution)
    (the angle itself for ``resolution_rad = 0``)."""
    if resolution_rad <= 0.0:
        return float(theta_rad)
    return resolution_rad * math.floor(theta_rad / resolution_rad)


@dataclass
class SpeedEstimator:
    """The filtered backward difference of the module's docstring: ``update(theta_m)`` once
    per sample gives w_hat [rad/s]; the first sample gives 0 (no previous angle).

    Parameters
    ----------
    sample_time_s : float
        T_s, s.
    filter_time_constant_s : float
        tau_w >= 0 of the low-pass, s (0: the bare difference).
    """

    sample_time_s: float
    filter_time_constant_s: float
    _previous: float | None = field(default=None, init=False, repr=False)
    _estimate: float = field(default=0.0, init=False, repr=False)

    def __post_init__(self):
        self.sample_time_s = v.positive("sampling.sample_time_s", self.sample_time_s)
        self.filter_time_constant_s = v.nonnegative("sampling.speed_filter_time_constant_s",
                                                    self.filter_time_constant_s)

    @property
    def pole(self) -> float:
        """a = exp(-T_s / tau_w) (0 for tau_w = 0)."""
        tau = self.filter_time_constant_s
        return 0.0 if tau == 0.0 else math.exp(-self.sample_time_s / tau)

    def reset(self):
        """Forget the previous angle and the estimate."""
        self._previous, self._estimate = None, 0.0

    def update(self, theta_m_rad: float) -> float:
        """w_hat[k] from the angle read at this sample, rad/s."""
        raw = 0.0 if self._previous is None else (theta_m_rad - self._previous) / self.sample_time_s
        self._previous = float(theta_m_rad)
        a = self.pole
        self._estimate = a * self._estimate + (1.0 - a) * raw
        return self._estimate
