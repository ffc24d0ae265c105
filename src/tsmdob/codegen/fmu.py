"""An FMI 2.0 co-simulation FMU of a sampled-data controller: the C99 export (double
precision) behind the FMI 2.0 C interface, with its sources and a Linux x86-64 binary.

Why FMI 2.0 and not 3.0: Simulink's FMU Import block, OpenModelica and Dymola have
imported 2.0 co-simulation FMUs for years, and many versions in use at rigs import only
2.0; for a fixed-step sampled controller with two inputs and two outputs 3.0 adds nothing
it needs (clocks would describe the sampling, but few importers run them yet).

The FMU (``modelIdentifier`` ``tsmdob_<kind>``): inputs ``reference_N`` and
``measurement_N``; outputs ``voltage_V`` and ``d_hat_V``. A controller that reads the
motor's encoder (``cascade_pi`` and ``cascade_pi_dob``, exported with their speed
estimator, and ``lqg``; :func:`tsmdob.codegen.c.export_form`) has an input for each raw
measurement instead, ``force_N`` and ``motor_angle_rad`` (the encoder's angle of the motor
pulley), and the cascades the output ``speed_estimate_rad_per_s`` besides
(:data:`ENCODER_VARIABLES`). The cascades' gains (and the DOB's tau) are FMU parameters;
the LQG servo's design is fixed at export. **Sampling:** the controller
samples at t_start + k T_s. A sample instant t_k is taken with the inputs given at t_k:
when the outputs are read after the inputs were set at t_k (a Gauss-Seidel master: set
y(t_k), read u[k], step the plant), or else at the start of ``fmi2DoStep(t_k, h)``.
Instants strictly inside a communication step use the inputs held from its start. So
with ``h = T_s`` a master that reads the outputs after each ``fmi2DoStep`` (fmpy's
``simulate_fmu``) records u[k] at t_(k+1): the command held since t_k.
"""

from __future__ import annotations

import hashlib
import shutil
import subprocess
import tempfile
import uuid
import zipfile
from pathlib import Path
from xml.sax.saxutils import escape

from ..control.cascade import EncoderCascade
from ..control.discrete import DiscreteController
from .c import HEADER, KIND_DESCRIPTIONS, SOURCE, reads_encoder, render_c
from .plant_c import PLANT_HEADER, PLANT_SOURCE, describe_plant, render_plant_c
from .tunable_c import TUNABLE_HEADER, TUNABLE_SOURCE, TunableCascade, TunableController, render_tunable_c

__all__ = ["render_fmu", "build_fmu", "fmu_variables", "ENCODER_VARIABLES",
           "render_plant_fmu", "build_plant_fmu", "FMI_VERSION", "VARIABLES",
           "PLANT_VARIABLES", "PLANT_CURRENT_VARIABLES", "PARAMETER_REFERENCES"]

FMI_VERSION = "2.0"
#: (name, value reference, causality, description)
VARIABLES = (("reference_N", 0, "input", "force reference r, N"),
             ("measurement_N", 1, "input", "measured force y, N"),
             ("voltage_V", 2, "output", "motor voltage u, held between samples, V"),
             ("d_hat_V", 3, "output", "disturbance estimate of the last sample, V"))
#: the variables of a controller that reads the motor's encoder (its C has ``TSMDOB_ENCODER``)
ENCODER_VARIABLES = (("reference_N", 0, "input", "force reference r, N"),
                     ("force_N", 1, "input", "measured distal force F_ext, N"),
                     ("motor_angle_rad", 9, "input", "motor pulley angle theta_l as the motor-shaft encoder reads it "
                      "(count x 2 pi / (counts per revolution x gear ratio)), rad"),
                     ("voltage_V", 2, "output", "motor voltage u, held between samples, V"),
                     ("d_hat_V", 3, "output", "disturbance estimate of the last sample (0: no DOB), V; for "
                      "cascade_pi_dob the DOB's estimate in rad/s of speed command"),
                     ("speed_estimate_rad_per_s", 10, "output", "the speed estimated from the encoder at the last "
                      "sample, rad/s"))
WRAPPER = "fmu.c"


def fmu_variables(ctrl) -> tuple:
    """The controller FMU's variables (name, value reference, causality, description):
    :data:`VARIABLES`, or for a controller that reads the encoder :data:`ENCODER_VARIABLES`
    (the LQG servo without ``speed_estimate_rad_per_s``: it estimates no speed of its own)."""
    if isinstance(ctrl, EncoderCascade):
        return ENCODER_VARIABLES
    if reads_encoder(ctrl):
        return tuple(var for var in ENCODER_VARIABLES if var[0] != "speed_estimate_rad_per_s")
    return VARIABLES

#: the FMI 2.0 C types and the includes every wrapper starts with (then its own header)
_PREAMBLE = r"""#include <stdlib.h>
#include <string.h>

typedef void *fmi2Component;
typedef void *fmi2ComponentEnvironment;
typedef void *fmi2FMUstate;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Integer;
typedef int fmi2Boolean;
typedef char fmi2Char;
typedef const fmi2Char *fmi2String;
typedef char fmi2Byte;
typedef enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending } fmi2Status;
typedef enum { fmi2ModelExchange, fmi2CoSimulation } fmi2Type;
typedef enum { fmi2DoStepStatus, fmi2PendingStatus, fmi2LastSuccessfulTime, fmi2Terminated } fmi2StatusKind;
typedef struct {
    void (*logger)(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String, ...);
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(fmi2ComponentEnvironment, fmi2Status);
    fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

#define EXPORT __attribute__((visibility("default")))
#define GUID "@GUID@"
"""

#: the FMI functions both wrappers implement alike (each instance has a ``time``)
_COMMON = r"""/* the functions every tsmdob FMU implements alike */
EXPORT const char *fmi2GetTypesPlatform(void) { return "default"; }
EXPORT const char *fmi2GetVersion(void) { return "2.0"; }
EXPORT fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[])
{ (void)c; (void)on; (void)n; (void)cat; return fmi2OK; }

EXPORT void fmi2FreeInstance(fmi2Component c) { free(c); }

EXPORT fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tol_defined, fmi2Real tol, fmi2Real start,
                                      fmi2Boolean stop_defined, fmi2Real stop)
{
    instance *s = (instance *)c;
    (void)tol_defined; (void)tol; (void)stop_defined; (void)stop;
    s->start = start;
    s->time = start;
    return fmi2OK;
}

EXPORT fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }

#define NONE_GET(T, name) EXPORT fmi2Status name(fmi2Component c, const fmi2ValueReference vr[], size_t n, T v[]) \
    { (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK; }
#define NONE_SET(T, name) EXPORT fmi2Status name(fmi2Component c, const fmi2ValueReference vr[], size_t n, \
    const T v[]) { (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK; }
NONE_GET(fmi2Integer, fmi2GetInteger)
NONE_GET(fmi2Boolean, fmi2GetBoolean)
NONE_GET(fmi2String, fmi2GetString)
NONE_SET(fmi2Integer, fmi2SetInteger)
NONE_SET(fmi2Boolean, fmi2SetBoolean)
NONE_SET(fmi2String, fmi2SetString)

EXPORT fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)c; (void)s; return fmi2Error; }
EXPORT fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) { (void)c; (void)s; return fmi2Error; }
EXPORT fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)c; (void)s; return fmi2Error; }
EXPORT fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n)
{ (void)c; (void)s; (void)n; return fmi2Error; }
EXPORT fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n)
{ (void)c; (void)s; (void)b; (void)n; return fmi2Error; }
EXPORT fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *s)
{ (void)c; (void)s; (void)b; (void)n; return fmi2Error; }
EXPORT fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                               const fmi2ValueReference z[], size_t nz, const fmi2Real dv[],
                                               fmi2Real dz[])
{ (void)c; (void)u; (void)nu; (void)z; (void)nz; (void)dv; (void)dz; return fmi2Error; }
EXPORT fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                              const fmi2Integer order[], const fmi2Real v[])
{ (void)c; (void)vr; (void)n; (void)order; (void)v; return fmi2Error; }
EXPORT fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                               const fmi2Integer order[], fmi2Real v[])
{ (void)c; (void)vr; (void)n; (void)order; (void)v; return fmi2Error; }
EXPORT fmi2Status fmi2CancelStep(fmi2Component c) { (void)c; return fmi2Error; }
EXPORT fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind k, fmi2Status *v)
{ (void)c; (void)k; *v = fmi2OK; return fmi2OK; }
EXPORT fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real *v)
{ instance *s = (instance *)c; if (k != fmi2LastSuccessfulTime) return fmi2Discard; *v = s->time; return fmi2OK; }
EXPORT fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind k, fmi2Integer *v)
{ (void)c; (void)k; (void)v; return fmi2Discard; }
EXPORT fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v)
{ (void)c; if (k != fmi2Terminated) return fmi2Discard; *v = 0; return fmi2OK; }
EXPORT fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind k, fmi2String *v)
{ (void)c; (void)k; (void)v; return fmi2Discard; }
"""

_CONTROLLER_C = r"""/* fmu.c: generated by tsmdob; do not edit. The FMI 2.0 co-simulation interface of
   the controller in @CSOURCE@ (see that header). */
@PREAMBLE@#include "@CHEADER@"

#define TS ((double)TSMDOB_SAMPLE_TIME_S)
#define EPS (1e-9 * TS)

typedef struct {
    tsmdob_state st;
    double start, time, r, y, u, d, theta, w;
    long k_next;        /* the next sample instant is start + k_next * T_s */
    int inputs_set;     /* inputs given since the last fmi2DoStep */
#ifdef TSMDOB_TUNABLE
    tsmdob_gains g;     /* the parameters, applied by fmi2ExitInitializationMode */
    int initialized;
    const fmi2CallbackFunctions *cb;
    char name[64];
#endif
} instance;

@GAINS@/* take the sample instants up to t (inclusive) or before it (not inclusive) */
static void sample_due(instance *c, double t, int inclusive)
{
    for (;;) {
        double tk = c->start + (double)c->k_next * TS;
        if (inclusive ? tk > t + EPS : tk >= t - EPS) break;
#ifdef TSMDOB_ENCODER
        c->u = (double)tsmdob_step(&c->st, (tsmdob_real)c->r, (tsmdob_real)c->y, (tsmdob_real)c->theta);
#ifdef TSMDOB_SPEED_ESTIMATE
        c->w = (double)tsmdob_speed_estimate(&c->st);
#endif
#else
        c->u = (double)tsmdob_step(&c->st, (tsmdob_real)c->r, (tsmdob_real)c->y);
#endif
        c->d = (double)tsmdob_d_hat(&c->st);
        c->k_next++;
    }
}

static void clear(instance *c)
{
    tsmdob_reset(&c->st);
    c->time = c->start;
    c->r = c->y = c->u = c->d = c->theta = c->w = 0.0;
    c->k_next = 0;
    c->inputs_set = 0;
}

EXPORT fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String resources,
                                     const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                                     fmi2Boolean logging)
{
    instance *c;
    (void)name; (void)resources; (void)functions; (void)visible; (void)logging;
    if (type != fmi2CoSimulation || guid == NULL || strcmp(guid, GUID) != 0) return NULL;
    c = (instance *)calloc(1, sizeof *c);
    if (c != NULL) {
#ifdef TSMDOB_TUNABLE
        c->cb = functions;
        if (name != NULL) strncpy(c->name, name, sizeof c->name - 1);
        tsmdob_default_gains(&c->g);
#endif
        tsmdob_init(&c->st);
        clear(c);
    }
    return c;
}

#ifdef TSMDOB_TUNABLE
EXPORT fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    instance *s = (instance *)c;
    const char *why = "";
    if (tsmdob_tune(&s->st, &s->g, &why) != 0) {
        if (s->cb != NULL && s->cb->logger != NULL)
            s->cb->logger(s->cb->componentEnvironment, s->name, fmi2Error, "error", "%s", why);
        return fmi2Error;
    }
    s->initialized = 1;
    clear(s);
    return fmi2OK;
}
EXPORT fmi2Status fmi2Reset(fmi2Component c)
{
    instance *s = (instance *)c;
    tsmdob_default_gains(&s->g);
    tsmdob_init(&s->st);
    s->initialized = 0;
    clear(s);
    return fmi2OK;
}
#else
EXPORT fmi2Status fmi2ExitInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }
EXPORT fmi2Status fmi2Reset(fmi2Component c) { clear((instance *)c); return fmi2OK; }
#endif
EXPORT fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }

EXPORT fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real value[])
{
    instance *s = (instance *)c;
    size_t i;
    if (s->inputs_set) sample_due(s, s->time, 1);
    for (i = 0; i < n; ++i) {
        switch (vr[i]) {
        case 0: value[i] = s->r; break;
        case 1: value[i] = s->y; break;
        case 2: value[i] = s->u; break;
        case 3: value[i] = s->d; break;
#ifdef TSMDOB_ENCODER
        case 9: value[i] = s->theta; break;
#endif
#ifdef TSMDOB_SPEED_ESTIMATE
        case 10: value[i] = s->w; break;
#endif
        default:
#ifdef TSMDOB_TUNABLE
            if (gain_of(&s->g, vr[i]) != NULL) { value[i] = *gain_of(&s->g, vr[i]); break; }
#endif
            return fmi2Error;
        }
    }
    return fmi2OK;
}

EXPORT fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real value[])
{
    instance *s = (instance *)c;
    size_t i;
    for (i = 0; i < n; ++i) {
        if (vr[i] == 0) s->r = value[i];
        else if (vr[i] == 1) s->y = value[i];
#ifdef TSMDOB_ENCODER
        else if (vr[i] == 9) s->theta = value[i];
#endif
#ifdef TSMDOB_TUNABLE
        else if (gain_of(&s->g, vr[i]) != NULL && !s->initialized) {  /* fixed parameters: before initialisation */
            *gain_of(&s->g, vr[i]) = value[i];
            continue;
        }
#endif
        else return fmi2Error;
        s->inputs_set = 1;
    }
    return fmi2OK;
}

EXPORT fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_prior)
{
    instance *s = (instance *)c;
    (void)no_prior;
    if (h < 0.0) return fmi2Error;
    s->time = t;
    sample_due(s, t, 1);           /* the instants up to t, with the inputs given at t */
    s->time = t + h;
    sample_due(s, s->time, 0);     /* those inside the step, with the inputs held */
    s->inputs_set = 0;
    return fmi2OK;
}

@COMMON@"""


_PLANT_C = r"""/* fmu.c: generated by tsmdob; do not edit. The FMI 2.0 co-simulation interface of
   the plant in tsmdob_plant.c (see that header). */
@PREAMBLE@#include <math.h>
#include <stdio.h>
#include "tsmdob_plant.h"

#define H ((double)TSMDOB_PLANT_STEP_S)
@DRIVE@
typedef struct {
    tsmdob_plant p;
    double start, time, volts, hold;
    double x_amp, v_amp;  /* a current-mode drive: the amplifier's integrator and its last voltage */
    int status;         /* the plant's status (0: fine); after a failure every step fails */
    const fmi2CallbackFunctions *cb;
    char name[64];
} instance;

static void fail(instance *s, const char *what)
{
    if (s->cb != NULL && s->cb->logger != NULL)
        s->cb->logger(s->cb->componentEnvironment, s->name, fmi2Error, "error", "%s", what);
}

static void clear(instance *s)
{
    tsmdob_plant_init(&s->p);
    s->time = s->start;
    s->volts = 0.0;
    s->x_amp = s->v_amp = 0.0;
    s->status = 0;
}

#if CURRENT_DRIVE
/* tsmdob.control.amplifier.CurrentAmplifier.step: the PI current loop, once per AMP_TA */
static double amplifier(instance *s, double i_cmd, double i_meas)
{
    double e = i_cmd - i_meas, v_lin = AMP_KP * e + s->x_amp, out = v_lin;
    if (out > AMP_VMAX) out = AMP_VMAX;
    if (out < -AMP_VMAX) out = -AMP_VMAX;
    if (!(out != v_lin && copysign(1.0, e) == copysign(1.0, v_lin - out))) s->x_amp += AMP_KI * AMP_TA * e;
    return out;
}
#endif

EXPORT fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String resources,
                                     const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                                     fmi2Boolean logging)
{
    instance *s;
    (void)resources; (void)visible; (void)logging;
    if (type != fmi2CoSimulation || guid == NULL || strcmp(guid, GUID) != 0) return NULL;
    s = (instance *)calloc(1, sizeof *s);
    if (s != NULL) {
        s->cb = functions;
        if (name != NULL) { strncpy(s->name, name, sizeof s->name - 1); }
        s->hold = HOLD_DEFAULT;
        clear(s);
    }
    return s;
}

EXPORT fmi2Status fmi2ExitInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }
EXPORT fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }
EXPORT fmi2Status fmi2Reset(fmi2Component c)
{ instance *s = (instance *)c; s->hold = HOLD_DEFAULT; clear(s); return fmi2OK; }

EXPORT fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real value[])
{
    instance *s = (instance *)c;
    size_t i;
    for (i = 0; i < n; ++i) {
        switch (vr[i]) {
        case 0: value[i] = s->volts; break;
        case 1: value[i] = tsmdob_plant_force(&s->p); break;
        case 2: value[i] = tsmdob_plant_motor_angle(&s->p); break;
        case 3: value[i] = tsmdob_plant_motor_speed(&s->p); break;
        case 4: value[i] = s->p.i_a; break;
        case 5: value[i] = tsmdob_plant_tension_in(&s->p); break;
        case 6: value[i] = s->hold; break;
#if CURRENT_DRIVE
        case 7: value[i] = s->v_amp; break;
#endif
        default: return fmi2Error;
        }
    }
    return fmi2OK;
}

EXPORT fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real value[])
{
    instance *s = (instance *)c;
    size_t i;
    for (i = 0; i < n; ++i) {
        if (vr[i] == 0) s->volts = value[i];
        else if (vr[i] == 6) s->hold = value[i];
        else return fmi2Error;
    }
    return fmi2OK;
}

EXPORT fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_prior)
{
    instance *s = (instance *)c;
    double n_real = h / H;
    long n = (long)floor(n_real + 0.5);
    char msg[200];
    (void)no_prior;
    if (s->status != 0) { fail(s, "the plant failed at an earlier step"); return fmi2Error; }
    if (h < 0.0 || fabs((double)n * H - h) > 1e-6 * H) {
        snprintf(msg, sizeof msg, "communication step %.17g s must be a whole number of the plant's steps of "
                 "%.17g s", h, H);
        fail(s, msg);
        return fmi2Error;
    }
#if CURRENT_DRIVE
    if (n % AMP_STEPS != 0) {
        snprintf(msg, sizeof msg, "communication step %.17g s must be a whole number of the current loop's periods "
                 "of %.17g s", h, AMP_TA);
        fail(s, msg);
        return fmi2Error;
    }
    {
        /* the current command, clipped at the drive's limit, is held; the amplifier makes the voltage */
        double i_cmd = s->volts;
        long j;
        if (i_cmd > I_LIMIT) i_cmd = I_LIMIT;
        if (i_cmd < -I_LIMIT) i_cmd = -I_LIMIT;
        for (j = 0; j < n / AMP_STEPS && s->status == 0; ++j) {
            s->v_amp = amplifier(s, i_cmd + s->hold, s->p.i_a);
            s->status = tsmdob_plant_advance(&s->p, s->v_amp, AMP_STEPS);
        }
    }
#else
    s->status = tsmdob_plant_advance(&s->p, s->volts + s->hold, n);
#endif
    s->time = t + h;
    if (s->status != 0) {
        snprintf(msg, sizeof msg, "the plant failed in the step from t = %.9g s: %s", t,
                 tsmdob_plant_message(s->status));
        fail(s, msg);
        return fmi2Error;
    }
    return fmi2OK;
}

@COMMON@"""

#: the plant FMU's variables: (name, value reference, causality, description)
PLANT_VARIABLES = (("voltage_V", 0, "input", "motor voltage command, held over each communication step, V (the FMU "
                    "adds holding_voltage_V)"),
                   ("force_N", 1, "output", "the force at the distal end F_ext, N"),
                   ("motor_angle_rad", 2, "output", "motor pulley angle theta_l, rad (stall coupling: the tendon's "
                    "displacement at the pulley over its radius)"),
                   ("motor_speed_rad_per_s", 3, "output", "motor pulley rate, rad/s"),
                   ("current_A", 4, "output", "armature current i_a, A"),
                   ("tension_in_N", 5, "output", "tendon tension at the motor end T_in, N"),
                   ("holding_voltage_V", 6, "parameter", "voltage added to voltage_V that holds the pretension at "
                    "rest, V (R_a i_0 with tendon.pretension_hold = motor_bias)"))


#: the plant FMU's variables with a current-mode drive (``sampling.drive = "current"``): the
#: servo amplifier of :mod:`tsmdob.control.amplifier` is in the FMU
PLANT_CURRENT_VARIABLES = (("current_command_A", 0, "input", "current command i* to the servo amplifier, held over "
                            "each communication step and clipped at the drive's current limit, A (the FMU adds "
                            "holding_current_A)"),
                           *PLANT_VARIABLES[1:6],
                           ("voltage_V", 7, "output", "the amplifier's voltage over its last period, V"),
                           ("holding_current_A", 6, "parameter", "current added to current_command_A that holds the "
                            "pretension at rest, A (rho_l T_0 / (eta n_g K_t))"))


def _drive_defines(amplifier, current_limit_A: float, step_s: float) -> str:
    """The plant wrapper's drive: a voltage input, or the current amplifier's constants."""
    if amplifier is None:
        return "#define CURRENT_DRIVE 0\n#define HOLD_DEFAULT TSMDOB_PLANT_HOLDING_VOLTAGE_V\n"
    import math

    n = round(amplifier.sample_time_s / step_s)
    if n < 1 or not math.isclose(n * step_s, amplifier.sample_time_s, rel_tol=1e-9):
        raise ValueError(f"simulation.step_s must divide sampling.current_loop_sample_time_s "
                         f"({amplifier.sample_time_s:g} s) for the plant FMU, got {step_s:g} s")
    kp, ki = amplifier.gains

    def lit(x):
        return "HUGE_VAL" if math.isinf(x) else repr(float(x))

    return ("#define CURRENT_DRIVE 1\n#define HOLD_DEFAULT TSMDOB_PLANT_HOLDING_CURRENT_A\n"
            f"/* the servo amplifier (tsmdob.control.amplifier): PI current loop tuned on L_a = "
            f"{amplifier.inductance_H!r} H, R_a = {amplifier.resistance_ohm!r} ohm, {amplifier.bandwidth_Hz!r} Hz */\n"
            f"#define AMP_KP {lit(kp)}\n#define AMP_KI {lit(ki)}\n#define AMP_TA {lit(amplifier.sample_time_s)}\n"
            f"#define AMP_STEPS {n}L\n#define AMP_VMAX {lit(amplifier.v_max_V)}\n"
            f"#define I_LIMIT {lit(current_limit_A)}\n")


def _variable_xml(name: str, vr: int, causality: str, text: str, start: float | None, variability: str) -> str:
    head = f'    <ScalarVariable name="{name}" valueReference="{vr}" causality="{causality}" '
    if causality == "input":
        return (head + f'variability="continuous" description="{escape(text)}">\n'
                f'      <Real start="{start if start is not None else 0.0!r}"/>\n    </ScalarVariable>')
    if causality == "parameter":
        return (head + f'variability="fixed" initial="exact" description="{escape(text)}">\n'
                f'      <Real start="{start!r}"/>\n    </ScalarVariable>')
    return (head + f'variability="{variability}" initial="calculated" description="{escape(text)}">\n'
            "      <Real/>\n    </ScalarVariable>")


def _model_description(ident: str, guid: str, version: str, text: str, variables, *, step_s: float,
                       feedthrough: bool, starts: dict | None = None, output_variability: str = "discrete",
                       sources=(WRAPPER,)) -> str:
    """modelDescription.xml of a co-simulation FMU; ``variables``: (name, vr, causality,
    description); outputs depend on the inputs directly if ``feedthrough``."""
    starts = starts or {}
    rows = [_variable_xml(name, vr, causality, desc, starts.get(name), output_variability)
            for name, vr, causality, desc in variables]
    outs = [i + 1 for i, var in enumerate(variables) if var[2] == "output"]
    ins = " ".join(str(i + 1) for i, var in enumerate(variables) if var[2] == "input") if feedthrough else ""
    kinds = " ".join("dependent" for var in variables if var[2] == "input") if feedthrough else ""
    kind_attr = f' dependenciesKind="{kinds}"' if kinds else ""
    unknowns = "\n".join(f'      <Unknown index="{i}" dependencies="{ins}"{kind_attr}/>' for i in outs)
    init = "\n".join(f'      <Unknown index="{i}" dependencies="{ins}"/>' for i in outs)
    files = "\n".join(f'      <File name="{f}"/>' for f in sources)
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="{ident}" guid="{guid}" description="{escape(text)}"
  generationTool="tsmdob {version}" variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="{ident}" canHandleVariableCommunicationStepSize="true"
    canInterpolateInputs="false" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true"
    canGetAndSetFMUstate="false" canSerializeFMUstate="false" providesDirectionalDerivative="false">
    <SourceFiles>
{files}
    </SourceFiles>
  </CoSimulation>
  <DefaultExperiment startTime="0.0" stepSize="{step_s!r}"/>
  <ModelVariables>
{chr(10).join(rows)}
  </ModelVariables>
  <ModelStructure>
    <Outputs>
{unknowns}
    </Outputs>
    <InitialUnknowns>
{init}
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
"""


def _guid(*texts: str) -> str:
    digest = hashlib.sha256("".join(texts).encode()).hexdigest()
    return "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, "tsmdob-fmu:" + digest)) + "}"


def _wrapper(template: str, guid: str, header: str = HEADER, source: str = SOURCE, gains: str = "") -> str:
    return (template.replace("@PREAMBLE@", _PREAMBLE).replace("@COMMON@", _COMMON).replace("@GUID@", guid)
            .replace("@CHEADER@", header).replace("@CSOURCE@", source).replace("@GAINS@", gains))


def _gain_lookup(tunable) -> str:
    """The wrapper's ``gain_of``: the field of ``tsmdob_gains`` behind each parameter's value reference."""
    if tunable is None:
        return ""
    cases = "".join(f"    case {PARAMETER_REFERENCES[name]}: return &g->{tunable.fields[name]};\n"
                    for name, _, _ in tunable.parameters)
    return ("/* the parameter of value reference vr, or NULL */\n"
            "static double *gain_of(tsmdob_gains *g, fmi2ValueReference vr)\n{\n    switch (vr) {\n"
            f"{cases}    default: return NULL;\n    }}\n}}\n\n")


#: the value references of the tunable controller's parameters (:mod:`tsmdob.codegen.tunable_c`)
PARAMETER_REFERENCES = {"k_P_V_per_N": 4, "k_I_V_per_Ns": 5, "tau_Q_s": 6, "reference_gain_V_per_N": 7, "v_max_V": 8,
                        # the cascade's (9 and 10 are its encoder input and speed output)
                        "k_Pf_rad_per_Ns": 11, "k_If_rad_per_Ns2": 12, "k_Pw_Vs_per_rad": 13, "k_Iw_V_per_rad": 14,
                        "k_ff_rad_per_N": 15, "tau_w_s": 16}


def render_fmu(ctrl: DiscreteController | EncoderCascade,
               tunable: TunableController | TunableCascade | None = None) -> dict[str, str]:
    """The FMU's text files (path inside the archive -> text): ``modelDescription.xml`` and
    ``sources/`` (the FMI wrapper and the double-precision C99 controller). With
    ``tunable`` (:func:`tsmdob.codegen.tunable_c.tunable_controller` of the same
    controller) its gains are FMU parameters (``causality="parameter"``, set before
    initialisation) and the C discretises the blocks with them; without, the C is the
    export of :mod:`tsmdob.codegen.c` with fixed coefficients."""
    from .. import __version__

    ident = f"tsmdob_{ctrl.kind}"
    if tunable is not None:
        files = render_tunable_c(tunable)
        header, source = TUNABLE_HEADER, TUNABLE_SOURCE
        params = tunable.parameters
    else:
        files = render_c(ctrl, real="double")
        header, source = HEADER, SOURCE
        params = ()
    guid = _guid(files[header], files[source], _CONTROLLER_C)
    describe = KIND_DESCRIPTIONS.get(ctrl.kind, ctrl.kind)
    if isinstance(ctrl, EncoderCascade):
        describe += (f", the speed estimator (filtered difference, tau_w = "
                     f"{ctrl.estimator.filter_time_constant_s!r} s) in it")
    elif reads_encoder(ctrl):
        describe += ", on the force and the encoder's angle, its design fixed at export"
    text = (f"sampled-data {describe} force controller of a tendon-sheath mechanism, "
            f"T_s = {ctrl.sample_time_s!r} s, voltage limit +/-{ctrl.v_max_V!r} V, "
            f"anti-windup {'on' if ctrl.anti_windup else 'off'} (tsmdob export-fmu)")
    variables = fmu_variables(ctrl) + tuple((name, PARAMETER_REFERENCES[name], "parameter", desc)
                                            for name, _, desc in params)
    md = _model_description(ident, guid, __version__, text, variables, step_s=ctrl.sample_time_s, feedthrough=True,
                            starts={name: float(x) for name, x, _ in params}, sources=(WRAPPER, source))
    wrapper = _wrapper(_CONTROLLER_C, guid, header, source, _gain_lookup(tunable))
    return {"modelDescription.xml": md, f"sources/{WRAPPER}": wrapper,
            f"sources/{header}": files[header], f"sources/{source}": files[source]}


def render_plant_fmu(model, step_s: float, sample_time_s: float | None = None, *, amplifier=None,
                     current_limit_A: float = float("inf"), ident: str = "tsmdob_plant") -> dict[str, str]:
    """The plant FMU's text files (:mod:`tsmdob.codegen.plant_c` behind the FMI 2.0
    co-simulation interface): the plant ``model`` (a :class:`~tsmdob.plant.PlantModel`)
    advanced at the fixed step ``step_s``; ``sample_time_s`` is the default
    experiment's communication step (default ``step_s``).

    With ``amplifier`` (a :class:`~tsmdob.control.amplifier.CurrentAmplifier`: a
    current-mode drive) the input is the current command, clipped at
    ``current_limit_A`` and followed by the amplifier's PI current loop once per its
    sample time (which ``step_s`` must divide), as :func:`tsmdob.sim.simulate_sampled` runs
    it (:data:`PLANT_CURRENT_VARIABLES`)."""
    from .. import __version__

    files = render_plant_c(model, step_s)
    drive = _drive_defines(amplifier, current_limit_A, step_s)
    guid = _guid(files[PLANT_HEADER], files[PLANT_SOURCE], _PLANT_C, drive)
    text = (f"segment plant of a tendon-sheath mechanism ({describe_plant(model)}), fixed-step implicit trapezoid "
            f"h = {step_s!r} s as tsmdob's engine (tsmdob export-fmu --what plant)")
    if amplifier is None:
        variables, starts = PLANT_VARIABLES, {"holding_voltage_V": float(model.holding_voltage())}
    else:
        variables, starts = PLANT_CURRENT_VARIABLES, {"holding_current_A": float(model.holding_current())}
        text += (f"; current-mode drive: the servo amplifier's PI current loop ({amplifier.bandwidth_Hz!r} Hz, every "
                 f"{amplifier.sample_time_s!r} s, supply +/-{amplifier.v_max_V!r} V, current limit "
                 f"+/-{current_limit_A!r} A)")
    md = _model_description(ident, guid, __version__, text, variables,
                            step_s=sample_time_s if sample_time_s is not None else step_s, feedthrough=False,
                            starts=starts, output_variability="continuous", sources=(WRAPPER, PLANT_SOURCE))
    return {"modelDescription.xml": md, f"sources/{WRAPPER}": _wrapper(_PLANT_C, guid).replace("@DRIVE@", drive),
            f"sources/{PLANT_HEADER}": files[PLANT_HEADER], f"sources/{PLANT_SOURCE}": files[PLANT_SOURCE]}


def _compiler(cc: str | None) -> str:
    exe = shutil.which(cc or "cc") or (None if cc else shutil.which("gcc"))
    if exe is None:
        raise ValueError(f"export-fmu needs a C compiler for the Linux binary: {cc or 'cc'} not found on PATH; "
                         "Debian: apt-get install gcc")
    return exe


def _pack(files: dict[str, str], ident: str, sources: tuple, path, cc: str | None) -> Path:
    exe = _compiler(cc)
    path = Path(path)
    with tempfile.TemporaryDirectory(prefix="tsmdob-fmu-") as tmp:
        src = Path(tmp)
        for name, text in files.items():
            if name.startswith("sources/"):
                (src / name[len("sources/"):]).write_text(text)
        lib = src / f"{ident}.so"
        done = subprocess.run([exe, "-std=c99", "-O2", "-shared", "-fPIC", "-fvisibility=hidden", "-Wall", "-Wextra",
                               "-Werror", *sources, "-o", lib.name, "-lm"], cwd=src, capture_output=True, text=True)
        if done.returncode != 0:
            err = [line for line in done.stderr.splitlines() if "error" in line] or done.stderr.strip().splitlines()
            raise ValueError(f"the C compiler failed on the FMU's sources: {err[0] if err else done.returncode}")
        with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
            for name, text in files.items():
                z.writestr(name, text)
            z.write(lib, f"binaries/linux64/{ident}.so")
    return path


def build_fmu(ctrl: DiscreteController | EncoderCascade, path, *,
              tunable: TunableController | TunableCascade | None = None,
              cc: str | None = None) -> Path:
    """Write the FMU of ``ctrl`` to ``path`` (a ``.fmu`` file): its sources and a Linux
    x86-64 binary ``binaries/linux64/tsmdob_<kind>.so`` built with the host's C compiler.
    With ``tunable``, its gains are FMU parameters (:func:`render_fmu`).

    Raises
    ------
    ValueError
        If no C compiler is found (``cc`` or ``cc`` on PATH) or the build fails.
    """
    _compiler(cc)
    source = SOURCE if tunable is None else TUNABLE_SOURCE
    return _pack(render_fmu(ctrl, tunable), f"tsmdob_{ctrl.kind}", (WRAPPER, source), path, cc)


def build_plant_fmu(model, path, step_s: float, sample_time_s: float | None = None, *, amplifier=None,
                    current_limit_A: float = float("inf"), cc: str | None = None) -> Path:
    """Write the plant FMU of :func:`render_plant_fmu` to ``path`` with its Linux x86-64
    binary ``binaries/linux64/tsmdob_plant.so`` (``amplifier``, ``current_limit_A``: a
    current-mode drive, as there).

    Raises
    ------
    ValueError
        If the plant is not one the generated C covers, ``step_s`` does not divide the
        amplifier's sample time, no C compiler is found or the build fails.
    """
    files = render_plant_fmu(model, step_s, sample_time_s, amplifier=amplifier, current_limit_A=current_limit_A)
    return _pack(files, "tsmdob_plant", (WRAPPER, PLANT_SOURCE), path, cc)
