"""C99 export of :class:`~tsmdob.control.discrete.DiscreteController`.

The generated ``tsmdob_controller.c`` does exactly what ``DiscreteController.step``
does, in the same order: the outer controller on e = r - y, the DOB's Q P_n^-1 on y
and Q on the applied voltage, saturation at +/-V_max, conditional integration of the
PI state and the saturated voltage fed to Q (anti-windup). Every coefficient is
computed in Python and written with 17 significant digits (``repr``).

A controller that reads the motor's encoder (``cascade_pi``, ``cascade_pi_dob``; ``lqg``
through :func:`render_lqg_c`, its observer on the force and the angle) is exported in its encoder
form (:class:`~tsmdob.control.cascade.EncoderCascade`, :func:`export_form`): the C
contains the speed estimator (the filtered difference of
:class:`~tsmdob.control.sensors.SpeedEstimator`) with the cascade, and its step takes the
raw measurements, ``tsmdob_step(&st, reference_N, force_N, motor_angle_rad)``, the angle
being the encoder's count times ``TSMDOB_ENCODER_RAD_PER_COUNT`` (the header defines
``TSMDOB_ENCODER``). The force-only controllers' API, ``tsmdob_step(&st, reference_N,
measured_force_N)``, is unchanged.

For float, ``lqg`` and ``cascade_pi_dob`` are written in deviation forms, the same maps as
their Python steps (the double C matches them to ~1e-13): ``lqg`` relative to the measured
angle with the integrator folded into a small state (:func:`lqg_deviation_form`), the
cascade DOB's Q P_n^-1 on the force's difference (:func:`deviation_form`) with both DOB
blocks updated as compensated sums. In the design's own coordinates float lost ~4e-5 of the
largest command to cancellation and to the DOB's integrating loop (README, "The rig
structures in C").
"""

from __future__ import annotations

import functools
import math
from pathlib import Path

import numpy as np

from ..control.cascade import EncoderCascade, reduced_shaft_model
from ..control.contract import capabilities_of
from ..control.discrete import DiscreteController
from ..control.lqg import LQGSampled
from ..outputs import staged

HEADER = "tsmdob_controller.h"
SOURCE = "tsmdob_controller.c"
EXAMPLE = "main.c"


def _lit(x: float, real: str) -> str:
    if math.isinf(x):
        inf = "HUGE_VALF" if real == "float" else "HUGE_VAL"
        return inf if x > 0 else "-" + inf
    s = repr(float(x))
    if "e" not in s and "." not in s and "inf" not in s:
        s += ".0"
    return s + ("f" if real == "float" else "")


def _array(name: str, a, real: str) -> str:
    flat = np.asarray(a, float).ravel()
    if flat.size == 0:
        return ""
    vals = ", ".join(_lit(v, real) for v in flat)
    return f"static const tsmdob_real {name}[{flat.size}] = {{{vals}}};\n"


def _block_code(tag: str, blk, inp: str, real: str, delta: bool = False) -> tuple[str, str, str]:
    """(constants, output expression code, update code) for one block x+ = A x + B w; with
    ``delta`` the C holds A - I and steps x+ = x + (A - I) x + B w (the delta form: a pole
    near z = 1 keeps its distance from 1 in float, where A's entries would round it away)."""
    A, B, C, D = blk
    n = A.shape[0]
    if delta:
        A = A - np.eye(n)
    consts = (_array(f"{tag}_A", A, real) + _array(f"{tag}_B", B[:, 0], real)
              + _array(f"{tag}_C", C[0], real)
              + f"static const tsmdob_real {tag}_D = {_lit(D[0, 0], real)};\n")
    out = f"    {tag}_out = (tsmdob_real)0;\n" + (
        f"    for (i = 0; i < {n}; ++i) {tag}_out += {tag}_C[i] * s->{tag.lower()}[i];\n" if n else "")
    upd = (f"    for (i = 0; i < {n}; ++i) {{\n"
           f"        acc = {f's->{tag.lower()}[i]' if delta else '(tsmdob_real)0'};\n"
           f"        for (j = 0; j < {n}; ++j) acc += {tag}_A[i * {n} + j] * s->{tag.lower()}[j];\n"
           f"        nx[i] = acc + {tag}_B[i] * ({inp});\n"
           f"    }}\n"
           f"    for (i = 0; i < {n}; ++i) s->{tag.lower()}[i] = nx[i];\n") if n else ""
    return consts, out, upd


def _compensated_update(tag: str, n: int, inp: str) -> str:
    """The update of a delta-form block (``{tag}_A`` holds A - I) as a compensated (Kahan)
    sum: the step d = (A - I) x + B w is added to x with ``s->{tag}_c`` carrying what the
    addition rounded away, so a state that integrates (the DOB's loop has a pole at z = 1)
    keeps the digits of its small steps instead of float's last bit of its size every sample.
    Exact arithmetic: x+ = x + d, the same map."""
    t = tag.lower()
    return (f"    for (i = 0; i < {n}; ++i) {{\n"
            f"        acc = {tag}_B[i] * ({inp});\n"
            f"        for (j = 0; j < {n}; ++j) acc += {tag}_A[i * {n} + j] * s->{t}[j];\n"
            f"        nx[i] = acc - s->{t}_c[i];\n"
            f"    }}\n"
            f"    for (i = 0; i < {n}; ++i) {{\n"
            f"        acc = s->{t}[i] + nx[i];\n"
            f"        s->{t}_c[i] = (acc - s->{t}[i]) - nx[i];\n"
            f"        s->{t}[i] = acc;\n"
            f"    }}\n")


def deviation_form(block) -> tuple | None:
    """The block (A, B, C, D) on the input's difference: with P = (I - A)^-1 B (the steady
    state per unit input) the state s = x - P w_prev, relative to the steady state of the
    last input, steps s+ = A s + A (A - I)^-1 B (w - w_prev) and the output is
    C s + D (w - w_prev) + g w_prev, g = C P + D the block's DC gain: the same map, returned
    as (A, A (A - I)^-1 B, C, D, g). For the cascade DOB's Q P_n^-1, which has a zero at
    z = 1 (g = 0 in exact arithmetic, 1.2e-12 of its terms after the discretisation), this
    keeps the zero in float, where the rounded C and D would give it a DC gain that the DOB's
    loop and the inner PI integrate twice; and the input difference of two close forces is
    exact. None where A has a pole near z = 1."""
    A, B, C, D = (np.atleast_2d(np.asarray(x, float)) for x in block)
    n = A.shape[0]
    if n == 0 or np.linalg.cond(np.eye(n) - A) > 1e8:
        return None
    P = np.linalg.solve(np.eye(n) - A, B)
    return A, A @ np.linalg.solve(A - np.eye(n), B), C, D, float((C @ P + D)[0, 0])


#: what the generated header calls each exportable controller
KIND_DESCRIPTIONS = {"pi": "PI", "pi_dob": "PI + disturbance observer", "p_dob": "P + disturbance observer",
                     "cascade_pi": "speed/force cascade (speed estimated from the encoder)",
                     "cascade_pi_dob": "speed/force cascade with a disturbance observer on its inner closed loop "
                                       "(speed estimated from the encoder)",
                     "lqg": "LQG servo (Kalman observer on the force and the encoder's angle, state feedback, "
                            "integral action)"}


def reads_encoder(ctrl) -> bool:
    """Whether the exported form ``ctrl`` steps on the force and the encoder's angle
    (``tsmdob_step(&st, reference_N, force_N, motor_angle_rad)``) rather than on the force alone."""
    return isinstance(ctrl, EncoderCascade | LQGSampled)


def export_form(controller, settings, params=None):
    """The sampled controller ``export-c`` writes for ``controller`` (a controller of the
    contract whose capabilities say ``exportable``): a force-only one's
    :class:`DiscreteController`, or, for one that reads the motor's encoder, its
    ``export_form(settings, gear_ratio)`` (:class:`~tsmdob.control.cascade.EncoderCascade`;
    ``params`` is the plant whose gear ratio converts the encoder's counts)."""
    caps = capabilities_of(controller)
    if not caps.exportable:
        raise ValueError(f"{getattr(controller, 'kind', controller)!r} is not exportable to C")
    if caps.force_only:
        return DiscreteController.build(controller, settings)
    if params is None:
        raise ValueError(f"{controller.kind} reads the motor encoder: its C export needs the plant's parameters "
                         "(the gear ratio converts the encoder's counts)")
    return controller.export_form(settings, params.motor.gear_ratio)


def shaft_example(nominal, sample_time_s: float) -> tuple:
    """(A_d, B_d, g) of the design model of :func:`tsmdob.control.cascade.reduced_shaft_model`
    of ``nominal``, discretised exactly (zero-order hold) at T_s: the cascade's example plant."""
    from scipy.linalg import expm

    J, c, K_th, b, g = reduced_shaft_model(nominal)
    M = np.zeros((3, 3))
    M[:2, :2] = [[0.0, 1.0], [-K_th / J, -c / J]]
    M[1, 2] = b / J
    E = expm(M * sample_time_s)
    return E[:2, :2], E[:2, 2], g


def _prelude(consts: str) -> str:
    """The start of every generated source: includes, SIGN, the coefficients and the
    state functions all controllers share (reset, init, state size, d_hat)."""
    return f"""/* {SOURCE}: generated by tsmdob; do not edit. See {HEADER}. */
#include "{HEADER}"
#include <math.h>
#include <string.h>

#define SIGN(x) (((x) > 0) - ((x) < 0))

{consts}
void tsmdob_reset(tsmdob_state *s) {{ memset(s, 0, sizeof *s); }}

void tsmdob_init(tsmdob_state *s) {{ tsmdob_reset(s); }}

size_t tsmdob_state_size(void) {{ return sizeof(tsmdob_state); }}

tsmdob_real tsmdob_d_hat(const tsmdob_state *s) {{ return s->d_hat; }}
"""


def render_c(ctrl: DiscreteController, *, real: str = "double", name: str = "tsmdob",
             example_plant: tuple[float, float] | None = None, reference: float = 5.0,
             steps: int = 50) -> dict[str, str]:
    """The C99 files of a sampled-data controller, as strings: header, source and an example main.

    Parameters
    ----------
    ctrl : DiscreteController
        The discrete controller (:meth:`DiscreteController.build`): PI, or PI+DOB with the
        blocks ``C``, ``F1`` = Q P_n^-1 and ``F2`` = Q, its sample time, voltage limit and
        anti-windup.
    real : {"double", "float"}, default "double"
        The C type of ``tsmdob_real``.
    name : str, default "tsmdob"
        The prefix of the generated identifiers.
    example_plant : tuple of float, optional
        (a, b) of the example's discrete first-order plant y+ = a y + b u (y in N, u in V);
        None: the example runs against y = 0.
    reference : float, default 5.0
        The example's constant reference, N.
    steps : int, default 50
        The example's number of samples.

    Returns
    -------
    dict of str to str
        File name -> text for ``tsmdob_controller.h``, ``tsmdob_controller.c`` and ``main.c``.

    Raises
    ------
    ValueError
        If ``real`` is neither ``"double"`` nor ``"float"``, or ``out_dir`` is refused.
    """
    if real not in ("double", "float"):
        raise ValueError(f"real must be 'double' or 'float', got {real!r}")
    if isinstance(ctrl, EncoderCascade):
        return render_cascade_c(ctrl, real=real, example_shaft=example_plant, reference=reference, steps=steps)
    if isinstance(ctrl, LQGSampled):
        return render_lqg_c(ctrl, real=real, reference=reference, steps=steps)
    dob = "F1" in ctrl.blocks
    describe = KIND_DESCRIPTIONS.get(ctrl.kind, f"{ctrl.kind} ({'with a disturbance observer' if dob else 'no DOB'})")
    sizes = {k: b[0].shape[0] for k, b in ctrl.blocks.items()}
    nmax = max(1, *sizes.values())
    members = "".join(f"    tsmdob_real {k.lower()}[{n}];\n" for k, n in sizes.items() if n)
    guard = "TSMDOB_CONTROLLER_H"
    header = f"""/* {HEADER}: generated by tsmdob; do not edit.

   Sampled-data {describe} force controller for a tendon-sheath
   mechanism (C. Lee, Actuators 14 (2025) 320).
   Sample time T_s = {ctrl.sample_time_s!r} s; voltage limit +/-{ctrl.v_max_V!r} V;
   anti-windup {'on' if ctrl.anti_windup else 'off'}.

   How to call it, once every T_s:
       tsmdob_state st;
       tsmdob_init(&st);
       for (;;) {{
           tsmdob_real u = tsmdob_step(&st, reference_N, measured_force_N);
           apply_motor_voltage(u);        (held until the next sample)
       }}
   tsmdob_reset(&st) clears the state (e.g. after a fault). tsmdob_d_hat(&st) is the
   disturbance estimate of the last step (V). No dynamic memory; C99.
*/
#ifndef {guard}
#define {guard}

#include <stddef.h>

typedef {real} tsmdob_real;

#define TSMDOB_SAMPLE_TIME_S {_lit(ctrl.sample_time_s, real)}

typedef struct {{
{members}    tsmdob_real d_hat;
}} tsmdob_state;

void tsmdob_init(tsmdob_state *s);
void tsmdob_reset(tsmdob_state *s);
tsmdob_real tsmdob_step(tsmdob_state *s, tsmdob_real reference, tsmdob_real measurement);
tsmdob_real tsmdob_d_hat(const tsmdob_state *s);
size_t tsmdob_state_size(void);

#endif
"""
    consts = ""
    parts = {}
    for tag, inp in (("C", "e"), ("F1", "y"), ("F2", "fed")):
        if tag in ctrl.blocks:
            c, o, u = _block_code(tag, ctrl.blocks[tag], inp, real)
            consts += c
            parts[tag] = (o, u)
    limited = math.isfinite(ctrl.v_max_V)
    aw = ctrl.anti_windup and limited  # without a limit nothing saturates
    decl = ["    tsmdob_real e = reference - measurement;", f"    tsmdob_real nx[{nmax}];", "    tsmdob_real acc;",
            "    tsmdob_real C_out, u;", "    int i, j;"]
    if dob:
        decl += ["    tsmdob_real y = measurement;", "    tsmdob_real F1_out, F2_out, a, c2x, fed;"]
    if limited:
        decl.append("    tsmdob_real u_lin;")
        if aw or dob:  # read by the conditional integration, or by the DOB's fed voltage without it
            decl.append("    int saturated;" if not aw else "    int saturated, hold;")
    body = "\n".join(decl) + "\n    (void)acc; (void)j;\n"
    body += parts["C"][0] + "    C_out += C_D * e;\n"
    if "R" in ctrl.blocks:  # the static reference feedforward
        consts += f"static const tsmdob_real R_D = {_lit(ctrl.blocks['R'][3][0, 0], real)};\n"
        body += "    C_out += R_D * reference;\n"
    lin = "u_lin" if limited else "u"
    if dob:
        body += parts["F1"][0] + parts["F2"][0]
        body += ("    a = F1_out + F1_D * y;\n    c2x = F2_out;\n"
                 f"    {lin} = (C_out - a + c2x) / ((tsmdob_real)1 - F2_D);\n")
    else:
        body += f"    {lin} = C_out;\n"
    if limited:
        vmax = _lit(ctrl.v_max_V, real)
        body += (f"    u = u_lin;\n    if (u > {vmax}) u = {vmax};\n    if (u < -{vmax}) u = -{vmax};\n"
                 + ("    saturated = (u != u_lin);\n" if aw or dob else ""))
    if dob:
        # the Q filter is fed the applied voltage with anti-windup, the unsaturated one without
        fed = "u" if aw or not limited else "(saturated ? u_lin : u)"
        body += (f"    fed = {fed};\n"
                 "    s->d_hat = a - c2x - F2_D * fed;\n" + parts["F1"][1] + parts["F2"][1])
    else:
        body += "    s->d_hat = (tsmdob_real)0;\n"
    if aw:
        # conditional integration: hold the PI state while saturated and pushing further
        update = parts["C"][1].replace("\n    ", "\n        ").replace("    for", "        for", 1)
        body += "    hold = saturated && (SIGN(e) == SIGN(u_lin - u));\n    if (!hold) {\n" + update + "    }\n"
    else:
        body += parts["C"][1]
    body += "    return u;\n"
    source = _prelude(consts) + f"""
tsmdob_real tsmdob_step(tsmdob_state *s, tsmdob_real reference, tsmdob_real measurement)
{{
{body}}}
"""
    a_p, b_p = example_plant if example_plant is not None else (0.0, 0.0)
    example = f"""/* {EXAMPLE}: runs a {reference!r} N step through the controller against the
   nominal first-order model P_n (discretised exactly at T_s) and prints the voltages.
   Build: cc -std=c99 -O2 main.c tsmdob_controller.c -o example */
#include <stdio.h>
#include "{HEADER}"

int main(void)
{{
    tsmdob_state st;
    tsmdob_real y = (tsmdob_real)0, u;
    const tsmdob_real a = {_lit(a_p, real)}, b = {_lit(b_p, real)};  /* y+ = a y + b u */
    int k;
    tsmdob_init(&st);
    printf("# k u_V d_hat_V y_N  (step, voltage, disturbance estimate, force)\\n");
    for (k = 0; k < {steps}; ++k) {{
        u = tsmdob_step(&st, {_lit(reference, real)}, y);
        printf("%d %.9g %.9g %.9g\\n", k, (double)u, (double)tsmdob_d_hat(&st), (double)y);
        y = a * y + b * u;
    }}
    return 0;
}}
"""
    return {HEADER: header, SOURCE: source, EXAMPLE: example}


def render_cascade_c(ctrl: EncoderCascade, *, real: str = "double", example_shaft: tuple | None = None,
                     reference: float = 5.0, steps: int = 50) -> dict[str, str]:
    """The C99 files of the cascade's encoder form (:class:`EncoderCascade`): the speed
    estimator and the sampled cascade in one ``tsmdob_step(s, reference, force_N,
    motor_angle_rad)``, the same arithmetic in the same order as
    :meth:`EncoderCascade.step`. ``example_shaft`` = (A_d, B_d, g) of :func:`shaft_example`
    (the example main's plant; None: it runs against F = 0 at rest)."""
    if real not in ("double", "float"):
        raise ValueError(f"real must be 'double' or 'float', got {real!r}")
    cas, est = ctrl.cascade, ctrl.estimator
    Ts = cas.sample_time_s
    dob = cas.F1 is not None
    # Q P_n^-1 on the force's difference, its state relative to the last force's steady state
    dev = deviation_form(cas.F1) if dob else None
    f1 = cas.F1 if dev is None else dev[:4]
    blocks = {"CO": cas.outer, "CI": cas.inner, **({"F1": f1, "F2": cas.F2} if dob else {})}
    sizes = {k: b[0].shape[0] for k, b in blocks.items()}
    nmax = max(1, *sizes.values())
    # the DOB's states with their compensations (the Kahan sums of _compensated_update)
    members = "".join(f"    tsmdob_real {k.lower()}[{n}];\n" + (f"    tsmdob_real {k.lower()}_c[{n}];\n"
                                                                  if k in ("F1", "F2") else "")
                      for k, n in sizes.items() if n)
    if dev is not None:
        members += "    tsmdob_real f_prev;\n"
    a = est.pole
    lim = math.isfinite(cas.v_max_V)
    aw = cas.anti_windup and lim
    dob_text = (" minus the DOB's disturbance estimate, Q P_n^-1 on the force and Q on\n   the speed command, "
                "P_n the inner closed loop's nominal model;") if dob else ""
    d_hat_text = ("the DOB's disturbance estimate of the last step (rad/s of speed\n   command)" if dob
                  else "0 (no disturbance observer)")
    dob_float = ("\n   The DOB's blocks are in real modal form, stepped in delta form as compensated (Kahan)\n"
                 "   sums (s->f1_c, s->f2_c)" + (",\n   Q P_n^-1 on the force's difference, its state relative to "
                                               "the last force's steady\n   state (s->f_prev)" if dev is not None
                                               else "") +
                 ": the same map, in which float keeps the small steps\n   of the DOB's integrating loop "
                 "and the zero of Q P_n^-1 at z = 1. Do not build it with\n   -ffast-math or "
                 "-fassociative-math, which remove the compensation.") if dob else ""
    header = f"""/* {HEADER}: generated by tsmdob; do not edit.

   Sampled-data {KIND_DESCRIPTIONS.get(cas.kind, cas.kind)} force controller for a
   tendon-sheath mechanism with a motor-shaft encoder: the speed estimator (the filtered
   backward difference of the encoder's angle, low-pass time constant
   {est.filter_time_constant_s!r} s) and the cascade (outer loop on the force error to a
   speed command, with the reference-rate feedforward;{dob_text} inner PI on the speed
   error to the voltage), as tsmdob's sampled-data loop runs them.{dob_float}
   Sample time T_s = {Ts!r} s; voltage limit +/-{cas.v_max_V!r} V; anti-windup
   {'on' if cas.anti_windup else 'off'}.

   Inputs, once every T_s: the reference (N), the distal force (N) and the motor pulley's
   angle theta_l (rad) as the encoder gives it, count * TSMDOB_ENCODER_RAD_PER_COUNT (the
   motor-shaft count over the gearbox; keep |theta_l| below about 100 rad in float, where
   one float step is still below a count).

{_ENCODER_USAGE}   tsmdob_reset(&st) clears the state (the next step is a first sample again: no previous
   angle or reference). tsmdob_speed_estimate(&st) is the last speed estimate (rad/s);
   tsmdob_d_hat(&st) is {d_hat_text}. No dynamic memory; C99.
*/
""" + _encoder_header_api(real, Ts, ctrl.encoder_resolution_rad,
                          f"{members}    tsmdob_real theta_prev, w_hat, r_prev, d_hat;\n    int started;\n", speed=True)
    consts = (f"static const tsmdob_real TS = {_lit(Ts, real)};\n"
              f"static const tsmdob_real EST_A = {_lit(a, real)};\n"
              f"static const tsmdob_real EST_B = {_lit(1.0 - a, real)};\n"
              f"static const tsmdob_real K_FF = {_lit(cas.feedforward, real)};\n")
    parts = {}
    f1_in = "force_N" if dev is None else "d_f"
    for tag, inp in (("CO", "e_f"), ("CI", "e_w"), ("F1", f1_in), ("F2", "w_ref")):
        if tag in blocks:  # the DOB's blocks, with poles near z = 1, in the delta form, compensated
            delta = tag in ("F1", "F2")
            c, o, u = _block_code(tag, blocks[tag], inp, real, delta=delta)
            consts += c
            parts[tag] = (o, _compensated_update(tag, sizes[tag], inp) if delta and sizes[tag] else u)
    g = dev[4] if dev is not None else 0.0
    if g:  # the DC gain the discretisation left to Q P_n^-1 (0 in exact arithmetic)
        consts += f"static const tsmdob_real F1_G = {_lit(g, real)};\n"
    decl = ["    tsmdob_real e_f = reference - force_N;", f"    tsmdob_real nx[{nmax}];", "    tsmdob_real acc;",
            "    tsmdob_real raw, w_ff, w_ref, e_w, CO_out, CI_out, u;", "    int i, j;"]
    if dob:
        decl.append("    tsmdob_real F1_out, F2_out, a, c2x;" if dev is None else
                    "    tsmdob_real F1_out, F2_out, a, c2x, d_f = force_N - s->f_prev;")
    if lim:
        decl.append("    tsmdob_real u_lin;")
        if aw:  # what the conditional integration reads
            decl.append("    int saturated, push;")
    body = "\n".join(decl) + "\n    (void)acc; (void)j;\n"
    body += ("    /* the speed estimator: filtered backward difference (0 on the first sample) */\n"
             "    raw = s->started ? (motor_angle_rad - s->theta_prev) / TS : (tsmdob_real)0;\n"
             "    s->theta_prev = motor_angle_rad;\n"
             "    s->w_hat = EST_A * s->w_hat + EST_B * raw;\n"
             "    /* the outer loop and the reference-rate feedforward (0 on the first sample) */\n"
             "    w_ff = K_FF * (reference - (s->started ? s->r_prev : reference)) / TS;\n")
    body += parts["CO"][0] + "    CO_out += CO_D * e_f;\n    w_ref = CO_out + w_ff;\n"
    if dob:  # omega_ref = omega_c - d_hat(omega_ref), solved for omega_ref
        body += ("    /* the DOB: Q P_n^-1 on the force, Q on the speed command */\n" + parts["F1"][0] + parts["F2"][0]
                 + ("    a = F1_out + F1_D * force_N;\n" if dev is None else
                    "    a = F1_out + F1_D * d_f" + (" + F1_G * s->f_prev" if g else "") + ";\n")
                 + "    c2x = F2_out;\n"
                 "    w_ref = (w_ref - a + c2x) / ((tsmdob_real)1 - F2_D);\n"
                 "    s->d_hat = a - c2x - F2_D * w_ref;\n")
    body += "    /* the inner loop */\n    e_w = w_ref - s->w_hat;\n"
    body += parts["CI"][0] + "    CI_out += CI_D * e_w;\n"
    if lim:
        vmax = _lit(cas.v_max_V, real)
        body += (f"    u_lin = CI_out;\n    u = u_lin;\n    if (u > {vmax}) u = {vmax};\n"
                 f"    if (u < -{vmax}) u = -{vmax};\n" + ("    saturated = (u != u_lin);\n" if aw else ""))
    else:
        body += "    u = CI_out;\n"

    def indent(code):
        return code.replace("\n    ", "\n        ").replace("    for", "        for", 1)

    if aw:  # conditional integration of each loop's integrator
        body += ("    push = SIGN(u_lin - u);\n"
                 "    if (!(saturated && SIGN(e_w) == push)) {\n" + indent(parts["CI"][1]) + "    }\n"
                 "    if (!(saturated && SIGN(e_f) == push)) {\n" + indent(parts["CO"][1]) + "    }\n")
    else:
        body += parts["CI"][1] + parts["CO"][1]
    if dob:
        body += parts["F1"][1] + parts["F2"][1]
    if dev is not None:
        body += "    s->f_prev = force_N;\n"
    body += "    s->r_prev = reference;\n    s->started = 1;\n"
    body += "    return u;\n" if dob else "    s->d_hat = (tsmdob_real)0;\n    return u;\n"
    source = _prelude(consts) + f"""
tsmdob_real tsmdob_speed_estimate(const tsmdob_state *s) {{ return s->w_hat; }}

tsmdob_real tsmdob_step(tsmdob_state *s, tsmdob_real reference, tsmdob_real force_N, tsmdob_real motor_angle_rad)
{{
{body}}}
"""
    if example_shaft is not None:
        Ad, Bd, g = example_shaft
    else:
        Ad, Bd, g = np.zeros((2, 2)), np.zeros(2), 0.0
    Ad, Bd = np.asarray(Ad, float), np.asarray(Bd, float)
    L = functools.partial(_lit, real=real)
    example = f"""/* {EXAMPLE}: runs a {reference!r} N step through the controller against the design
   model of the shaft on the tendon (J theta'' + c theta' + K_th theta = b u, F = g theta;
   tsmdob.control.cascade.reduced_shaft_model of the nominal plant, discretised exactly at
   T_s), its angle read by the encoder, and prints the voltages.
   Build: cc -std=c99 -O2 main.c tsmdob_controller.c -o example -lm */
#include <math.h>
#include <stdio.h>
#include "{HEADER}"

int main(void)
{{
    tsmdob_state st;
    double th = 0.0, w = 0.0, th_next, angle, res = (double)TSMDOB_ENCODER_RAD_PER_COUNT;
    const double a11 = {L(Ad[0, 0])}, a12 = {L(Ad[0, 1])}, a21 = {L(Ad[1, 0])}, a22 = {L(Ad[1, 1])};
    const double b1 = {L(Bd[0])}, b2 = {L(Bd[1])}, g = {L(g)};
    tsmdob_real u;
    int k;
    tsmdob_init(&st);
    printf("# k u_V w_hat_rad_per_s F_N  (step, voltage, speed estimate, force)\\n");
    for (k = 0; k < {steps}; ++k) {{
        angle = res > 0.0 ? res * floor(th / res) : th;
        u = tsmdob_step(&st, {L(reference)}, (tsmdob_real)(g * th), (tsmdob_real)angle);
        printf("%d %.9g %.9g %.9g\\n", k, (double)u, (double)tsmdob_speed_estimate(&st), g * th);
        th_next = a11 * th + a12 * w + b1 * (double)u;
        w = a21 * th + a22 * w + b2 * (double)u;
        th = th_next;
    }}
    return 0;
}}
"""
    return {HEADER: header, SOURCE: source, EXAMPLE: example}


#: how a controller that reads the encoder is called, in its header's comment
_ENCODER_USAGE = """       tsmdob_state st;
       tsmdob_init(&st);
       for (;;) {
           tsmdob_real u = tsmdob_step(&st, reference_N, force_N,
                                       (tsmdob_real)encoder_count * TSMDOB_ENCODER_RAD_PER_COUNT);
           apply_motor_voltage(u);        (held until the next sample)
       }
"""


def _encoder_header_api(real: str, Ts: float, resolution_rad: float, members: str, speed: bool) -> str:
    """The header's part every controller that reads the encoder shares: the defines, the
    state and the functions (``tsmdob_speed_estimate`` where it estimates a speed)."""
    speed_define = "#define TSMDOB_SPEED_ESTIMATE 1\n" if speed else ""
    speed_fn = "tsmdob_real tsmdob_speed_estimate(const tsmdob_state *s);\n" if speed else ""
    return f"""#ifndef TSMDOB_CONTROLLER_H
#define TSMDOB_CONTROLLER_H

#include <stddef.h>

typedef {real} tsmdob_real;

#define TSMDOB_SAMPLE_TIME_S {_lit(Ts, real)}
#define TSMDOB_ENCODER 1
{speed_define}#define TSMDOB_ENCODER_RAD_PER_COUNT {_lit(resolution_rad, real)}

typedef struct {{
{members}}} tsmdob_state;

void tsmdob_init(tsmdob_state *s);
void tsmdob_reset(tsmdob_state *s);
tsmdob_real tsmdob_step(tsmdob_state *s, tsmdob_real reference, tsmdob_real force_N, tsmdob_real motor_angle_rad);
{speed_fn}tsmdob_real tsmdob_d_hat(const tsmdob_state *s);
size_t tsmdob_state_size(void);

#endif
"""


def lqg_deviation_form(design) -> dict:
    """The constants of the LQG servo's C (:func:`render_lqg_c`), which steps it in deviation
    form, each state relative to what the measurements pin down, in the same map as
    :meth:`~tsmdob.control.lqg.LQGSampled.step`.

    In the design's own coordinates u = N_u r - K_x (x_hat - N_x r) - K_I x_I is a few volts
    made of terms of hundreds (K_x's angle entry is 1.6e5 V/rad on 0.005 rad, K_I x_I 120 V,
    N_u + K_x N_x 110 V/N on 5 N on rig_structures.toml), which float cannot hold: its
    rounding costs ~1e-5 of the largest abs(u) on each of them. So the C keeps
    ``x = x_p - G theta_prev`` (G = C_theta^T / (C_theta C_theta^T), so C_theta G = 1: the
    estimate relative to the last measured angle, a few counts) and, in place of x_I,
    ``z = K_x x_p + K_I x_I - C_R r_prev`` with C_R = N_u + K_x N_x (about -u). Then
    u = C_R (r - r_prev) - z - K_x M (y - C x_p), and the prediction is stepped in delta form
    from small terms only, x_p+ - x_p = (A - I) (x_hat - G theta) + (A - I) G theta + B u
    + M (y - C x_p), which is also z's step with K_x, + K_I T_s e - C_R (r - r_prev): only
    differences of the measurements and small states meet the large gains. (Held relative to
    the angle, the estimate still differs from it by the model's mismatch, 6e-4 rad at 8 N on
    rig_structures.toml; rounding that sum each sample would cost 1e-5 of abs(u) on a design
    with larger gains.) With x_p = x_I = r_prev = theta_prev = 0 the stored state is 0
    (``tsmdob_reset``'s memset).

    Returns
    -------
    dict
        ``G``, ``AG`` = (A - I) G, ``KM`` = K_x M, ``CG_F`` = C_F G and ``C_R``.
    """
    A, C = np.asarray(design.A, float), np.asarray(design.C, float)
    c_theta = C[1]
    G = c_theta / float(c_theta @ c_theta)
    return {"G": G, "AG": (A - np.eye(A.shape[0])) @ G, "KM": np.asarray(design.K_x, float) @ design.M,
            "CG_F": float(C[0] @ G), "C_R": float(design.N_u + design.K_x @ design.N_x)}


#: the branch state and r_eq of :meth:`~tsmdob.control.lqg.LQGSampled.reference_input` in C
BRANCH_C = """    /* the reference input on the capstan's branch, r_eq = r exp(-KAPPA q) with q = 1 - s the
       branch state's distance from the pulling branch (0 after reset), and its change
       dr = r_eq - r_eq_prev = (r - r_prev) g + r_prev g_prev expm1(-KAPPA dq) from small terms */
    d_in = reference - s->r_in_prev;
    dq = (tsmdob_real)0;
    if (d_in != (tsmdob_real)0) {
        sg = d_in > (tsmdob_real)0 ? (tsmdob_real)1 : (tsmdob_real)-1;
        dq = (s->q_branch - (tsmdob_real)1 + sg) * EXPM1(-FABS(d_in) / TRANSITION);
    }
    g_prev = EXP(-KAPPA * s->q_branch);
    g = g_prev * EXP(-KAPPA * dq);
    dr = d_in * g + s->r_in_prev * g_prev * EXPM1(-KAPPA * dq);
    s->q_branch += dq;
    s->r_in_prev = reference;
"""


def render_lqg_c(ctrl: LQGSampled, *, real: str = "double", reference: float = 5.0,
                 steps: int = 50) -> dict[str, str]:
    """The C99 files of the LQG servo (:class:`~tsmdob.control.lqg.LQGSampled`): the
    current estimator on the force and the encoder's angle, the state feedback with the
    reference input, the integrator with its anti-windup, and the prediction, in one
    ``tsmdob_step(s, reference, force_N, motor_angle_rad)``: the same map as
    :meth:`LQGSampled.step`, stepped in the deviation form of :func:`lqg_deviation_form` (which
    float needs: the design's own coordinates cancel hundreds of volts to a few), the design's
    matrices fixed at export. The example main runs against the design model itself (its ZOH
    matrices), its angle read by the encoder. With the capstan's branch in the reference input
    (``ctrl.capstan_exponent`` > 0) the branch state is kept as q = 1 - s (0 after reset, the
    pulling branch) and the change of r_eq is formed from small terms (:data:`BRANCH_C`); with
    0 the C is the plain servo's, unchanged. With the integrator's dead zone
    (``ctrl.integral_deadband_N`` > 0) the force error the integrator takes is set to 0 where
    its magnitude is at most the band (``DEADBAND``); with 0 there is no such line."""
    if real not in ("double", "float"):
        raise ValueError(f"real must be 'double' or 'float', got {real!r}")
    d = ctrl.design
    n = d.A.shape[0]
    Ts = d.sample_time_s
    lim = math.isfinite(ctrl.v_max_V)
    aw = ctrl.anti_windup and lim
    kappa = float(getattr(ctrl, "capstan_exponent", 0.0))
    branch_state = ", q_branch, r_in_prev" if kappa > 0.0 else ""
    branch_vars = "    tsmdob_real d_in, dq, sg, g, g_prev;\n" if kappa > 0.0 else ""
    dr_line = "" if kappa > 0.0 else "    dr = reference - s->r_prev;\n"
    suffix = "f" if real == "float" else ""
    deadband = float(ctrl.integral_deadband_N)
    branch_c = ""
    if kappa > 0.0:
        branch_c = (BRANCH_C.replace("EXPM1", f"expm1{suffix}").replace("EXP", f"exp{suffix}")
                    .replace("FABS", f"fabs{suffix}"))
    branch_doc = (f"""
   The reference input is on the capstan's branch: r_eq = r exp({kappa!r} (s - 1)), the branch
   state s stepped by s = sg - (sg - s) exp(-abs(dr) / {ctrl.transition_N!r}) on each change dr
   of the reference (sg its sign; s = +1, the pulling branch, and a reference of 0 after reset;
   stored as q = 1 - s), in place of r in N_u r and N_x r (and r_prev); the integrator acts on
   r - force.
""" if kappa > 0.0 else "") + (f"""
   The integrator holds on a sample where abs(r - force) <= {deadband!r} N (its dead zone, against
   hunting at the tendon's stick) and integrates r - force otherwise.
""" if deadband > 0.0 else "")
    header = f"""/* {HEADER}: generated by tsmdob; do not edit.

   Sampled-data {KIND_DESCRIPTIONS["lqg"]} force controller for a tendon-sheath mechanism
   with a motor-shaft encoder, as tsmdob's sampled-data loop runs it: the current estimator
   x_hat = x_p + M (y - C x_p) on y = (force, angle), u = N_u r - K_x (x_hat - N_x r) - K_I x_I,
   the integral x_I of the force error (held while the voltage saturates and the error pushes
   further), and the prediction x_p = A x_hat + B u. The design ({n} states of the nominal
   plant's modally truncated model, dlqr and dlqe) is fixed at export. It is stepped in
   deviation form, the same map: the state x = x_p - G theta_prev (the estimate relative to
   the last measured angle, C_theta G = 1) and z = K_x x_p + K_I x_I - (N_u + K_x N_x) r_prev
   in place of x_I, so u = C_R (r - r_prev) - z - K_x M (y - C x_p) with C_R = N_u + K_x N_x,
   and the prediction is stepped in delta form, x_p+ - x_p from small terms: in float no
   term of hundreds of volts cancels to the few of u (tsmdob.codegen.c.lqg_deviation_form).
   Sample time T_s = {Ts!r} s; voltage limit +/-{ctrl.v_max_V!r} V; anti-windup
   {'on' if ctrl.anti_windup else 'off'}.
{branch_doc}
   Inputs, once every T_s: the reference (N), the distal force (N) and the motor pulley's
   angle theta_l (rad) as the encoder gives it, count * TSMDOB_ENCODER_RAD_PER_COUNT.

{_ENCODER_USAGE}   tsmdob_reset(&st) clears the estimate and the integrator. tsmdob_d_hat(&st) is 0 (no
   disturbance observer). No dynamic memory; C99.
*/
""" + _encoder_header_api(real, Ts, ctrl.encoder_resolution_rad,
                          f"    tsmdob_real x[{n}], z, theta_prev, r_prev, d_hat{branch_state};\n", speed=False)
    f = lqg_deviation_form(d)
    consts = (_array("A_MINUS_I", d.A - np.eye(n), real) + _array("B", d.B[:, 0], real) + _array("C", d.C, real)
              + _array("M", d.M, real) + _array("K_X", d.K_x, real) + _array("G", f["G"], real)
              + _array("AG", f["AG"], real) + _array("KM", f["KM"], real)
              + f"static const tsmdob_real CG_F = {_lit(f['CG_F'], real)};\n"
              f"static const tsmdob_real C_R = {_lit(f['C_R'], real)};\n"
              + (f"static const tsmdob_real K_I = {_lit(d.K_I, real)};\n" if aw else "")
              + f"static const tsmdob_real K_I_TS = {_lit(d.K_I * Ts, real)};\n"
              + (f"static const tsmdob_real KAPPA = {_lit(kappa, real)};\n"
                 f"static const tsmdob_real TRANSITION = {_lit(ctrl.transition_N, real)};\n" if kappa > 0.0 else "")
              + (f"static const tsmdob_real DEADBAND = {_lit(deadband, real)};\n" if deadband > 0.0 else ""))
    zero = "(tsmdob_real)0"
    body = f"""    tsmdob_real dl[{n}], corr[{n}], h[{n}], inc, acc, d_theta, inn_f, inn_t, dr, e, u_lin, u;
{branch_vars}    int i, j;
{branch_c}    /* the prior relative to this sample's angle, dl = x_p - G theta (s->x = x_p - G theta_prev) */
    d_theta = motor_angle_rad - s->theta_prev;
    for (i = 0; i < {n}; ++i) dl[i] = s->x[i] - G[i] * d_theta;
    /* the innovation y - C x_p (C_theta G = 1: the angle's is -C_theta dl) */
    inn_f = force_N - CG_F * motor_angle_rad;
    inn_t = {zero};
    for (j = 0; j < {n}; ++j) {{
        inn_f -= C[j] * dl[j];
        inn_t -= C[{n} + j] * dl[j];
    }}
    /* the current estimate relative to the angle, h = x_hat - G theta = dl + M (y - C x_p) */
    for (i = 0; i < {n}; ++i) {{
        corr[i] = M[i * 2] * inn_f + M[i * 2 + 1] * inn_t;
        h[i] = dl[i] + corr[i];
    }}
    /* u = N_u r - K_x (x_hat - N_x r) - K_I x_I = C_R (r - r_prev) - z - K_x M (y - C x_p) */
{dr_line}    u_lin = (C_R * dr - s->z) - (KM[0] * inn_f + KM[1] * inn_t);
    u = u_lin;
"""
    if lim:
        vmax = _lit(ctrl.v_max_V, real)
        body += f"    if (u > {vmax}) u = {vmax};\n    if (u < -{vmax}) u = -{vmax};\n"
    body += f"""    /* the prediction x_p+ = A x_hat + B u in delta form, from small terms only:
       inc = x_p+ - x_p = (A - I) h + (A - I) G theta + B u + M (y - C x_p), then
       s->x += inc - G (theta - theta_prev); and z's step K_x inc + K_I T_s e - C_R (r - r_prev) */
    acc = {zero};
    for (i = 0; i < {n}; ++i) {{
        inc = AG[i] * motor_angle_rad + B[i] * u;
        for (j = 0; j < {n}; ++j) inc += A_MINUS_I[i * {n} + j] * h[j];
        inc += corr[i];
        acc += K_X[i] * inc;
        s->x[i] += inc - G[i] * d_theta;
    }}
    e = reference - force_N;
"""
    if deadband > 0.0:
        body += f"    if (fabs{suffix}(e) <= DEADBAND) e = {zero};\n"
    if aw:  # hold x_I where the voltage saturates and its next step (-K_I T_s e in u) pushes further
        body += "    if (!(u != u_lin && SIGN(-K_I * e) == SIGN(u_lin - u))) acc += K_I_TS * e;\n"
    else:
        body += "    acc += K_I_TS * e;\n"
    body += f"""    s->z += acc - C_R * dr;
    s->theta_prev = motor_angle_rad;
    s->r_prev = reference;
    s->d_hat = {zero};
    return u;
"""
    source = _prelude(consts) + f"""
tsmdob_real tsmdob_step(tsmdob_state *s, tsmdob_real reference, tsmdob_real force_N, tsmdob_real motor_angle_rad)
{{
{body}}}
"""
    L = functools.partial(_lit, real=real)
    rows = ",\n        ".join("{" + ", ".join(L(x) for x in row) + "}" for row in d.A)
    crow = ",\n        ".join("{" + ", ".join(L(x) for x in row) + "}" for row in d.C)
    example = f"""/* {EXAMPLE}: runs a {reference!r} N step through the controller against its own design
   model (the nominal plant's truncated model, ZOH at T_s: x+ = A x + B u, F = C_F x,
   theta_l = C_theta x), its angle read by the encoder, and prints the voltages.
   Build: cc -std=c99 -O2 main.c tsmdob_controller.c -o example -lm */
#include <math.h>
#include <stdio.h>
#include "{HEADER}"

int main(void)
{{
    static const double A[{n}][{n}] = {{
        {rows}}};
    static const double B[{n}] = {{{", ".join(L(x) for x in d.B[:, 0])}}};
    static const double C[2][{n}] = {{
        {crow}}};
    double x[{n}] = {{0.0}}, nx[{n}], F, th, angle, res = (double)TSMDOB_ENCODER_RAD_PER_COUNT;
    tsmdob_state st;
    tsmdob_real u;
    int i, j, k;
    tsmdob_init(&st);
    printf("# k u_V F_N theta_rad  (step, voltage, force, motor pulley angle)\\n");
    for (k = 0; k < {steps}; ++k) {{
        F = 0.0;
        th = 0.0;
        for (j = 0; j < {n}; ++j) {{ F += C[0][j] * x[j]; th += C[1][j] * x[j]; }}
        angle = res > 0.0 ? res * floor(th / res) : th;
        u = tsmdob_step(&st, {L(reference)}, (tsmdob_real)F, (tsmdob_real)angle);
        printf("%d %.9g %.9g %.9g\\n", k, (double)u, F, th);
        for (i = 0; i < {n}; ++i) {{
            nx[i] = B[i] * (double)u;
            for (j = 0; j < {n}; ++j) nx[i] += A[i][j] * x[j];
        }}
        for (i = 0; i < {n}; ++i) x[i] = nx[i];
    }}
    return 0;
}}
"""
    return {HEADER: header, SOURCE: source, EXAMPLE: example}


def export_c(ctrl: DiscreteController, out_dir, *, real: str = "double", nominal=None,
             overwrite: bool = False) -> list[Path]:
    """Write the C99 files of :func:`render_c` to ``out_dir``.

    The files are written into a temporary folder and moved into place together
    (:mod:`tsmdob.outputs`).

    Parameters
    ----------
    ctrl : DiscreteController
        The discrete controller to export.
    out_dir : str or path-like or tsmdob.outputs.OutputFolder
        The folder (created if needed; refused if it holds another run's outputs, unless
        ``overwrite``).
    real : {"double", "float"}, default "double"
        The C type of ``tsmdob_real``.
    nominal : TSMParams, optional
        If given, the example main runs against the nominal first-order plant (17),
        discretised exactly at the controller's sample time.
    overwrite : bool, default False
        Replace another run's outputs in ``out_dir``.

    Returns
    -------
    list of pathlib.Path
        The files written.

    Raises
    ------
    ValueError
        If ``real`` is neither ``"double"`` nor ``"float"``, or ``out_dir`` is refused.

    Examples
    --------
    >>> import tempfile
    >>> from tsmdob.params import load_preset
    >>> from tsmdob.control.discrete import DiscreteController, SampledSettings
    >>> nom = load_preset("lee2025-nominal")
    >>> ctrl = DiscreteController.build("pi_dob", SampledSettings(), nom, nom)
    >>> len(export_c(ctrl, tempfile.mkdtemp(), nominal=nom))
    3
    """
    plant = None  # the LQG servo's example runs against its own design model
    if nominal is not None and isinstance(ctrl, EncoderCascade):
        plant = shaft_example(nominal, ctrl.sample_time_s)
    elif nominal is not None and not isinstance(ctrl, LQGSampled):
        a0, a1, b0 = nominal.alpha0, nominal.alpha1, nominal.beta0
        ad = math.exp(-a0 / a1 * ctrl.sample_time_s)
        plant = (ad, b0 / a0 * (1.0 - ad))
    files = render_c(ctrl, real=real, example_plant=plant)
    with staged(out_dir, option="out_dir", overwrite=overwrite, command="export-c") as out:
        for fname, text in files.items():
            (out.path / fname).write_text(text)
    return out.files
