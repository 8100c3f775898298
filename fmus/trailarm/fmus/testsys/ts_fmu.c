/* FMI 2.0 co-simulation FMUs for testing co-simulation masters (issue 20, docs/master-algorithms.md), written for
 * this project. One source, one model per build:
 *   -DTS_MODEL_MASS  TsMass      one body, wall spring-damper, coupling spring-damper to an input body, input force
 *   -DTS_MODEL_LOOP  TsLoopGain  y = a u + b sin(omega t + phase) + c (direct feedthrough: algebraic loops)
 * and -DTS_NAME="..." (model identifier), -DTS_GUID="{...}", -DTS_ROLLBACK=0|1 (canGetAndSetFMUstate).
 *
 * Inputs can be interpolated (canInterpolateInputs = true): fmi2SetRealInputDerivatives (order 1) makes an input
 * u(t) = u + du (t - tc) during the next fmi2DoStep(tc, H) only; at the end of that step the input holds u + du H
 * (the value the outputs at tc + H are computed with) and its derivative is zero again. TsMass integrates its ODE
 * with the classical Runge-Kutta method on ceil(H / h_int) equal sub-steps, the inputs evaluated at the RK4 stages.
 * Any communication step H > 0 is accepted; the communication point must be the FMU's own time (after a rollback
 * through fmi2SetFMUstate: the restored time). No allocation per step, no global state, libc and libm only; log
 * messages contain no '%'. The fmi2* functions are fmus/native/fmi2_common.c's (compiled in). */
#include "fmi2_common.h"

#include "ts_vars.h"

#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <string.h>

#ifndef TS_ROLLBACK
#define TS_ROLLBACK 1
#endif

#if defined(TS_MODEL_MASS)
#define TS_VARIABLES TS_MASS_VARIABLES
#define NVARS TS_MASS_NVARS
#define FIRST_INPUT TS_MASS_FIRST_INPUT
#define FIRST_OUTPUT TS_MASS_FIRST_OUTPUT
#elif defined(TS_MODEL_LOOP)
#define TS_VARIABLES TS_LOOP_VARIABLES
#define NVARS TS_LOOP_NVARS
#define FIRST_INPUT TS_LOOP_FIRST_INPUT
#define FIRST_OUTPUT TS_LOOP_FIRST_OUTPUT
#else
#error "define TS_MODEL_MASS or TS_MODEL_LOOP"
#endif
#define NINPUTS (FIRST_OUTPUT - FIRST_INPUT)

static const char *const VAR_NAMES[NVARS] = {
#define X(vr, name, caus, start, unit, desc) #name,
    TS_VARIABLES(X)
#undef X
};
static const double VAR_START[NVARS] = {
#define X(vr, name, caus, start, unit, desc) start,
    TS_VARIABLES(X)
#undef X
};
static const int VAR_TYPES[NVARS] = { /* every variable is a Real */
#define X(vr, name, caus, start, unit, desc) FMI2C_T_Real,
    TS_VARIABLES(X)
#undef X
};
static const int VAR_CAUS[NVARS] = {
#define X(vr, name, caus, start, unit, desc) FMI2C_C_##caus,
    TS_VARIABLES(X)
#undef X
};

typedef struct Data {
    Fmi2cCore core;      /* mode, start time, the FMU's time */
    double r[NVARS];     /* parameters and inputs as set; outputs as last computed */
    double der[NINPUTS]; /* first derivatives of the inputs for the next step */
    double x, v;         /* TsMass state */
} Data;

typedef struct Instance {
    Fmi2cInstance base; /* callbacks, name, logging (fmi2_common) */
    Data d;
} Instance;

/* -------------------------------------------------------------------------------------------- the models */
static void set_defaults(Data *d)
{
    int i;
    memset(d, 0, sizeof(*d));
    for (i = 0; i < NVARS; ++i) d->r[i] = VAR_START[i];
}

static int check_parameters(const Data *d, char *msg, size_t n)
{
    int i;
    for (i = 0; i < FIRST_INPUT; ++i) {
        if (!isfinite(d->r[i])) {
            snprintf(msg, n, "parameter %s must be finite", VAR_NAMES[i]);
            return -1;
        }
    }
#if defined(TS_MODEL_MASS)
    if (!(d->r[0] > 0.0)) {
        snprintf(msg, n, "parameter m must be > 0 kg");
        return -1;
    }
    if (!(d->r[7] > 0.0)) {
        snprintf(msg, n, "parameter h_int must be > 0 s");
        return -1;
    }
#endif
    return 0;
}

#if defined(TS_MODEL_MASS)
static double accel(const Data *d, double x, double v, const double u[NINPUTS])
{
    const double *p = d->r;
    return (-p[1] * x - p[2] * v - p[3] * (x - u[0]) - p[4] * (v - u[1]) + u[2]) / p[0];
}

static void compute_outputs(Data *d)
{
    const double *p = d->r;
    double x = d->core.mode == FMI2C_STEP ? d->x : p[5];
    double v = d->core.mode == FMI2C_STEP ? d->v : p[6];
    d->r[11] = x;
    d->r[12] = v;
    d->r[13] = p[3] * (x - p[8]) + p[4] * (v - p[9]);
}

static void advance(Data *d, double H)
{
    long n = (long)ceil(H / d->r[7] - 1e-9);
    double hs, u0[NINPUTS], um[NINPUTS], u1[NINPUTS];
    long s;
    int j;
    if (n < 1) n = 1;
    hs = H / (double)n;
    for (s = 0; s < n; ++s) {
        double tau = (double)s * hs, x = d->x, v = d->v;
        double k1x, k1v, k2x, k2v, k3x, k3v, k4x, k4v;
        for (j = 0; j < NINPUTS; ++j) {
            u0[j] = d->r[FIRST_INPUT + j] + d->der[j] * tau;
            um[j] = d->r[FIRST_INPUT + j] + d->der[j] * (tau + 0.5 * hs);
            u1[j] = d->r[FIRST_INPUT + j] + d->der[j] * (tau + hs);
        }
        k1x = v;
        k1v = accel(d, x, v, u0);
        k2x = v + 0.5 * hs * k1v;
        k2v = accel(d, x + 0.5 * hs * k1x, k2x, um);
        k3x = v + 0.5 * hs * k2v;
        k3v = accel(d, x + 0.5 * hs * k2x, k3x, um);
        k4x = v + hs * k3v;
        k4v = accel(d, x + hs * k3x, k4x, u1);
        d->x = x + hs / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
        d->v = v + hs / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
    }
}

static void enter_step_mode(Data *d)
{
    d->x = d->r[5];
    d->v = d->r[6];
}
#else
static void compute_outputs(Data *d)
{
    const double *p = d->r;
    d->r[6] = p[0] * p[5] + p[1] * sin(p[2] * d->core.time + p[3]) + p[4];
}

static void advance(Data *d, double H)
{
    (void)d;
    (void)H;
}

static void enter_step_mode(Data *d)
{
    (void)d;
}
#endif

/* -------------------------------------------------------------------------------------------- FMI hooks */
static Data *data_of(Fmi2cInstance *b) { return &((Instance *)b)->d; }

static void hook_defaults(Fmi2cInstance *b) { set_defaults(data_of(b)); }

static int hook_build(Fmi2cInstance *b, int exiting, char *msg, size_t len)
{
    if (!exiting) return 0;
    if (check_parameters(data_of(b), msg, len) != 0) return -1;
    enter_step_mode(data_of(b));
    return 0;
}

static double hook_output(Fmi2cInstance *b, fmi2ValueReference vr)
{
    compute_outputs(data_of(b));
    return data_of(b)->r[vr];
}

/* from t to t + H; the inputs end at their interpolated value and their derivatives are zero again */
static int hook_advance(Fmi2cInstance *b, double t, double H)
{
    Data *d = data_of(b);
    int j;
    (void)t;
    advance(d, H);
    for (j = 0; j < NINPUTS; ++j) {
        d->r[FIRST_INPUT + j] += d->der[j] * H;
        d->der[j] = 0.0;
    }
    return 0;
}

static fmi2Status hook_set_input_derivatives(Fmi2cInstance *b, const fmi2ValueReference vr[], size_t nvr,
                                             const fmi2Integer order[], const fmi2Real value[])
{
    size_t i;
    char msg[160];
    if (nvr && (!vr || !order || !value)) return fmi2c_fail(b, "fmi2SetRealInputDerivatives", "NULL argument");
    for (i = 0; i < nvr; ++i) { /* check all first: a refused call changes nothing */
        if (vr[i] < FIRST_INPUT || vr[i] >= FIRST_OUTPUT) {
            snprintf(msg, sizeof(msg), "value reference %u is not an input", (unsigned)vr[i]);
            return fmi2c_fail(b, "fmi2SetRealInputDerivatives", msg);
        }
        if (order[i] != 1)
            return fmi2c_fail(b, "fmi2SetRealInputDerivatives", "only order 1 (linear interpolation) is supported");
        if (!isfinite(value[i])) return fmi2c_fail(b, "fmi2SetRealInputDerivatives", "the derivative must be finite");
    }
    for (i = 0; i < nvr; ++i) data_of(b)->der[vr[i] - FIRST_INPUT] = value[i];
    return fmi2OK;
}

const Fmi2cModel fmi2c_model = {
    TS_NAME, TS_GUID, NVARS, VAR_NAMES, VAR_TYPES, VAR_CAUS,
    sizeof(Instance), offsetof(Instance, d), sizeof(Data),
    offsetof(Data, r), (size_t)-1, (size_t)-1,
    0.0, NULL, TS_ROLLBACK, {'T', 'S', 'F', 'M', 'U', 'S', 'T', '1'},
    hook_defaults, hook_build, hook_output, NULL, hook_advance, NULL, NULL, hook_set_input_derivatives,
};
