"""The controller of Figure 2 as one state-space system with inputs (r, y) and
outputs (u, d_hat), for simulation and export.

    e = r - y,  u_c = C(s) e,  d_hat = Q P_n^-1 y - Q u,  u = u_c - d_hat.

Q P_n^-1 is proper because nu_q >= nu, and Q is strictly proper, so the loop
through d_hat has no algebraic part and the assembly below is exact.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .qfilter import QFilter, pi_controller


@dataclass(frozen=True)
class ControllerSS:
    """x' = A x + B [r, y];  [u, d_hat] = C x + D [r, y]."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    kind: str

    @property
    def nstates(self) -> int:
        """Number of controller states (rows of A)."""
        return self.A.shape[0]

    def state_space(self) -> ControllerSS:
        """The controller contract (:mod:`tsmdob.control.controllers`): a ControllerSS is its own
        state-space form."""
        return self

    def ss(self):
        """As a ``control.StateSpace`` with inputs (r, y) and outputs (u, d_hat)."""
        import control

        return control.ss(self.A, self.B, self.C, self.D, inputs=["r", "y"],
                          outputs=["u", "d_hat"], name=self.kind)


def tf_coefficients(G):
    """(num, den) from a control.TransferFunction or a (num, den) pair."""
    if hasattr(G, "num") and hasattr(G, "den"):
        return np.asarray(G.num[0][0], float), np.asarray(G.den[0][0], float)
    num, den = G
    return np.atleast_1d(np.asarray(num, float)), np.atleast_1d(np.asarray(den, float))


def ss_matrices(G):
    """Controllable canonical realisation of a proper SISO transfer function (the form
    scipy.signal.tf2ss returns). Done here in numpy so that simulating does not import
    python-control and scipy.signal, which would add 1-2 s of start-up."""
    num, den = tf_coefficients(G)
    den = np.trim_zeros(den, "f")
    num = np.trim_zeros(num, "f")
    if num.size == 0:
        num = np.zeros(1)
    n = den.size - 1
    if num.size > den.size:
        raise ValueError("transfer function must be proper")
    num = np.concatenate([np.zeros(den.size - num.size), num]) / den[0]
    a = den / den[0]
    D = np.array([[num[0]]])
    if n == 0:
        return np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), D
    A = np.zeros((n, n))
    A[0, :] = -a[1:]
    A[1:, :-1] = np.eye(n - 1)
    B = np.zeros((n, 1))
    B[0, 0] = 1.0
    C = (num[1:] - a[1:] * num[0]).reshape(1, n)
    return A, B, C, D


def zero_controller() -> ControllerSS:
    """u = 0, no states: the plant driven by its voltage input alone (the sampled-data
    loop holds the discrete controller's voltage on that input)."""
    return ControllerSS(np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((2, 0)), np.zeros((2, 2)), "external")


def open_loop_controller() -> ControllerSS:
    """u = r: the reference is the voltage (V)."""
    z = np.zeros((0, 0))
    return ControllerSS(z, np.zeros((0, 2)), np.zeros((2, 0)), np.array([[1.0, 0.0], [0.0, 0.0]]),
                        "open_loop")


def pi_controller_ss(kp: float, ki: float) -> ControllerSS:
    """PI (18) alone: x' = e, u = k_P e + k_I x."""
    A = np.zeros((1, 1))
    B = np.array([[1.0, -1.0]])
    C = np.array([[ki], [0.0]])
    D = np.array([[kp, -kp], [0.0, 0.0]])
    return ControllerSS(A, B, C, D, "pi")


def dob_controller(C_tf, Pn, Q, reference_gain: float = 0.0) -> ControllerSS:
    """The outer controller C with the DOB of Figure 2, eqs. (11)-(13), in state-space form.

    With u_c = C e + ``reference_gain`` r, the plant input is u = u_c - d_hat and
    d_hat = Q P_n^-1 y - Q u.

    Parameters
    ----------
    C_tf : control.TransferFunction or tuple
        The outer controller C(s) (e.g. the PI of (18)), V/N; or a (num, den) pair.
    Pn : control.TransferFunction or tuple
        The nominal model P_n(s) of (9), N/V; or a (num, den) pair.
    Q : QFilter or control.TransferFunction or tuple
        The Q-filter of (13); its relative degree must be at least P_n's, so Q P_n^-1 is proper.
    reference_gain : float, default 0.0
        A static feedforward of the reference added to the outer controller's output, V/N
        (0: Figure 2).

    Returns
    -------
    ControllerSS
        Inputs (r, y) in N, outputs (u, d_hat) in V, ``kind`` ``"pi_dob"``.

    Raises
    ------
    ValueError
        If Q is not strictly proper.

    Examples
    --------
    >>> from tsmdob.control import QFilter, first_order_plant, pi_controller
    >>> from tsmdob.params import load_preset
    >>> Pn = first_order_plant(load_preset("lee2025-nominal"))
    >>> ss = dob_controller(pi_controller(0.1, 1000.0), Pn, QFilter.first_order(1e-3))
    >>> ss.nstates
    3
    """
    NQ, DQ = Q.polynomials() if isinstance(Q, QFilter) else tf_coefficients(Q)
    Nn, Dn = tf_coefficients(Pn)
    Ac, Bc, Cc, Dc = ss_matrices(C_tf)
    # Q P_n^-1 = N_Q D_n / (D_Q N_n), input y (proper since nu_q >= nu)
    A1, B1, C1, D1 = ss_matrices((np.polymul(NQ, Dn), np.polymul(DQ, Nn)))
    A2, B2, C2, D2 = ss_matrices((NQ, DQ))  # Q, input u
    if np.any(D2 != 0.0):
        raise ValueError("Q must be strictly proper (relative degree >= 1) for the DOB loop")
    nc, n1, n2 = Ac.shape[0], A1.shape[0], A2.shape[0]
    n = nc + n1 + n2
    sc, s1, s2 = slice(0, nc), slice(nc, nc + n1), slice(nc + n1, n)
    # u = Cc xc + Dc (r - y) - C1 x1 - D1 y + C2 x2
    Cu = np.zeros((1, n))
    Cu[:, sc], Cu[:, s1], Cu[:, s2] = Cc, -C1, C2
    Du = np.array([[Dc[0, 0] + reference_gain, -Dc[0, 0] - D1[0, 0]]])
    Cd = np.zeros((1, n))
    Cd[:, s1], Cd[:, s2] = C1, -C2
    Dd = np.array([[0.0, D1[0, 0]]])
    A = np.zeros((n, n))
    B = np.zeros((n, 2))
    A[sc, sc] = Ac
    B[sc, :] = Bc @ np.array([[1.0, -1.0]])
    A[s1, s1] = A1
    B[s1, 1:2] = B1
    A[s2, s2] = A2
    A[s2, :] += B2 @ Cu
    B[s2, :] += B2 @ Du
    return ControllerSS(A, B, np.vstack([Cu, Cd]), np.vstack([Du, Dd]), "pi_dob")


def dob_equivalent(C_tf, Pn, Q):
    """The DOB loop of Figure 2 as a two-degree-of-freedom controller u = K_r r - K_y y.

    From u = C e - d_hat and d_hat = Q P_n^-1 y - Q u::

        K_r = C / (1 - Q),    K_y = (C + Q P_n^-1) / (1 - Q).

    With C = k_P + k_I/s and Q = 1/(tau s + 1), K_y = (k_P + alpha_1/(beta_0n tau))
    + (k_I + k_P/tau + alpha_0/(beta_0n tau))/s + (k_I/tau)/s^2: the outer integrator in
    series with 1/(1 - Q) makes the loop type 2.

    Parameters
    ----------
    C_tf : control.TransferFunction or tuple
        The outer controller C(s), V/N; or a (num, den) pair.
    Pn : control.TransferFunction or tuple
        The nominal model P_n(s) of (9), N/V; or a (num, den) pair.
    Q : QFilter or control.TransferFunction or tuple
        The Q-filter of (13).

    Returns
    -------
    K_r : control.TransferFunction
        From the reference r (N) to u (V).
    K_y : control.TransferFunction
        From the measurement y (N) to -u (V).
    """
    import control

    NQ, DQ = Q.polynomials() if isinstance(Q, QFilter) else tf_coefficients(Q)
    Nn, Dn = tf_coefficients(Pn)
    C = C_tf if hasattr(C_tf, "num") else control.tf(*tf_coefficients(C_tf))
    Qt, Pnt = control.tf(NQ, DQ), control.tf(Nn, Dn)
    one_minus_q = control.tf(np.polysub(DQ, NQ), DQ)
    K_r = control.minreal(C / one_minus_q, verbose=False)
    K_y = control.minreal((C + Qt / Pnt) / one_minus_q, verbose=False)
    return K_r, K_y


def nominal_closed_loop(Pn, C_tf):
    """y_n / r = P_n C / (1 + P_n C), the target of nominal performance recovery
    (python-control transfer functions in and out)."""
    import control

    return control.feedback(Pn * C_tf, 1)


__all__ = ["ControllerSS", "ss_matrices", "tf_coefficients", "zero_controller", "open_loop_controller",
           "pi_controller_ss", "dob_controller", "dob_equivalent",
           "nominal_closed_loop", "pi_controller"]
