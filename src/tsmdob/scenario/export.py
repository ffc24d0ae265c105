"""``tsmdob export-c`` and ``tsmdob export-fmu``: a scenario's sampled-data controller as
C99, and as an FMI 2.0 co-simulation FMU."""

from __future__ import annotations

from ..control.contract import capabilities_of
from ..control.discrete import SampledSettings
from .config import load_scenario

__all__ = ["check_measurable", "export_controller_c", "export_joint_controllers_c", "current_amplifier",
           "export_controller_fmu", "export_plant_fmu", "export_fmu", "exportable_controllers",
           "FMU_KINDS"]

#: what ``tsmdob export-fmu --what`` writes
FMU_KINDS = ("controller", "plant")


def export_controller_c(path, out_dir, *, real="double", overwrite: bool = False, echo=print):
    """Each of the scenario's controllers as C99 (they must all be exportable: pi, pi_dob,
    p_dob, and the rig structures cascade_pi and cascade_pi_dob, whose C has the speed
    estimator, and lqg, whose C has its observer, all three on the raw force and encoder
    angle, :func:`tsmdob.codegen.c.export_form`): one controller's files go into ``out_dir`` itself; a scenario
    naming several (``controller = ["pi", "pi_dob"]``, or ``"compare"``, the default)
    writes each into its own ``out_dir/<name>/``, since their C symbols are the same.
    Sampling settings absent from the file take the defaults of :class:`SampledSettings`
    (10 kHz, ZOH, no limit). ``out_dir`` is checked before any work and written at its end;
    a folder holding another run's outputs is refused unless ``overwrite``
    (:mod:`tsmdob.outputs`). Returns the files written."""
    from ..codegen import export_c
    from ..codegen.c import export_form, reads_encoder
    from ..outputs import staged
    from ..params.toml_io import read_toml
    from .joints import is_joint_file

    data = read_toml(path)
    if is_joint_file(data):
        return export_joint_controllers_c(path, data, out_dir, real=real, overwrite=overwrite, echo=echo)
    s = load_scenario(path)
    ctrls = exportable_controllers(s, "export-c")
    sampling = s.sampling or SampledSettings()
    check_measurable(s, ctrls, "export-c")
    built = {key: export_form(ctrl, sampling, s.params) for key, ctrl in ctrls.items()}
    with staged(out_dir, option="--out", overwrite=overwrite, command="export-c") as out:
        for key, dc in built.items():
            export_c(dc, out.path / key if len(built) > 1 else out.path, real=real, nominal=s.design,
                     overwrite=True)
    for key, dc in built.items():
        where = out.target / key if len(built) > 1 else out.target
        names = sorted(p.name for p in out.files if p.parent == where)
        reads = ""
        if reads_encoder(dc):
            inside = "the speed estimator" if dc.kind.startswith("cascade") else "the observer"
            reads = f"; tsmdob_step(&st, reference_N, force_N, motor_angle_rad): {inside} is in the C"
        echo(f"wrote {', '.join(names)} to {where} ({dc.kind} controller, T_s = {sampling.sample_time_s:g} s, "
             f"{sampling.method}, {real}{reads})")
    return out.files


def export_joint_controllers_c(path, data, out_dir, *, real="double", overwrite: bool = False, echo=print):
    """``export-c`` on a ``[joints]`` file (:mod:`tsmdob.scenario.joints`): each of its joint
    loops, with its options and the file's ``sample_time_s``, as C99
    (:func:`tsmdob.codegen.joint_c.render_joint_c`) into ``out_dir/<controller>/`` (their C
    symbols are the same). Returns the files written."""
    from ..codegen.joint_c import render_joint_c
    from ..control.joint_control import joint_controller
    from ..outputs import staged
    from .joints import joint_control_scenario_from_dict

    js = joint_control_scenario_from_dict(data, source=str(path))
    if real not in ("double", "float"):
        raise ValueError(f"real must be 'double' or 'float', got {real!r}")
    ctrls = {c: joint_controller(c, js.params, js.sample_time_s, **js.options.get(c, {})) for c in js.controllers}
    files = {c: render_joint_c(ctrl, real=real) for c, ctrl in ctrls.items()}
    with staged(out_dir, option="--out", overwrite=overwrite, command="export-c") as out:
        for c, texts in files.items():
            (out.path / c).mkdir(parents=True, exist_ok=True)
            for fname, text in texts.items():
                (out.path / c / fname).write_text(text)
    for c, ctrl in ctrls.items():
        if ctrl.measures == "tension":
            measured = ("measured motor angles then tensions "
                        + ("at the motors" if ctrl.torque_sensor == "proximal" else "at the joint"))
        else:
            measured = f"measured {ctrl.measures} angles"
        ref = "tau_ref, tau_rate, tau_acc" if ctrl.measures == "tension" else "q_ref, q_rate, q_acc"
        echo(f"wrote {', '.join(sorted(files[c]))} to {out.target / c} (joint loop {c}, T_s = {js.sample_time_s:g} s, "
             f"{real}; tsmdob_joint_step(&st, {ref}, {measured}, u))")
    return out.files


def exportable_controllers(s, command: str, refusal: str | None = None) -> dict:
    """The scenario's controllers, each of which must be exportable to C (its capabilities
    say so); otherwise a ValueError naming those that are not, from ``refusal`` (a format
    string with ``{names}``) or a message naming ``command``."""
    ctrls = s.controllers()
    refused = [k for k, c in ctrls.items() if not capabilities_of(c).exportable]
    if refused:
        names = ", ".join(refused)
        raise ValueError(refusal.format(names=names) if refusal is not None else
                         f"{command} writes controllers with an exported form (pi, pi_dob, p_dob, cascade_pi, "
                         "cascade_pi_dob, lqg, ...); "
                         f"simulation.controller = {s.controller!r} includes {names}, which has none: "
                         "name only exportable controllers")
    return ctrls


def check_measurable(s, ctrls, command: str):
    """A ValueError (one line) if a controller reads the motor's shaft on a coupling without one."""
    from ..plant.model import plant_model

    for key, ctrl in ctrls.items():
        shaft = [m for m in capabilities_of(ctrl).measurements if m in ("motor_angle_rad", "motor_speed_rad_per_s")]
        if shaft and "theta" not in plant_model(s.params, s.coupling).channels:
            raise ValueError(f"{command}: controller {key!r} reads the motor encoder, which the {s.coupling!r} "
                             "coupling does not have (its motor shaft does not move); use "
                             "simulation.coupling = 'dynamic'")


def export_controller_fmu(path, out_dir, *, overwrite: bool = False, cc: str | None = None, echo=print):
    """Each of the scenario's controllers as an FMI 2.0 co-simulation FMU
    (:mod:`tsmdob.codegen.fmu`: the double-precision C99 export behind the FMI interface,
    its sources and a Linux x86-64 binary), written to ``out_dir/tsmdob_<name>.fmu``.
    Sampling settings absent from the file take the defaults of :class:`SampledSettings`.
    ``out_dir`` is checked before any work and written at its end (:mod:`tsmdob.outputs`).
    Returns the files written."""
    from ..codegen.c import export_form
    from ..codegen.fmu import build_fmu, fmu_variables
    from ..codegen.tunable_c import tunable_controller
    from ..outputs import staged

    s = load_scenario(path)
    ctrls = exportable_controllers(s, "export-fmu")
    sampling = s.sampling or SampledSettings()
    check_measurable(s, ctrls, "export-fmu")
    built = {key: export_form(ctrl, sampling, s.params) for key, ctrl in ctrls.items()}
    tunable = {key: tunable_controller(ctrls[key], sampling, dc.kind, gear_ratio=s.params.motor.gear_ratio)
               for key, dc in built.items()}
    with staged(out_dir, option="--out", overwrite=overwrite, command="export-fmu") as out:
        for key, dc in built.items():
            build_fmu(dc, out.path / f"tsmdob_{key}.fmu", tunable=tunable[key], cc=cc)
    for key, dc in built.items():
        params = ", ".join(name for name, _, _ in tunable[key].parameters) if tunable[key] else "none"
        var = fmu_variables(dc)
        ins = ", ".join(name for name, _, c, _ in var if c == "input")
        outs = ", ".join(name for name, _, c, _ in var if c == "output")
        echo(f"wrote tsmdob_{key}.fmu to {out.target} (FMI 2.0 co-simulation, {dc.kind} controller, "
             f"T_s = {sampling.sample_time_s:g} s, {sampling.method}; inputs {ins}; outputs "
             f"{outs}; parameters {params}; sources and a linux64 binary)")
    return out.files


def export_plant_fmu(path, out_dir, *, overwrite: bool = False, cc: str | None = None, echo=print):
    """The scenario's plant as an FMI 2.0 co-simulation FMU, ``out_dir/tsmdob_plant.fmu``
    (:mod:`tsmdob.codegen.plant_c`: the segment plant with the scenario's parameters and
    coupling, advanced by the engine's fixed-step implicit trapezoid at
    ``simulation.step_s``; input the motor voltage, outputs F_ext, the motor angle and
    speed, the current and T_in). Its default communication step is the sampling's T_s,
    which must be a whole number of steps. With a current-mode drive (``sampling.drive =
    "current"``) the servo amplifier is in the FMU (:func:`current_amplifier`): the input
    is the current command, clipped at ``sampling.current_limit_A``, and the amplifier's
    voltage is an output. Returns the files written."""
    import math

    from ..codegen.fmu import build_plant_fmu
    from ..codegen.plant_c import plant_c_support
    from ..outputs import staged
    from ..plant.model import plant_model

    s = load_scenario(path)
    model = plant_model(s.params, s.coupling)
    plant_c_support(model)
    sampling = s.sampling or SampledSettings()
    Ts, h = sampling.sample_time_s, s.step_s
    n = round(Ts / h)
    if n < 1 or not math.isclose(n * h, Ts, rel_tol=1e-9):
        raise ValueError(f"simulation.step_s must divide sampling.sample_time_s ({Ts:g} s) for the plant FMU, "
                         f"got {h:g} s")
    amplifier, drive = None, "input voltage_V; outputs force_N"
    if sampling.drive == "current":
        amplifier = current_amplifier(s)
        Ta = sampling.current_loop_sample_time_s
        n_amp = round(Ts / Ta)
        if n_amp < 1 or not math.isclose(n_amp * Ta, Ts, rel_tol=1e-9):
            raise ValueError(f"sampling.current_loop_sample_time_s must divide sampling.sample_time_s ({Ts:g} s) for "
                             f"the plant FMU, got {Ta:g} s")
        drive = (f"current-mode drive, the servo amplifier in it ({sampling.current_loop_bandwidth_Hz:g} Hz current "
                 f"loop every {Ta:g} s, tuned on {s.params.name}); input current_command_A; outputs voltage_V, "
                 "force_N")
    with staged(out_dir, option="--out", overwrite=overwrite, command="export-fmu") as out:
        build_plant_fmu(model, out.path / "tsmdob_plant.fmu", h, Ts, amplifier=amplifier,
                        current_limit_A=sampling.current_limit_A, cc=cc)
    fixed = " (simulation.adaptive is ignored: the FMU takes fixed steps)" if s.adaptive else ""
    echo(f"wrote tsmdob_plant.fmu to {out.target} (FMI 2.0 co-simulation, {s.params.name} plant, {s.coupling} "
         f"coupling, {model.f} segments, fixed step {h:g} s{fixed}, default communication step {Ts:g} s; {drive}, "
         "motor_angle_rad, motor_speed_rad_per_s, current_A, tension_in_N; sources and a linux64 binary)")
    return out.files


def current_amplifier(s):
    """The servo amplifier of a current-mode scenario (``sampling.drive = "current"``) as
    ``tsmdob simulate`` runs it (:func:`tsmdob.sim.simulate_sampled` without a nominal
    plant: tuned on the scenario's plant's L_a and R_a, the supply ``sampling.v_max_V``)."""
    from ..control.amplifier import CurrentAmplifier

    st = s.sampling
    return CurrentAmplifier(s.params.motor.inductance_H, s.params.motor.resistance_ohm, st.current_loop_bandwidth_Hz,
                            st.current_loop_sample_time_s, st.v_max_V)


def export_fmu(path, out_dir, *, what: str = "controller", overwrite: bool = False, cc: str | None = None,
               echo=print):
    """``tsmdob export-fmu --what controller|plant``: :func:`export_controller_fmu` or
    :func:`export_plant_fmu`."""
    if what not in FMU_KINDS:
        raise ValueError(f"--what must be one of {', '.join(FMU_KINDS)}, got {what!r}")
    fn = export_controller_fmu if what == "controller" else export_plant_fmu
    return fn(path, out_dir, overwrite=overwrite, cc=cc, echo=echo)
