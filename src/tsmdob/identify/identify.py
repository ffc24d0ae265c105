"""From rig logs to a parameter set, its intervals and an uncertainty box.

Which fits run on a log depends on its columns:

* ``tension_in_N`` with ``tension_out_N`` or ``force_N``: the capstan fit (lambda, T_0,
  and with a displacement k_e and xi_B; :mod:`.capstan_fit`);
* with also ``voltage_V`` and a reversal of T_in (a pull, then a release), and unless
  told not to (``friction=False``): the Dahl stiffness sigma (:mod:`.friction_fit`), on
  the base with everything else identified (a second pass: it needs mu, E, T_0 of the
  capstan fit and the motor of the first-order fit);
* otherwise ``voltage_V`` with ``force_N``: the first-order model (17) from voltage to
  force; with ``current_A`` also voltage to current and the static current-to-force gain
  (F_ext = beta_0 i_a at stall, eq. (7)).

Several logs are several experiments: each is fitted on its own; a quantity's pooled
value is the mean over the logs that give it, and its box the smallest interval holding
every log's interval.

The identified values are mapped onto a base parameter set's physical fields
(:func:`identified_params`): mu = lambda / wrap with the base route, E = E A / A with
the base area, T_0, the efficiency from beta_0 (the other factors of (17) kept), the
inductance from alpha_1, R_a = alpha_0 (the given resistance).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

from ..params.groups import TSMParams
from .capstan_fit import CapstanFit, first_pull, fit_capstan
from .estimate import DEFAULT_CONFIDENCE, Estimate, IdentificationError
from .first_order import FirstOrderFit, StaticGainFit, fit_first_order, fit_static_gain
from .friction_fit import DahlFit, fit_dahl_stiffness
from .log import LogError, RigLog

__all__ = ["has_reversal_data",
           "LogIdentification", "Identification", "identify", "identify_log", "identified_params", "identified_box",
           "MODELS", "SUMMARY_KEYS"]

#: How alpha_1 maps onto ``motor.inductance_H``: ``compliance_aware``: L_a = alpha_1 - L_s
#: (the stall plant then has the measured time constant; L_s is the stretch's back-EMF
#: inductance, ``tsmdob.control.stretch_inductance_H``); ``first_order``: L_a = alpha_1
#: (the paper's (17) read literally: P_n of (9) then has the measured time constant).
MODELS = ("compliance_aware", "first_order")
#: The pooled quantities, with the keys of ``tsmdob model --json`` where there is one.
SUMMARY_KEYS = {"lambda": "-", "coulomb_coefficient": "-", "effective_stiffness_N_per_m": "N/m", "backlash_m": "m",
                "pretension_N": "N", "axial_stiffness_N": "N", "beta0": "N/A", "alpha1": "H", "alpha0": "ohm",
                "time_constant_s": "s", "dc_gain_N_per_V": "N/V", "beta0_from_current": "N/A",
                "resistance_from_current_ohm": "ohm", "dahl_stiffness_per_m": "1/m"}


@dataclass(frozen=True)
class LogIdentification:
    """The fits of one log (None where the log's columns do not allow one).

    Attributes
    ----------
    source : the log.
    force : voltage to force, (17).
    current : voltage to current.
    current_force : the static current-to-force gain (beta_0 at stall).
    capstan : Appendix A's parameters.
    dahl : the Dahl stiffness sigma (eq. (21)).
    """

    source: str
    force: FirstOrderFit | None = None
    current: FirstOrderFit | None = None
    current_force: StaticGainFit | None = None
    capstan: CapstanFit | None = None
    dahl: DahlFit | None = None

    def estimates(self) -> dict[str, Estimate]:
        """This log's estimates under the keys of :data:`SUMMARY_KEYS`."""
        out = {}
        if self.capstan is not None:
            c = self.capstan
            for key, est in (("lambda", c.friction_exponent), ("coulomb_coefficient", c.coulomb_coefficient),
                             ("pretension_N", c.pretension_N), ("effective_stiffness_N_per_m",
                                                                c.effective_stiffness_N_per_m),
                             ("backlash_m", c.backlash_m), ("axial_stiffness_N", c.axial_stiffness_N)):
                if est is not None:
                    out[key] = est
        if self.dahl is not None:
            out["dahl_stiffness_per_m"] = self.dahl.dahl_stiffness_per_m
        if self.force is not None:
            f = self.force
            out.update(beta0=f.beta0, alpha1=f.alpha1, alpha0=f.alpha0, time_constant_s=f.time_constant_s,
                       dc_gain_N_per_V=f.gain)
        if self.current is not None:
            g = self.current.gain
            out["resistance_from_current_ohm"] = Estimate(1 / g.value, 1 / g.upper, 1 / g.lower, "ohm", g.confidence)
        if self.current_force is not None:
            out["beta0_from_current"] = self.current_force.gain
        return out

    def rms_residuals(self) -> dict[str, float]:
        """rms of measured minus fitted output of each fit, in the output's unit."""
        out = {}
        if self.force is not None:
            out["force_N"] = self.force.rms_residual
        if self.current is not None:
            out["current_A"] = self.current.rms_residual
        if self.current_force is not None:
            out["force_N_from_current"] = self.current_force.rms_residual
        if self.capstan is not None:
            out["tension_out_N"] = self.capstan.rms_residual_N
        if self.dahl is not None:
            out["tension_out_N_after_reversals"] = self.dahl.rms_residual_N
        return out


@dataclass(frozen=True)
class Identification:
    """Every log's fits, pooled.

    Attributes
    ----------
    logs : one :class:`LogIdentification` per log, in order.
    base : the parameter set the fits were made with (R_a, the route, the link).
    confidence : the intervals' confidence level.
    """

    logs: tuple[LogIdentification, ...]
    base: TSMParams
    confidence: float = DEFAULT_CONFIDENCE
    _pooled: dict = field(default_factory=dict, repr=False, compare=False)

    def values(self) -> dict[str, float]:
        """Pooled value of every identified quantity: the mean over the logs that give it."""
        return {k: e.value for k, e in self.pooled().items()}

    def pooled(self) -> dict[str, Estimate]:
        """Pooled estimates: the mean over the logs, with the interval of the mean of
        independent logs (half-width sqrt(sum h_i^2) / n; a single log's own interval)."""
        if not self._pooled:
            per = [lg.estimates() for lg in self.logs]
            for key in SUMMARY_KEYS:
                ests = [p[key] for p in per if key in p]
                if not ests:
                    continue
                n = len(ests)
                val = sum(e.value for e in ests) / n
                lo = val - math.sqrt(sum((e.value - e.lower) ** 2 for e in ests)) / n
                hi = val + math.sqrt(sum((e.upper - e.value) ** 2 for e in ests)) / n
                self._pooled[key] = Estimate(val, lo, hi, ests[0].unit, self.confidence)
        return dict(self._pooled)

    def box(self) -> dict[str, tuple[float, float]]:
        """The uncertainty box: for each quantity, the smallest interval holding every
        log's interval (min of the lower ends, max of the upper ends)."""
        per = [lg.estimates() for lg in self.logs]
        out = {}
        for key in SUMMARY_KEYS:
            ests = [p[key] for p in per if key in p]
            if ests:
                out[key] = (min(e.lower for e in ests), max(e.upper for e in ests))
        return out

    def to_dict(self) -> dict:
        """The JSON of ``tsmdob identify --json``: the pooled values under the keys of
        ``tsmdob model --json`` (and more), their ``intervals``, the ``box`` over logs,
        ``rms_residual`` per log and output, and every log's fits."""
        pooled = self.pooled()
        return {**{k: e.value for k, e in pooled.items()},
                "units": {k: SUMMARY_KEYS[k] for k in pooled},
                "confidence": self.confidence,
                "intervals": {k: [e.lower, e.upper] for k, e in pooled.items()},
                "box": {k: list(b) for k, b in self.box().items()},
                "rms_residual": {lg.source: lg.rms_residuals() for lg in self.logs},
                "logs": [{"source": lg.source, **{k: e.to_dict() for k, e in lg.estimates().items()}}
                         for lg in self.logs]}


def identify_log(log: RigLog, base: TSMParams, *, resistance_ohm: float | None = None,
                 confidence: float = DEFAULT_CONFIDENCE) -> LogIdentification:
    """Run the fits that the log's columns allow (see :mod:`tsmdob.identify.identify`).

    Parameters
    ----------
    log : the rig log.
    base : parameters for R_a (unless ``resistance_ohm``), rho_r / h, rho_l, l and the route.
    resistance_ohm : R_a, ohm, for alpha_0 (None: the base's).
    confidence : the intervals' confidence level.

    Returns
    -------
    LogIdentification

    Raises
    ------
    LogError
        If the log has no pair of columns any fit can use.
    IdentificationError
        If a fit cannot determine its parameters.
    """
    R = base.motor.resistance_ohm if resistance_ohm is None else resistance_ohm
    if "tension_in_N" in log:
        cap = fit_capstan(log, force_per_tension=base.link.force_per_tension,
                          motor_pulley_radius_m=base.link.motor_pulley_radius_m, length_m=base.tendon.length_m,
                          wrap_rad=base.route.wrap_rad, confidence=confidence)
        return LogIdentification(log.source, capstan=cap)
    has = set(log.columns)
    if not ({"voltage_V", "force_N"} <= has or {"voltage_V", "current_A"} <= has):
        raise LogError(f"{log.source}: nothing to identify from the columns {', '.join(log.columns)}: the "
                       f"first-order model needs 'voltage_V' with 'force_N' (or 'current_A'), the capstan fit "
                       f"'tension_in_N' with 'tension_out_N' or 'force_N'")
    force = fit_first_order(log, R, confidence=confidence) if "force_N" in has and "voltage_V" in has else None
    cur = fit_first_order(log, R, output="current_A", confidence=confidence) if "current_A" in has else None
    cf = fit_static_gain(log, confidence=confidence) if {"current_A", "force_N"} <= has else None
    return LogIdentification(log.source, force=force, current=cur, current_force=cf)


def has_reversal_data(log: RigLog) -> bool:
    """Whether a log has what the Dahl stiffness fit needs: ``voltage_V``, ``tension_in_N``,
    ``tension_out_N`` or ``force_N``, and a reversal of T_in (it falls after rising).

    Parameters
    ----------
    log : the rig log.

    Returns
    -------
    bool
    """
    if not ("voltage_V" in log and "tension_in_N" in log and ("tension_out_N" in log or "force_N" in log)):
        return False
    T = log["tension_in_N"]
    return 3 <= first_pull(T) < T.size


def identify(logs, base: TSMParams, *, resistance_ohm: float | None = None,
             confidence: float = DEFAULT_CONFIDENCE, friction: bool = False,
             model: str = "compliance_aware") -> Identification:
    """Identify the model and its uncertainty from one or more rig logs.

    Parameters
    ----------
    logs : a :class:`RigLog` or a sequence of them.
    base : the parameter set the identified values are mapped onto (R_a, the route, the
        link and whatever the logs do not determine).
    resistance_ohm : R_a, ohm, that alpha_0 is fixed to (None: the base's).
    confidence : the intervals' confidence level, in (0, 1).
    friction : also fit the Dahl stiffness sigma to the logs that allow it
        (:func:`has_reversal_data`); it costs some 30 simulations of each such log, and
        it needs lambda and the drive's gain right to well under 1 % (off by default:
        see :func:`tsmdob.identify.friction_fit.fit_dahl_stiffness`).
    model : how alpha_1 maps onto the inductance for the plant the sigma fit simulates,
        one of :data:`MODELS`.

    Returns
    -------
    Identification

    Raises
    ------
    LogError, IdentificationError
        From the logs and fits, naming the log.
    """
    from ..params import validate as v

    conf = v.real("confidence (--confidence)", confidence)
    if not 0.0 < conf < 1.0:  # one rule, one message: the open interval
        raise ValueError(f"confidence (--confidence) must be in (0, 1), the open interval, got {v.shown(confidence)}")
    if resistance_ohm is not None:
        v.positive("resistance_ohm", resistance_ohm)
    logs = (logs,) if isinstance(logs, RigLog) else tuple(logs)
    if not logs:
        raise ValueError("identify needs at least one log")
    v.choice("model", model, MODELS)
    fits = tuple(identify_log(lg, base, resistance_ohm=resistance_ohm, confidence=conf) for lg in logs)
    first = Identification(fits, base, conf)
    if not friction or not any(f.capstan is not None and has_reversal_data(lg) for f, lg in zip(fits, logs,
                                                                                                  strict=True)):
        return first
    plant, _ = identified_params(first, model=model)

    def dahl(lg):
        try:
            return fit_dahl_stiffness(lg, plant, confidence=conf)
        except IdentificationError as exc:
            raise IdentificationError(f"{exc} (the sigma fit is optional: drop --friction / friction=True)") from None

    return Identification(tuple(dataclasses.replace(f, dahl=dahl(lg)) if f.capstan is not None
                                and has_reversal_data(lg) else f for f, lg in zip(fits, logs, strict=True)),
                          base, conf)


def _efficiency(p: TSMParams, beta0: float) -> float:
    """eta such that (17)'s beta_0 = eta n_g rho_r K_t exp(-lambda)/(rho_l h) equals ``beta0``."""
    return beta0 / p.beta0 * p.motor.efficiency


def _inductance(p: TSMParams, alpha1: float, model: str) -> float:
    from ..control import stretch_inductance_H

    return alpha1 - stretch_inductance_H(p) if model == "compliance_aware" else alpha1


def identified_params(ident: Identification, base: TSMParams | None = None, *, model: str = "compliance_aware",
                      values: dict | None = None) -> tuple[TSMParams, dict[str, str]]:
    """The base parameters with the identified values in their physical fields.

    Parameters
    ----------
    ident : the identification.
    base : the parameter set to map onto (default: ``ident.base``).
    model : how alpha_1 maps onto the inductance, one of :data:`MODELS`.
    values : quantities to use instead of the pooled values (e.g. a box corner).

    Returns
    -------
    (TSMParams, dict)
        The parameters, and for each field set from a fit (``"friction.coulomb_coefficient"``,
        ...) where its value came from.

    Raises
    ------
    ValueError
        If a mapped value leaves its field's range: beta_0 needing an efficiency above 1
        with the base's gear ratio, K_t, pulleys and lambda, or alpha_1 below the stretch's
        inductance L_s under ``compliance_aware``.
    """
    from ..params import validate as v

    v.choice("model", model, MODELS)
    p = ident.base if base is None else base
    vals = ident.values() if values is None else values
    fields: dict[str, str] = {}
    if "lambda" in vals:
        p = p.replace(friction=dataclasses.replace(p.friction, coulomb_coefficient=vals["lambda"] / p.route.wrap_rad))
        fields["friction.coulomb_coefficient"] = "lambda / wrap angle of the base route (A13)"
    tendon = {}
    if "axial_stiffness_N" in vals:
        tendon["youngs_modulus_Pa"] = vals["axial_stiffness_N"] / p.tendon.area_m2
        fields["tendon.youngs_modulus_Pa"] = "E A = k_e l (e^lambda - 1)/lambda (A20), over the base area"
    if "dahl_stiffness_per_m" in vals:
        p = p.replace(friction=dataclasses.replace(p.friction, dahl_stiffness_per_m=vals["dahl_stiffness_per_m"]))
        fields["friction.dahl_stiffness_per_m"] = "sigma of the plateaus after the reversals (21)"
    if "pretension_N" in vals:
        tendon["pretension_N"] = max(vals["pretension_N"], 0.0)
        fields["tendon.pretension_N"] = "T_0 of the first pull (A14)"
    if tendon:
        p = p.replace(tendon=dataclasses.replace(p.tendon, **tendon))
    motor = {}
    if "alpha0" in vals:
        motor["resistance_ohm"] = vals["alpha0"]
        fields["motor.resistance_ohm"] = "alpha_0, fixed to the given R_a (not fitted)"
    if "beta0" in vals:
        eta = _efficiency(p, vals["beta0"])
        if not 0.0 < eta <= 1.0:
            raise ValueError(f"the identified beta_0 = {vals['beta0']:.4g} N/A needs motor.efficiency = {eta:.4g} "
                             f"(must be in (0, 1]) with the base's gear ratio, K_t, pulleys and lambda; give a base "
                             f"with those right (--config)")
        motor["efficiency"] = eta
        fields["motor.efficiency"] = "beta_0 (17) over n_g rho_r K_t e^-lambda/(rho_l h) of the base"
    if motor:
        p = p.replace(motor=dataclasses.replace(p.motor, **motor))
    if "alpha1" in vals:
        L = _inductance(p, vals["alpha1"], model)
        if not L > 0.0:
            raise ValueError(f"the identified alpha_1 = {vals['alpha1']:.4g} H is below the stretch's inductance "
                             f"({vals['alpha1'] - L:.4g} H), so motor.inductance_H would be {L:.4g}; use "
                             f"--model first_order, or a staircase log (the pulling branch)")
        p = p.replace(motor=dataclasses.replace(p.motor, inductance_H=L))
        fields["motor.inductance_H"] = ("alpha_1 - L_s (the stretch's back-EMF inductance)"
                                        if model == "compliance_aware" else "alpha_1 (17)")
    return p.replace(name="identified"), fields


def identified_box(ident: Identification, params: TSMParams, *, model: str = "compliance_aware"
                   ) -> dict[str, tuple[float, float]]:
    """The box over logs as intervals of the physical parameters an uncertainty set varies
    (names of ``tsmdob.robust.PHYSICAL_PARAMETERS`` / ``PLANT_PARAMETERS``).

    ``coulomb_coefficient`` from the box of lambda, ``efficiency`` from that of beta_0 (at
    the identified lambda; capped at 1), ``inductance_H`` from that of alpha_1 (minus L_s
    under ``compliance_aware``), ``pretension_N`` from that of T_0 (>= 0). A box over
    these independent parameters holds the identified beta_0 box and more (beta_0 also
    moves with mu). k_e and xi_B have no entry (E is not among the varied parameters).

    Parameters
    ----------
    ident : the identification.
    params : the identified parameters (:func:`identified_params`).
    model : as for :func:`identified_params`.

    Returns
    -------
    dict
        name -> (lower, upper).
    """
    box = ident.box()
    out = {}
    if "lambda" in box:
        out["coulomb_coefficient"] = tuple(x / params.route.wrap_rad for x in box["lambda"])
    if "beta0" in box:
        lo, hi = (_efficiency(params, x) for x in box["beta0"])
        out["efficiency"] = (lo, min(hi, 1.0))
    if "alpha1" in box:
        shift = params.motor.inductance_H - _inductance(params, params.motor.inductance_H, model)
        lo, hi = (x - shift for x in box["alpha1"])
        out["inductance_H"] = (max(lo, 1e-3 * hi), hi)
    if "pretension_N" in box:
        out["pretension_N"] = (max(box["pretension_N"][0], 0.0), max(box["pretension_N"][1], 0.0))
    if not out:
        raise IdentificationError("the logs identify none of lambda, beta_0, alpha_1, T_0: no uncertainty box")
    return out
