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
 * messages contain no '%'. */
#include "fmi2Functions.h"

#include "ts_vars.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifndef TS_ROLLBACK
#define TS_ROLLBACK 1
#endif
#define MSG_LEN 512
#define TIME_TOL 1e-9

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

enum { M_INSTANTIATED = 0, M_INIT, M_STEP, M_TERMINATED, M_ERROR };

typedef struct Data {
    int mode;
    double r[NVARS];     /* parameters and inputs as set; outputs as last computed */
    double der[NINPUTS]; /* first derivatives of the inputs for the next step */
    double time;
    double x, v;         /* TsMass state */
} Data;

typedef struct Instance {
    fmi2CallbackFunctions cb;
    char name[128];
    int logging_on;
    Data d;
} Instance;

typedef struct State {
    char magic[8];
    Data d;
} State;

static const char STATE_MAGIC[8] = {'T', 'S', 'F', 'M', 'U', 'S', 'T', '1'};

static void logf_(Instance *in, fmi2Status status, const char *category, const char *fmt, ...)
{
    char msg[MSG_LEN];
    va_list ap;
    char *p;
    if (!in || !in->cb.logger) return;
    if (status == fmi2OK && !in->logging_on) return;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof(msg), fmt, ap);
    va_end(ap);
    for (p = msg; *p; ++p)
        if (*p == '%') *p = '#';
    in->cb.logger(in->cb.componentEnvironment, in->name, status, category, msg);
}

static fmi2Status fail(Instance *in, const char *function, const char *what)
{
    logf_(in, fmi2Error, "logStatusError", "%s: %s", function, what);
    return fmi2Error;
}

#define NEED(c)                                                                                                       \
    Instance *in = (Instance *)(c);                                                                                   \
    if (!in) return fmi2Error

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
    double x = d->mode == M_STEP ? d->x : p[5];
    double v = d->mode == M_STEP ? d->v : p[6];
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
    d->r[6] = p[0] * p[5] + p[1] * sin(p[2] * d->time + p[3]) + p[4];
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

/* -------------------------------------------------------------------------------------------- common functions */
const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    NEED(c);
    (void)nCategories;
    (void)categories;
    in->logging_on = loggingOn ? 1 : 0;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn)
{
    Instance *in;
    (void)fmuResourceLocation;
    (void)visible;
    if (!functions) return NULL;
    in = (Instance *)calloc(1, sizeof(Instance));
    if (!in) return NULL;
    in->cb = *functions;
    snprintf(in->name, sizeof(in->name), "%s", instanceName ? instanceName : TS_NAME);
    in->logging_on = loggingOn ? 1 : 0;
    if (fmuType != fmi2CoSimulation) {
        logf_(in, fmi2Error, "logStatusError", "fmi2Instantiate: %s supports co-simulation only", TS_NAME);
        free(in);
        return NULL;
    }
    if (!fmuGUID || strcmp(fmuGUID, TS_GUID) != 0) {
        logf_(in, fmi2Error, "logStatusError", "fmi2Instantiate: GUID mismatch: the binary is %s, the "
              "modelDescription.xml says %s", TS_GUID, fmuGUID ? fmuGUID : "(null)");
        free(in);
        return NULL;
    }
    set_defaults(&in->d);
    return in;
}

void fmi2FreeInstance(fmi2Component c) { free(c); }

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    NEED(c);
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    if (in->d.mode != M_INSTANTIATED) return fail(in, "fmi2SetupExperiment", "only allowed after fmi2Instantiate");
    if (!isfinite(startTime)) return fail(in, "fmi2SetupExperiment", "startTime must be finite");
    in->d.time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    NEED(c);
    if (in->d.mode != M_INSTANTIATED) return fail(in, "fmi2EnterInitializationMode", "only allowed after "
                                                  "fmi2Instantiate or fmi2Reset");
    in->d.mode = M_INIT;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    char msg[MSG_LEN];
    NEED(c);
    if (in->d.mode != M_INIT) return fail(in, "fmi2ExitInitializationMode", "only allowed in initialization mode");
    if (check_parameters(&in->d, msg, sizeof(msg)) != 0) {
        logf_(in, fmi2Error, "logStatusError", "%s '%s': invalid parameters: %s", TS_NAME, in->name, msg);
        in->d.mode = M_ERROR;
        return fmi2Error;
    }
    enter_step_mode(&in->d);
    in->d.mode = M_STEP;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    NEED(c);
    in->d.mode = M_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c)
{
    NEED(c);
    set_defaults(&in->d);
    return fmi2OK;
}

/* -------------------------------------------------------------------------------------------- get / set */
static int check_vr(Instance *in, const char *function, fmi2ValueReference vr)
{
    char msg[96];
    if (vr >= NVARS) {
        snprintf(msg, sizeof(msg), "unknown value reference %u", (unsigned)vr);
        fail(in, function, msg);
        return 0;
    }
    return 1;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[])
{
    size_t i;
    NEED(c);
    if (nvr && (!vr || !value)) return fail(in, "fmi2GetReal", "NULL argument");
    compute_outputs(&in->d);
    for (i = 0; i < nvr; ++i) {
        if (!check_vr(in, "fmi2GetReal", vr[i])) return fmi2Error;
        value[i] = in->d.r[vr[i]];
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[])
{
    size_t i;
    char msg[160];
    NEED(c);
    if (nvr && (!vr || !value)) return fail(in, "fmi2SetReal", "NULL argument");
    for (i = 0; i < nvr; ++i) {
        if (!check_vr(in, "fmi2SetReal", vr[i])) return fmi2Error;
        if (vr[i] >= FIRST_OUTPUT) {
            snprintf(msg, sizeof(msg), "%s is an output and cannot be set", VAR_NAMES[vr[i]]);
            return fail(in, "fmi2SetReal", msg);
        }
        if (vr[i] < FIRST_INPUT && in->d.mode != M_INSTANTIATED && in->d.mode != M_INIT) {
            snprintf(msg, sizeof(msg), "parameter %s is fixed: set it before fmi2ExitInitializationMode",
                     VAR_NAMES[vr[i]]);
            return fail(in, "fmi2SetReal", msg);
        }
        if (!isfinite(value[i])) {
            snprintf(msg, sizeof(msg), "%s must be finite", VAR_NAMES[vr[i]]);
            return fail(in, "fmi2SetReal", msg);
        }
        in->d.r[vr[i]] = value[i];
    }
    return fmi2OK;
}

static fmi2Status no_values(Instance *in, const char *function, size_t nvr)
{
    return nvr ? fail(in, function, "this FMU has Real variables only") : fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[])
{
    NEED(c);
    (void)vr;
    (void)value;
    return no_values(in, "fmi2GetInteger", nvr);
}
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[])
{
    NEED(c);
    (void)vr;
    (void)value;
    return no_values(in, "fmi2GetBoolean", nvr);
}
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[])
{
    NEED(c);
    (void)vr;
    (void)value;
    return no_values(in, "fmi2GetString", nvr);
}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[])
{
    NEED(c);
    (void)vr;
    (void)value;
    return no_values(in, "fmi2SetInteger", nvr);
}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[])
{
    NEED(c);
    (void)vr;
    (void)value;
    return no_values(in, "fmi2SetBoolean", nvr);
}
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[])
{
    NEED(c);
    (void)vr;
    (void)value;
    return no_values(in, "fmi2SetString", nvr);
}

/* -------------------------------------------------------------------------------------------- stepping */
fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    int j;
    char msg[200];
    NEED(c);
    (void)noSetFMUStatePriorToCurrentPoint;
    if (in->d.mode != M_STEP) return fail(in, "fmi2DoStep", "only allowed after fmi2ExitInitializationMode");
    if (!(communicationStepSize > 0.0) || !isfinite(communicationStepSize))
        return fail(in, "fmi2DoStep", "the communication step size must be finite and > 0 s");
    if (fabs(currentCommunicationPoint - in->d.time) > TIME_TOL * fmax(1.0, fabs(in->d.time))) {
        snprintf(msg, sizeof(msg), "communication point %.17g s is not the FMU time %.17g s (steps must follow each "
                 "other; roll back with fmi2SetFMUstate first)", currentCommunicationPoint, in->d.time);
        return fail(in, "fmi2DoStep", msg);
    }
    advance(&in->d, communicationStepSize);
    for (j = 0; j < NINPUTS; ++j) {
        in->d.r[FIRST_INPUT + j] += in->d.der[j] * communicationStepSize;
        in->d.der[j] = 0.0;
    }
    in->d.time = currentCommunicationPoint + communicationStepSize;
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c)
{
    NEED(c);
    return fail(in, "fmi2CancelStep", "is not supported (fmi2DoStep never returns fmi2Pending)");
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    NEED(c);
    (void)s;
    (void)value;
    return fail(in, "fmi2GetStatus", "is not supported (fmi2DoStep never returns fmi2Pending)");
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    NEED(c);
    if (s == fmi2LastSuccessfulTime && value) {
        *value = in->d.time;
        return fmi2OK;
    }
    return fail(in, "fmi2GetRealStatus", "supports fmi2LastSuccessfulTime only");
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{
    NEED(c);
    (void)s;
    (void)value;
    return fail(in, "fmi2GetIntegerStatus", "is not supported");
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    NEED(c);
    if (s == fmi2Terminated && value) {
        *value = fmi2False;
        return fmi2OK;
    }
    return fail(in, "fmi2GetBooleanStatus", "supports fmi2Terminated only");
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{
    NEED(c);
    (void)s;
    (void)value;
    return fail(in, "fmi2GetStringStatus", "is not supported");
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[])
{
    size_t i;
    char msg[160];
    NEED(c);
    if (nvr && (!vr || !order || !value)) return fail(in, "fmi2SetRealInputDerivatives", "NULL argument");
    for (i = 0; i < nvr; ++i) {
        if (vr[i] < FIRST_INPUT || vr[i] >= FIRST_OUTPUT) {
            snprintf(msg, sizeof(msg), "value reference %u is not an input", (unsigned)vr[i]);
            return fail(in, "fmi2SetRealInputDerivatives", msg);
        }
        if (order[i] != 1)
            return fail(in, "fmi2SetRealInputDerivatives", "only order 1 (linear interpolation) is supported");
        if (!isfinite(value[i])) return fail(in, "fmi2SetRealInputDerivatives", "the derivative must be finite");
        in->d.der[vr[i] - FIRST_INPUT] = value[i];
    }
    return fmi2OK;
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[])
{
    NEED(c);
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    return fail(in, "fmi2GetRealOutputDerivatives", "is not supported (maxOutputDerivativeOrder = 0)");
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[])
{
    NEED(c);
    (void)vUnknown_ref;
    (void)nUnknown;
    (void)vKnown_ref;
    (void)nKnown;
    (void)dvKnown;
    (void)dvUnknown;
    return fail(in, "fmi2GetDirectionalDerivative", "is not supported (providesDirectionalDerivative = false)");
}

/* -------------------------------------------------------------------------------------------- FMU state */
#if TS_ROLLBACK
#define NO_ROLLBACK(in, f) (void)0
#else
#define NO_ROLLBACK(in, f) return fail(in, f, "is not supported (canGetAndSetFMUstate = false)")
#endif

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    State *s;
    NEED(c);
    NO_ROLLBACK(in, "fmi2GetFMUstate");
    if (!FMUstate) return fail(in, "fmi2GetFMUstate", "NULL argument");
    s = (State *)(*FMUstate);
    if (!s) {
        s = (State *)calloc(1, sizeof(State));
        if (!s) return fail(in, "fmi2GetFMUstate", "out of memory");
    }
    memcpy(s->magic, STATE_MAGIC, sizeof(STATE_MAGIC));
    s->d = in->d;
    *FMUstate = s;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate)
{
    const State *s = (const State *)FMUstate;
    NEED(c);
    NO_ROLLBACK(in, "fmi2SetFMUstate");
    if (!s || memcmp(s->magic, STATE_MAGIC, sizeof(STATE_MAGIC)) != 0)
        return fail(in, "fmi2SetFMUstate", "not an FMU state of " TS_NAME);
    in->d = s->d;
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    NEED(c);
    if (FMUstate) {
        free(*FMUstate);
        *FMUstate = NULL;
    }
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size)
{
    NEED(c);
    NO_ROLLBACK(in, "fmi2SerializedFMUstateSize");
    (void)FMUstate;
    if (!size) return fail(in, "fmi2SerializedFMUstateSize", "NULL argument");
    *size = sizeof(State);
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size)
{
    const State *s = (const State *)FMUstate;
    NEED(c);
    NO_ROLLBACK(in, "fmi2SerializeFMUstate");
    if (!s || memcmp(s->magic, STATE_MAGIC, sizeof(STATE_MAGIC)) != 0)
        return fail(in, "fmi2SerializeFMUstate", "not an FMU state of " TS_NAME);
    if (!serializedState || size < sizeof(State))
        return fail(in, "fmi2SerializeFMUstate", "buffer smaller than fmi2SerializedFMUstateSize");
    memcpy(serializedState, s, sizeof(State));
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate)
{
    State *s;
    NEED(c);
    NO_ROLLBACK(in, "fmi2DeSerializeFMUstate");
    if (!serializedState || !FMUstate || size != sizeof(State) ||
        memcmp(serializedState, STATE_MAGIC, sizeof(STATE_MAGIC)) != 0)
        return fail(in, "fmi2DeSerializeFMUstate", "not a serialized state of this " TS_NAME " build");
    s = (State *)(*FMUstate);
    if (!s) {
        s = (State *)calloc(1, sizeof(State));
        if (!s) return fail(in, "fmi2DeSerializeFMUstate", "out of memory");
    }
    memcpy(s, serializedState, sizeof(State));
    *FMUstate = s;
    return fmi2OK;
}
