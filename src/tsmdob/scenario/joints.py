"""Joint-control scenarios (issue 27): a ``[joints]`` chain, a ``[joint_control]`` table,
and the run behind ``tsmdob simulate`` on such a file.

A joint-control file holds the sections of a joint chain
(:func:`tsmdob.params.joints.joint_chain_params_from_dict`: ``[motor]``, ``[tendon]``,
``[route]``, ``[friction]``, ``[joints]``) and one ``[joint_control]`` table (strict keys)::

    [joint_control]
    controller = ["joint_pid", "motor_pid", "motor_pid_hysteresis"]  # one name or a list
    duration_s = 2.0
    sample_time_s = 1e-3
    motor_encoder_counts = 4096   # per motor-shaft revolution; 0: ideal
    settle_s = 1.0                # the metrics' window starts here
    rtol = 1e-7                   # solve_ivp's, per sample interval
    atol = 1e-10

    [joint_control.reference]     # kind = "sines" (one value per joint) ...
    kind = "sines"
    amplitude_deg = [30.0, 30.0]
    frequency_Hz = [1.0, 1.0]
    phase_deg = [0.0, -90.0]      # optional
    offset_deg = [0.0, 0.0]       # optional
    # ... or kind = "hold", angle_deg = [20.0, -10.0], ramp_s = 0.2

    [joint_control.options.motor_pid_hysteresis]   # a controller's options, by its name
    smoothing_rad_s = 0.05

    [joint_control.design]        # optional: tsmdob design's scan and gate (tsmdob.design.joints)
    low = 50.0                    # the scanned speed's range, rad/s, and its grid's ratio
    high = 400.0
    grid_ratio = 1.05
    check_samples = 500           # the sampled check's draws beyond the box's vertices
    verify_samples = 200          # the gate's plants

Options (:mod:`tsmdob.control.joint_control`): ``bandwidth_rad_s``, ``derivative_filter_s``,
``feedforward``, ``v_max_V``, ``integrator_deadband_rad`` for every loop, ``smoothing_rad_s`` and ``load_compensation``
for ``motor_pid_hysteresis``, ``torque_bandwidth_rad_s`` and ``torque_sensor`` for
``joint_torque``; an unknown one raises naming it and the known ones.

**Torque control.** ``controller = "joint_torque"`` (every joint with an ``environment`` and a
``contact_length_m`` in ``[joints]``) takes a reference in the joints' torques, N m:
``kind = "hold"`` with ``torque_Nm = [...]`` (and ``ramp_s``), or ``kind = "sines"`` with
``amplitude_Nm``, ``frequency_Hz``, ``phase_deg``, ``offset_Nm``. A file runs angle loops or
torque loops, not both (their references differ). Its metrics are of the torque the tendons
put on each joint (R_q^T T_out) less the reference: ``rms_error_Nm``, ``max_error_Nm``,
``limit_cycle_Nm``; ``docs/examples/wrist_torque.toml`` is one such file.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..control.joint_control import JOINT_CONTROLLERS, JOINT_TORQUE_CONTROLLERS, joint_controller
from ..outputs import staged
from ..params import validate as v
from ..params.joints import JointChainParams, joint_chain_params_from_dict
from ..params.toml_io import ConfigError, read_toml
from ..sim.joint_control import JointHold, JointSines, joint_tracking_metrics, simulate_joint_control
from ..sim.result import SimulationError

__all__ = ["JointControlScenario", "joint_control_scenario_from_dict", "load_joint_control_scenario",
           "run_joint_control_scenario", "is_joint_file", "JOINT_CONTROL_KEYS", "JOINT_DESIGN_KEYS",
           "joint_certificates", "format_joint_certificates"]

#: the keys of ``[joint_control]``
JOINT_CONTROL_KEYS = ("controller", "duration_s", "sample_time_s", "motor_encoder_counts", "settle_s", "rtol",
                      "atol", "reference", "options", "design")
#: the keys of ``[joint_control.design]`` (``tsmdob design`` on the file: :mod:`tsmdob.design.joints`)
JOINT_DESIGN_KEYS = ("low", "high", "grid_ratio", "check_samples", "verify_samples", "candidates", "limit_cycle_deg",
                     "converged_rel")
_SINE_KEYS = ("kind", "amplitude_deg", "frequency_Hz", "phase_deg", "offset_deg")
_HOLD_KEYS = ("kind", "angle_deg", "ramp_s")
_TORQUE_SINE_KEYS = ("kind", "amplitude_Nm", "frequency_Hz", "phase_deg", "offset_Nm")
_TORQUE_HOLD_KEYS = ("kind", "torque_Nm", "ramp_s")


@dataclass(frozen=True)
class JointControlScenario:
    """A joint chain, its loops, the joint reference and the run's settings (module docstring)."""

    params: JointChainParams
    controllers: tuple[str, ...] = ("joint_pid", "motor_pid", "motor_pid_hysteresis")
    reference: object = field(default_factory=lambda: JointSines((math.radians(30.0),) * 2, (1.0, 1.0),
                                                                 (0.0, -math.pi / 2)))
    duration_s: float = 2.0
    sample_time_s: float = 1e-3
    motor_encoder_counts: int = 4096
    settle_s: float = 1.0
    rtol: float = 1e-7
    atol: float = 1e-10
    options: dict = field(default_factory=dict)  # controller name -> its options
    design: dict = field(default_factory=dict)  # [joint_control.design]: tsmdob design's settings

    def __post_init__(self):
        known = (*JOINT_CONTROLLERS, *JOINT_TORQUE_CONTROLLERS)
        for c in self.controllers:
            if c not in known:
                raise ValueError(f"joint_control.controller must name {', '.join(known)}, got {c!r}")
        torque = [c in JOINT_TORQUE_CONTROLLERS for c in self.controllers]
        if any(torque) and not all(torque):
            raise ValueError(f"joint_control.controller mixes angle loops and torque loops "
                             f"({', '.join(self.controllers)}): their references differ; one kind per file")
        for c, opts in self.options.items():
            if c not in self.controllers:
                raise ValueError(f"joint_control.options.{c} is for a controller the scenario does not run "
                                 f"({', '.join(self.controllers)})")
            joint_controller(c, self.params, self.sample_time_s, **opts)  # checks the options now
        if not 0.0 <= self.settle_s < self.duration_s:
            raise ValueError(f"joint_control.settle_s must be in [0, duration_s = {self.duration_s!r}), got "
                             f"{self.settle_s!r}")

    @property
    def torque(self) -> bool:
        """Whether the scenario's loops are torque loops (a reference in N m)."""
        return self.controllers[0] in JOINT_TORQUE_CONTROLLERS

    def run(self, controller: str, plant: JointChainParams | None = None):
        """One controller's :func:`~tsmdob.sim.joint_control.simulate_joint_control` run: the
        loop designed on the scenario's chain, run on it or on ``plant`` (another chain)."""
        ctrl = joint_controller(controller, self.params, self.sample_time_s, **self.options.get(controller, {}))
        return simulate_joint_control(self.params if plant is None else plant, ctrl, self.reference, self.duration_s,
                                      sample_time_s=self.sample_time_s,
                                      motor_encoder_counts=self.motor_encoder_counts, rtol=self.rtol,
                                      atol=self.atol)


def is_joint_file(data: dict) -> bool:
    """Whether a scenario file's tables describe a joint chain (a ``[joints]`` table)."""
    return isinstance(data, dict) and "joints" in data


def _values(where, values, n, to=float):
    if not isinstance(values, list) or len(values) != n:
        raise ValueError(f"{where} must be a list of {n} values (one per joint), got {values!r}")
    return tuple(to(v.real(f"{where}[{i}]", x)) for i, x in enumerate(values))


def _degrees(where, values, n):
    return _values(where, values, n, math.radians)


def _reference(t, n: int, torque: bool = False):
    """The reference of ``[joint_control.reference]``: joint angles (degree keys) or, for a
    torque loop, joint torques (``_Nm`` keys), module docstring."""
    kind = t.get("kind", "sines") if isinstance(t, dict) else None
    where = "joint_control.reference"
    amp, off, hold = ("amplitude_Nm", "offset_Nm", "torque_Nm") if torque else ("amplitude_deg", "offset_deg",
                                                                               "angle_deg")
    conv = _values if torque else _degrees
    if kind == "sines":
        t = v.table_of(where, t, _TORQUE_SINE_KEYS if torque else _SINE_KEYS)
        for key in (amp, "frequency_Hz"):
            if key not in t:
                raise ValueError(f"missing key {where}.{key}")
        return JointSines(conv(f"{where}.{amp}", t[amp], n), _values(f"{where}.frequency_Hz", t["frequency_Hz"], n),
                          _degrees(f"{where}.phase_deg", t.get("phase_deg", [0.0] * n), n),
                          conv(f"{where}.{off}", t.get(off, [0.0] * n), n))
    if kind == "hold":
        t = v.table_of(where, t, _TORQUE_HOLD_KEYS if torque else _HOLD_KEYS)
        if hold not in t:
            raise ValueError(f"missing key {where}.{hold}")
        return JointHold(conv(f"{where}.{hold}", t[hold], n), t.get("ramp_s", 0.2))
    raise ValueError(f"{where}.kind must be one of sines, hold, got {kind!r}")


def joint_control_scenario_from_dict(data: dict, source: str = "scenario") -> JointControlScenario:
    """Build a :class:`JointControlScenario` from a file's tables (strict keys; errors name ``source``)."""
    params = joint_chain_params_from_dict(data, source=source, name=Path(str(source)).stem,
                                          extra_sections=("joint_control",))
    try:
        jc = v.table_of("joint_control", data.get("joint_control", {}), JOINT_CONTROL_KEYS)
        ctrl = jc.get("controller", list(JOINT_CONTROLLERS))
        ctrl = (ctrl,) if isinstance(ctrl, str) else ctrl
        if not isinstance(ctrl, list | tuple) or not ctrl or not all(isinstance(c, str) for c in ctrl):
            raise ValueError(f"joint_control.controller must be a name or a list of names, got {ctrl!r}")
        n = len(params.chain.joints)
        kw = {k: jc[k] for k in ("duration_s", "sample_time_s", "motor_encoder_counts", "settle_s", "rtol", "atol")
              if k in jc}
        for k in ("duration_s", "sample_time_s", "rtol", "atol"):
            if k in kw:
                kw[k] = v.positive(f"joint_control.{k}", kw[k])
        if "settle_s" in kw:
            kw["settle_s"] = v.nonnegative("joint_control.settle_s", kw["settle_s"])
        if "motor_encoder_counts" in kw:
            kw["motor_encoder_counts"] = v.whole("joint_control.motor_encoder_counts", kw["motor_encoder_counts"], 0)
        design = v.table_of("joint_control.design", jc.get("design", {}), JOINT_DESIGN_KEYS)
        for k, x in design.items():
            design[k] = (v.whole(f"joint_control.design.{k}", x, 0) if k in ("check_samples", "verify_samples",
                                                                             "candidates")
                         else v.positive(f"joint_control.design.{k}", x))
        opts = jc.get("options", {})
        if not isinstance(opts, dict) or not all(isinstance(o, dict) for o in opts.values()):
            raise ValueError(f"joint_control.options must hold one table per controller name, got {opts!r}")
        torque = bool(ctrl) and ctrl[0] in JOINT_TORQUE_CONTROLLERS
        if "reference" in jc:
            reference = _reference(jc["reference"], n, torque)
        elif torque:
            raise ValueError("a torque loop needs [joint_control.reference] (kind = \"hold\" with torque_Nm, or "
                             "kind = \"sines\" with amplitude_Nm and frequency_Hz)")
        else:
            reference = JointSines((math.radians(30.0),) * n, (1.0,) * n)
        return JointControlScenario(params, tuple(ctrl), reference, options=dict(opts), design=dict(design), **kw)
    except ValueError as exc:
        if isinstance(exc, ConfigError):
            raise
        raise ConfigError(f"{source}: {exc}") from None


def load_joint_control_scenario(path) -> JointControlScenario:
    """Read a joint-control file (TOML; module docstring)."""
    return joint_control_scenario_from_dict(read_toml(path), source=str(path))


def _metrics_json(m: dict) -> dict:
    return {k: (np.degrees(val).tolist() if k.endswith("_rad") else np.asarray(val).tolist()) for k, val in m.items()}


def _write_csv(res, path: Path) -> Path:
    """One column per channel and axis (``joint_angle_pitch_rad``, ``voltage_m_pitch_V``, ...)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    names = {"joint": res.meta["joints"], "motor": res.meta["motors"], "tension": res.meta["tendons"]}
    cols = {"time_s": res.channels["time"]}
    for key, data in res.channels.items():
        if key == "time":
            continue
        axes = names[key.split("_")[0] if key.split("_")[0] in names else "motor"]
        for i, axis in enumerate(axes):
            cols[f"{key}_{axis}_{res.units[key].replace(' ', '')}"] = data[:, i]
    np.savetxt(path, np.column_stack(list(cols.values())), delimiter=",", header=",".join(cols), comments="",
               fmt="%.10g")
    return path


def run_joint_control_scenario(s: JointControlScenario, out_dir, *, overwrite: bool = False, echo=print) -> dict:
    """Run each loop of ``s``, write one CSV per controller and ``metrics.json`` (per
    controller and joint, in degrees: ``rms_error_deg``, ``max_error_deg``,
    ``limit_cycle_deg`` over t >= settle_s; a torque loop's in N m, ``rms_error_Nm``, ...)
    into ``out_dir``; return the metrics. A
    diverged run is reported and then raised as a ``SimulationError`` after the others are written."""
    metrics, failed = {}, {}
    with staged(out_dir, overwrite=overwrite, command="simulate") as out:
        for c in s.controllers:
            try:
                res = s.run(c)
            except SimulationError as exc:
                failed[c] = exc
                metrics[c] = {"status": "diverged", "message": str(exc), "time_s": exc.time_s}
                continue
            m = joint_tracking_metrics(res, settle_s=s.settle_s)
            metrics[c] = {**{k.replace("_rad", "_deg"): val for k, val in _metrics_json(m).items()},
                          "joints": res.meta["joints"], "status": "ok"}
            _write_csv(res, Path(out.path) / f"{c}.csv")
        Path(out.path).mkdir(parents=True, exist_ok=True)
        (Path(out.path) / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n")
    unit, scale, what = ("Nm", 1e3, "joint torque error (mN m)") if s.torque else ("deg", 1.0, "joint error (deg)")
    for c, m in metrics.items():
        if m["status"] == "ok":
            joints = ", ".join(f"{j} {r * scale:.4f}" for j, r in zip(m["joints"], m[f"rms_error_{unit}"], strict=True))
            lc = ", ".join(f"{x * scale:.4f}" for x in m[f"limit_cycle_{unit}"])
            echo(f"{c}: rms {what} {joints}; half peak-to-peak {lc}")
    echo(f"wrote {', '.join(sorted(p.name for p in out.files))} to {out.target}")
    if failed:
        c, exc = next(iter(failed.items()))
        raise SimulationError(f"{c} diverged", exc.time_s, {})
    return metrics


def joint_certificates(s: JointControlScenario, *, margin: float = 0.1, samples: int | None = None,
                       seed: int = 0) -> dict:
    """controller name -> the sampled check of its loop
    (:func:`tsmdob.robust.joints.certify_joint_loop`, as a dict) for each of the scenario's
    controllers with its options, at its ``sample_time_s``, over
    :func:`~tsmdob.robust.joints.joint_uncertainty` (``margin``): what ``tsmdob analyze``
    prints for a ``[joints]`` file. Never "certified" (module docstring of
    :mod:`tsmdob.robust.joints`)."""
    from ..robust.joints import JOINT_CHECK_DRAWS, certify_joint_loop, joint_uncertainty

    unc = joint_uncertainty(margin, environment=any(j.environment is not None for j in s.params.chain.joints))
    n = JOINT_CHECK_DRAWS if samples is None else v.whole("samples", samples, 0)
    out = {}
    for c in s.controllers:
        ctrl = joint_controller(c, s.params, s.sample_time_s, **s.options.get(c, {}))
        out[c] = certify_joint_loop(ctrl, s.params, unc, samples=n, seed=seed).to_dict()
    return out


def format_joint_certificates(certs: dict) -> str:
    """The joint loops' checks of :func:`joint_certificates` as text, one paragraph per loop."""
    lines = ["Joint loops: the discrete closed loop with the linear chain (ZOH), sampled check over the "
             "wrist's uncertainty set (tsmdob.robust.joints)"]
    for name, c in certs.items():
        conds = ", ".join(f"{k} {'yes' if ok else 'NO'}" for k, ok in c["conditions"].items())
        lines.append(f"  {name}: {c['status']} ({conds})\n    {c['message']}")
    return "\n".join(lines)
