"""A linear screen that sees the tendon's modes: the segment chain in closed loop with a
controller, without friction or with every segment held by Dahl's pre-sliding springs.

The first-order and dynamic design models of :mod:`tsmdob.robust.certify` have no chain,
so a certificate on them cannot see a gain that destabilises the tendon's modes (README,
"Controllers that work": a certified P+DOB with k_P = 2.94 V/N diverged on 9 of 200
plants). Here the plant is the segment plant's linearisation
(:meth:`~tsmdob.plant.model.SegmentPlant.linear_frictionless` or
:meth:`~tsmdob.plant.model.SegmentPlant.linear_sticking`) and the loop is closed with the
controller's y -> u block (u = K_y y, positive feedback as the controller's state space
defines it):

    A_cl = [[A_p + B_p D_k C_p, B_p C_k], [B_k C_p, A_k]]   (D_p = 0)

whose eigenvalues' largest real part is the loop's fastest **growth rate** [1/s].

Measured on the 1024 vertices of the paper's 10 % box, frictionless chain (README,
"Controllers that work"): every design that runs (Table 4's PI, PI+DOB and P+DOB, the
tuned PI and PI+DOB of ``docs/designs``; the dynamic-coupling P+DOB there) leaves some
chain mode at 24-97 kHz growing at up to 87-220 /s (a damping ratio of about -2e-4,
which the sheath's friction outweighs: none of them diverged in the 600 full-plant runs
of the comparison table); the two P+DOBs that diverged (k_P = 2.94 V/N, and the tuned
2.31 V/N of ``docs/designs/p_dob``) push the 11 kHz mode to 11 000-14 000 /s on every
vertex. A strict stability test would reject the working designs;
:data:`GROWTH_LIMIT_PER_S` (1000 /s) lies a factor of 4.5 above the worst working design
and 11 below the best diverging one. This is a screen on the vertices, not a proof over
the box: the growth rate is not shown to be largest at a vertex.
"""

from __future__ import annotations

import functools
import itertools

import numpy as np

from ..control.registry import as_state_space
from ..plant.model import plant_model

__all__ = ["GROWTH_LIMIT_PER_S", "CHAIN_MODELS", "closed_loop_matrix", "chain_growth_rate", "box_vertices",
           "chain_screen"]

#: The growth rate [1/s] above which the chain screen rejects a design (see the module).
GROWTH_LIMIT_PER_S = 1000.0
#: The linear chains the screen can use.
CHAIN_MODELS = ("frictionless", "sticking")


def closed_loop_matrix(P, K) -> np.ndarray:
    """A_cl of the SISO plant ``P`` (a ``control.StateSpace`` with D = 0) under u = K y for
    the SISO controller block ``K`` (a ``control.StateSpace``)."""
    return _closed_loop(_plant_abc(P), K)


def chain_growth_rate(params, controller, *, chain: str = "frictionless", coupling: str = "stall",
                      operating_point_N: float = 5.0, nominal=None) -> tuple[float, float]:
    """(growth rate [1/s], frequency [Hz]) of the fastest-growing closed-loop mode of the
    linear ``chain`` (``"frictionless"``, or ``"sticking"`` at the tension of the
    operating point ``operating_point_N`` of F_ext) under ``controller`` (an object or a
    registered name)."""
    K = as_state_space(controller, params, nominal).ss()[0, 1]
    growth, freq = _fastest(np.linalg.eigvals(closed_loop_matrix(_linear_chain(params, chain, coupling,
                                                                               operating_point_N), K))[None])
    return float(growth[0]), float(freq[0])


def _linear_chain(params, chain, coupling, operating_point_N):
    if chain not in CHAIN_MODELS:
        raise ValueError(f"chain must be one of {', '.join(CHAIN_MODELS)}, got {chain!r}")
    model = plant_model(params, coupling)
    if not model.linear_chain:
        raise ValueError(f"coupling {model.name!r} has no linear chain model (linear_frictionless and "
                         f"linear_sticking are for one tendon, a SingleTendonPlant)")
    if chain == "frictionless":
        return model.linear_frictionless()
    return model.linear_sticking(operating_point_N / model.params.link.force_per_tension)


def box_vertices(base, unc) -> list:
    """The plants at the 2^n vertices of the physical box ``unc``
    (:class:`~tsmdob.robust.uncertainty.PhysicalUncertainty`) around ``base``."""
    from ..robust.uncertainty import with_physical_values

    n = len(unc.intervals)
    return [with_physical_values(base, unc.values_at(np.array(u, float)))
            for u in itertools.product((0.0, 1.0), repeat=n)]


@functools.lru_cache(maxsize=4096)
def _open_loop(params, chain, coupling, operating_point_N) -> tuple:
    """(A_p, B_p, C_p) of a plant's linear chain, read-only: a design screens the same
    plants (the box's vertices) for every candidate, so each is linearised once."""
    mats = _plant_abc(_linear_chain(params, chain, coupling, operating_point_N))
    for m in mats:
        m.setflags(write=False)
    return mats


def chain_screen(plants, controller, *, chain: str = "frictionless", coupling: str = "stall",
                 operating_point_N: float = 5.0, nominal=None,
                 growth_limit_per_s: float = GROWTH_LIMIT_PER_S) -> dict:
    """The chain screen on ``plants``: ``ok`` when no plant's loop has a mode growing
    faster than ``growth_limit_per_s``; the worst growth rate, its frequency and the
    indices of the plants over the limit.

    The loops' A_cl (:func:`closed_loop_matrix`) go to one stacked ``numpy.linalg.eigvals``
    call, which runs LAPACK's geev on each as the single-matrix call does."""
    # a controller object's y -> u block does not depend on the plant: built once
    K = None if isinstance(controller, str) else as_state_space(controller).ss()[0, 1]
    a_cl = np.stack([_closed_loop(_open_loop(p, chain, coupling, float(operating_point_N)),
                                  as_state_space(controller, p, nominal).ss()[0, 1] if K is None else K)
                     for p in plants])
    growth, freq = _fastest(np.linalg.eigvals(a_cl))
    worst = int(np.argmax(growth))
    over = [int(i) for i in np.flatnonzero(growth > growth_limit_per_s)]
    return {"ok": not over, "chain": chain, "plants": len(plants), "growth_limit_per_s": float(growth_limit_per_s),
            "worst_growth_per_s": float(growth[worst]), "worst_frequency_Hz": float(freq[worst]),
            "worst_plant": worst, "over_limit": over}


def _plant_abc(P) -> tuple:
    """(A_p, B_p, C_p) of a strictly proper SISO plant, as new float arrays."""
    if np.any(np.asarray(P.D, float) != 0.0):
        raise ValueError("closed_loop_matrix needs a strictly proper plant (D = 0)")
    return tuple(np.array(m, float) for m in (P.A, P.B, P.C))


def _fastest(poles) -> tuple:
    """(growth rate [1/s], frequency [Hz]) of each row's pole of largest real part."""
    z = poles[np.arange(poles.shape[0]), np.argmax(poles.real, axis=1)]
    return z.real, np.abs(z.imag) / (2.0 * np.pi)


def _closed_loop(plant_abc, K) -> np.ndarray:
    """A_cl of :func:`closed_loop_matrix` from the plant's (A_p, B_p, C_p)."""
    Ap, Bp, Cp = plant_abc
    Ak, Bk, Ck, Dk = (np.asarray(m, float) for m in (K.A, K.B, K.C, K.D))
    return np.vstack([np.hstack([Ap + Bp @ Dk @ Cp, Bp @ Ck]), np.hstack([Bk @ Cp, Ak])])
