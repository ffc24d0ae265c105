"""The DOB loop of Figure 2 for one plant: the closed-loop maps of eqs. (11)-(12),
S_DOB and T_DOB, and the polynomials delta(s; tau) (15), p_s (16a) and p_f (16b)."""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np

from .qfilter import QFilter


def tf_polys(G: control.TransferFunction) -> tuple[np.ndarray, np.ndarray]:
    """(numerator, denominator) coefficient arrays of a SISO transfer function."""
    num, den = G.num[0][0], G.den[0][0]
    return np.trim_zeros(np.asarray(num, float), "f"), np.trim_zeros(np.asarray(den, float), "f")


def high_frequency_gain(num, den) -> float:
    """lim_{s -> inf} s^nu N(s)/D(s): the ratio of leading coefficients."""
    return float(np.trim_zeros(num, "f")[0] / np.trim_zeros(den, "f")[0])


def _padd(a, b):
    n = max(len(a), len(b))
    return np.concatenate([np.zeros(n - len(a)), a]) + np.concatenate([np.zeros(n - len(b)), b])


def _pmul(*ps):
    out = np.array([1.0])
    for p in ps:
        out = np.polymul(out, p)
    return out


def delta_polynomial(N, D, Nn, Dn, NC, DC, NQ, DQ) -> np.ndarray:
    """delta = N (D_n D_C N_Q + N_n N_C D_Q) + D D_C N_n (D_Q - N_Q), eq. (15)."""
    X = _padd(_pmul(Dn, DC, NQ), _pmul(Nn, NC, DQ))
    Y = _pmul(DC, Nn, _padd(DQ, -np.asarray(NQ)))
    return _padd(_pmul(N, X), _pmul(D, Y))


def delta_parts(Nn, Dn, NC, DC, NQ, DQ) -> tuple[np.ndarray, np.ndarray]:
    """(X, Y) with delta = N X + D Y: delta is affine in the plant's coefficients."""
    X = _padd(_pmul(Dn, DC, NQ), _pmul(Nn, NC, DQ))
    Y = _pmul(DC, Nn, _padd(DQ, -np.asarray(NQ)))
    return X, Y


@dataclass(frozen=True)
class DOBLoop:
    """Transfer functions and polynomials of the DOB loop for plant P, nominal P_n,
    outer controller C and Q-filter Q (at its tau)."""

    P: control.TransferFunction
    Pn: control.TransferFunction
    C: control.TransferFunction
    Q: QFilter

    def _parts(self, tau=None):
        N, D = tf_polys(self.P)
        Nn, Dn = tf_polys(self.Pn)
        NC, DC = tf_polys(self.C)
        NQ, DQ = self.Q.polynomials(tau)
        return N, D, Nn, Dn, NC, DC, NQ, DQ

    # Each map is written over the coprime factors (multiplied through by D_n D D_C D_Q),
    # so no cancellation is attempted and the coefficients are exact; the common
    # denominator of (12) is then delta (15).
    def _tf(self, num, den):
        return control.tf(num, den)

    @property
    def T_r(self):
        """P_n P C / Delta = N_n N N_C D_Q / delta."""
        N, D, Nn, Dn, NC, DC, NQ, DQ = self._parts()
        return self._tf(_pmul(Nn, N, NC, DQ), self.delta())

    @property
    def T_d(self):
        """P_n P (1 - Q) / Delta = N_n N D_C (D_Q - N_Q) / delta."""
        N, D, Nn, Dn, NC, DC, NQ, DQ = self._parts()
        return self._tf(_pmul(Nn, N, DC, _padd(DQ, -NQ)), self.delta())

    @property
    def T_v(self):
        """P (Q + P_n C) / Delta = N (N_Q D_n D_C + N_n N_C D_Q) / delta."""
        N, D, Nn, Dn, NC, DC, NQ, DQ = self._parts()
        return self._tf(_pmul(N, _padd(_pmul(NQ, Dn, DC), _pmul(Nn, NC, DQ))), self.delta())

    def _dob_den(self):
        N, D, Nn, Dn, NC, DC, NQ, DQ = self._parts()
        return _padd(_pmul(Nn, _padd(DQ, -NQ), D), _pmul(N, NQ, Dn))

    @property
    def S_DOB(self):
        """P_n (1 - Q) / (P_n (1 - Q) + P Q) = N_n (D_Q - N_Q) D / (... + N N_Q D_n)."""
        N, D, Nn, Dn, NC, DC, NQ, DQ = self._parts()
        return self._tf(_pmul(Nn, _padd(DQ, -NQ), D), self._dob_den())

    @property
    def T_DOB(self):
        """P Q / (P_n (1 - Q) + P Q) = N N_Q D_n / (...)."""
        N, D, Nn, Dn, NC, DC, NQ, DQ = self._parts()
        return self._tf(_pmul(N, NQ, Dn), self._dob_den())

    def delta(self, tau=None) -> np.ndarray:
        """delta(s; tau), eq. (15)."""
        return delta_polynomial(*self._parts(tau))

    def p_s(self) -> np.ndarray:
        """p_s = (D_n D_C + N_n N_C) N, eq. (16a)."""
        N, D, Nn, Dn, NC, DC, *_ = self._parts()
        return _pmul(_padd(_pmul(Dn, DC), _pmul(Nn, NC)), N)

    def gain_ratio(self) -> float:
        """lim_{s -> inf} P(s)/P_n(s)."""
        N, D, Nn, Dn, *_ = self._parts()
        return high_frequency_gain(N, D) / high_frequency_gain(Nn, Dn)

    def p_f(self) -> np.ndarray:
        """p_f = D_Q(s; 1) + (lim P/P_n - 1) N_Q(s; 1), eq. (16b)."""
        NQ, DQ = self.Q.polynomials(1.0)
        return _padd(DQ, (self.gain_ratio() - 1.0) * NQ)


__all__ = ["DOBLoop", "delta_polynomial", "delta_parts", "tf_polys", "high_frequency_gain"]
