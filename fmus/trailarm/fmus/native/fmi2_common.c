/* The FMI 2.0 co-simulation functions of the project's C FMU wrappers, once (fmi2_common.h says what the layer does
 * and what a wrapper supplies), written for this project. */
#include "fmi2_common.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define M (fmi2c_model)
#define NO_OFFSET ((size_t)-1)

/* -------------------------------------------------------------------------------------------- logging */
static void sanitize(char *s)
{
    for (; *s; ++s) {
        unsigned char ch = (unsigned char)*s;
        if (ch == '%') *s = '#';
        else if (ch < 32 || ch > 126) *s = ' ';
    }
}

void fmi2c_log(Fmi2cInstance *in, fmi2Status status, const char *category, const char *fmt, ...)
{
    char text[FMI2C_MSG_LEN];
    va_list ap;
    if (!in || !in->cb.logger) return;
    if (status == fmi2OK && !in->logging_on) return;
    va_start(ap, fmt);
    vsnprintf(text, sizeof(text), fmt, ap);
    va_end(ap);
    sanitize(text);
    in->cb.logger(in->cb.componentEnvironment, in->name, status, category, text);
}

fmi2Status fmi2c_fail(Fmi2cInstance *in, const char *fn, const char *what)
{
    fmi2c_log(in, fmi2Error, "logStatusError", "%s: %s", fn, what);
    return fmi2Error;
}

#define LOG_ERROR(in, ...) fmi2c_log(in, fmi2Error, "logStatusError", __VA_ARGS__)

double fmi2c_time(const Fmi2cInstance *in)
{
    const Fmi2cCore *c = in->core;
    return M.dt > 0.0 ? c->t0 + (double)c->n_steps * M.dt : c->time;
}

/* -------------------------------------------------------------------------------------------- helpers */
static double *reals(Fmi2cInstance *in) { return (double *)((char *)in->core + M.real_offset); }
static int *integers(Fmi2cInstance *in) { return (int *)((char *)in->core + M.integer_offset); }
static char *string_of(Fmi2cInstance *in, fmi2ValueReference vr)
{
    return (char *)in->core + M.string_offset + (size_t)vr * FMI2C_STR_LEN;
}

static int check_vr(Fmi2cInstance *in, const char *fn, fmi2ValueReference vr, int type)
{
    static const char *const type_names[] = {"Real", "Integer", "Boolean", "String"};
    size_t where = type == FMI2C_T_Real ? M.real_offset : type == FMI2C_T_String ? M.string_offset : M.integer_offset;
    if (vr >= (fmi2ValueReference)M.nvars) {
        LOG_ERROR(in, "%s: unknown value reference %u (this FMU has 0..%d)", fn, vr, M.nvars - 1);
        return 0;
    }
    if (M.var_types[vr] != type || where == NO_OFFSET) {
        LOG_ERROR(in, "%s: variable %s (value reference %u) is not of type %s", fn, M.var_names[vr], vr,
                  type_names[type]);
        return 0;
    }
    return 1;
}

/* may the variable vr be set now? (parameters before the end of initialization, inputs in init and step mode) */
static int check_settable(Fmi2cInstance *in, const char *fn, fmi2ValueReference vr)
{
    int caus = M.var_caus[vr], mode = in->core->mode;
    if (caus == FMI2C_C_output) {
        LOG_ERROR(in, "%s: %s is an output and cannot be set", fn, M.var_names[vr]);
        return 0;
    }
    if (caus == FMI2C_C_parameter && mode != FMI2C_INSTANTIATED && mode != FMI2C_INIT) {
        LOG_ERROR(in, "%s: fixed parameter %s cannot be set after fmi2ExitInitializationMode (reset or "
                  "re-instantiate the FMU)", fn, M.var_names[vr]);
        return 0;
    }
    if (mode == FMI2C_TERMINATED || mode == FMI2C_ERROR) {
        LOG_ERROR(in, "%s: %s cannot be set after fmi2Terminate or an error", fn, M.var_names[vr]);
        return 0;
    }
    return 1;
}

#define NEED(c)                                                                                                      \
    Fmi2cInstance *in = (Fmi2cInstance *)(c);                                                                        \
    if (!in) return fmi2Error
#define NEED_ARGS(fn)                                                                                                \
    if (nvr && (!vr || !value)) return fmi2c_fail(in, fn, "NULL argument")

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
    Fmi2cInstance *in;
    (void)fmuResourceLocation;
    (void)visible;
    if (!functions) return NULL;
    in = (Fmi2cInstance *)calloc(1, M.instance_size);
    if (!in) return NULL;
    in->cb = *functions;
    snprintf(in->name, sizeof(in->name), "%s", instanceName ? instanceName : M.name);
    in->logging_on = loggingOn ? 1 : 0;
    in->model = &M;
    in->core = (Fmi2cCore *)((char *)in + M.data_offset);
    if (fmuType != fmi2CoSimulation) {
        LOG_ERROR(in, "fmi2Instantiate: %s supports co-simulation only (fmuType = fmi2CoSimulation)", M.name);
        free(in);
        return NULL;
    }
    if (!fmuGUID || strcmp(fmuGUID, M.guid) != 0) {
        LOG_ERROR(in, "fmi2Instantiate: GUID mismatch: the binary is %s, the modelDescription.xml says %s", M.guid,
                  fmuGUID ? fmuGUID : "(null)");
        free(in);
        return NULL;
    }
    M.defaults(in);
    in->core->mode = FMI2C_INSTANTIATED;
    return in;
}

void fmi2FreeInstance(fmi2Component c)
{
    Fmi2cInstance *in = (Fmi2cInstance *)c;
    if (!in) return;
    if (M.release) M.release(in);
    free(in);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    NEED(c);
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    if (in->core->mode != FMI2C_INSTANTIATED)
        return fmi2c_fail(in, "fmi2SetupExperiment", "only allowed after fmi2Instantiate");
    if (!isfinite(startTime)) return fmi2c_fail(in, "fmi2SetupExperiment", "startTime must be finite");
    in->core->t0 = startTime;
    in->core->time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    char msg[FMI2C_MSG_LEN];
    NEED(c);
    if (in->core->mode != FMI2C_INSTANTIATED)
        return fmi2c_fail(in, "fmi2EnterInitializationMode", "only allowed after fmi2Instantiate or fmi2Reset");
    in->core->mode = FMI2C_INIT;
    if (M.build) M.build(in, 0, msg, sizeof(msg)); /* initial outputs readable; a refusal is reported at exit */
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    char msg[FMI2C_MSG_LEN];
    NEED(c);
    if (in->core->mode != FMI2C_INIT)
        return fmi2c_fail(in, "fmi2ExitInitializationMode", "only allowed in initialization mode");
    msg[0] = 0;
    if (M.build && M.build(in, 1, msg, sizeof(msg)) != 0) {
        LOG_ERROR(in, "%s '%s': invalid parameters: %s", M.name, in->name, msg);
        in->core->mode = FMI2C_ERROR;
        return fmi2Error;
    }
    in->core->n_steps = 0;
    in->core->mode = FMI2C_STEP;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    NEED(c);
    in->core->mode = FMI2C_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c)
{
    NEED(c);
    M.defaults(in);
    in->core->mode = FMI2C_INSTANTIATED;
    return fmi2OK;
}

/* -------------------------------------------------------------------------------------------- get / set */
fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[])
{
    size_t i;
    NEED(c);
    NEED_ARGS("fmi2GetReal");
    for (i = 0; i < nvr; ++i) {
        if (!check_vr(in, "fmi2GetReal", vr[i], FMI2C_T_Real)) return fmi2Error;
        value[i] = M.var_caus[vr[i]] == FMI2C_C_output ? M.output(in, vr[i]) : reals(in)[vr[i]];
    }
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[])
{
    size_t i;
    NEED(c);
    NEED_ARGS("fmi2GetInteger");
    for (i = 0; i < nvr; ++i) {
        if (!check_vr(in, "fmi2GetInteger", vr[i], FMI2C_T_Integer)) return fmi2Error;
        value[i] = integers(in)[vr[i]];
    }
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[])
{
    size_t i;
    NEED(c);
    NEED_ARGS("fmi2GetBoolean");
    for (i = 0; i < nvr; ++i) {
        if (!check_vr(in, "fmi2GetBoolean", vr[i], FMI2C_T_Boolean)) return fmi2Error;
        value[i] = integers(in)[vr[i]] ? fmi2True : fmi2False;
    }
    return fmi2OK;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[])
{
    size_t i;
    NEED(c);
    NEED_ARGS("fmi2GetString");
    for (i = 0; i < nvr; ++i) {
        if (!check_vr(in, "fmi2GetString", vr[i], FMI2C_T_String)) return fmi2Error;
        value[i] = string_of(in, vr[i]);
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[])
{
    size_t i;
    NEED(c);
    NEED_ARGS("fmi2SetReal");
    for (i = 0; i < nvr; ++i) { /* check all first: a refused call changes nothing */
        if (!check_vr(in, "fmi2SetReal", vr[i], FMI2C_T_Real) || !check_settable(in, "fmi2SetReal", vr[i]))
            return fmi2Error;
        if (M.var_caus[vr[i]] == FMI2C_C_input && !isfinite(value[i])) {
            LOG_ERROR(in, "%s '%s': input %s = %g refused at t = %.17g s: inputs must be finite (check the sensor "
                      "signal or the connection feeding it)", M.name, in->name, M.var_names[vr[i]], value[i],
                      fmi2c_time(in));
            return fmi2Error;
        }
    }
    for (i = 0; i < nvr; ++i) reals(in)[vr[i]] = value[i];
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[])
{
    size_t i;
    NEED(c);
    NEED_ARGS("fmi2SetInteger");
    for (i = 0; i < nvr; ++i)
        if (!check_vr(in, "fmi2SetInteger", vr[i], FMI2C_T_Integer) || !check_settable(in, "fmi2SetInteger", vr[i]))
            return fmi2Error;
    for (i = 0; i < nvr; ++i) integers(in)[vr[i]] = value[i];
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[])
{
    size_t i;
    NEED(c);
    NEED_ARGS("fmi2SetBoolean");
    for (i = 0; i < nvr; ++i)
        if (!check_vr(in, "fmi2SetBoolean", vr[i], FMI2C_T_Boolean) || !check_settable(in, "fmi2SetBoolean", vr[i]))
            return fmi2Error;
    for (i = 0; i < nvr; ++i) integers(in)[vr[i]] = value[i] ? 1 : 0;
    return fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[])
{
    size_t i;
    NEED(c);
    NEED_ARGS("fmi2SetString");
    for (i = 0; i < nvr; ++i) {
        if (!check_vr(in, "fmi2SetString", vr[i], FMI2C_T_String) || !check_settable(in, "fmi2SetString", vr[i]))
            return fmi2Error;
        if (!value[i] || strlen(value[i]) >= FMI2C_STR_LEN) {
            LOG_ERROR(in, "fmi2SetString: %s must be a string of fewer than %d characters (one of the names in its "
                      "description)", M.var_names[vr[i]], FMI2C_STR_LEN);
            return fmi2Error;
        }
    }
    for (i = 0; i < nvr; ++i) strcpy(string_of(in, vr[i]), value[i]);
    return fmi2OK;
}

/* -------------------------------------------------------------------------------------------- stepping */
static fmi2Status step_fixed(Fmi2cInstance *in, double cp, double h)
{
    Fmi2cCore *d = in->core;
    double dt = M.dt, k_real = floor(h / dt + 0.5), expected;
    long long k, i;
    if (!(h > 0.0) || !isfinite(h) || k_real < 1.0 || fabs(h - k_real * dt) > FMI2C_STEP_TOL * h || k_real > 1e15) {
        LOG_ERROR(in, "%s '%s': communication step size %.17g s refused at t = %.17g s: %s, so the step must be an "
                  "integer multiple of %g s (e.g. %g, %g, %g). Fix: set the master's step (fmpy simulate: "
                  "--output-interval %g).", M.name, in->name, h, cp, M.rate_text, dt, dt, 2.0 * dt,
                  10.0 * dt, dt);
        return fmi2Error;
    }
    expected = d->t0 + (double)d->n_steps * dt;
    if (cp != expected &&
        !(fabs(cp - expected) <= fmax(FMI2C_STEP_TOL * fmax(fabs(cp), fabs(expected)), 1e-12))) {
        LOG_ERROR(in, "%s '%s': expected currentCommunicationPoint = %.17g s but got %.17g s (communication points "
                  "must continue the last one).", M.name, in->name, expected, cp);
        return fmi2Error;
    }
    k = (long long)k_real;
    for (i = 0; i < k; ++i) {
        if (M.sample(in, d->t0 + (double)d->n_steps * dt) != 0) {
            d->mode = FMI2C_ERROR;
            return fmi2Error;
        }
        d->n_steps += 1;
    }
    return fmi2OK;
}

static fmi2Status step_variable(Fmi2cInstance *in, double cp, double h)
{
    Fmi2cCore *d = in->core;
    char msg[200];
    if (!(h > 0.0) || !isfinite(h))
        return fmi2c_fail(in, "fmi2DoStep", "the communication step size must be finite and > 0 s");
    if (fabs(cp - d->time) > FMI2C_STEP_TOL * fmax(1.0, fabs(d->time))) {
        snprintf(msg, sizeof(msg), "communication point %.17g s is not the FMU time %.17g s (steps must follow each "
                 "other; roll back with fmi2SetFMUstate first)", cp, d->time);
        return fmi2c_fail(in, "fmi2DoStep", msg);
    }
    if (M.advance(in, cp, h) != 0) {
        d->mode = FMI2C_ERROR;
        return fmi2Error;
    }
    d->time = cp + h;
    return fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    NEED(c);
    (void)noSetFMUStatePriorToCurrentPoint;
    if (in->core->mode != FMI2C_STEP) {
        LOG_ERROR(in, "%s '%s': fmi2DoStep is only allowed after fmi2ExitInitializationMode (and before "
                  "fmi2Terminate or an error)", M.name, in->name);
        return fmi2Error;
    }
    return M.dt > 0.0 ? step_fixed(in, currentCommunicationPoint, communicationStepSize)
                      : step_variable(in, currentCommunicationPoint, communicationStepSize);
}

fmi2Status fmi2CancelStep(fmi2Component c)
{
    NEED(c);
    return fmi2c_fail(in, "fmi2CancelStep", "is not supported (fmi2DoStep never returns fmi2Pending)");
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    NEED(c);
    (void)s;
    (void)value;
    return fmi2c_fail(in, "fmi2GetStatus", "is not supported (no asynchronous steps)");
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    NEED(c);
    if (s == fmi2LastSuccessfulTime && value) {
        *value = fmi2c_time(in);
        return fmi2OK;
    }
    return fmi2c_fail(in, "fmi2GetRealStatus", "supports fmi2LastSuccessfulTime only");
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{
    NEED(c);
    (void)s;
    (void)value;
    return fmi2c_fail(in, "fmi2GetIntegerStatus", "is not supported");
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    NEED(c);
    if (s == fmi2Terminated && value) {
        *value = fmi2False;
        return fmi2OK;
    }
    return fmi2c_fail(in, "fmi2GetBooleanStatus", "supports fmi2Terminated only");
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{
    NEED(c);
    (void)s;
    (void)value;
    return fmi2c_fail(in, "fmi2GetStringStatus", "is not supported");
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[])
{
    NEED(c);
    if (M.set_input_derivatives) return M.set_input_derivatives(in, vr, nvr, order, value);
    return fmi2c_fail(in, "fmi2SetRealInputDerivatives", "is not supported (canInterpolateInputs = false)");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[])
{
    NEED(c);
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    return fmi2c_fail(in, "fmi2GetRealOutputDerivatives", "is not supported (maxOutputDerivativeOrder = 0)");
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
    return fmi2c_fail(in, "fmi2GetDirectionalDerivative", "is not supported (providesDirectionalDerivative = false)");
}

/* -------------------------------------------------------------------------------------------- FMU state */
/* An FMU state and a serialized state: the model's magic, then a copy of its Data. */
typedef union StateHead {
    char magic[8];
    double align_d;
    long long align_ll;
    void *align_p;
} StateHead;

static size_t state_size(void) { return sizeof(StateHead) + M.data_size; }
static int is_state(const void *s) { return s && memcmp(s, M.state_magic, sizeof(M.state_magic)) == 0; }

#define NEED_STATE_SUPPORT(fn)                                                                                       \
    if (!M.can_get_set_state) return fmi2c_fail(in, fn, "is not supported (canGetAndSetFMUstate = false)")

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    char *s;
    NEED(c);
    NEED_STATE_SUPPORT("fmi2GetFMUstate");
    if (!FMUstate) return fmi2c_fail(in, "fmi2GetFMUstate", "NULL argument");
    s = (char *)(*FMUstate);
    if (!s) {
        s = (char *)calloc(1, state_size());
        if (!s) return fmi2c_fail(in, "fmi2GetFMUstate", "out of memory");
    }
    memcpy(s, M.state_magic, sizeof(M.state_magic));
    memcpy(s + sizeof(StateHead), in->core, M.data_size);
    *FMUstate = s;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate)
{
    char what[160];
    NEED(c);
    NEED_STATE_SUPPORT("fmi2SetFMUstate");
    if (!is_state(FMUstate)) {
        snprintf(what, sizeof(what), "not an FMU state of %s", M.name);
        return fmi2c_fail(in, "fmi2SetFMUstate", what);
    }
    memcpy(in->core, (const char *)FMUstate + sizeof(StateHead), M.data_size);
    if (M.restored && M.restored(in) != 0) return fmi2Error;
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
    NEED_STATE_SUPPORT("fmi2SerializedFMUstateSize");
    (void)FMUstate;
    if (!size) return fmi2c_fail(in, "fmi2SerializedFMUstateSize", "NULL argument");
    *size = state_size();
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size)
{
    char what[160];
    NEED(c);
    NEED_STATE_SUPPORT("fmi2SerializeFMUstate");
    if (!is_state(FMUstate)) {
        snprintf(what, sizeof(what), "not an FMU state of %s", M.name);
        return fmi2c_fail(in, "fmi2SerializeFMUstate", what);
    }
    if (!serializedState || size < state_size())
        return fmi2c_fail(in, "fmi2SerializeFMUstate", "buffer smaller than fmi2SerializedFMUstateSize");
    memcpy(serializedState, FMUstate, state_size());
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate)
{
    char *s, what[200];
    NEED(c);
    NEED_STATE_SUPPORT("fmi2DeSerializeFMUstate");
    if (!serializedState || !FMUstate || size != state_size() || !is_state(serializedState)) {
        snprintf(what, sizeof(what), "not a serialized state of this %s build (same FMU version and platform "
                 "needed)", M.name);
        return fmi2c_fail(in, "fmi2DeSerializeFMUstate", what);
    }
    s = (char *)(*FMUstate);
    if (!s) {
        s = (char *)calloc(1, state_size());
        if (!s) return fmi2c_fail(in, "fmi2DeSerializeFMUstate", "out of memory");
    }
    memcpy(s, serializedState, state_size());
    *FMUstate = s;
    return fmi2OK;
}
