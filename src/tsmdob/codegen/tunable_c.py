"""C99 of a sampled-data controller whose gains are set at run time, for the controller
FMU's parameters (:mod:`tsmdob.codegen.fmu`).

Where :mod:`tsmdob.codegen.c` writes the discrete blocks' coefficients as computed in
Python, this writes the blocks' continuous-time transfer functions as functions of the
gains, and discretises them in C once the gains are known (``tsmdob_tune``): the outer
controller C(s) (k_P + k_I/s, or k_P), Q(s; tau) (the scenario's Q-filter, normalised in
tau s) and Q P_n^-1 (P_n fixed at export). Each block is realised in controllable
canonical form and discretised as python-control's ``sample_system`` does through
scipy's ``cont2discrete``: ZOH by the matrix exponential of [[A, B], [0, 0]] T_s
(scaling and squaring of a Taylor series), Tustin and backward Euler as the generalised
bilinear transform (alpha 1/2, 1). The realisation differs from python-control's; the
input-output map is the same up to rounding. ``tsmdob_step`` then does exactly what
:meth:`tsmdob.control.discrete.DiscreteController.step` does.

The velocity cascade (``cascade_pi``, :class:`TunableCascade`) is written in its encoder
form: both PIs realised from K_Pf, K_If and K_Pw, K_Iw by the same code, the speed
estimator's pole exp(-T_s / tau_w) computed from tau_w, and ``tsmdob_step(s, r, force,
angle)`` doing what :meth:`tsmdob.control.cascade.EncoderCascade.step` does. The cascade
with its DOB (``cascade_pi_dob``) adds tau_Q: P_n is rebuilt from the inner gains on the
shaft model fixed at export (:func:`tsmdob.control.cascade_dob.inner_nominal_model`), and
Q P_n^-1 and Q are realised by the force DOB's code. The LQG servo has no tunable form (its
gains come from two Riccati equations): its FMU has the coefficients of
:mod:`tsmdob.codegen.c`, fixed at export.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..control.cascade import reduced_shaft_model
from ..control.discrete import SampledSettings
from ..control.sensors import encoder_resolution_rad

__all__ = ["TunableController", "TunableCascade", "tunable_controller", "render_tunable_c", "TUNABLE_HEADER",
           "TUNABLE_SOURCE", "MAX_ORDER"]

TUNABLE_HEADER = "tsmdob_tunable.h"
TUNABLE_SOURCE = "tsmdob_tunable.c"
#: the largest block order the C handles
MAX_ORDER = 8
_METHOD = {"zoh": 0, "tustin": 1, "backward_euler": 2}


@dataclass(frozen=True)
class TunableController:
    """What the tunable C needs: the structure (``outer`` "pi" or "p", a DOB or not, a
    reference feedforward or not) and the default values of the gains."""

    kind: str
    outer: str
    k_P: float
    k_I: float
    reference_gain: float | None
    dob: bool
    q_numerator: tuple = ()
    q_denominator: tuple = ()
    tau_s: float = 0.0
    nominal_num: tuple = ()
    nominal_den: tuple = ()
    sample_time_s: float = 1e-4
    method: str = "zoh"
    v_max_V: float = math.inf
    anti_windup: bool = True

    @property
    def parameters(self) -> tuple:
        """(name, default, description) of each FMU parameter, in value-reference order."""
        rows = [("k_P_V_per_N", self.k_P, "proportional gain k_P, V/N")]
        if self.outer == "pi":
            rows.append(("k_I_V_per_Ns", self.k_I, "integral gain k_I, V/(N s)"))
        if self.dob:
            rows.append(("tau_Q_s", self.tau_s, "the Q-filter's time constant tau, s"))
        if self.reference_gain is not None:
            rows.append(("reference_gain_V_per_N", self.reference_gain, "static reference feedforward, V/N"))
        vmax = self.v_max_V if math.isfinite(self.v_max_V) else float(np.finfo(float).max)
        rows.append(("v_max_V", vmax, "voltage limit, V (the largest double: none)"))
        return tuple(rows)

    #: the C field of ``tsmdob_gains`` behind each parameter
    fields = {"k_P_V_per_N": "k_P", "k_I_V_per_Ns": "k_I", "tau_Q_s": "tau_Q",
              "reference_gain_V_per_N": "reference_gain", "v_max_V": "v_max"}


@dataclass(frozen=True)
class TunableCascade:
    """What the tunable C of the velocity cascade in its encoder form needs
    (:class:`tsmdob.control.cascade.EncoderCascade`): the default gains K_Pf, K_If, K_Pw,
    K_Iw, K_ff, the speed estimator's tau_w and the voltage limit, and what stays fixed (T_s,
    the method, anti-windup, the encoder's count in rad)."""

    kind: str
    k_Pf: float
    k_If: float
    k_Pw: float
    k_Iw: float
    k_ff: float
    tau_w_s: float
    sample_time_s: float
    encoder_resolution_rad: float = 0.0
    method: str = "zoh"
    v_max_V: float = math.inf
    anti_windup: bool = True
    #: ``cascade_pi_dob``: the DOB's Q (in tau s) and tau, and the shaft model (c, K_th, b, g)
    #: of :func:`tsmdob.control.cascade.reduced_shaft_model` its P_n is built from
    dob: bool = False
    q_numerator: tuple = ()
    q_denominator: tuple = ()
    tau_s: float = 0.0
    shaft: tuple = (0.0, 0.0, 0.0, 0.0)

    @property
    def parameters(self) -> tuple:
        """(name, default, description) of each FMU parameter."""
        vmax = self.v_max_V if math.isfinite(self.v_max_V) else float(np.finfo(float).max)
        dob = (("tau_Q_s", self.tau_s, "the DOB's Q-filter time constant tau, s (controller.q_time_constant_s)"),) \
            if self.dob else ()
        return dob + (("k_Pf_rad_per_Ns", self.k_Pf, "outer loop: speed command per N of force error, rad/(N s) "
                 "(controller.force_to_speed_proportional_gain_rad_per_Ns)"),
                ("k_If_rad_per_Ns2", self.k_If, "outer loop's integral gain, rad/(N s^2) "
                 "(controller.force_to_speed_integral_gain_rad_per_Ns2)"),
                ("k_Pw_Vs_per_rad", self.k_Pw, "inner loop: command per rad/s of speed error, V s/rad (A s/rad with "
                 "a current-mode drive) (controller.speed_proportional_gain_Vs_per_rad)"),
                ("k_Iw_V_per_rad", self.k_Iw, "inner loop's integral gain, V/rad (A/rad with a current-mode drive) "
                 "(controller.speed_integral_gain_V_per_rad)"),
                ("k_ff_rad_per_N", self.k_ff, "reference-rate feedforward, rad/N "
                 "(controller.speed_feedforward_rad_per_N)"),
                ("tau_w_s", self.tau_w_s, "the speed estimator's low-pass time constant tau_w, s (0: the bare "
                 "difference) (sampling.speed_filter_time_constant_s)"),
                ("v_max_V", vmax, "command limit, V (the largest double: none) (sampling.v_max_V)"))

    #: the C field of ``tsmdob_gains`` behind each parameter
    fields = {"k_Pf_rad_per_Ns": "k_Pf", "k_If_rad_per_Ns2": "k_If", "k_Pw_Vs_per_rad": "k_Pw",
              "k_Iw_V_per_rad": "k_Iw", "k_ff_rad_per_N": "k_ff", "tau_w_s": "tau_w", "v_max_V": "v_max",
              "tau_Q_s": "tau_Q"}


def tunable_controller(controller, settings: SampledSettings, kind: str, *,
                       gear_ratio: float | None = None) -> TunableController | TunableCascade | None:
    """The :class:`TunableController` of a PI, PI+DOB or P+DOB controller object
    (:mod:`tsmdob.control.controllers`), the :class:`TunableCascade` of ``cascade_pi``
    (given the plant's ``gear_ratio``, which converts the encoder's count), or None for any
    other (its FMU then has fixed coefficients)."""
    common_extra = {} if gear_ratio is None else {"gear_ratio": gear_ratio}
    common = {"kind": kind, "sample_time_s": settings.sample_time_s, "method": settings.method,
              "v_max_V": settings.v_max_V, "anti_windup": settings.anti_windup}
    name = type(controller).__name__
    if name in ("CascadePI", "CascadePIDOB"):
        if "gear_ratio" not in common_extra:
            return None
        dob = {}
        if name == "CascadePIDOB":  # Q and the shaft model of P_n; the cascade's gains
            q = controller.q
            if len(q.denominator) + 2 > MAX_ORDER + 1:
                return None
            _, c, K_th, b, g = reduced_shaft_model(controller.nominal)
            dob = {"dob": True, "q_numerator": tuple(q.numerator), "q_denominator": tuple(q.denominator),
                   "tau_s": q.tau_s, "shaft": (c, K_th, b, g)}
            controller = controller.cascade
        return TunableCascade(kind=kind, k_Pf=controller.force_kp_rad_per_Ns, k_If=controller.force_ki_rad_per_Ns2,
                              k_Pw=controller.speed_kp_Vs_per_rad, k_Iw=controller.speed_ki_V_per_rad,
                              k_ff=controller.speed_feedforward_rad_per_N,
                              tau_w_s=settings.speed_filter_time_constant_s, sample_time_s=settings.sample_time_s,
                              encoder_resolution_rad=encoder_resolution_rad(settings.encoder_counts_per_rev,
                                                                            common_extra["gear_ratio"]),
                              method=settings.method, v_max_V=settings.v_max_V, anti_windup=settings.anti_windup,
                              **dob)
    if name == "PI":
        return TunableController(outer="pi", k_P=controller.kp_V_per_N, k_I=controller.ki_V_per_Ns,
                                 reference_gain=None, dob=False, **common)
    if name not in ("PIDOB", "PDOB"):
        return None
    nn, dn = (np.atleast_1d(np.asarray(x, float)) for x in controller.nominal_polys())
    q = controller.q
    if len(q.denominator) + len(nn) > MAX_ORDER + 1:
        return None
    dob = {"dob": True, "q_numerator": tuple(q.numerator), "q_denominator": tuple(q.denominator), "tau_s": q.tau_s,
           "nominal_num": tuple(nn.tolist()), "nominal_den": tuple(dn.tolist())}
    if name == "PIDOB":
        return TunableController(outer="pi", k_P=controller.pi.kp_V_per_N, k_I=controller.pi.ki_V_per_Ns,
                                 reference_gain=None, **dob, **common)
    return TunableController(outer="p", k_P=controller.kp_V_per_N, k_I=0.0,
                             reference_gain=controller.reference_gain_V_per_N, **dob, **common)


def _lit(x: float) -> str:
    s = repr(float(x))
    return s + ".0" if ("e" not in s and "." not in s) else s


def _arr(xs) -> str:
    return "{" + ", ".join(_lit(x) for x in xs) + "}" if len(xs) else "{0.0}"


_HEADER = r"""/* tsmdob_tunable.h: generated by tsmdob; do not edit.
   The sampled-data @KIND@ controller with its gains set at run time: fill a
   tsmdob_gains (tsmdob_default_gains gives the exported ones), call tsmdob_tune, then
   tsmdob_step once every T_s = TSMDOB_SAMPLE_TIME_S. */
#ifndef TSMDOB_TUNABLE_H
#define TSMDOB_TUNABLE_H

#define TSMDOB_TUNABLE 1
#define TSMDOB_SAMPLE_TIME_S @TS@
#define TSMDOB_MAX_ORDER @MAXN@

typedef double tsmdob_real;

typedef struct { double k_P, k_I, tau_Q, reference_gain, v_max; } tsmdob_gains;
typedef struct {
    int n;
    double A[TSMDOB_MAX_ORDER * TSMDOB_MAX_ORDER], B[TSMDOB_MAX_ORDER], C[TSMDOB_MAX_ORDER], D;
    double x[TSMDOB_MAX_ORDER];
} tsmdob_block;
typedef struct { tsmdob_block c, f1, f2; double reference_gain, v_max, d_hat; } tsmdob_state;

void tsmdob_default_gains(tsmdob_gains *g);
/* tsmdob_tune with the exported gains */
void tsmdob_init(tsmdob_state *s);
/* 0, or 1 (and *why) if a gain is out of range */
int tsmdob_tune(tsmdob_state *s, const tsmdob_gains *g, const char **why);
void tsmdob_reset(tsmdob_state *s);
double tsmdob_step(tsmdob_state *s, double reference, double measurement);
double tsmdob_d_hat(const tsmdob_state *s);

#endif
"""

_FORCE_HEAD = r"""/* tsmdob_tunable.c: generated by tsmdob; do not edit. See tsmdob_tunable.h. */
#include <math.h>
#include <string.h>
#include "tsmdob_tunable.h"

#define NMAX TSMDOB_MAX_ORDER
#define M1 (NMAX + 1)
#define OUTER_PI @OUTER_PI@
#define HAS_DOB @HAS_DOB@
#define HAS_R @HAS_R@
#define METHOD @METHOD@          /* 0 ZOH, 1 Tustin, 2 backward Euler */
#define ANTI_WINDUP @AW@
#define SIGN(x) (((x) > 0) - ((x) < 0))

static const double Q_NUM[] = @QNUM@, Q_DEN[] = @QDEN@;   /* in tau s, highest power first */
static const int Q_NN = @QNN@, Q_ND = @QND@;
static const double PN_NUM[] = @PNN@, PN_DEN[] = @PND@;   /* P_n, highest power first */
static const int PN_NN = @PNNN@, PN_ND = @PNND@;

void tsmdob_default_gains(tsmdob_gains *g)
{
    g->k_P = @KP@; g->k_I = @KI@; g->tau_Q = @TAU@; g->reference_gain = @RG@; g->v_max = @VMAX@;
}
"""

#: the C both tunable controllers share: a linear solve, the matrix exponential, and the
#: realisation and discretisation of a transfer function (needs NMAX, M1 and METHOD)
_NUMERICS = r"""/* X (n x m, row stride M1) = M^-1 R by Gaussian elimination with partial pivoting; M is destroyed */
static void solve(int n, double *M, double *R, int m)
{
    int i, j, k, p;
    for (k = 0; k < n; ++k) {
        double t;
        p = k;
        for (i = k + 1; i < n; ++i) if (fabs(M[i * M1 + k]) > fabs(M[p * M1 + k])) p = i;
        if (p != k) {
            for (j = 0; j < n; ++j) { t = M[k * M1 + j]; M[k * M1 + j] = M[p * M1 + j]; M[p * M1 + j] = t; }
            for (j = 0; j < m; ++j) { t = R[k * M1 + j]; R[k * M1 + j] = R[p * M1 + j]; R[p * M1 + j] = t; }
        }
        for (i = k + 1; i < n; ++i) {
            double f = M[i * M1 + k] / M[k * M1 + k];
            for (j = k; j < n; ++j) M[i * M1 + j] -= f * M[k * M1 + j];
            for (j = 0; j < m; ++j) R[i * M1 + j] -= f * R[k * M1 + j];
        }
    }
    for (k = n - 1; k >= 0; --k)
        for (j = 0; j < m; ++j) {
            double acc = R[k * M1 + j];
            for (i = k + 1; i < n; ++i) acc -= M[k * M1 + i] * R[i * M1 + j];
            R[k * M1 + j] = acc / M[k * M1 + k];
        }
}

static void matmul(int n, const double *X, const double *Y, double *Z)
{
    int i, j, k;
    for (i = 0; i < n; ++i)
        for (j = 0; j < n; ++j) {
            double acc = 0.0;
            for (k = 0; k < n; ++k) acc += X[i * M1 + k] * Y[k * M1 + j];
            Z[i * M1 + j] = acc;
        }
}

/* E = exp(M) (n x n, stride M1): scaling and squaring of the Taylor series */
static void expm(int n, const double *M, double *E)
{
    double S[M1 * M1], T[M1 * M1], P[M1 * M1], norm = 0.0;
    int i, j, k, s = 0;
    for (j = 0; j < n; ++j) {
        double col = 0.0;
        for (i = 0; i < n; ++i) col += fabs(M[i * M1 + j]);
        if (col > norm) norm = col;
    }
    while (norm > 0.5) { norm *= 0.5; ++s; }
    for (i = 0; i < n; ++i) for (j = 0; j < n; ++j) S[i * M1 + j] = ldexp(M[i * M1 + j], -s);
    for (i = 0; i < n; ++i) for (j = 0; j < n; ++j) { E[i * M1 + j] = (i == j); T[i * M1 + j] = (i == j); }
    for (k = 1; k <= 20; ++k) {
        matmul(n, T, S, P);
        for (i = 0; i < n; ++i) for (j = 0; j < n; ++j) {
            T[i * M1 + j] = P[i * M1 + j] / k;
            E[i * M1 + j] += T[i * M1 + j];
        }
    }
    for (k = 0; k < s; ++k) {
        matmul(n, E, E, P);
        memcpy(E, P, sizeof P);
    }
}

/* the block x+ = A x + B w, out = C x + D w of num/den (highest power first) at T */
static int realise(const double *num, int nn, const double *den, int nd, double T, tsmdob_block *b)
{
    double a[M1] = {0.0}, bp[M1] = {0.0}, Ac[M1 * M1], W[M1 * M1], R[M1 * M1];
    int n = nd - 1, i, j;
    memset(b, 0, sizeof *b);
    if (n > NMAX || nn > nd || den[0] == 0.0) return 1;
    for (i = 0; i < nd; ++i) { a[i] = den[i] / den[0]; bp[i] = 0.0; }
    for (i = 0; i < nn; ++i) bp[nd - nn + i] = num[i] / den[0];
    b->n = n;
    b->D = bp[0];
    if (n == 0) return 0;
    memset(Ac, 0, sizeof Ac);
    for (j = 0; j < n; ++j) Ac[j] = -a[j + 1];
    for (i = 1; i < n; ++i) Ac[i * M1 + i - 1] = 1.0;
    /* B = e_1, C_j = b_(j+1) - D a_(j+1) */
    memset(W, 0, sizeof W);
    memset(R, 0, sizeof R);
    if (METHOD == 0) {
        for (i = 0; i < n; ++i) for (j = 0; j < n; ++j) W[i * M1 + j] = Ac[i * M1 + j] * T;
        W[0 * M1 + n] = T;
        expm(n + 1, W, R);
        for (i = 0; i < n; ++i) {
            for (j = 0; j < n; ++j) b->A[i * NMAX + j] = R[i * M1 + j];
            b->B[i] = R[i * M1 + n];
            b->C[i] = bp[i + 1] - b->D * a[i + 1];
        }
    } else {
        double alpha = METHOD == 1 ? 0.5 : 1.0, c0[NMAX];
        /* ima = I - alpha T A; [Ad | Bd] = ima^-1 [I + (1 - alpha) T A | T B]; Cd = C ima^-1 */
        for (i = 0; i < n; ++i) {
            for (j = 0; j < n; ++j) {
                W[i * M1 + j] = (i == j) - alpha * T * Ac[i * M1 + j];
                R[i * M1 + j] = (i == j) + (1.0 - alpha) * T * Ac[i * M1 + j];
            }
            R[i * M1 + n] = i == 0 ? T : 0.0;
            c0[i] = bp[i + 1] - b->D * a[i + 1];
        }
        solve(n, W, R, n + 1);
        for (i = 0; i < n; ++i) {
            for (j = 0; j < n; ++j) b->A[i * NMAX + j] = R[i * M1 + j];
            b->B[i] = R[i * M1 + n];
        }
        /* Cd^T = ima^-T C^T */
        memset(W, 0, sizeof W);
        memset(R, 0, sizeof R);
        for (i = 0; i < n; ++i) {
            for (j = 0; j < n; ++j) W[i * M1 + j] = (i == j) - alpha * T * Ac[j * M1 + i];
            R[i * M1] = c0[i];
        }
        solve(n, W, R, 1);
        for (i = 0; i < n; ++i) b->C[i] = R[i * M1];
        for (i = 0; i < n; ++i) b->D += alpha * c0[i] * b->B[i];
    }
    return 0;
}
"""

#: the DOB's blocks from tau and P_n, both tunable controllers' (needs HAS_DOB, Q_NUM, Q_DEN, Q_NN, Q_ND)
_DOB = r"""#if HAS_DOB
static void polymul(const double *x, int nx, const double *y, int ny, double *z)
{
    int i, j;
    for (i = 0; i < nx + ny - 1; ++i) z[i] = 0.0;
    for (i = 0; i < nx; ++i) for (j = 0; j < ny; ++j) z[i + j] += x[i] * y[j];
}

/* f1 = Q P_n^-1, f2 = Q (Q of Q_NUM/Q_DEN in tau s) at T; 0, or 1 and *why */
static int dob_blocks(double tau, const double *pn_num, int pn_nn, const double *pn_den, int pn_nd, double T,
                      tsmdob_block *f1, tsmdob_block *f2, const char **why)
{
    double qn[M1], qd[M1], fn[2 * M1], fd[2 * M1];
    int i;
    if (!(isfinite(tau) && tau > 0.0)) { *why = "tau_Q_s must be a finite number > 0"; return 1; }
    for (i = 0; i < Q_NN; ++i) qn[i] = Q_NUM[i] * pow(tau, Q_NN - 1 - i);
    for (i = 0; i < Q_ND; ++i) qd[i] = Q_DEN[i] * pow(tau, Q_ND - 1 - i);
    polymul(qn, Q_NN, pn_den, pn_nd, fn);
    polymul(qd, Q_ND, pn_num, pn_nn, fd);
    if (realise(fn, Q_NN + pn_nd - 1, fd, Q_ND + pn_nn - 1, T, f1) || realise(qn, Q_NN, qd, Q_ND, T, f2)) {
        *why = "the DOB's blocks exceed the generated code's order";
        return 1;
    }
    return 0;
}
#endif
#define Q_UNUSED() ((void)Q_NUM, (void)Q_DEN, (void)Q_NN, (void)Q_ND)

"""

#: what both tunable controllers' blocks do alike: init with the exported gains, a block's
#: output C x + D w and its update
_BLOCKS = r"""void tsmdob_init(tsmdob_state *s)
{
    tsmdob_gains g;
    const char *why;
    tsmdob_default_gains(&g);
    (void)tsmdob_tune(s, &g, &why);
}

double tsmdob_d_hat(const tsmdob_state *s) { return s->d_hat; }

static double output(const tsmdob_block *b, double w)
{
    double acc = 0.0;
    int i;
    for (i = 0; i < b->n; ++i) acc += b->C[i] * b->x[i];
    return acc + b->D * w;
}

static void update(tsmdob_block *b, double w)
{
    double nx[NMAX];
    int i, j;
    for (i = 0; i < b->n; ++i) {
        double acc = 0.0;
        for (j = 0; j < b->n; ++j) acc += b->A[i * NMAX + j] * b->x[j];
        nx[i] = acc + b->B[i] * w;
    }
    for (i = 0; i < b->n; ++i) b->x[i] = nx[i];
}
"""

_FORCE_TAIL = r"""int tsmdob_tune(tsmdob_state *s, const tsmdob_gains *g, const char **why)
{
    const double T = TSMDOB_SAMPLE_TIME_S;
    double num[2], den[2];
    memset(s, 0, sizeof *s);
    if (!(isfinite(g->k_P) && g->k_P >= 0.0)) { *why = "k_P_V_per_N must be a finite number >= 0"; return 1; }
    if (!(isfinite(g->k_I) && g->k_I >= 0.0)) { *why = "k_I_V_per_Ns must be a finite number >= 0"; return 1; }
    if (!(g->v_max > 0.0)) { *why = "v_max_V must be > 0"; return 1; }
#if OUTER_PI
    num[0] = g->k_P; num[1] = g->k_I; den[0] = 1.0; den[1] = 0.0;
    realise(num, 2, den, 2, T, &s->c);
#else
    num[0] = g->k_P; den[0] = 1.0;
    realise(num, 1, den, 1, T, &s->c);
#endif
#if HAS_DOB
    if (dob_blocks(g->tau_Q, PN_NUM, PN_NN, PN_DEN, PN_ND, T, &s->f1, &s->f2, why)) return 1;
#else
    (void)PN_NUM; (void)PN_DEN; (void)PN_NN; (void)PN_ND;
    Q_UNUSED();
#endif
    if (!isfinite(g->reference_gain)) { *why = "reference_gain_V_per_N must be finite"; return 1; }
    s->reference_gain = g->reference_gain;
    s->v_max = g->v_max;
    return 0;
}

void tsmdob_reset(tsmdob_state *s)
{
    memset(s->c.x, 0, sizeof s->c.x);
    memset(s->f1.x, 0, sizeof s->f1.x);
    memset(s->f2.x, 0, sizeof s->f2.x);
    s->d_hat = 0.0;
}

double tsmdob_step(tsmdob_state *s, double reference, double measurement)
{
    double e = reference - measurement, y = measurement;
    double uc = output(&s->c, e), u_lin, u;
    int saturated, hold;
#if HAS_R
    uc += s->reference_gain * reference;
#endif
#if HAS_DOB
    double a = output(&s->f1, y), c2x = output(&s->f2, 0.0), fed;
    u_lin = (uc - a + c2x) / (1.0 - s->f2.D);
#else
    (void)y;
    u_lin = uc;
#endif
    u = u_lin;
    if (u > s->v_max) u = s->v_max;
    if (u < -s->v_max) u = -s->v_max;
    saturated = u != u_lin;
#if HAS_DOB
    fed = (ANTI_WINDUP || !saturated) ? u : u_lin;
    s->d_hat = a - c2x - s->f2.D * fed;
    update(&s->f1, y);
    update(&s->f2, fed);
#else
    s->d_hat = 0.0;
#endif
    hold = ANTI_WINDUP && saturated && SIGN(e) == SIGN(u_lin - u);
    if (!hold) update(&s->c, e);
    return u;
}
"""


def render_tunable_c(tc: TunableController | TunableCascade) -> dict[str, str]:
    """``tsmdob_tunable.h`` and ``tsmdob_tunable.c`` of ``tc``."""
    if isinstance(tc, TunableCascade):
        return _render_cascade(tc)
    vmax = dict((n, x) for n, x, _ in tc.parameters)["v_max_V"]
    subs = {"KIND": tc.kind, "TS": _lit(tc.sample_time_s), "MAXN": str(MAX_ORDER),
            "OUTER_PI": "1" if tc.outer == "pi" else "0", "HAS_DOB": "1" if tc.dob else "0",
            "HAS_R": "1" if tc.reference_gain is not None else "0", "METHOD": str(_METHOD[tc.method]),
            "AW": "1" if tc.anti_windup else "0", "QNUM": _arr(tc.q_numerator), "QDEN": _arr(tc.q_denominator),
            "QNN": str(len(tc.q_numerator)), "QND": str(len(tc.q_denominator)), "PNN": _arr(tc.nominal_num),
            "PND": _arr(tc.nominal_den), "PNNN": str(len(tc.nominal_num)), "PNND": str(len(tc.nominal_den)),
            "KP": _lit(tc.k_P), "KI": _lit(tc.k_I), "TAU": _lit(tc.tau_s),
            "RG": _lit(tc.reference_gain or 0.0), "VMAX": _lit(vmax)}
    hdr, src = _HEADER, _FORCE_HEAD + _NUMERICS + _DOB + _BLOCKS + _FORCE_TAIL
    for key, val in subs.items():
        hdr = hdr.replace(f"@{key}@", val)
        src = src.replace(f"@{key}@", val)
    return {TUNABLE_HEADER: hdr, TUNABLE_SOURCE: src}


_CASCADE_HEADER = r"""/* tsmdob_tunable.h: generated by tsmdob; do not edit.
   The sampled-data speed/force cascade (@KIND@) in its encoder form, with its gains
   set at run time: the speed estimator (the filtered backward difference of the encoder's
   angle, low-pass pole exp(-T_s / tau_w)) and the cascade (outer PI on the force error to a
   speed command, plus the reference-rate feedforward, minus the DOB's estimate where there
   is one; inner PI on the speed error to the command). Fill a tsmdob_gains
   (tsmdob_default_gains gives the exported ones), call tsmdob_tune, then
   tsmdob_step(&st, reference_N, force_N, motor_angle_rad) once every
   T_s = TSMDOB_SAMPLE_TIME_S, the angle being count * TSMDOB_ENCODER_RAD_PER_COUNT. */
#ifndef TSMDOB_TUNABLE_H
#define TSMDOB_TUNABLE_H

#define TSMDOB_TUNABLE 1
#define TSMDOB_ENCODER 1
#define TSMDOB_SPEED_ESTIMATE 1
#define TSMDOB_SAMPLE_TIME_S @TS@
#define TSMDOB_ENCODER_RAD_PER_COUNT @RES@
#define TSMDOB_MAX_ORDER @MAXN@

typedef double tsmdob_real;

typedef struct { double k_Pf, k_If, k_Pw, k_Iw, k_ff, tau_w, v_max, tau_Q; } tsmdob_gains;
typedef struct {
    int n;
    double A[TSMDOB_MAX_ORDER * TSMDOB_MAX_ORDER], B[TSMDOB_MAX_ORDER], C[TSMDOB_MAX_ORDER], D;
    double x[TSMDOB_MAX_ORDER];
} tsmdob_block;
typedef struct {
    tsmdob_block co, ci, f1, f2;
    double est_a, est_b, k_ff, v_max;
    double theta_prev, w_hat, r_prev, d_hat;
    int started;
} tsmdob_state;

void tsmdob_default_gains(tsmdob_gains *g);
/* tsmdob_tune with the exported gains */
void tsmdob_init(tsmdob_state *s);
/* 0, or 1 (and *why) if a gain is out of range */
int tsmdob_tune(tsmdob_state *s, const tsmdob_gains *g, const char **why);
void tsmdob_reset(tsmdob_state *s);
double tsmdob_step(tsmdob_state *s, double reference, double force_N, double motor_angle_rad);
double tsmdob_speed_estimate(const tsmdob_state *s);
double tsmdob_d_hat(const tsmdob_state *s);

#endif
"""

_CASCADE_HEAD = r"""/* tsmdob_tunable.c: generated by tsmdob; do not edit. See tsmdob_tunable.h. */
#include <math.h>
#include <string.h>
#include "tsmdob_tunable.h"

#define NMAX TSMDOB_MAX_ORDER
#define M1 (NMAX + 1)
#define METHOD @METHOD@          /* 0 ZOH, 1 Tustin, 2 backward Euler */
#define ANTI_WINDUP @AW@
#define HAS_DOB @HAS_DOB@
#define SIGN(x) (((x) > 0) - ((x) < 0))

static const double Q_NUM[] = @QNUM@, Q_DEN[] = @QDEN@;   /* in tau s, highest power first */
static const int Q_NN = @QNN@, Q_ND = @QND@;
/* the shaft model of tsmdob.control.cascade.reduced_shaft_model (P_n of the DOB) */
static const double SHAFT_C = @SC@, SHAFT_K = @SK@, SHAFT_B = @SB@, SHAFT_G = @SG@;

void tsmdob_default_gains(tsmdob_gains *g)
{
    g->k_Pf = @KPF@; g->k_If = @KIF@; g->k_Pw = @KPW@; g->k_Iw = @KIW@; g->k_ff = @KFF@;
    g->tau_w = @TAUW@; g->v_max = @VMAX@; g->tau_Q = @TAU@;
}
"""

_CASCADE_TAIL = r"""
static int gain_ok(double x) { return isfinite(x) && x >= 0.0; }

int tsmdob_tune(tsmdob_state *s, const tsmdob_gains *g, const char **why)
{
    const double T = TSMDOB_SAMPLE_TIME_S;
    double num[2], den[2] = {1.0, 0.0};
    memset(s, 0, sizeof *s);
    if (!gain_ok(g->k_Pf)) { *why = "k_Pf_rad_per_Ns must be a finite number >= 0"; return 1; }
    if (!gain_ok(g->k_If)) { *why = "k_If_rad_per_Ns2 must be a finite number >= 0"; return 1; }
    if (!gain_ok(g->k_Pw)) { *why = "k_Pw_Vs_per_rad must be a finite number >= 0"; return 1; }
    if (!gain_ok(g->k_Iw)) { *why = "k_Iw_V_per_rad must be a finite number >= 0"; return 1; }
    if (!gain_ok(g->k_ff)) { *why = "k_ff_rad_per_N must be a finite number >= 0"; return 1; }
    if (!gain_ok(g->tau_w)) { *why = "tau_w_s must be a finite number >= 0"; return 1; }
    if (!(g->v_max > 0.0)) { *why = "v_max_V must be > 0"; return 1; }
    num[0] = g->k_Pf; num[1] = g->k_If;
    realise(num, 2, den, 2, T, &s->co);
    num[0] = g->k_Pw; num[1] = g->k_Iw;
    realise(num, 2, den, 2, T, &s->ci);
#if HAS_DOB
    {
        /* P_n of tsmdob.control.cascade_dob.inner_nominal_model, from the inner gains */
        double pn_num[2], pn_den[3];
        int nn = 2, nd = 3;
        if (!(g->k_Pw > 0.0 || g->k_Iw > 0.0)) {
            *why = "the DOB's nominal model needs k_Pw_Vs_per_rad > 0 or k_Iw_V_per_rad > 0";
            return 1;
        }
        pn_num[0] = SHAFT_G * SHAFT_B * g->k_Pw;
        pn_den[0] = SHAFT_C + SHAFT_B * g->k_Pw;
        if (g->k_Iw == 0.0) {  /* the common s cancels */
            nn = 1;
            nd = 2;
            pn_den[1] = SHAFT_K;
        } else {
            pn_num[1] = SHAFT_G * SHAFT_B * g->k_Iw;
            pn_den[1] = SHAFT_K + SHAFT_B * g->k_Iw;
            pn_den[2] = 0.0;
        }
        if (dob_blocks(g->tau_Q, pn_num, nn, pn_den, nd, T, &s->f1, &s->f2, why)) return 1;
    }
#else
    (void)SHAFT_C; (void)SHAFT_K; (void)SHAFT_B; (void)SHAFT_G;
    Q_UNUSED();
#endif
    s->est_a = g->tau_w == 0.0 ? 0.0 : exp(-T / g->tau_w);   /* as tsmdob.control.sensors.SpeedEstimator */
    s->est_b = 1.0 - s->est_a;
    s->k_ff = g->k_ff;
    s->v_max = g->v_max;
    return 0;
}

void tsmdob_reset(tsmdob_state *s)
{
    memset(s->co.x, 0, sizeof s->co.x);
    memset(s->ci.x, 0, sizeof s->ci.x);
    memset(s->f1.x, 0, sizeof s->f1.x);
    memset(s->f2.x, 0, sizeof s->f2.x);
    s->theta_prev = s->w_hat = s->r_prev = s->d_hat = 0.0;
    s->started = 0;
}

double tsmdob_speed_estimate(const tsmdob_state *s) { return s->w_hat; }

/* what tsmdob.control.cascade.EncoderCascade.step does, in the same order */
double tsmdob_step(tsmdob_state *s, double reference, double force_N, double motor_angle_rad)
{
    const double T = TSMDOB_SAMPLE_TIME_S;
    double raw, w_ff, w_ref, e_f = reference - force_N, e_w, u_lin, u;
    int saturated, push;
    raw = s->started ? (motor_angle_rad - s->theta_prev) / T : 0.0;
    s->theta_prev = motor_angle_rad;
    s->w_hat = s->est_a * s->w_hat + s->est_b * raw;
    w_ff = s->k_ff * (reference - (s->started ? s->r_prev : reference)) / T;
    w_ref = output(&s->co, e_f) + w_ff;
#if HAS_DOB
    {
        double a = output(&s->f1, force_N), c2x = output(&s->f2, 0.0);
        w_ref = (w_ref - a + c2x) / (1.0 - s->f2.D);
        s->d_hat = a - c2x - s->f2.D * w_ref;
    }
#endif
    e_w = w_ref - s->w_hat;
    u_lin = output(&s->ci, e_w);
    u = u_lin;
    if (u > s->v_max) u = s->v_max;
    if (u < -s->v_max) u = -s->v_max;
    saturated = u != u_lin;
    push = SIGN(u_lin - u);
    if (!(ANTI_WINDUP && saturated && SIGN(e_w) == push)) update(&s->ci, e_w);
    if (!(ANTI_WINDUP && saturated && SIGN(e_f) == push)) update(&s->co, e_f);
#if HAS_DOB
    update(&s->f1, force_N);
    update(&s->f2, w_ref);
#endif
    s->r_prev = reference;
    s->started = 1;
    return u;
}
"""


def _render_cascade(tc: TunableCascade) -> dict[str, str]:
    vmax = dict((n, x) for n, x, _ in tc.parameters)["v_max_V"]
    subs = {"KIND": tc.kind, "TS": _lit(tc.sample_time_s), "RES": _lit(tc.encoder_resolution_rad),
            "METHOD": str(_METHOD[tc.method]),
            "AW": "1" if tc.anti_windup else "0", "KPF": _lit(tc.k_Pf), "KIF": _lit(tc.k_If), "KPW": _lit(tc.k_Pw),
            "KIW": _lit(tc.k_Iw), "KFF": _lit(tc.k_ff), "TAUW": _lit(tc.tau_w_s), "VMAX": _lit(vmax),
            "HAS_DOB": "1" if tc.dob else "0", "MAXN": str(MAX_ORDER if tc.dob else 1), "TAU": _lit(tc.tau_s),
            "QNUM": _arr(tc.q_numerator), "QDEN": _arr(tc.q_denominator), "QNN": str(len(tc.q_numerator)),
            "QND": str(len(tc.q_denominator)), **dict(zip(("SC", "SK", "SB", "SG"), map(_lit, tc.shaft), strict=True))}
    hdr, src = _CASCADE_HEADER, _CASCADE_HEAD + _NUMERICS + _DOB + _BLOCKS + _CASCADE_TAIL
    for key, val in subs.items():
        hdr = hdr.replace(f"@{key}@", val)
        src = src.replace(f"@{key}@", val)
    return {TUNABLE_HEADER: hdr, TUNABLE_SOURCE: src}
