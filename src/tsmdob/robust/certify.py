"""Certificates for a controller design over an uncertainty set, on a chosen design model.

The design models of the plant (each P(s) = N(s)/D(s) with coefficients that are
monotone in every physical parameter, so their box is exact from the physical box's
vertices):

* ``first_order``: the paper's (17), beta_0 / (alpha_1 s + alpha_0);
* ``compliance_aware``: (17) with alpha_1 + L_s, the stretch's back-EMF
  (:func:`tsmdob.control.compliance_aware_coefficients`);
* ``dynamic``: the dynamic coupling's relative-degree-3 model
  (:func:`tsmdob.robust.uncertainty.dynamic_model_polys`), the motor inertia kept.

:func:`certify` decides, exactly: without a DOB, is 1 + P C stable for every plant of
the box (the characteristic polynomial D D_C + N N_C is affine in the plant's
coefficients: Edge Theorem); with a DOB, Theorem 1's conditions (1a), (1b), (2) and
the robust stability of delta(s; tau) over the box (:func:`robustly_stable`).

The rig's structures, which read more than the force, are certified in
:mod:`tsmdob.robust.structures` with the same :class:`Certificate`.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import control
import numpy as np

from ..control import QFilter, compliance_aware_coefficients, first_order_coefficients
from ..control.loop import tf_polys
from ..params.groups import TSMParams
from .polynomials import is_hurwitz, polytope_is_hurwitz
from .theorem1 import check_theorem1, robustly_stable
from .uncertainty import CoefficientUncertainty, PhysicalUncertainty, dynamic_model_polys, with_physical_values

__all__ = ["DESIGN_MODELS", "model_polys", "design_plant", "vertex_box", "coefficient_box", "motor_extras",
           "Certificate", "METHODS", "certify", "theorem1_conditions"]

DESIGN_MODELS = ("first_order", "compliance_aware", "dynamic")


def model_polys(p: TSMParams, model: str) -> tuple[np.ndarray, np.ndarray]:
    """(N, D) of the design model ``model`` of the plant ``p`` (coefficients, highest power first)."""
    if model == "first_order":
        c = first_order_coefficients(p)
    elif model == "compliance_aware":
        c = compliance_aware_coefficients(p)
    elif model == "dynamic":
        return dynamic_model_polys(p)
    else:
        raise ValueError(f"design model must be one of {', '.join(DESIGN_MODELS)}, got {model!r}")
    return np.array([c.beta0]), np.array([c.alpha1, c.alpha0])


def design_plant(p: TSMParams, model: str) -> control.TransferFunction:
    """The design model of ``p`` as a python-control transfer function."""
    return control.tf(*model_polys(p, model))


def vertex_box(unc: PhysicalUncertainty, extra: dict, polys, name: str) -> CoefficientUncertainty:
    """Exact coefficient box of a model ``polys(p) -> (N, D)`` whose coefficients are each
    monotone in each physical parameter: their extremes are at vertices of the physical
    box (``unc``'s intervals and the ``extra`` motor-parameter intervals)."""
    names = list(unc.intervals) + list(extra)
    ranges = [unc.bounds(n) for n in unc.intervals] + [extra[n] for n in extra]
    nums, dens = [], []
    for corner in itertools.product(*ranges):
        p = with_physical_values(unc.base, dict(zip(names, corner, strict=True)))
        N, D = polys(p)
        nums.append(N)
        dens.append(D)
    nums, dens = np.array(nums), np.array(dens)
    return CoefficientUncertainty(tuple(nums.min(0)), tuple(nums.max(0)), tuple(dens.min(0)),
                                  tuple(dens.max(0)), name=name)


def motor_extras(*params: TSMParams, margin: float) -> dict:
    """Intervals of the motor inertia and damping (which the first-order model does not
    see) spanned by ``params`` and widened by ``margin``: the dynamic model's extra box."""
    extra = {}
    for name in ("inertia_kg_m2", "damping_Nms_per_rad"):
        vals = [getattr(p.motor, name) for p in params]
        extra[name] = (min(vals) * (1 - margin), max(vals) * (1 + margin))
    return extra


def coefficient_box(unc: PhysicalUncertainty, model: str, extra: dict | None = None) -> CoefficientUncertainty:
    """The coefficient box of the design model over the physical box (the first-order
    model's box in closed form, the others from the vertices; ``extra``: the motor
    intervals of :func:`motor_extras`, used by the dynamic model)."""
    if model == "first_order":
        return unc.coefficients()
    if model == "compliance_aware":
        return vertex_box(unc, {}, lambda p: model_polys(p, model), "compliance-aware first order")
    if model == "dynamic":
        return vertex_box(unc, extra or {}, dynamic_model_polys, "dynamic coupling, relative degree 3")
    raise ValueError(f"design model must be one of {', '.join(DESIGN_MODELS)}, got {model!r}")


#: the tests a certificate reports (``Certificate.method``)
METHODS = ("edge_theorem", "theorem1", "edge_theorem+theorem1", "sampled_check", "not_applicable")


@dataclass(frozen=True)
class Certificate:
    """The verdict of :func:`certify` (and of the structures' tests): ``ok`` when every
    condition holds and the test is a certificate; ``conditions`` maps each condition to its
    boolean, ``message`` says which failed.

    ``method`` (:data:`METHODS`) is the test; ``plants_checked`` the number of plants of a
    sampled check (whose ``ok`` is always False: it certifies nothing); ``equivalent`` what
    the certified loop stands for (a continuous equivalent of a sampled controller);
    ``largest_abs_z`` a sampled check's largest closed-loop pole modulus over its plants
    (>= 1: unstable on one of them; NaN for the other tests)."""

    ok: bool
    model: str
    conditions: dict
    message: str
    method: str = ""
    plants_checked: int = 0
    equivalent: str = ""
    largest_abs_z: float = float("nan")

    def __post_init__(self):
        if self.method and self.method not in METHODS:
            raise ValueError(f"certificate.method must be one of {', '.join(METHODS)}, got {self.method!r}")
        if self.ok and self.method in ("sampled_check", "not_applicable"):
            raise ValueError(f"a {self.method} certifies nothing: certificate.ok must be False")

    @property
    def status(self) -> str:
        """``certified``, ``not applicable``, ``not certified: checked on N plants`` or ``not certified``."""
        if self.ok:
            return "certified"
        if self.method == "not_applicable":
            return "not applicable"
        if self.method == "sampled_check":
            return f"not certified: checked on {self.plants_checked} plants"
        return "not certified"

    def to_dict(self) -> dict:
        """The certificate as a JSON-ready dict."""
        return {"ok": self.ok, "status": self.status, "model": self.model, "method": self.method,
                "conditions": dict(self.conditions), "message": self.message,
                "plants_checked": self.plants_checked, "equivalent": self.equivalent,
                "largest_abs_z": None if math.isnan(self.largest_abs_z) else self.largest_abs_z}


def theorem1_conditions(unc: CoefficientUncertainty, Pn, C, Q: QFilter, prefix: str = "") -> dict:
    """Theorem 1's conditions for the DOB on ``Pn`` with ``Q`` (at its tau) and the outer
    ``C`` over ``unc``, and the exact robust stability of delta(s; tau), by name (each
    name after ``prefix``)."""
    rep = check_theorem1(unc, Pn, C, Q)
    conds = {"assumption1": rep.assumption1.ok, "nominal_stable": rep.nominal_stable,
             "minimum_phase": rep.minimum_phase, "q_admissible": rep.q_admissible,
             "fast_polynomial_stable": rep.fast_polynomial_stable,
             "robustly_stable": bool(rep.q_admissible and robustly_stable(unc, Pn, C, Q, Q.tau_s).ok)}
    return {prefix + k: x for k, x in conds.items()}


def certify(C: control.TransferFunction, unc: CoefficientUncertainty, Pn: control.TransferFunction,
            Q: QFilter | None = None, *, model: str = "first_order") -> Certificate:
    """Robust stability of the loop with outer controller ``C`` over the coefficient box
    ``unc``: without a DOB (``Q`` None) by the Edge Theorem on D D_C + N N_C; with the
    DOB on ``Pn`` and ``Q`` (at its tau) by Theorem 1 and the exact test of delta(s; tau).
    """
    NC, DC = tf_polys(C)
    conds = {}
    if Q is None:
        Nn, Dn = tf_polys(Pn)
        conds["nominal_stable"] = bool(is_hurwitz(np.polyadd(np.polymul(Dn, DC), np.polymul(Nn, NC))))
        kn, kd = len(unc.num_lower), len(unc.den_lower)
        dirs = [np.polymul(NC, np.eye(kn)[j]) for j in range(kn)] + [np.polymul(DC, np.eye(kd)[j])
                                                                     for j in range(kd)]
        lo, hi = unc.box()
        conds["robustly_stable"] = bool(polytope_is_hurwitz(np.zeros(1), dirs, lo, hi).ok)
    else:
        conds.update(theorem1_conditions(unc, Pn, C, Q))
    failed = [k for k, ok in conds.items() if not ok]
    msg = "all conditions hold" if not failed else "fails: " + ", ".join(failed)
    return Certificate(not failed, model, conds, msg, "edge_theorem" if Q is None else "theorem1")
