/* FMI 2.0 co-simulation wrapper of the native ALQ channel (AlqControllerNative.fmu), written for this project.
 *
 * Behaviour (docs/controller-fmu.md): the variables of AlqController.fmu (alq_fmu_vars.h); parameters are read at
 * fmi2ExitInitializationMode and validated like AlqParams (a refused value fails that call with fmi2Error and a
 * message naming the parameter and its limit); non-finite inputs are refused by fmi2SetReal with fmi2Error; a
 * communication step that is an integer multiple of 1 ms is run as that many 1 kHz controller samples with the
 * inputs held, any other step is refused with fmi2Error. No allocation per step (instances and FMU states are
 * allocated by fmi2Instantiate / fmi2GetFMUstate), no global state, no dependency but libc and libm.
 * Log messages are plain text without '%', so hosts that use them as printf formats are safe.
 * The fmi2* functions are fmi2_common.c's (the FMI layer shared by every C FMU of the project); this file is the
 * model: the variable tables, the parameters, the outputs and one controller sample (fmi2c_model). */
#include "fmi2_common.h"

#include "alq_channel.h"
#include "alq_fmu_guid.h"
#include "alq_fmu_vars.h"

#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <string.h>

#define STR_LEN FMI2C_STR_LEN
#define MSG_LEN 512

static const char *const VAR_NAMES[ALQ_FMU_NVARS] = {
#define X(vr, name, type, causality) #name,
    ALQ_FMU_VARIABLES(X)
#undef X
};
static const int VAR_TYPES[ALQ_FMU_NVARS] = {
#define X(vr, name, type, causality) FMI2C_T_##type,
    ALQ_FMU_VARIABLES(X)
#undef X
};
/* the String variables are value references 0 .. 2 (Data.str is indexed by value reference) */
typedef char alq_string_vrs_check[(VR_mode == 0 && VR_reference_form == 1 && VR_gain_update == 2 &&
                                   VR_r_min == 3) ? 1 : -1];
static const int VAR_CAUS[ALQ_FMU_NVARS] = {
#define X(vr, name, type, causality) FMI2C_C_##causality,
    ALQ_FMU_VARIABLES(X)
#undef X
};

/* Everything an FMU state must hold (copied by value). */
typedef struct Data {
    Fmi2cCore core;        /* mode, start time, samples since exitInitializationMode */
    int built;             /* channel built from the current parameters */
    double real[ALQ_FMU_NVARS];
    int integer[ALQ_FMU_NVARS]; /* Integer and Boolean values */
    char str[3][STR_LEN];  /* mode, reference_form, gain_update (indexed by value reference) */
    AlqChannel ch;
} Data;

typedef struct Instance {
    Fmi2cInstance base; /* callbacks, name, logging (fmi2_common) */
    Data d;
} Instance;

#define LOG_ERROR FMI2C_LOG_ERROR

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
    /* issue 18 items 3-4: inf -> the UNLIMITED stand-in, as the face publishes it */
    d->real[VR_tau_rate_max] = isinf(p.tau_rate_max) ? ALQ_FMU_UNLIMITED : p.tau_rate_max;
    d->real[VR_supervisor_power] = isinf(p.supervisor_power) ? ALQ_FMU_UNLIMITED : p.supervisor_power;
    d->real[VR_supervisor_tracking] = isinf(p.supervisor_tracking) ? ALQ_FMU_UNLIMITED : p.supervisor_tracking;
    d->real[VR_supervisor_duty] = isinf(p.supervisor_duty) ? ALQ_FMU_UNLIMITED : p.supervisor_duty;
    d->real[VR_supervisor_window] = p.supervisor_window;
    d->real[VR_supervisor_release] = p.supervisor_release;
    d->real[VR_supervisor_fade] = p.supervisor_fade;
    d->real[VR_supervisor_hold] = p.supervisor_hold;
    d->real[VR_supervisor_backoff] = p.supervisor_backoff;
    d->integer[VR_supervisor] = p.supervisor;
    d->integer[VR_supervisor_dissipative] = p.supervisor_dissipative;
    d->real[VR_ride_gain] = p.ride_gain; /* issue 18: the band-limited ride path */
    d->real[VR_ride_cutoff] = p.ride_cutoff;
    d->real[VR_ride_cancel] = p.ride_cancel;
    d->real[VR_supervisor_verify] = isinf(p.supervisor_verify) ? ALQ_FMU_UNLIMITED : p.supervisor_verify;
    d->real[VR_supervisor_verify_floor] = p.supervisor_verify_floor;
    d->real[VR_supervisor_verify_time] = p.supervisor_verify_time;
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
    else if (strcmp(mode, "ride") == 0) p->mode = ALQ_MODE_RIDE;
    else {
        snprintf(msg, len, "AlqParams.mode must be one of ('alq', 'ordinary_alq', 'passive', 'skyhook', 'ride') "
                 "(got '%s')", mode);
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
    /* issue 18 items 3-4 (fmi_limit: values >= UNLIMITED mean inf) */
#define ALQ_FMU_LIMIT(name) p->name = d->real[VR_##name] >= ALQ_FMU_UNLIMITED ? INFINITY : d->real[VR_##name]
    ALQ_FMU_LIMIT(tau_rate_max);
    ALQ_FMU_LIMIT(supervisor_power);
    ALQ_FMU_LIMIT(supervisor_tracking);
    ALQ_FMU_LIMIT(supervisor_duty);
    ALQ_FMU_LIMIT(supervisor_window);
    ALQ_FMU_LIMIT(supervisor_release);
    ALQ_FMU_LIMIT(supervisor_fade);
    ALQ_FMU_LIMIT(supervisor_hold);
    ALQ_FMU_LIMIT(supervisor_backoff);
    ALQ_FMU_LIMIT(supervisor_verify);
    ALQ_FMU_LIMIT(supervisor_verify_floor);
    ALQ_FMU_LIMIT(supervisor_verify_time);
#undef ALQ_FMU_LIMIT
    p->supervisor = d->integer[VR_supervisor] != 0;
    p->supervisor_dissipative = d->integer[VR_supervisor_dissipative] != 0;
    p->ride_gain = d->real[VR_ride_gain];
    p->ride_cutoff = d->real[VR_ride_cutoff];
    p->ride_cancel = d->real[VR_ride_cancel];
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
    case VR_supervisor_active: return c->sup_on && c->sup.active ? 1.0 : 0.0; /* issue 18 item 4 */
    case VR_supervisor_trips: return c->sup_on ? (double)c->sup.trips : 0.0;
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

/* -------------------------------------------------------------------------------------------- FMI hooks */
static Instance *inst_of(Fmi2cInstance *b) { return (Instance *)b; }

static void hook_defaults(Fmi2cInstance *b) { set_defaults(&inst_of(b)->d); }

static int hook_build(Fmi2cInstance *b, int exiting, char *msg, size_t len)
{
    (void)exiting;
    return build_model(&inst_of(b)->d, msg, len);
}

static double hook_output(Fmi2cInstance *b, fmi2ValueReference vr) { return output_value(&inst_of(b)->d, (int)vr); }

/* one 1 kHz controller sample from t with the inputs held */
static int hook_sample(Fmi2cInstance *b, double t)
{
    Instance *in = inst_of(b);
    Data *d = &in->d;
    char msg[MSG_LEN];
    double ta = d->integer[VR_use_measured_torque] ? d->real[VR_tau_applied] : NAN;
    if (alq_channel_step(&d->ch, d->real[VR_arm_angle], d->real[VR_acc_vertical], ta, NAN,
                         d->real[VR_body_velocity], d->real[VR_arm_rate], msg, sizeof(msg)) != ALQ_OK) {
        LOG_ERROR(in, "AlqControllerNative '%s': step at t = %.17g s failed: %s", b->name, t, msg);
        return -1;
    }
    return 0;
}

const Fmi2cModel fmi2c_model = {
    "AlqControllerNative", ALQ_FMU_GUID, ALQ_FMU_NVARS, VAR_NAMES, VAR_TYPES, VAR_CAUS,
    sizeof(Instance), offsetof(Instance, d), sizeof(Data),
    offsetof(Data, real), offsetof(Data, integer), offsetof(Data, str),
    ALQ_FMU_DT, "the controller samples at 1 kHz", 1, {'A', 'L', 'Q', 'N', 'A', 'T', 'V', '2'},
    hook_defaults, hook_build, hook_output, hook_sample, NULL, NULL, NULL, NULL,
};
