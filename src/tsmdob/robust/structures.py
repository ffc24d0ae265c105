"""Certificates of the controllers that read more than the force (the rig's structures).

Their ``loop(settings)``
gives a :class:`~tsmdob.control.contract.MeasurementLoop`) are decided on the dynamic model
with all its outputs (:func:`tsmdob.control.plant_tf.dynamic_model_outputs`: one input,
F_ext, theta_l and i_a over one denominator D):

* a continuous controller u = -(sum_j N_Kj y_j)/D_K (:func:`certify_measurement_loop`): the
  closed loop's characteristic polynomial D D_K + sum_j N_j N_Kj is affine in the plant's
  coefficients (those of D and of each N_j), so the Edge Theorem over their box
  (:func:`measurement_box`, exact per coefficient: each is monotone in each physical
  parameter) decides it. The box treats the coefficients as independent, although they share
  the physical parameters, so it holds more plants than the physical box: a certificate is
  sufficient, a refusal names a member of the coefficient box that may not be physical.
  With a DOB inside (``MeasurementLoop.dob``), Theorem 1 is decided on the DOB's own family
  as well (P_n's form over the physical box) and must hold too. A current-mode drive puts
  the amplifier's PI current loop (:class:`tsmdob.control.amplifier.CurrentAmplifier`, its
  gains fixed) between the controller's current command and the voltage, reading i_a.
* a discrete controller (:func:`sampled_check`): the closed loop of the zero-order-hold
  discretised model is checked on the physical box's vertices and random draws. That is
  not a certificate, and it never says so: "not certified: checked on N plants".

The first-order models have no motor angle or shaft: a structure that reads the motor is
"not applicable" on them (:func:`not_applicable`).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from ..control.plant_tf import dynamic_model_outputs
from ..params.groups import TSMParams
from .certify import Certificate, theorem1_conditions, vertex_box
from .discretise import zoh_batch
from .polynomials import is_hurwitz, polytope_is_hurwitz
from .uncertainty import PhysicalUncertainty, with_physical_values

__all__ = ["MeasurementBox", "vertex_models", "measurement_box", "with_drive", "characteristic_family",
           "certify_measurement_loop", "vertex_root_real_parts", "dynamic_model_ss", "box_plants", "zoh_models",
           "sampled_check", "not_applicable"]


@dataclass(frozen=True)
class MeasurementBox:
    """The coefficient box of the dynamic model with all its outputs
    (:func:`tsmdob.control.plant_tf.dynamic_model_outputs`): ``denominator`` and each
    output's numerator as (lower, upper) arrays, highest power first."""

    denominator: tuple
    numerators: dict

    def __post_init__(self):
        for name, (lo, hi) in [("denominator", self.denominator), *self.numerators.items()]:
            if np.shape(lo) != np.shape(hi) or np.any(np.asarray(lo) > np.asarray(hi)):
                raise ValueError(f"measurement box {name}: need lower <= upper of one shape, got {lo!r}, {hi!r}")


def _corners(unc: PhysicalUncertainty, extra: dict):
    """The physical box's vertices (a parameter that does not vary counted once)."""
    names = list(unc.intervals) + list(extra)
    ranges = [sorted(set(unc.bounds(n))) for n in unc.intervals] + [sorted(set(extra[n])) for n in extra]
    for corner in itertools.product(*ranges):
        yield with_physical_values(unc.base, dict(zip(names, corner, strict=True)))


#: the dynamic model at the vertices of the last few physical boxes (they do not depend on the
#: controller, and a design certifies many controllers on one box)
_VERTEX_MODELS: dict = {}
_VERTEX_CACHE_SIZE = 4


def _box_key(unc: PhysicalUncertainty, extra: dict) -> tuple:
    """What identifies a physical box (its base plant, its intervals, the motor's extras)."""
    return (repr(unc.base), tuple((n, tuple(unc.bounds(n))) for n in unc.intervals),
            tuple((n, tuple(extra[n])) for n in extra))


def _remember(cache: dict, key, make):
    """``cache[key]``, made by ``make()`` the first time; the oldest entry goes beyond
    :data:`_VERTEX_CACHE_SIZE`."""
    if key not in cache:
        if len(cache) >= _VERTEX_CACHE_SIZE:
            cache.pop(next(iter(cache)))
        cache[key] = make()
    return cache[key]


def vertex_models(unc: PhysicalUncertainty, extra: dict | None = None) -> tuple:
    """(D, {output: N}) of :func:`~tsmdob.control.plant_tf.dynamic_model_outputs` at each
    vertex of the physical box (``unc`` with the motor's ``extra`` intervals), computed once
    per box."""
    extra = extra or {}
    return _remember(_VERTEX_MODELS, _box_key(unc, extra),
                     lambda: tuple(dynamic_model_outputs(p) for p in _corners(unc, extra)))


def measurement_box(unc: PhysicalUncertainty, extra: dict | None = None) -> MeasurementBox:
    """The exact box of every coefficient of :func:`~tsmdob.control.plant_tf.dynamic_model_outputs`
    over the physical box (``unc``, with the motor's ``extra`` intervals of :func:`motor_extras`):
    each coefficient is monotone in each parameter, so its extremes are at vertices."""
    dens, nums = [], {}
    for D, N in vertex_models(unc, extra):
        dens.append(D)
        for k, n in N.items():
            nums.setdefault(k, []).append(n)
    dens = np.array(dens)
    return MeasurementBox((dens.min(0), dens.max(0)),
                          {k: (np.array(n).min(0), np.array(n).max(0)) for k, n in nums.items()})


def with_drive(outputs, numerators, denominator, drive: str = "voltage", amplifier=None):
    """(outputs, numerators, D_K) of the feedback to the *voltage*: as given for a voltage
    drive; for ``drive = "current"`` the controller's command is a current command i* that
    the amplifier's PI current loop v = (K_p + K_i/s)(i* - i_a) follows (``amplifier`` =
    (K_p [V/A], K_i [V/(A s)])), so with A(s) = (K_p s + K_i)/s every N_j becomes
    (K_p s + K_i) N_j, D_K becomes s D_K and i_a is read with (K_p s + K_i) D_K."""
    outputs, numerators = list(outputs), [np.asarray(n, float) for n in numerators]
    if drive == "voltage":
        return outputs, numerators, np.asarray(denominator, float)
    if drive != "current":
        raise ValueError(f"sampling.drive must be 'voltage' or 'current', got {drive!r}")
    if amplifier is None:
        raise ValueError("a current-mode drive needs the amplifier's gains (K_p, K_i) for the certificate")
    if "current_A" in outputs:
        raise ValueError("the controller reads current_A itself: a current-mode drive reads it too")
    NA = np.array([float(amplifier[0]), float(amplifier[1])])
    return (outputs + ["current_A"], [np.polymul(NA, n) for n in numerators] + [np.polymul(NA, denominator)],
            np.polymul([1.0, 0.0], denominator))


def characteristic_family(outputs, numerators, denominator, box: MeasurementBox):
    """(p0, directions, lower, upper) of the closed loop's characteristic polynomial
    D D_K + sum_j N_j N_Kj as an affine family in the plant's coefficients q (those of D,
    then of each read output's numerator, highest power first; coefficients that do not vary
    are folded into p0), for :func:`~tsmdob.robust.polynomials.polytope_is_hurwitz`."""
    terms = [(box.denominator, denominator)]
    for name, NK in zip(outputs, numerators, strict=True):
        if name not in box.numerators:
            raise ValueError(f"the dynamic model has no output {name!r} (it has {', '.join(box.numerators)})")
        terms.append((box.numerators[name], NK))
    p0, dirs, lo, hi = np.zeros(1), [], [], []
    for (plo, phi), K in terms:
        n = len(plo) - 1
        for k in range(n + 1):
            d = np.polymul(K, np.eye(n + 1)[k])  # K s^(n - k)
            if plo[k] == phi[k]:
                p0 = np.polyadd(p0, plo[k] * d)
            else:
                dirs.append(d)
                lo.append(plo[k])
                hi.append(phi[k])
    return p0, dirs, np.array(lo), np.array(hi)


def certify_measurement_loop(loop, unc: PhysicalUncertainty, extra: dict, design: TSMParams, *,
                             drive: str = "voltage", amplifier=None) -> Certificate:
    """The certificate of a continuous :class:`~tsmdob.control.contract.MeasurementLoop` on
    the dynamic model over the physical box ``unc`` (and the motor's ``extra`` intervals):
    ``nominal_stable`` (the loop on ``design``'s dynamic model), ``robustly_stable`` (Edge
    Theorem over the coefficient box, :func:`characteristic_family`; sufficient, see the
    module's docstring), ``stable_at_physical_vertices`` (the roots at each vertex of the
    physical box: necessary only, it tells a refusal by the box's over-bound from a physical
    plant that fails) and, with a DOB, Theorem 1 on the DOB's family (``dob_*``)."""
    outputs, nums, den = with_drive(loop.outputs, loop.numerators, loop.denominator, drive, amplifier)
    D, N = dynamic_model_outputs(design)
    char = np.polymul(D, den)
    for name, NK in zip(outputs, nums, strict=True):
        char = np.polyadd(char, np.polymul(N[name], NK))
    conds = {"nominal_stable": bool(is_hurwitz(char))}
    conds["robustly_stable"] = bool(polytope_is_hurwitz(*characteristic_family(outputs, nums, den,
                                                                               measurement_box(unc, extra))).ok)
    # necessary, not sufficient: tells a refusal by the box's over-bound from an unstable physical corner
    conds["stable_at_physical_vertices"] = bool(np.all(
        vertex_root_real_parts(vertex_models(unc, extra), outputs, nums, den) < 0.0))
    method = "edge_theorem"
    if loop.dob is not None:
        method = "edge_theorem+theorem1"
        C, Q, Pn = loop.dob
        fam = vertex_box(unc, extra, lambda p: loop.dob_family(p, drive), "the DOB's nominal form over the box")
        conds.update(theorem1_conditions(fam, Pn, C, Q, prefix="dob_"))
    failed = [k for k, ok in conds.items() if not ok]
    msg = "all conditions hold" if not failed else "fails: " + ", ".join(failed)
    if failed and conds["stable_at_physical_vertices"]:
        msg += (" (stable at every vertex of the physical box: the refusal may be the coefficient box's "
                "over-bound, not a physical plant)")
    return Certificate(not failed, "dynamic", conds, msg, method, equivalent=loop.equivalent)


def _times(rows: np.ndarray, K) -> np.ndarray:
    """Each row of ``rows`` (polynomials, highest power first) times the polynomial ``K``."""
    K = np.atleast_1d(np.asarray(K, float))
    n = rows.shape[1]
    out = np.zeros((rows.shape[0], n + K.size - 1))
    for j, k in enumerate(K):
        out[:, j:j + n] += k * rows
    return out


def _padded_sum(parts) -> np.ndarray:
    width = max(p.shape[1] for p in parts)
    return sum(np.pad(p, ((0, 0), (width - p.shape[1], 0))) for p in parts)


def vertex_root_real_parts(models, outputs, nums, den) -> np.ndarray:
    """The largest real part of the closed loop's roots, D D_K + sum_j N_j N_Kj, at each
    vertex model (D, {output: N}) of :func:`vertex_models` (companion matrices' eigenvalues,
    all vertices at once)."""
    D = np.array([m[0] for m in models], float)
    parts = [_times(D, den)] + [_times(np.array([m[1][name] for m in models], float), NK)
                                for name, NK in zip(outputs, nums, strict=True)]
    char = _padded_sum(parts)
    lead = np.flatnonzero(np.any(char != 0.0, axis=0))[0]
    char = char[:, lead:]
    if np.any(char[:, 0] == 0.0):
        raise ValueError("the closed loop's characteristic polynomial loses its leading coefficient at a vertex")
    deg = char.shape[1] - 1
    comp = np.zeros((char.shape[0], deg, deg))
    comp[:, 0, :] = -char[:, 1:] / char[:, :1]
    comp[:, np.arange(1, deg), np.arange(deg - 1)] = 1.0
    return np.linalg.eigvals(comp).real.max(axis=1)


def dynamic_model_ss(p: TSMParams):
    """The dynamic model as a state space (states i_a, theta_l, theta_l'; input v_m;
    outputs F_ext, theta_l, i_a) from (1), (2) with T_in = rho_l K theta_l and F_ext =
    e^-lambda (rho_r/h) T_in: a realisation of
    :func:`~tsmdob.control.plant_tf.dynamic_model_outputs` (arrays A, B, C)."""
    m, t, ln = p.motor, p.tendon, p.link
    K = t.segment_stiffness_N_per_m / (t.segments + 1)
    kt = m.efficiency * m.gear_ratio * m.torque_constant_Nm_per_A
    L, R, J, B = m.inductance_H, m.resistance_ohm, m.inertia_kg_m2, m.damping_Nms_per_rad
    rl = ln.motor_pulley_radius_m
    A = np.array([[-R / L, 0.0, -m.back_emf_constant_Vs_per_rad * m.gear_ratio / L],
                  [0.0, 0.0, 1.0],
                  [kt / J, -rl * rl * K / J, -B / J]])
    Bv = np.array([[1.0 / L], [0.0], [0.0]])
    g = np.exp(-p.friction_exponent) * ln.force_per_tension * K * rl
    C = np.array([[0.0, g, 0.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])
    return A, Bv, C


#: the sampled check's plants of the last few boxes, and their zero-order-hold models
_BOX_PLANTS: dict = {}
_ZOH_MODELS: dict = {}


def box_plants(unc: PhysicalUncertainty, extra: dict, samples: int, seed: int = 0) -> tuple:
    """The plants of a sampled check: the physical box's vertices (with ``extra``), then
    ``samples`` uniform draws from it (seeded); made once per box."""
    def make():
        plants = list(_corners(unc, extra))
        rng = np.random.default_rng(seed)
        names = list(unc.intervals) + list(extra)
        ranges = [unc.bounds(n) for n in unc.intervals] + [extra[n] for n in extra]
        for _ in range(int(samples)):
            vals = {n: lo + (hi - lo) * rng.random() for n, (lo, hi) in zip(names, ranges, strict=True)}
            plants.append(with_physical_values(unc.base, vals))
        return tuple(plants)

    return _remember(_BOX_PLANTS, (*_box_key(unc, extra), int(samples), int(seed)), make)


def zoh_models(plants, sample_time_s: float) -> tuple:
    """(Ad, Bd, C) stacked over ``plants``: the zero-order-hold discretisation of
    :func:`dynamic_model_ss` at T_s (one batched matrix exponential; kept for the plants of
    :func:`box_plants`)."""
    key = (id(plants), float(sample_time_s))
    cached = _ZOH_MODELS.get(key)
    if cached is not None and cached[0] is plants:
        return cached[1]
    mats = [dynamic_model_ss(p) for p in plants]
    Ad, Bd = zoh_batch(np.array([A for A, _, _ in mats]), np.array([B for _, B, _ in mats]), sample_time_s)
    out = (Ad, Bd, np.array([C for _, _, C in mats]))
    if isinstance(plants, tuple):  # kept with the plants themselves, so a reused id is not mistaken for them
        _ZOH_MODELS.pop(key, None)
        _remember(_ZOH_MODELS, key, lambda: (plants, out))
    return out


def sampled_check(loop, plants, *, drive: str = "voltage") -> Certificate:
    """The discrete controller of ``loop`` (``MeasurementLoop.discrete``, u = K(z) y) with the
    zero-order-hold discretisation of :func:`dynamic_model_ss` of each of ``plants``: are all
    the closed loop's eigenvalues inside the unit circle? Never a certificate: the verdict
    says "not certified: checked on N plants"."""
    if drive != "voltage":
        raise ValueError(f"the sampled check takes a voltage drive, got sampling.drive = {drive!r}")
    K = loop.discrete
    Ak, Bk, Ck, Dk = (np.atleast_2d(np.asarray(x, float)) for x in (K.A, K.B, K.C, K.D))
    rows = [("force_N", "motor_angle_rad", "current_A").index(o) for o in loop.outputs]
    Ad, Bd, C = zoh_models(plants, float(K.dt))
    Cm = C[:, rows, :]
    n_pl, n, nk = Ad.shape[0], Ad.shape[1], Ak.shape[0]
    Acl = np.zeros((n_pl, n + nk, n + nk))
    Acl[:, :n, :n] = Ad + Bd @ Dk @ Cm
    Acl[:, :n, n:] = Bd @ Ck
    Acl[:, n:, :n] = Bk @ Cm
    Acl[:, n:, n:] = Ak
    radius = np.abs(np.linalg.eigvals(Acl)).max(axis=1)
    worst, unstable = float(radius.max()), int(np.sum(radius >= 1.0))
    msg = (f"not certified: checked on {n_pl} plants (the box's vertices and random draws), "
           + (f"all stable (largest |z| = {worst:.6f})" if not unstable else
              f"unstable on {unstable} of them (largest |z| = {worst:.6f})"))
    return Certificate(False, "dynamic", {"stable_on_checked_plants": not unstable}, msg, "sampled_check",
                       plants_checked=n_pl, equivalent=loop.equivalent, largest_abs_z=worst)


def not_applicable(model: str, measurements) -> Certificate:
    """The verdict for a structure that reads the motor (``measurements``, names of
    :data:`tsmdob.control.contract.MEASUREMENTS`) on a model without one (the first-order models)."""
    return Certificate(False, model, {}, f"not applicable: the {model} model has no motor angle or shaft, and the "
                       f"controller reads {', '.join(measurements)} (its certificate is on the dynamic model)",
                       "not_applicable")
