"""Hurwitz tests for single polynomials and families of them.

Coefficients are given highest power first, as in numpy and python-control.

* :func:`is_hurwitz` is decided exactly: the Routh array is built in rational
  arithmetic (``fractions.Fraction``; every float is a rational number).
* Families are decided without sampling: a segment by Bialas' eigenvalue test, a
  one-parameter ray by the guardian map det H(p0 + q p1) (generalised eigenvalues
  of Hurwitz matrices), an interval polynomial by Kharitonov's four polynomials, a
  polytope by the Edge Theorem (every edge of the parameter box, each by the
  segment test). Each eigenvalue-based crossing is confirmed with the exact Routh
  test at the crossing's neighbours, and every refuted family comes with a
  counterexample.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from fractions import Fraction

import numpy as np

__all__ = ["is_hurwitz", "hurwitz_matrix", "kharitonov_polynomials", "interval_is_hurwitz",
           "segment_is_hurwitz", "stability_interval", "polytope_is_hurwitz", "FamilyVerdict",
           "SegmentVerdict"]


def _coeffs(p, name="coeffs") -> np.ndarray:
    a = np.atleast_1d(np.asarray(p, dtype=float))
    if a.ndim != 1 or a.size == 0:
        raise ValueError(f"{name} must be a non-empty 1-D sequence, got {p!r}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be finite, got {a.tolist()}")
    return a


def _trim(a: np.ndarray) -> np.ndarray:
    nz = np.flatnonzero(a)
    return a[nz[0]:] if nz.size else a[-1:]


def _balance(polys):
    """Scale s -> w s (w > 0; Hurwitz-ness is unchanged) so that the coefficients of
    the first polynomial are of similar size: w = (a_n / a_0)^(1/n)."""
    p = _trim(polys[0])
    n = p.size - 1
    if n < 1 or p[-1] == 0.0:
        return polys
    w = abs(p[-1] / p[0]) ** (1.0 / n)
    w = 2.0 ** round(math.log2(w)) if w > 0 and math.isfinite(w) else 1.0  # exact scaling
    out = []
    for q in polys:
        m = q.size - 1
        out.append(q * w ** np.arange(m, -1, -1) / w**m)
    return out


def is_hurwitz(coeffs) -> bool:
    """True if every root of the polynomial has a negative real part.

    Decided by the Routh-Hurwitz test in exact rational arithmetic. A constant is Hurwitz
    when it is non-zero.

    Parameters
    ----------
    coeffs : array_like
        The coefficients, highest power first (leading zeros are dropped).

    Returns
    -------
    bool
        Whether the polynomial is Hurwitz.

    Raises
    ------
    ValueError
        If ``coeffs`` is empty, not 1-D, or not finite.

    Examples
    --------
    >>> is_hurwitz([1.0, 3.0, 2.0]), is_hurwitz([1.0, -1.0])
    (True, False)
    """
    a = _trim(_coeffs(coeffs))
    if a[0] < 0:
        a = -a
    if a.size == 1:
        return bool(a[0] != 0.0)
    if np.any(a <= 0.0):
        return False  # necessary condition: all coefficients positive
    rows = [[Fraction(x) for x in a[0::2]], [Fraction(x) for x in a[1::2]]]
    n = a.size - 1
    for _ in range(n - 1):
        r0, r1 = rows[-2], rows[-1]
        if r1[0] <= 0:
            return False
        new = []
        for j in range(len(r0) - 1):
            b = r1[j + 1] if j + 1 < len(r1) else Fraction(0)
            new.append((r1[0] * r0[j + 1] - r0[0] * b) / r1[0])
        rows.append(new or [Fraction(0)])
    return all(r[0] > 0 for r in rows)


def hurwitz_matrix(coeffs) -> np.ndarray:
    """The n x n Hurwitz matrix of a_0 s^n + ... + a_n: H[i, j] = a_{2j - i + 1}.

    Parameters
    ----------
    coeffs : array_like
        (a_0, ..., a_n), highest power first.

    Returns
    -------
    numpy.ndarray
        H, shape (n, n).

    Examples
    --------
    >>> hurwitz_matrix([1.0, 2.0, 3.0]).tolist()
    [[2.0, 0.0], [1.0, 3.0]]
    """
    a = _coeffs(coeffs)
    n = a.size - 1
    H = np.zeros((n, n))
    for i in range(n):
        for j in range(n):
            k = 2 * (j + 1) - (i + 1)
            if 0 <= k <= n:
                H[i, j] = a[k]
    return H


def _pad(a, n):
    return np.concatenate([np.zeros(n - a.size), a]) if a.size < n else a


@dataclass(frozen=True)
class SegmentVerdict:
    """Result of :func:`segment_is_hurwitz`: ``crossings`` are the t in [0, 1] where
    (1 - t) p_a + t p_b has a root on the imaginary axis; ``counterexample`` is an
    unstable member (None when the segment is Hurwitz)."""

    ok: bool
    crossings: tuple[float, ...] = ()
    counterexample_t: float | None = None
    counterexample: np.ndarray | None = field(default=None, compare=False)

    def __bool__(self):
        return self.ok


def _crossings(Ha, Hb, lo, hi):
    """Real t in [lo, hi] where det((1 - t) Ha + t Hb) = 0 (Bialas)."""
    try:
        mu = np.linalg.eigvals(np.linalg.solve(Ha, Hb))
    except np.linalg.LinAlgError:
        return None
    out = []
    for m in mu:
        if abs(m.imag) <= 1e-9 * max(1.0, abs(m)):
            m = m.real
            if m == 1.0:
                continue  # (1 - t) + t m = 1: never zero
            t = 1.0 / (1.0 - m)  # (1 - t) + t m = 0
            if lo - 1e-12 <= t <= hi + 1e-12:
                out.append(min(max(t, lo), hi))
    return sorted(out)


def segment_is_hurwitz(p_a, p_b) -> SegmentVerdict:
    """Is every (1 - t) p_a + t p_b, t in [0, 1], Hurwitz?

    Decided by Bialas' test: both ends Hurwitz, the degree constant, and no real eigenvalue
    mu <= 0 of H(p_a)^-1 H(p_b).

    Parameters
    ----------
    p_a, p_b : array_like
        The segment's end polynomials, highest power first.

    Returns
    -------
    SegmentVerdict
        ``ok``, the imaginary-axis ``crossings`` and, if refuted, an unstable member.

    Examples
    --------
    >>> segment_is_hurwitz([1.0, 1.0], [1.0, 3.0]).ok
    True
    """
    a, b = _coeffs(p_a, "p_a"), _coeffs(p_b, "p_b")
    n = max(a.size, b.size)
    a, b = _pad(a, n), _pad(b, n)
    while a.size > 1 and a[0] == 0.0 and b[0] == 0.0:  # leading zeros of both ends: a lower degree
        a, b = a[1:], b[1:]
    for t, p in ((0.0, a), (1.0, b)):
        if not is_hurwitz(p):
            return SegmentVerdict(False, (), t, p)
    if a[0] * b[0] <= 0.0:  # leading coefficient passes through zero: the degree drops
        t = a[0] / (a[0] - b[0])
        return SegmentVerdict(False, (t,), t, (1 - t) * a + t * b)
    if np.sign(a[0]) < 0:
        a, b = -a, -b
    a_s, b_s = _balance([_trim(a), _pad(_trim(b), _trim(a).size)])
    if a_s.size < 2:
        return SegmentVerdict(True)
    ts = _crossings(hurwitz_matrix(a_s), hurwitz_matrix(b_s), 0.0, 1.0)
    if ts is None:
        raise ValueError("segment test failed: singular Hurwitz matrix at an end")
    # a counterexample lies between crossings: confirm with the exact test
    cands = sorted(set([0.0] + ts + [1.0]))
    for lo, hi in itertools.pairwise(cands):
        mid = 0.5 * (lo + hi)
        p = (1 - mid) * a + mid * b
        if not is_hurwitz(p):
            return SegmentVerdict(False, tuple(ts), mid, p)
    for t in ts:  # a touching crossing: the polynomial at t itself is on the boundary
        p = (1 - t) * a + t * b
        if not is_hurwitz(p) and 0.0 < t < 1.0:
            return SegmentVerdict(False, tuple(ts), t, p)
    return SegmentVerdict(True, tuple(ts))


def stability_interval(p0, p1) -> tuple[float, float]:
    """The largest interval (q_min, q_max) around q = 0 on which p0 + q p1 stays Hurwitz.

    The ends are where the guardian map det H(p0 + q p1) (a_n Delta_{n-1}) or the leading
    coefficient vanishes, each confirmed by the exact test on both sides.

    Parameters
    ----------
    p0 : array_like
        A Hurwitz polynomial, highest power first.
    p1 : array_like
        The direction, of degree at most that of ``p0``.

    Returns
    -------
    q_min : float
        The interval's lower end.
    q_max : float
        The interval's upper end; an unbounded end is exactly ``-inf`` or ``inf``.

    Raises
    ------
    ValueError
        If ``p0`` is not Hurwitz or ``p1`` has a higher degree.

    Examples
    --------
    >>> [float(q) for q in stability_interval([1.0, 1.0], [0.0, 1.0])]  # s + 1 + q
    [-1.0, inf]
    """
    a, b = _coeffs(p0, "p0"), _coeffs(p1, "p1")
    if not is_hurwitz(a):
        raise ValueError(f"p0 must be Hurwitz, got {a.tolist()}")
    n = max(a.size, b.size)
    a, b = _pad(a, n), _pad(b, n)
    a_t = _trim(a)
    if a_t.size < n:
        raise ValueError("p1 must not have a higher degree than p0 (the degree would change at q = 0)")
    cands = []
    if b[0] != 0.0:
        cands.append(-a[0] / b[0])  # degree drop
    if a.size >= 2:
        a_s, b_s = _balance([a, b])
        Ha, Hb = hurwitz_matrix(a_s), hurwitz_matrix(b_s)
        mu = np.linalg.eigvals(np.linalg.solve(Ha, Hb))  # det(Ha + q Hb) = 0 <=> q = -1/mu
        for m in mu:
            if abs(m.imag) <= 1e-9 * max(1.0, abs(m)) and m.real != 0.0:
                cands.append(-1.0 / m.real)
    # a candidate is an end only if the exact test confirms it: Hurwitz just inside,
    # not Hurwitz at it or just beyond (a floating eigenvalue near zero gives a huge
    # spurious candidate, which the exact test rejects); no confirmed end: exactly inf
    def end(qs):
        for q in sorted(qs, key=abs):
            inside, beyond = q * (1 - 1e-9), q * (1 + 1e-9)
            if is_hurwitz(a + inside * b) and not (is_hurwitz(a + q * b) and is_hurwitz(a + beyond * b)):
                return q
        return None

    q_pos = end([q for q in cands if q > 0])
    q_neg = end([q for q in cands if q < 0])
    return (-math.inf if q_neg is None else q_neg, math.inf if q_pos is None else q_pos)


def kharitonov_polynomials(lower, upper) -> list[np.ndarray]:
    """Kharitonov's four polynomials of an interval polynomial.

    Parameters
    ----------
    lower, upper : array_like
        The coefficient bounds, lower <= upper, highest power first. The leading interval
        must not contain 0.

    Returns
    -------
    list of numpy.ndarray
        The four Kharitonov polynomials, highest power first.

    Raises
    ------
    ValueError
        If the bounds differ in length, an interval is empty, or the leading interval
        contains 0.
    """
    lo, hi = _coeffs(lower, "lower"), _coeffs(upper, "upper")
    if lo.shape != hi.shape:
        raise ValueError(f"lower and upper must have the same length, got {lo.size} and {hi.size}")
    bad = np.flatnonzero(lo > hi)
    if bad.size:
        j = bad[0]
        raise ValueError(f"interval {j} is empty: lower {float(lo[j])!r} > upper {float(hi[j])!r}")
    if lo[0] <= 0.0 <= hi[0]:
        raise ValueError(f"the leading coefficient's interval [{float(lo[0])!r}, {float(hi[0])!r}] contains 0: "
                         "the degree would drop")
    if hi[0] < 0:
        lo, hi = -hi, -lo
    # ascending powers: patterns (l l u u), (u u l l), (l u u l), (u l l u)
    asc_lo, asc_hi = lo[::-1], hi[::-1]
    patterns = ("lluu", "uull", "luul", "ullu")
    out = []
    for pat in patterns:
        c = np.array([asc_lo[k] if pat[k % 4] == "l" else asc_hi[k] for k in range(lo.size)])
        out.append(c[::-1])
    return out


def interval_is_hurwitz(lower, upper) -> bool:
    """Kharitonov's theorem: is every polynomial with coefficients in the box Hurwitz?

    Parameters
    ----------
    lower, upper : array_like
        The coefficient bounds, highest power first (see :func:`kharitonov_polynomials`).

    Returns
    -------
    bool
        True iff the four Kharitonov polynomials are Hurwitz.

    Raises
    ------
    ValueError
        As :func:`kharitonov_polynomials`.

    Examples
    --------
    >>> interval_is_hurwitz([1.0, 2.0, 1.0], [1.0, 3.0, 2.0])
    True
    """
    return all(is_hurwitz(k) for k in kharitonov_polynomials(lower, upper))


@dataclass(frozen=True)
class FamilyVerdict:
    """Result of :func:`polytope_is_hurwitz`: ``ok``, the edges tested, and for a refuted
    family the parameter vector ``q`` of an unstable member and that member."""

    ok: bool
    edges_tested: int
    counterexample_q: np.ndarray | None = None
    counterexample: np.ndarray | None = field(default=None, compare=False)

    def __bool__(self):
        return self.ok


def polytope_is_hurwitz(p0, directions, lower, upper) -> FamilyVerdict:
    """Is p0 + sum_i q_i p_i Hurwitz for every q in the box lower <= q <= upper?

    Decided by the Edge Theorem: each of the m 2^(m-1) edges of the box by the exact
    segment test (checking the vertices alone is not enough).

    Parameters
    ----------
    p0 : array_like
        The base polynomial, highest power first.
    directions : sequence of array_like
        The m polynomials p_i, highest power first.
    lower, upper : array_like
        The m bounds of q.

    Returns
    -------
    FamilyVerdict
        ``ok``, ``edges_tested`` and, for a refuted family, ``counterexample_q`` and the
        unstable member ``counterexample``.

    Raises
    ------
    ValueError
        If the bounds do not match the directions, or an interval is empty.
    """
    p0 = _coeffs(p0, "p0")
    dirs = [_coeffs(d, f"directions[{j}]") for j, d in enumerate(directions)]
    lo, hi = np.atleast_1d(np.asarray(lower, float)), np.atleast_1d(np.asarray(upper, float))
    m = len(dirs)
    if lo.shape != (m,) or hi.shape != (m,):
        raise ValueError(f"lower and upper must have one bound per direction ({m})")
    for j in range(m):
        if not lo[j] <= hi[j]:
            raise ValueError(f"interval {j} is empty: lower {float(lo[j])!r} > upper {float(hi[j])!r}")
    n = max([p0.size] + [d.size for d in dirs])
    P0 = _pad(p0, n)
    D = np.array([_pad(d, n) for d in dirs]).reshape(m, n)
    while P0.size > 1 and P0[0] == 0.0 and not np.any(D[:, 0]):  # a leading zero of every member
        P0, D = P0[1:], D[:, 1:]
    if m == 0:
        ok = is_hurwitz(P0)
        return FamilyVerdict(ok, 0, None if ok else np.zeros(0), None if ok else P0)

    def member(q):
        return P0 + q @ D

    # the leading coefficient is affine in q: it keeps its sign iff it does at all vertices
    verts = np.array(list(itertools.product(*zip(lo, hi, strict=True)))).reshape(-1, m)
    leads = P0[0] + verts @ D[:, 0]
    if np.any(leads == 0.0) or np.any(np.sign(leads) != np.sign(leads[0])):
        q = verts[np.argmin(np.abs(leads))]
        return FamilyVerdict(False, 0, q, member(q))
    edges = 0
    for j in range(m):
        others = [k for k in range(m) if k != j]
        for corner in itertools.product(*[(lo[k], hi[k]) for k in others]):
            qa = np.empty(m)
            qa[others] = corner
            qb = qa.copy()
            qa[j], qb[j] = lo[j], hi[j]
            edges += 1
            verdict = segment_is_hurwitz(member(qa), member(qb))
            if not verdict.ok:
                t = verdict.counterexample_t
                q = (1 - t) * qa + t * qb
                return FamilyVerdict(False, edges, q, member(q))
    return FamilyVerdict(True, edges)
