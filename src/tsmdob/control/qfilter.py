"""Q-filters of the form (13) and the PI controller (18)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..params import validate as v


def pi_controller(kp: float, ki: float):
    """C(s) = k_P + k_I / s, eq. (18), as a ``control.TransferFunction``."""
    import control

    return control.tf([kp, ki], [1.0, 0.0], inputs="e", outputs="u_c", name="C")


@dataclass(frozen=True)
class QFilter:
    """Q(s; tau) = (c_{m} (tau s)^m + ... + c_0) / ((tau s)^nq + a_{nq-1} (tau s)^{nq-1} + ... + a_0),
    eq. (13); ``numerator`` = (c_m, ..., c_0) and ``denominator`` = (1, a_{nq-1}, ..., a_0),
    highest power first. The relative degree is nu_q = nq - m; a_0 = c_0 != 0 gives unity
    DC gain.
    """

    numerator: tuple[float, ...]
    denominator: tuple[float, ...]
    tau_s: float

    def __post_init__(self):
        num = tuple(v.real(f"qfilter.numerator[{j}]", c) for j, c in enumerate(self.numerator))
        den = tuple(v.real(f"qfilter.denominator[{j}]", c) for j, c in enumerate(self.denominator))
        object.__setattr__(self, "numerator", num)
        object.__setattr__(self, "denominator", den)
        object.__setattr__(self, "tau_s", v.positive("qfilter.tau_s", self.tau_s))
        if not num or not den:
            raise ValueError("qfilter numerator and denominator must be non-empty")
        if den[0] != 1.0:
            raise ValueError(f"qfilter.denominator[0] must be 1 (monic in tau s, eq. 13), "
                             f"got {den[0]!r}")
        if len(den) - len(num) < 1:
            raise ValueError(f"qfilter relative degree must be >= 1 (strictly proper), got "
                             f"{len(den) - len(num)}")
        if num[-1] == 0.0 or not math.isclose(num[-1], den[-1], rel_tol=1e-12):
            raise ValueError(f"qfilter needs a_0 = c_0 != 0 (unity DC gain), got c_0={num[-1]!r},"
                             f" a_0={den[-1]!r}")

    @classmethod
    def first_order(cls, tau_s: float, a0: float = 1.0) -> QFilter:
        """Q(s) = a0 / (tau s + a0); eq. (20) is a0 = 1."""
        return cls((a0,), (1.0, a0), tau_s)

    @classmethod
    def binomial(cls, order: int, relative_degree: int, tau_s: float) -> QFilter:
        """Denominator (tau s + 1)^order, numerator its binomial terms up to
        (tau s)^(order - relative_degree): the common choice in DOB practice."""
        order = v.whole("qfilter.order", order, 1)
        rel = v.whole("qfilter.relative_degree", relative_degree, 1)
        if rel > order:
            raise ValueError(f"qfilter.relative_degree must be <= order ({order}), got {rel}")
        den = tuple(float(math.comb(order, j)) for j in range(order + 1))
        num = den[rel:]
        return cls(num, den, tau_s)

    @property
    def order(self) -> int:
        """n_q, the degree of the denominator D_Q of eq. (13)."""
        return len(self.denominator) - 1

    @property
    def relative_degree(self) -> int:
        """nu_q = deg D_Q - deg N_Q of eq. (13)."""
        return len(self.denominator) - len(self.numerator)

    def _scaled(self, coeffs, tau):
        n = len(coeffs) - 1
        return [c * tau ** (n - j) for j, c in enumerate(coeffs)]

    def tf(self, tau_s: float | None = None):
        """Q(s; tau) as a python-control transfer function in s."""
        import control

        tau = self.tau_s if tau_s is None else tau_s
        return control.tf(self._scaled(self.numerator, tau), self._scaled(self.denominator, tau),
                          name="Q")

    def polynomials(self, tau_s: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(N_Q(s; tau), D_Q(s; tau)) coefficient arrays, highest power first."""
        tau = self.tau_s if tau_s is None else tau_s
        return (np.array(self._scaled(self.numerator, tau)),
                np.array(self._scaled(self.denominator, tau)))
