"""An H-infinity mixed-sensitivity force controller (``hinf``), by python-control's
``mixsyn`` (Glover and Doyle, Systems & Control Letters 11, 1988; Skogestad and
Postlethwaite, *Multivariable Feedback Control*, 2nd ed., 2005, sections 2.8 and 9.3). It
needs slycot (the ``[hinf]`` extra: ``pip install 'tsmdob[hinf]'``).

**Design model**: the force output of the LQG servo's design model
(:func:`tsmdob.control.lqg.lqg_design_model`: the nominal plant's linear frictionless
dynamic-coupling model, force times e^-lambda, truncated to its three slow modes, so the
motor-on-tendon mode is in it), input v_m [V], output F [N].

**Weights** (S = 1/(1 + G K), K S the voltage per newton of reference or noise):

    W_1(s) = (s / M_s + w_b) / (s + w_b A),     W_2 = 1 / k_max,

so min over K of the norm of [W_1 S; W_2 K S] asks for a bandwidth near w_b, a sensitivity
peak near M_s, an error at DC of A (nearly integral action), and a controller gain
limited to about k_max V/N where the loop gain is small (the high frequencies, where the
force sensor's noise is). Defaults :data:`HINF_DEFAULTS`.

The controller K(s) is on the force error: u = K (r - F). ``mixsyn``'s K has a pole far
above the sampling rate (the constant W_2 on a strictly proper plant); the modes of K above
``cutoff_rad_s`` are replaced by their DC gain (:func:`tsmdob.control.lqg.modal_truncation`
with ``residualise``). K is a linear force-only controller: it runs in the sampled-data
loop (``discrete_blocks``: K discretised by the method of ``[sampling]``), in ``export-c``
(its one block "C") and, through ``state_space``, in ``tsmdob.sim.simulate``; it does not
declare ``continuous``, so that ``tsmdob compare``'s and the sweeps' default set (every
continuous controller, on the paper's stall coupling) leaves this dynamic-coupling design out.

The design's values at the defaults and its loop's poles are checked in
tests/control/test_hinf.py against python-control.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from ..params import validate as v
from ..params.groups import TSMParams
from .contract import Capabilities, LoopParts
from .discrete import DISCRETISATION_METHODS
from .dob import ControllerSS
from .lqg import lqg_design_model, modal_truncation
from .registry import check_options

__all__ = ["HinfMixsyn", "HINF_DEFAULTS", "hinf_weights", "slycot_available"]

#: the weights' defaults: w_b [rad/s], M_s, A, k_max [V/N]: of seven (w_b, k_max) pairs
#: from (60, 50) to (1500, 20) tried on the *nominal* preset with docs/make_rig_structures.py's
#: tests, the lowest rms tracking error plus hold limit cycle with a voltage noise std of at
#: most 1 V
HINF_DEFAULTS = {"bandwidth_rad_s": 1500.0, "sensitivity_peak": 2.0, "dc_error": 1e-4, "gain_limit_V_per_N": 20.0}


def slycot_available() -> bool:
    """Whether slycot (the ``[hinf]`` extra) can be imported."""
    try:
        import slycot  # noqa: F401
    except ImportError:
        return False
    return True


def hinf_weights(bandwidth_rad_s: float, sensitivity_peak: float, dc_error: float, gain_limit_V_per_N: float):
    """(W_1, W_2) of the module's docstring as python-control state spaces."""
    import control

    wb = v.positive("controller.hinf_bandwidth_rad_s", bandwidth_rad_s)
    ms = v.positive("controller.hinf_sensitivity_peak", sensitivity_peak)
    a = v.in_range("controller.hinf_dc_error", dc_error, 0.0, 1.0)
    k = v.positive("controller.hinf_gain_limit_V_per_N", gain_limit_V_per_N)
    if ms <= 1.0:
        raise ValueError(f"controller.hinf_sensitivity_peak must be > 1 (a sensitivity peak), got {ms!r}")
    return control.ss(control.tf([1.0 / ms, wb], [1.0, wb * a])), control.ss(control.tf([1.0 / k], [1.0]))


@dataclass(frozen=True)
class HinfMixsyn:
    """The mixed-sensitivity controller of the module's docstring (registered as ``hinf``).

    Parameters
    ----------
    nominal : TSMParams
        The plant of the design model.
    bandwidth_rad_s, sensitivity_peak, dc_error, gain_limit_V_per_N : float
        w_b > 0 [rad/s], M_s > 1, 0 < A < 1 and k_max > 0 [V/N] of the weights.
    cutoff_rad_s : float, default 1e6
        K's modes above this are replaced by their DC gain, rad/s.

    Raises
    ------
    ValueError
        If a weight is out of its range (naming it), or ``nominal`` is not a TSMParams.
    ImportError
        On :meth:`design` without slycot (the message names the ``[hinf]`` extra).
    """

    nominal: TSMParams
    bandwidth_rad_s: float = HINF_DEFAULTS["bandwidth_rad_s"]
    sensitivity_peak: float = HINF_DEFAULTS["sensitivity_peak"]
    dc_error: float = HINF_DEFAULTS["dc_error"]
    gain_limit_V_per_N: float = HINF_DEFAULTS["gain_limit_V_per_N"]
    cutoff_rad_s: float = 1e6
    kind = "hinf"
    #: discrete (a linear force-only K) and exportable (its block "C"). ``state_space()``
    #: works, but ``continuous`` is not declared: ``tsmdob compare`` and sweeps default to
    #: every continuous controller on the paper's stall coupling, where this
    #: dynamic-coupling design diverges (and without slycot cannot be built). Its weights are
    #: not [controller] fields (the Python constructor sets them). Exportable only where
    #: slycot is installed (without it there is no K to write, and the tools that export
    #: every exportable controller would stop on the ImportError).
    capabilities = Capabilities(continuous=False, discrete=True, exportable=slycot_available())

    def __post_init__(self):
        if not isinstance(self.nominal, TSMParams):
            raise ValueError(f"controller.nominal must be a TSMParams, got {self.nominal!r}")
        hinf_weights(self.bandwidth_rad_s, self.sensitivity_peak, self.dc_error, self.gain_limit_V_per_N)
        object.__setattr__(self, "cutoff_rad_s", v.positive("controller.hinf_cutoff_rad_s", self.cutoff_rad_s))

    @classmethod
    def from_params(cls, p: TSMParams, q=None, **options) -> HinfMixsyn:
        """The design model of ``p`` and :data:`HINF_DEFAULTS`; ``q`` is accepted and unused; no options."""
        check_options("hinf", options, ())
        if not isinstance(p, TSMParams):
            raise ValueError(f"params must be a TSMParams, got {p!r}")
        return cls(p)

    def plant(self):
        """G(s): the force output of :func:`tsmdob.control.lqg.lqg_design_model`."""
        import control

        M = lqg_design_model(self.nominal)
        return control.ss(M.A, M.B, M.C[:1], [[0.0]], inputs=["v_m"], outputs=["F_ext"])

    def weights(self):
        """(W_1, W_2)."""
        return hinf_weights(self.bandwidth_rad_s, self.sensitivity_peak, self.dc_error, self.gain_limit_V_per_N)

    def design(self):
        """(K, gamma): ``mixsyn``'s controller with its modes above ``cutoff_rad_s``
        residualised (a python-control state space, e [N] -> u [V]), and the achieved
        norm gamma of [W_1 S; W_2 K S]."""
        import control

        if not slycot_available():
            raise ImportError("controller 'hinf' needs slycot for control.mixsyn: pip install 'tsmdob[hinf]'")
        W1, W2 = self.weights()
        with warnings.catch_warnings():  # python-control's own use of its deprecated connect()
            warnings.simplefilter("ignore", FutureWarning)
            K, _, info = control.mixsyn(self.plant(), W1, W2, None)
        fast = np.abs(np.linalg.eigvals(np.asarray(K.A))) >= self.cutoff_rad_s
        if np.any(fast):
            K = modal_truncation(K, self.cutoff_rad_s, residualise=True)
        return K, float(info[0])

    def controller_tf_ss(self):
        """K as (A, B, C, D) arrays (e -> u)."""
        K, _ = self.design()
        return tuple(np.atleast_2d(np.asarray(x, float)) for x in (K.A, K.B, K.C, K.D))

    def loop(self) -> LoopParts:
        """The loop of the certificate: C(s) = K (a transfer function, V/N), no DOB."""
        import control

        K, _ = self.design()
        return LoopParts(control.ss2tf(K))

    def state_space(self) -> ControllerSS:
        """The contract's form: u = K (r - y), inputs (r, y), outputs (u, d_hat = 0)."""
        A, B, C, D = self.controller_tf_ss()
        n = A.shape[0]
        return ControllerSS(A, np.hstack([B, -B]), np.vstack([C, np.zeros((1, n))]),
                            np.array([[D[0, 0], -D[0, 0]], [0.0, 0.0]]), self.kind)

    def discrete_blocks(self, sample_time_s: float, method: str) -> dict:
        """``{"C": (A, B, C, D)}``: K discretised at ``sample_time_s`` by ``method``."""
        import control

        v.choice("sampling.method", method, tuple(DISCRETISATION_METHODS))
        K, _ = self.design()
        Kd = control.c2d(K, v.positive("sampling.sample_time_s", sample_time_s),
                         method=DISCRETISATION_METHODS[method])
        return {"C": tuple(np.atleast_2d(np.asarray(x, float)) for x in (Kd.A, Kd.B, Kd.C, Kd.D))}
