"""Q-filters of the form (13) and the PI controller (18)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..params import validate as v


def pi_controller(kp: float, ki: float):
    """C(s) = k_P + k_I/s, eq. (18), as a python-control transfer function.

    Parameters
    ----------
    kp : float
        Proportional gain k_P, V/N (Table 4: 0.1).
    ki : float
        Integral gain k_I, V/(N s) (Table 4: 1000).

    Returns
    -------
    control.TransferFunction
        C(s) in V/N, input ``e``, output ``u_c``.

    Examples
    --------
    >>> C = pi_controller(0.1, 1000.0)
    >>> C.num[0][0].tolist(), C.den[0][0].tolist()
    ([0.1, 1000.0], [1.0, 0.0])
    """
    import control

    return control.tf([kp, ki], [1.0, 0.0], inputs="e", outputs="u_c", name="C")


@dataclass(frozen=True)
class QFilter:
    """A Q-filter of the form (13), normalised in tau s.

    Q(s; tau) = (c_m (tau s)^m + ... + c_0) / ((tau s)^nq + a_{nq-1} (tau s)^{nq-1} + ... + a_0).
    The relative degree is nu_q = nq - m; a_0 = c_0 != 0 gives unity DC gain. Build the
    usual filters with :meth:`first_order` (Q of (20)) and :meth:`binomial`.

    Parameters
    ----------
    numerator : tuple of float
        (c_m, ..., c_0), highest power first.
    denominator : tuple of float
        (1, a_{nq-1}, ..., a_0), highest power first (monic).
    tau_s : float
        The time constant tau, s (Table 4: 1e-3).

    Raises
    ------
    ValueError
        If the denominator is not monic, Q is not strictly proper, c_0 != a_0 or c_0 = 0, or
        tau_s is not positive.

    Examples
    --------
    >>> Q = QFilter.first_order(1e-3)  # Q(s) = 1/(tau s + 1), eq. (20)
    >>> Q.order, Q.relative_degree
    (1, 1)
    >>> Q.polynomials()[1].tolist()
    [0.001, 1.0]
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
        """Q(s) = a0/(tau s + a0); eq. (20) is ``a0 = 1``.

        Parameters
        ----------
        tau_s : float
            The time constant tau, s.
        a0 : float, default 1.0
            a_0 = c_0 of (13); any a_0 > 0 satisfies (19) for the first-order plant.

        Returns
        -------
        QFilter
            The first-order filter, relative degree 1.
        """
        return cls((a0,), (1.0, a0), tau_s)

    @classmethod
    def binomial(cls, order: int, relative_degree: int, tau_s: float) -> QFilter:
        """The binomial Q-filter, the common choice in DOB practice.

        The denominator is (tau s + 1)^order; the numerator is its binomial terms up to
        (tau s)^(order - relative_degree), so c_0 = a_0 = 1.

        Parameters
        ----------
        order : int
            n_q >= 1, the denominator's degree.
        relative_degree : int
            nu_q, 1 <= nu_q <= n_q; it must be at least the plant's relative degree nu, eq. (13).
        tau_s : float
            The time constant tau, s.

        Returns
        -------
        QFilter
            The filter of (13).

        Raises
        ------
        ValueError
            If ``order`` or ``relative_degree`` is not a whole number >= 1, or
            ``relative_degree > order``.

        Examples
        --------
        >>> Q = QFilter.binomial(3, 2, 1e-3)
        >>> Q.numerator, Q.denominator
        ((3.0, 1.0), (1.0, 3.0, 3.0, 1.0))
        """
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
