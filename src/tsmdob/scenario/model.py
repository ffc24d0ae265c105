"""The :class:`Scenario` object: what to simulate, with which controllers and settings."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

from ..control import QFilter
from ..control.controllers import NOMINAL_MODELS
from ..control.discrete import SampledSettings
from ..control.registry import CONTROLLERS
from ..params import validate as v
from ..params.groups import TSMParams
from ..params.presets import load_preset
from ..plant.model import PLANT_MODELS
from ..sim.disturbance import Disturbance
from ..sim.engine import DEFAULT_ERROR_TOL_N, DEFAULT_MAX_STEP_S, DEFAULT_OUTPUT_DT_S, DEFAULT_STEP_S
from ..sim.references import Reference, paper_demo_reference

__all__ = ["Scenario", "paper_scenario", "COMPARE"]

#: ``controller = "compare"``: the paper's comparison, PI against PI+DOB.
COMPARE = ("pi", "pi_dob")


@dataclass(frozen=True)
class Scenario:
    """What to simulate: the plant, the reference, the controllers and the settings of a run.

    Built by :func:`load_scenario` from a TOML file or directly; every field is checked
    on construction (``ValueError`` naming the field).

    Attributes
    ----------
    params : TSMParams
        The real plant (Tables 2-3).
    reference : Reference
        The force reference r(t), N.
    controller : str or tuple of str
        A registered controller name, ``"compare"`` (PI against PI+DOB) or a tuple of names.
    coupling : str
        The plant model's name (``"stall"``, ``"dynamic"``, ...; ``tsmdob.plant.PLANT_MODELS``).
    duration_s : float
        Simulated time, s.
    step_s : float
        The engine's fixed step, s (with ``adaptive``, the smallest step).
    adaptive : bool
        Choose the step between ``step_s`` and ``max_step_s`` by the local error estimate,
        bounded by ``error_tol_N`` (:func:`tsmdob.sim.simulate`).
    error_tol_N : float
        The adaptive step's local error tolerance per step, N.
    max_step_s : float
        The adaptive step's largest step, s.
    output_dt_s : float
        Spacing of recorded samples, s: a whole multiple of ``step_s`` (or below it: every
        step); the default 5e-5 is taken to the nearest whole number of steps.
    nominal : TSMParams or None
        The nominal plant of P_n (eq. (9)); None: the plant's own first-order model.
    q_order, q_relative_degree : int
        n_q and nu_q of the Q-filter (13); 1 and 1 give Q of (20).
    uncertainty_margin : float
        For ``tsmdob analyze``: the relative widening of the uncertainty box.
    sampling : SampledSettings or None
        Sampled-data controller settings; None: continuous-time controller.
    disturbance : Disturbance or None
        The input disturbance d and measurement noise v of Figure 2.
    tail_fraction : float
        Share of the run, at its end, that the limit-cycle metrics look at (0, 1].
    operating_point_N : float or None
        Force for the limit-cycle prediction, N; None: the reference at the end of the run.
    nominal_model : str
        The DOB's P_n: ``"first_order"`` (eq. (9)) or ``"compliance_aware"``.
    uncertainty : dict or None
        An explicit box, parameter name -> (lower, upper) in SI units; None: the box
        spanned by the plant and the nominal, widened by ``uncertainty_margin``.
    pil_clock_mhz, pil_cycles_per_instruction : float
        For ``tsmdob pil`` (``[pil]`` table ``clock_mhz``, ``cycles_per_instruction``): the
        processor clock, MHz, and the cycles per executed instruction the instruction budget
        is stated at (defaults 168 and 2).
    name : str
        The scenario's name (a file's stem), used for output files.
    """
    params: TSMParams
    reference: Reference
    controller: str | tuple = "compare"  # a registered name, "compare", or a tuple of names
    coupling: str = "stall"
    duration_s: float = 1.0
    step_s: float = DEFAULT_STEP_S
    output_dt_s: float = DEFAULT_OUTPUT_DT_S
    adaptive: bool = False
    error_tol_N: float = DEFAULT_ERROR_TOL_N
    max_step_s: float = DEFAULT_MAX_STEP_S
    nominal: TSMParams | None = None  # None: the plant's own first-order model
    q_order: int = 1
    q_relative_degree: int = 1
    uncertainty_margin: float = 0.1  # for tsmdob analyze: relative widening of the box
    sampling: SampledSettings | None = None  # None: continuous-time controller
    disturbance: Disturbance | None = None  # d and v of Figure 2
    tail_fraction: float = 0.2  # share of the run, at its end, that the limit-cycle metrics look at
    operating_point_N: float | None = None  # for tsmdob analyze's limit-cycle prediction; None: r at the end
    nominal_model: str = "first_order"  # the DOB's P_n: first_order (9) or compliance_aware
    #: an explicit uncertainty box, name -> (lower, upper) over names of
    #: PHYSICAL_PARAMETERS / PLANT_PARAMETERS (e.g. from ``tsmdob identify``); None: the box
    #: spanned by the plant and the nominal, widened by the margin
    uncertainty: dict | None = None
    pil_clock_mhz: float = 168.0  # tsmdob pil: the clock the instruction budget is stated at
    pil_cycles_per_instruction: float = 2.0  # ... and the cycles assumed per executed instruction
    name: str = field(default="scenario", compare=False)

    def __post_init__(self):
        if isinstance(self.controller, list | tuple):
            object.__setattr__(self, "controller", tuple(self.controller))
            if not self.controller:
                raise ValueError("simulation.controller must name at least one controller, got []")
            for name in self.controller:
                v.choice("simulation.controller", name, tuple(CONTROLLERS))
            if len(set(self.controller)) != len(self.controller):
                raise ValueError(f"simulation.controller must not repeat a name, got {list(self.controller)}")
        else:
            v.choice("simulation.controller", self.controller, (*CONTROLLERS, "compare"))
        v.choice("simulation.coupling", self.coupling, tuple(PLANT_MODELS))
        object.__setattr__(self, "duration_s", v.positive("simulation.duration_s", self.duration_s))
        object.__setattr__(self, "step_s", v.positive("simulation.step_s", self.step_s))
        object.__setattr__(self, "output_dt_s", v.positive("simulation.output_dt_s",
                                                           self.output_dt_s))
        if self.step_s > self.duration_s:
            raise ValueError(f"simulation.step_s must be <= duration_s ({self.duration_s}), "
                             f"got {self.step_s}")
        k = round(self.output_dt_s / self.step_s)
        if self.output_dt_s > self.step_s and abs(k * self.step_s - self.output_dt_s) > 1e-9 * self.output_dt_s:
            if self.output_dt_s != DEFAULT_OUTPUT_DT_S:
                raise ValueError(f"simulation.output_dt_s must be a whole multiple of simulation.step_s = "
                                 f"{self.step_s:g} s (the run records every k-th step), got {self.output_dt_s:g} s "
                                 f"({self.output_dt_s / self.step_s:.6g} steps); use e.g. {k * self.step_s:g} s")
            object.__setattr__(self, "output_dt_s", k * self.step_s)  # the default: the nearest whole number of steps
        object.__setattr__(self, "uncertainty_margin", v.nonnegative("simulation.uncertainty_margin",
                                                                  self.uncertainty_margin))
        object.__setattr__(self, "adaptive", v.flag("simulation.adaptive", self.adaptive))
        object.__setattr__(self, "error_tol_N", v.positive("simulation.error_tol_N", self.error_tol_N))
        object.__setattr__(self, "max_step_s", v.positive("simulation.max_step_s", self.max_step_s))
        if self.adaptive and self.max_step_s < self.step_s:
            raise ValueError(f"simulation.max_step_s must be >= simulation.step_s ({self.step_s}), "
                             f"got {self.max_step_s}")
        tf = v.positive("simulation.tail_fraction", self.tail_fraction)
        if tf > 1.0:
            raise ValueError(f"simulation.tail_fraction must be <= 1, got {tf}")
        object.__setattr__(self, "tail_fraction", tf)
        v.choice("simulation.nominal_model", self.nominal_model, NOMINAL_MODELS)
        self.qfilter()  # validates order and relative degree
        if self.disturbance is not None and not isinstance(self.disturbance, Disturbance):
            raise ValueError(f"disturbance must be a Disturbance, got {self.disturbance!r}")
        if self.uncertainty is not None:
            if not isinstance(self.uncertainty, dict) or not self.uncertainty:
                raise ValueError(f"[uncertainty] must be a non-empty table of name = [lower, upper], "
                                 f"got {self.uncertainty!r}")
            box = {}
            for name, pair in self.uncertainty.items():
                if not isinstance(pair, list | tuple) or len(pair) != 2:
                    raise ValueError(f"uncertainty.{name} must be [lower, upper], got {pair!r}")
                box[name] = (v.real(f"uncertainty.{name}[0]", pair[0]), v.real(f"uncertainty.{name}[1]", pair[1]))
            object.__setattr__(self, "uncertainty", box)
            self.physical_uncertainty()  # validates the names and the intervals
        object.__setattr__(self, "pil_clock_mhz", v.positive("pil.clock_mhz", self.pil_clock_mhz))
        object.__setattr__(self, "pil_cycles_per_instruction", v.positive("pil.cycles_per_instruction",
                                                                          self.pil_cycles_per_instruction))
        if self.sampling is not None and "open_loop" in self.controller_names:
            raise ValueError("simulation.controller = 'open_loop' cannot be combined with [sampling]")

    def physical_uncertainty(self):
        """The ``[uncertainty]`` box as a :class:`~tsmdob.robust.PhysicalUncertainty` around
        the plant, or None when the scenario has none."""
        if self.uncertainty is None:
            return None
        from ..robust.uncertainty import PhysicalUncertainty

        return PhysicalUncertainty(self.params, dict(self.uncertainty))

    def uncertainty_set(self, margin: float | None = None):
        """The scenario's uncertainty set: its ``[uncertainty]`` box as given, or else the
        box spanned by the plant and the nominal, widened by ``margin`` (default
        :attr:`uncertainty_margin`)."""
        given = self.physical_uncertainty()
        if given is not None:
            return given
        from ..robust.uncertainty import PhysicalUncertainty

        margin = self.uncertainty_margin if margin is None else margin
        return PhysicalUncertainty.around(self.params, self.nominal or self.params, margin=margin)

    @property
    def controller_names(self) -> tuple:
        """The registered controllers this scenario runs, in order."""
        if isinstance(self.controller, tuple):
            return self.controller
        return COMPARE if self.controller == "compare" else (self.controller,)

    @property
    def design(self) -> TSMParams:
        """The parameters the controller is designed on: P_n, and gains and tau of the plant."""
        nom = self.nominal or self.params
        return nom.replace(controller=self.params.controller)

    def replace_controller(self, controller) -> Scenario:
        """A copy of the scenario running ``controller`` (a name, ``"compare"`` or a tuple of names)."""
        return dataclasses.replace(self, controller=controller)

    def step_options(self) -> dict:
        """The adaptive-step keyword arguments of :func:`~tsmdob.sim.simulate` for this scenario (none if fixed)."""
        if not self.adaptive:
            return {}
        return {"adaptive": True, "error_tol_N": self.error_tol_N, "max_step_s": self.max_step_s}

    def qfilter(self) -> QFilter:
        """The Q-filter (13) of order ``q_order`` and relative degree ``q_relative_degree`` with the plant's tau, s."""
        return QFilter.binomial(self.q_order, self.q_relative_degree,
                                self.params.controller.q_time_constant_s)

    def controllers(self) -> dict:
        """name -> controller object, built through the registry on :attr:`design`
        (``nominal_model`` goes to the controllers that take it, the DOB loops)."""
        q = self.qfilter()
        opts = {} if self.nominal_model == "first_order" else {"nominal_model": self.nominal_model}
        out = {}
        for name in self.controller_names:
            entry = CONTROLLERS[name]
            out[name] = entry.factory(self.design, q, **{k: x for k, x in opts.items() if k in entry.options})
        return out


def paper_scenario() -> Scenario:
    """Figure 4 as tsmdob reproduces it: real plant (Tables 2-3), stall coupling, PI of
    Table 4 and PI+DOB with Q of (20), tau = 1 ms, designed on the nominal preset, on
    :func:`~tsmdob.sim.references.paper_demo_reference` for 1 s."""
    return Scenario(params=load_preset("lee2025-real"), reference=paper_demo_reference(),
                    controller="compare", nominal=load_preset("lee2025-nominal"), name="reproduce")
