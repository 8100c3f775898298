/* FMI 2.0 co-simulation wrapper of the native ALQ channel (AlqControllerNative.fmu), written for this project.
 *
 * Behaviour (docs/controller-fmu.md): the variables of AlqController.fmu (alq_fmu_vars.h); parameters are read at
 * fmi2ExitInitializationMode and validated like AlqParams (a refused value fails that call with fmi2Error and a
 * message naming the parameter and its limit); non-finite inputs are refused by fmi2SetReal with fmi2Error; a
 * communication step that is an integer multiple of 1 ms is run as that many 1 kHz controller samples with the
 * inputs held, any other step is refused with fmi2Error. No allocation per step (instances and FMU states are
 * allocated by fmi2Instantiate / fmi2GetFMUstate), no global state, no dependency but libc and libm.
 * Log messages are plain text without '%', so hosts that use them as printf formats are safe. */
#include "fmi2Functions.h"

#include "alq_channel.h"
#include "alq_fmu_guid.h"
#include "alq_fmu_vars.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define STR_LEN 32
#define MSG_LEN 512
#define STEP_TOL 1e-9 /* relative tolerance on the communication step and point (fmus/layer.py _STEP_TOL) */

enum { M_INSTANTIATED = 0, M_INIT, M_STEP, M_TERMINATED, M_ERROR };

static const char *const VAR_NAMES[ALQ_FMU_NVARS] = {
#define X(vr, name, type, causality) #name,
    ALQ_FMU_VARIABLES(X)
#undef X
};
enum { T_Real, T_Integer, T_Boolean, T_String };
static const int VAR_TYPES[ALQ_FMU_NVARS] = {
#define X(vr, name, type, causality) T_##type,
    ALQ_FMU_VARIABLES(X)
#undef X
};
enum { C_parameter, C_input, C_output };
/* the String variables are value references 0 .. 2 (Data.str is indexed by value reference) */
typedef char alq_string_vrs_check[(VR_mode == 0 && VR_reference_form == 1 && VR_gain_update == 2 &&
                                   VR_r_min == 3) ? 1 : -1];
static const int VAR_CAUS[ALQ_FMU_NVARS] = {
#define X(vr, name, type, causality) C_##causality,
    ALQ_FMU_VARIABLES(X)
#undef X
};

/* Everything an FMU state must hold (copied by value). */
typedef struct Data {
    int mode;
    int built;             /* channel built from the current parameters */
    double real[ALQ_FMU_NVARS];
    int integer[ALQ_FMU_NVARS]; /* Integer and Boolean values */
    char str[3][STR_LEN];  /* mode, reference_form, gain_update (indexed by value reference) */
    double t0;
    long long n_steps;     /* 1 ms samples since exitInitializationMode */
    AlqChannel ch;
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

static const char STATE_MAGIC[8] = {'A', 'L', 'Q', 'N', 'A', 'T', 'V', '1'};

/* -------------------------------------------------------------------------------------------- logging */
static void sanitize(char *s)
{
    for (; *s; ++s) {
        unsigned char ch = (unsigned char)*s;
        if (ch == '%') *s = '#';
        else if (ch < 32 || ch > 126) *s = ' ';
    }
}

static void log_msg(Instance *in, fmi2Status status, const char *category, const char *fmt, ...)
{
    char text[MSG_LEN];
    va_list ap;
    if (!in || !in->cb.logger) return;
    if (status == fmi2OK && !in->logging_on) return;
    va_start(ap, fmt);
    vsnprintf(text, sizeof(text), fmt, ap);
    va_end(ap);
    sanitize(text);
    in->cb.logger(in->cb.componentEnvironment, in->name, status, category, text);
}

#define LOG_ERROR(in, ...) log_msg(in, fmi2Error, "logStatusError", __VA_ARGS__)

/* -------------------------------------------------------------------------------------------- parameters */
static void set_defaults(Data *d)
{
    AlqParams p;
    alq_params_default(&p);
    memset(d, 0, sizeof(*d));
    strcpy(d->str[VR_mode], "alq");
    strcpy(d->str[VR_reference_form], "eq4");
    strcpy(d->str[VR_gain_update], "are");
    d->real[VR_r_min] = p.r_min;
    d->real[VR_r_max] = p.r_max;
    d->real[VR_r_init] = p.r_init;
    d->real[VR_k_ref] = p.k_ref;
    d->real[VR_acc_scale] = p.acc_scale;
    d->real[VR_lpf_cutoff] = p.lpf_cutoff;
    d->real[VR_hf_cutoff] = p.hf_cutoff;
    d->real[VR_tau0] = p.tau0;
    d->real[VR_lq_weight] = p.lq_weight;
    d->real[VR_q1] = p.q1;
    d->real[VR_observer_pole] = p.observer_pole;
    d->real[VR_filter_pole] = p.filter_pole;
    d->real[VR_gamma] = p.gamma;
    d->real[VR_alpha_n] = p.alpha_n;
    d->real[VR_b0_min_frac] = p.b0_min_frac;
    d->real[VR_box_frac] = p.box_frac;
    d->real[VR_sigma0] = p.sigma0;
    d->real[VR_sigma_m0] = p.sigma_m0;
    d->real[VR_dead_zone] = p.dead_zone;
    d->real[VR_stability_margin] = p.stability_margin;
    d->real[VR_ref_change_tol] = p.ref_change_tol;
    d->real[VR_velocity_gain] = p.velocity_gain;
    d->real[VR_velocity_cutoff] = p.velocity_cutoff;
    d->real[VR_headroom] = p.headroom;
    d->real[VR_skyhook_c] = p.skyhook_c;
    d->real[VR_arm_length] = p.arm_length;
    d->real[VR_strut_lever] = p.strut_lever;
    d->real[VR_strut_c1] = p.strut_c1;
    d->real[VR_strut_c2_bump] = p.strut_c2_bump;
    d->real[VR_strut_c2_reb] = p.strut_c2_reb;
    d->real[VR_theta0_b0] = p.theta0[0];
    d->real[VR_theta0_a1] = p.theta0[1];
    d->real[VR_theta0_a0] = p.theta0[2];
    d->real[VR_anchor_cutoff] = p.anchor_cutoff;
    d->real[VR_torque_scale] = 0.0;
    d->real[VR_tau_max] = ALQ_FMU_UNLIMITED;
    d->integer[VR_gain_update_steps] = p.gain_update_steps;
    d->integer[VR_foh] = p.foh ? 1 : 0;
    d->integer[VR_use_measured_torque] = 0;
    d->integer[VR_model_n] = p.n; /* issue 18: the general design model (theta0_b1..b3, a2, a3 start at 0) */
    d->integer[VR_model_m] = p.m;
    d->real[VR_arm_angle] = p.r_init;
    d->real[VR_acc_vertical] = 0.0;
    d->real[VR_tau_applied] = 0.0;
    d->real[VR_body_velocity] = 0.0;
    d->real[VR_arm_rate] = 0.0;
}

/* issue 18: theta0 = (b_m .. b_0, a_(n-1) .. a_0) from theta0_b0..b3, theta0_a0..a3 and model_n, model_m
 * (faces/alq_controller.py model_theta0, same checks and messages): an entry the model does not use must be 0. */
static const int THETA_B_VR[ALQ_N_MAX] = {VR_theta0_b0, VR_theta0_b1, VR_theta0_b2, VR_theta0_b3};
static const int THETA_A_VR[ALQ_N_MAX] = {VR_theta0_a0, VR_theta0_a1, VR_theta0_a2, VR_theta0_a3};
static const int THETA_HAT_B_VR[ALQ_N_MAX] = {VR_theta_hat_b0, VR_theta_hat_b1, VR_theta_hat_b2, VR_theta_hat_b3};
static const int THETA_HAT_A_VR[ALQ_N_MAX] = {VR_theta_hat_a0, VR_theta_hat_a1, VR_theta_hat_a2, VR_theta_hat_a3};
static const int LQ_GAIN_VR[ALQ_NMAX] = {VR_lq_gain_1, VR_lq_gain_2, VR_lq_gain_3, VR_lq_gain_4, VR_lq_gain_5};

static int read_theta0(const Data *d, AlqParams *p, char *msg, size_t len)
{
    const int n = d->integer[VR_model_n], m = d->integer[VR_model_m];
    int i, k = 0;
    if (!(n >= 1 && n <= ALQ_N_MAX)) {
        snprintf(msg, len, "model_n = %d is outside its declared range [1, %d]", n, ALQ_N_MAX);
        return -1;
    }
    if (!(m >= 0 && m <= n - 1)) {
        snprintf(msg, len, "model_m = %d must satisfy 0 <= model_m <= model_n - 1 = %d", m, n - 1);
        return -1;
    }
    for (i = 0; i < 2 * ALQ_N_MAX; ++i) {
        const int is_b = i < ALQ_N_MAX, j = is_b ? i : i - ALQ_N_MAX;
        const double v = d->real[is_b ? THETA_B_VR[j] : THETA_A_VR[j]];
        if ((is_b ? j > m : j >= n) && v != 0.0) {
            snprintf(msg, len, "%s = %.17g is not used by the model (model_n = %d, model_m = %d); set it to 0 or "
                     "raise model_n / model_m", VAR_NAMES[is_b ? THETA_B_VR[j] : THETA_A_VR[j]], v, n, m);
            return -1;
        }
    }
    p->n = n;
    p->m = m;
    for (i = m; i >= 0; --i) p->theta0[k++] = d->real[THETA_B_VR[i]];
    for (i = n - 1; i >= 0; --i) p->theta0[k++] = d->real[THETA_A_VR[i]];
    return 0;
}

/* The AlqParams of the current parameter values (AlqController.py _params); -1 with a message if a string is
 * unknown. */
static int read_params(const Data *d, AlqParams *p, char *msg, size_t len)
{
    alq_params_default(p);
    const char *mode = d->str[VR_mode], *form = d->str[VR_reference_form], *gain = d->str[VR_gain_update];
    /* checked in the order of AlqParams.__post_init__ (reference_form first) */
    if (strcmp(form, "eq4") == 0) p->reference_form = ALQ_REF_EQ4;
    else if (strcmp(form, "anchored") == 0) p->reference_form = ALQ_REF_ANCHORED;
    else {
        snprintf(msg, len, "AlqParams.reference_form must be one of ('eq4', 'anchored') (got '%s')", form);
        return -1;
    }
    if (strcmp(mode, "alq") == 0) p->mode = ALQ_MODE_ALQ;
    else if (strcmp(mode, "ordinary_alq") == 0) p->mode = ALQ_MODE_ORDINARY;
    else if (strcmp(mode, "passive") == 0) p->mode = ALQ_MODE_PASSIVE;
    else if (strcmp(mode, "skyhook") == 0) p->mode = ALQ_MODE_SKYHOOK;
    else {
        snprintf(msg, len, "AlqParams.mode must be one of ('alq', 'ordinary_alq', 'passive', 'skyhook') (got '%s')",
                 mode);
        return -1;
    }
    if (strcmp(gain, "are") == 0) p->gain_update = ALQ_GAIN_ARE;
    else if (strcmp(gain, "newton") == 0) p->gain_update = ALQ_GAIN_NEWTON;
    else {
        snprintf(msg, len, "AlqParams.gain_update must be one of ('are', 'newton') (got '%s')", gain);
        return -1;
    }
    p->r_min = d->real[VR_r_min];
    p->r_max = d->real[VR_r_max];
    p->r_init = d->real[VR_r_init];
    p->k_ref = d->real[VR_k_ref];
    p->acc_scale = d->real[VR_acc_scale];
    p->lpf_cutoff = d->real[VR_lpf_cutoff];
    p->hf_cutoff = d->real[VR_hf_cutoff];
    p->tau0 = d->real[VR_tau0];
    p->lq_weight = d->real[VR_lq_weight];
    p->q1 = d->real[VR_q1];
    p->observer_pole = d->real[VR_observer_pole];
    p->filter_pole = d->real[VR_filter_pole];
    p->gamma = d->real[VR_gamma];
    p->alpha_n = d->real[VR_alpha_n];
    p->b0_min_frac = d->real[VR_b0_min_frac];
    p->box_frac = d->real[VR_box_frac];
    p->sigma0 = d->real[VR_sigma0];
    p->sigma_m0 = d->real[VR_sigma_m0];
    p->dead_zone = d->real[VR_dead_zone];
    p->stability_margin = d->real[VR_stability_margin];
    p->ref_change_tol = d->real[VR_ref_change_tol];
    p->velocity_gain = d->real[VR_velocity_gain];
    p->velocity_cutoff = d->real[VR_velocity_cutoff];
    p->headroom = d->real[VR_headroom];
    p->skyhook_c = d->real[VR_skyhook_c];
    p->arm_length = d->real[VR_arm_length];
    p->strut_lever = d->real[VR_strut_lever];
    p->strut_c1 = d->real[VR_strut_c1];
    p->strut_c2_bump = d->real[VR_strut_c2_bump];
    p->strut_c2_reb = d->real[VR_strut_c2_reb];
    p->anchor_cutoff = d->real[VR_anchor_cutoff] >= ALQ_FMU_UNLIMITED ? INFINITY : d->real[VR_anchor_cutoff];
    if (read_theta0(d, p, msg, len) != 0) return -1;
    p->torque_scale = d->real[VR_torque_scale];
    p->tau_max = d->real[VR_tau_max] >= ALQ_FMU_UNLIMITED ? INFINITY : d->real[VR_tau_max];
    p->gain_update_steps = d->integer[VR_gain_update_steps];
    p->foh = d->integer[VR_foh] != 0;
    p->dt = ALQ_FMU_DT;
    return 0;
}

/* Build the channel from the parameters and reset it at the arm_angle input (AlqController.build_model). */
static int build_model(Data *d, char *msg, size_t len)
{
    AlqParams p;
    d->built = 0;
#define ALQ_RANGE_CHECK(name, arr, lo, hi)                                                                           \
    if (!((double)d->arr[VR_##name] >= (double)(lo) && (double)d->arr[VR_##name] <= (double)(hi))) {                 \
        snprintf(msg, len, #name " = %.17g is outside its declared range [%.17g, %.17g]", (double)d->arr[VR_##name], \
                 (double)(lo), (double)(hi));                                                                        \
        return -1;                                                                                                   \
    }
    if (read_params(d, &p, msg, len) != 0) return -1;
    if (alq_channel_init(&d->ch, &p, msg, len) != ALQ_OK) return -1; /* AlqParams' own messages first */
    ALQ_FMU_RANGES(ALQ_RANGE_CHECK)
#undef ALQ_RANGE_CHECK
    if (alq_channel_reset(&d->ch, d->real[VR_arm_angle], NAN, msg, len) != ALQ_OK) return -1;
    d->built = 1;
    return 0;
}

static double output_value(const Data *d, int vr)
{
    double v[ALQ_THETA_MAX];
    const AlqChannel *c = &d->ch;
    int i;
    if (!d->built) return 0.0;
    switch (vr) {
    case VR_tau_cmd: return c->tau_cmd;
    case VR_reference: return c->reference;
    case VR_estimation_error: return c->estimation_error;
    default: break;
    }
    for (i = 0; i < ALQ_N_MAX; ++i) { /* theta = (b_m .. b_0, a_(n-1) .. a_0); unused entries read 0 */
        if (vr == THETA_HAT_B_VR[i] || vr == THETA_HAT_A_VR[i]) {
            const int is_b = vr == THETA_HAT_B_VR[i];
            if (is_b ? i > c->m : i >= c->n) return 0.0;
            alq_channel_theta_hat(c, v);
            return is_b ? v[c->m - i] : v[c->nb + c->n - 1 - i];
        }
    }
    for (i = 0; i < ALQ_NMAX; ++i) {
        if (vr == LQ_GAIN_VR[i]) {
            if (i >= c->nst) return 0.0;
            alq_channel_lq_gain(c, v);
            return v[i];
        }
    }
    return 0.0;
}

/* -------------------------------------------------------------------------------------------- helpers */
static Instance *inst_of(fmi2Component c) { return (Instance *)c; }

static fmi2Status fail(Instance *in, const char *fn, const char *fmt_detail, const char *detail)
{
    LOG_ERROR(in, "%s: %s %s", fn, fmt_detail, detail ? detail : "");
    return fmi2Error;
}

static int check_vr(Instance *in, const char *fn, fmi2ValueReference vr, int type)
{
    static const char *const type_names[] = {"Real", "Integer", "Boolean", "String"};
    if (vr >= ALQ_FMU_NVARS) {
        LOG_ERROR(in, "%s: unknown value reference %u (this FMU has 0..%d)", fn, vr, ALQ_FMU_NVARS - 1);
        return 0;
    }
    if (VAR_TYPES[vr] != type) {
        LOG_ERROR(in, "%s: variable %s (value reference %u) is not of type %s", fn, VAR_NAMES[vr], vr,
                  type_names[type]);
        return 0;
    }
    return 1;
}

/* may the variable vr be set now? (parameters before the end of initialization, inputs in init and step mode) */
static int check_settable(Instance *in, const char *fn, fmi2ValueReference vr)
{
    int caus = VAR_CAUS[vr], mode = in->d.mode;
    if (caus == C_output) {
        LOG_ERROR(in, "%s: %s is an output and cannot be set", fn, VAR_NAMES[vr]);
        return 0;
    }
    if (caus == C_parameter && mode != M_INSTANTIATED && mode != M_INIT) {
        LOG_ERROR(in, "%s: fixed parameter %s cannot be set after fmi2ExitInitializationMode (reset or "
                  "re-instantiate the FMU)", fn, VAR_NAMES[vr]);
        return 0;
    }
    if (mode == M_TERMINATED || mode == M_ERROR) {
        LOG_ERROR(in, "%s: %s cannot be set after fmi2Terminate or an error", fn, VAR_NAMES[vr]);
        return 0;
    }
    return 1;
}

#define NEED(c)                                                                                                      \
    Instance *in = inst_of(c);                                                                                       \
    if (!in) return fmi2Error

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
    snprintf(in->name, sizeof(in->name), "%s", instanceName ? instanceName : "AlqControllerNative");
    in->logging_on = loggingOn ? 1 : 0;
    if (fmuType != fmi2CoSimulation) {
        LOG_ERROR(in, "fmi2Instantiate: AlqControllerNative supports co-simulation only (fmuType = fmi2CoSimulation)");
        free(in);
        return NULL;
    }
    if (!fmuGUID || strcmp(fmuGUID, ALQ_FMU_GUID) != 0) {
        LOG_ERROR(in, "fmi2Instantiate: GUID mismatch: the binary is %s, the modelDescription.xml says %s",
                  ALQ_FMU_GUID, fmuGUID ? fmuGUID : "(null)");
        free(in);
        return NULL;
    }
    set_defaults(&in->d);
    in->d.mode = M_INSTANTIATED;
    return in;
}

void fmi2FreeInstance(fmi2Component c)
{
    free(c);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    NEED(c);
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    if (in->d.mode != M_INSTANTIATED) return fail(in, "fmi2SetupExperiment", "only allowed after fmi2Instantiate", 0);
    if (!isfinite(startTime)) return fail(in, "fmi2SetupExperiment", "startTime must be finite", 0);
    in->d.t0 = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    char msg[MSG_LEN];
    NEED(c);
    if (in->d.mode != M_INSTANTIATED) return fail(in, "fmi2EnterInitializationMode", "only allowed after "
                                                  "fmi2Instantiate or fmi2Reset", 0);
    in->d.mode = M_INIT;
    build_model(&in->d, msg, sizeof(msg)); /* initial outputs readable; a refusal is reported at exit */
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    char msg[MSG_LEN];
    NEED(c);
    if (in->d.mode != M_INIT) return fail(in, "fmi2ExitInitializationMode", "only allowed in initialization mode", 0);
    if (build_model(&in->d, msg, sizeof(msg)) != 0) {
        LOG_ERROR(in, "AlqControllerNative '%s': invalid parameters: %s", in->name, msg);
        in->d.mode = M_ERROR;
        return fmi2Error;
    }
    in->d.n_steps = 0;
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
    in->d.mode = M_INSTANTIATED;
    return fmi2OK;
}

/* -------------------------------------------------------------------------------------------- get / set */
fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[])
{
    size_t i;
    NEED(c);
    if (nvr && (!vr || !value)) return fail(in, "fmi2GetReal", "NULL argument", 0);
    for (i = 0; i < nvr; ++i) {
        if (!check_vr(in, "fmi2GetReal", vr[i], T_Real)) return fmi2Error;
        value[i] = VAR_CAUS[vr[i]] == C_output ? output_value(&in->d, (int)vr[i]) : in->d.real[vr[i]];
    }
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[])
{
    size_t i;
    NEED(c);
    if (nvr && (!vr || !value)) return fail(in, "fmi2GetInteger", "NULL argument", 0);
    for (i = 0; i < nvr; ++i) {
        if (!check_vr(in, "fmi2GetInteger", vr[i], T_Integer)) return fmi2Error;
        value[i] = in->d.integer[vr[i]];
    }
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[])
{
    size_t i;
    NEED(c);
    if (nvr && (!vr || !value)) return fail(in, "fmi2GetBoolean", "NULL argument", 0);
    for (i = 0; i < nvr; ++i) {
        if (!check_vr(in, "fmi2GetBoolean", vr[i], T_Boolean)) return fmi2Error;
        value[i] = in->d.integer[vr[i]] ? fmi2True : fmi2False;
    }
    return fmi2OK;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[])
{
    size_t i;
    NEED(c);
    if (nvr && (!vr || !value)) return fail(in, "fmi2GetString", "NULL argument", 0);
    for (i = 0; i < nvr; ++i) {
        if (!check_vr(in, "fmi2GetString", vr[i], T_String)) return fmi2Error;
        value[i] = in->d.str[vr[i]];
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[])
{
    size_t i;
    NEED(c);
    if (nvr && (!vr || !value)) return fail(in, "fmi2SetReal", "NULL argument", 0);
    for (i = 0; i < nvr; ++i) { /* check all first: a refused call changes nothing */
        if (!check_vr(in, "fmi2SetReal", vr[i], T_Real) || !check_settable(in, "fmi2SetReal", vr[i]))
            return fmi2Error;
        if (VAR_CAUS[vr[i]] == C_input && !isfinite(value[i])) {
            LOG_ERROR(in, "AlqControllerNative '%s': input %s = %g refused at t = %.17g s: inputs must be finite "
                      "(check the sensor signal or the connection feeding it)", in->name, VAR_NAMES[vr[i]],
                      value[i], in->d.t0 + (double)in->d.n_steps * ALQ_FMU_DT);
            return fmi2Error;
        }
    }
    for (i = 0; i < nvr; ++i) in->d.real[vr[i]] = value[i];
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[])
{
    size_t i;
    NEED(c);
    if (nvr && (!vr || !value)) return fail(in, "fmi2SetInteger", "NULL argument", 0);
    for (i = 0; i < nvr; ++i)
        if (!check_vr(in, "fmi2SetInteger", vr[i], T_Integer) || !check_settable(in, "fmi2SetInteger", vr[i]))
            return fmi2Error;
    for (i = 0; i < nvr; ++i) in->d.integer[vr[i]] = value[i];
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[])
{
    size_t i;
    NEED(c);
    if (nvr && (!vr || !value)) return fail(in, "fmi2SetBoolean", "NULL argument", 0);
    for (i = 0; i < nvr; ++i)
        if (!check_vr(in, "fmi2SetBoolean", vr[i], T_Boolean) || !check_settable(in, "fmi2SetBoolean", vr[i]))
            return fmi2Error;
    for (i = 0; i < nvr; ++i) in->d.integer[vr[i]] = value[i] ? 1 : 0;
    return fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[])
{
    size_t i;
    NEED(c);
    if (nvr && (!vr || !value)) return fail(in, "fmi2SetString", "NULL argument", 0);
    for (i = 0; i < nvr; ++i) {
        if (!check_vr(in, "fmi2SetString", vr[i], T_String) || !check_settable(in, "fmi2SetString", vr[i]))
            return fmi2Error;
        if (!value[i] || strlen(value[i]) >= STR_LEN) {
            LOG_ERROR(in, "fmi2SetString: %s must be a string of fewer than %d characters (one of the names in its "
                      "description)", VAR_NAMES[vr[i]], STR_LEN);
            return fmi2Error;
        }
    }
    for (i = 0; i < nvr; ++i) strcpy(in->d.str[vr[i]], value[i]);
    return fmi2OK;
}

/* -------------------------------------------------------------------------------------------- stepping */
fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    Data *d;
    double h = communicationStepSize, k_real, expected;
    long long k, i;
    NEED(c);
    (void)noSetFMUStatePriorToCurrentPoint;
    d = &in->d;
    if (d->mode != M_STEP) {
        LOG_ERROR(in, "AlqControllerNative '%s': fmi2DoStep is only allowed after fmi2ExitInitializationMode "
                  "(and before fmi2Terminate or an error)", in->name);
        return fmi2Error;
    }
    k_real = floor(h / ALQ_FMU_DT + 0.5);
    if (!(h > 0.0) || !isfinite(h) || k_real < 1.0 || fabs(h - k_real * ALQ_FMU_DT) > STEP_TOL * h ||
        k_real > 1e15) {
        LOG_ERROR(in, "AlqControllerNative '%s': communication step size %.17g s refused at t = %.17g s: the "
                  "controller samples at 1 kHz, so the step must be an integer multiple of 0.001 s (e.g. 0.001, "
                  "0.002, 0.01). Fix: set the master's step (fmpy simulate: --output-interval 0.001).", in->name, h,
                  currentCommunicationPoint);
        return fmi2Error;
    }
    expected = d->t0 + (double)d->n_steps * ALQ_FMU_DT;
    if (currentCommunicationPoint != expected &&
        !(fabs(currentCommunicationPoint - expected) <= fmax(STEP_TOL * fmax(fabs(currentCommunicationPoint),
                                                                         fabs(expected)), 1e-12))) {
        LOG_ERROR(in, "AlqControllerNative '%s': expected currentCommunicationPoint = %.17g s but got %.17g s "
                  "(communication points must continue the last one).", in->name, expected,
                  currentCommunicationPoint);
        return fmi2Error;
    }
    k = (long long)k_real;
    for (i = 0; i < k; ++i) {
        char msg[MSG_LEN];
        double ta = d->integer[VR_use_measured_torque] ? d->real[VR_tau_applied] : NAN;
        if (alq_channel_step(&d->ch, d->real[VR_arm_angle], d->real[VR_acc_vertical], ta, NAN,
                             d->real[VR_body_velocity], d->real[VR_arm_rate], msg, sizeof(msg)) != ALQ_OK) {
            LOG_ERROR(in, "AlqControllerNative '%s': step at t = %.17g s failed: %s", in->name,
                      d->t0 + (double)d->n_steps * ALQ_FMU_DT, msg);
            d->mode = M_ERROR;
            return fmi2Error;
        }
        d->n_steps += 1;
    }
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c)
{
    NEED(c);
    return fail(in, "fmi2CancelStep", "is not supported (fmi2DoStep never returns fmi2Pending)", 0);
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    NEED(c);
    (void)s;
    (void)value;
    return fail(in, "fmi2GetStatus", "is not supported (no asynchronous steps)", 0);
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    NEED(c);
    if (s == fmi2LastSuccessfulTime && value) {
        *value = in->d.t0 + (double)in->d.n_steps * ALQ_FMU_DT;
        return fmi2OK;
    }
    return fail(in, "fmi2GetRealStatus", "supports fmi2LastSuccessfulTime only", 0);
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{
    NEED(c);
    (void)s;
    (void)value;
    return fail(in, "fmi2GetIntegerStatus", "is not supported", 0);
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    NEED(c);
    if (s == fmi2Terminated && value) {
        *value = fmi2False;
        return fmi2OK;
    }
    return fail(in, "fmi2GetBooleanStatus", "supports fmi2Terminated only", 0);
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{
    NEED(c);
    (void)s;
    (void)value;
    return fail(in, "fmi2GetStringStatus", "is not supported", 0);
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[])
{
    NEED(c);
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    return fail(in, "fmi2SetRealInputDerivatives", "is not supported (canInterpolateInputs = false)", 0);
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[])
{
    NEED(c);
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    return fail(in, "fmi2GetRealOutputDerivatives", "is not supported (maxOutputDerivativeOrder = 0)", 0);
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
    return fail(in, "fmi2GetDirectionalDerivative", "is not supported (providesDirectionalDerivative = false)", 0);
}

/* -------------------------------------------------------------------------------------------- FMU state */
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    State *s;
    NEED(c);
    if (!FMUstate) return fail(in, "fmi2GetFMUstate", "NULL argument", 0);
    s = (State *)(*FMUstate);
    if (!s) {
        s = (State *)calloc(1, sizeof(State));
        if (!s) return fail(in, "fmi2GetFMUstate", "out of memory", 0);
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
    if (!s || memcmp(s->magic, STATE_MAGIC, sizeof(STATE_MAGIC)) != 0)
        return fail(in, "fmi2SetFMUstate", "not an FMU state of AlqControllerNative", 0);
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
    (void)FMUstate;
    if (!size) return fail(in, "fmi2SerializedFMUstateSize", "NULL argument", 0);
    *size = sizeof(State);
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size)
{
    const State *s = (const State *)FMUstate;
    NEED(c);
    if (!s || memcmp(s->magic, STATE_MAGIC, sizeof(STATE_MAGIC)) != 0)
        return fail(in, "fmi2SerializeFMUstate", "not an FMU state of AlqControllerNative", 0);
    if (!serializedState || size < sizeof(State))
        return fail(in, "fmi2SerializeFMUstate", "buffer smaller than fmi2SerializedFMUstateSize", 0);
    memcpy(serializedState, s, sizeof(State));
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate)
{
    State *s;
    NEED(c);
    if (!serializedState || !FMUstate || size != sizeof(State) ||
        memcmp(serializedState, STATE_MAGIC, sizeof(STATE_MAGIC)) != 0)
        return fail(in, "fmi2DeSerializeFMUstate", "not a serialized state of this AlqControllerNative build "
                    "(same FMU version and platform needed)", 0);
    s = (State *)(*FMUstate);
    if (!s) {
        s = (State *)calloc(1, sizeof(State));
        if (!s) return fail(in, "fmi2DeSerializeFMUstate", "out of memory", 0);
    }
    memcpy(s, serializedState, sizeof(State));
    *FMUstate = s;
    return fmi2OK;
}
