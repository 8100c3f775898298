/* FMI 2.0 co-simulation wrapper of the native quarter car (QuarterCarNative.fmu), written for this project.
 *
 * Behaviour = QuarterCar.fmu (fmus/faces/quarter_car.py on fmus/layer.py): the variables of qc_fmu_vars.h;
 * parameters are read at fmi2ExitInitializationMode (a refused set fails that call with fmi2Error and the message of
 * the Python model); non-finite inputs are refused by fmi2SetReal with fmi2Error; a communication step that is an
 * integer multiple of 1 ms runs that many 1 ms model steps with the inputs held, any other step is refused; the
 * envelope warnings of fmus/envelope.py. No allocation per step (the ISO 8608 tables are built at initialization),
 * no global state but the read-only ziggurat tables, no dependency but libc and libm. Log messages contain no '%'.
 * The fmi2* functions are fmus/native/fmi2_common.c's (the FMI layer shared by every C FMU of the project); this file
 * is the model: the variable tables, parameters, road, realism, outputs, envelope and one 1 ms step (fmi2c_model). */
#include "fmi2_common.h"

#include "qc_fmu_guid.h"
#include "qc_fmu_vars.h"
#include "tp_quarter_car.h"

#include <ctype.h>
#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define STR_LEN FMI2C_STR_LEN
#define MSG_LEN 1024
#define FMU_DT 1e-3
#define UNLIMITED 1e30
#define NAME "QuarterCarNative"
#define MODEL "QuarterCar" /* the model name in messages, as the Python face writes it */

static const char *const VAR_NAMES[QC_FMU_NVARS] = {
#define X(vr, name, type, causality, start) #name,
    QC_FMU_VARIABLES(X)
#undef X
};
static const int VAR_TYPES[QC_FMU_NVARS] = {
#define X(vr, name, type, causality, start) FMI2C_T_##type,
    QC_FMU_VARIABLES(X)
#undef X
};
static const int VAR_CAUS[QC_FMU_NVARS] = {
#define X(vr, name, type, causality, start) FMI2C_C_##causality,
    QC_FMU_VARIABLES(X)
#undef X
};

typedef struct Envelope {
    int acc_on, disp_on, arm_on, warned_acc, warned_disp, warned_stop, warned_finite, since_set;
    double acc_max, disp_max, stop_time, a_lo, a_hi, since;
} Envelope;

/* the road selection the tables were built for (compared on fmi2SetFMUstate) */
typedef struct RoadKey {
    int kind, external, built;
    TpRoad shape; /* pointers zeroed */
} RoadKey;

/* Everything an FMU state holds (copied by value). */
typedef struct Data {
    Fmi2cCore core; /* mode, start time, 1 ms steps since exitInitializationMode */
    int built;
    double real[QC_FMU_NVARS];
    int integer[QC_FMU_NVARS];
    char str[QC_FMU_NVARS][STR_LEN];
    int external;
    RoadKey road_key;
    Envelope env;
    TpQuarterCar qc;
} Data;

typedef struct Instance {
    Fmi2cInstance base; /* callbacks, name, logging (fmi2_common) */
    TpRoad road; /* owns the ISO 8608 tables */
    RoadKey road_key;
    Data d;
} Instance;

#define LOG_ERROR FMI2C_LOG_ERROR
#define LOG_WARNING FMI2C_LOG_WARNING

/* -------------------------------------------------------------------------------------------- parameters */
static void set_defaults(Data *d)
{
    memset(d, 0, sizeof(*d));
#define X_Real(vr, start) d->real[vr] = (start);
#define X_Integer(vr, start) d->integer[vr] = (start);
#define X_Boolean(vr, start) d->integer[vr] = (start);
#define X_String(vr, start) snprintf(d->str[vr], STR_LEN, "%s", (start));
#define X(vr, name, type, causality, start) X_##type(vr, start)
    QC_FMU_VARIABLES(X)
#undef X
#undef X_Real
#undef X_Integer
#undef X_Boolean
#undef X_String
}

static double fmi_limit(double v) { return v >= UNLIMITED ? INFINITY : v; }

/* str(x).strip().lower() */
static void norm(const char *s, char *out)
{
    size_t n;
    while (*s && isspace((unsigned char)*s)) ++s;
    snprintf(out, STR_LEN, "%s", s);
    n = strlen(out);
    while (n && isspace((unsigned char)out[n - 1])) out[--n] = 0;
    for (n = 0; out[n]; ++n) out[n] = (char)tolower((unsigned char)out[n]);
}

static int read_params(const Data *d, TpQuarterCarParams *p)
{
    const double *R = d->real;
    tp_quarter_car_params_default(p);
    p->arm.L_a = R[VR_L_a];
    p->arm.r_arm = R[VR_r_arm];
    p->arm.m_arm = R[VR_m_arm];
    p->arm.I_arm_cg = R[VR_I_arm_cg];
    p->arm.m_w = R[VR_m_w];
    p->arm.lever_l_d = R[VR_lever_l_d];
    p->arm.lever_bend = R[VR_lever_bend];
    p->arm.a0 = R[VR_a0];
    p->arm.strut_beta0 = R[VR_strut_beta0];
    p->arm.strut_l0 = R[VR_strut_l0];
    p->arm.a_stop_lo = R[VR_a_stop_lo];
    p->arm.a_stop_hi = R[VR_a_stop_hi];
    p->arm.k_stop = R[VR_k_stop];
    p->arm.c_stop = R[VR_c_stop];
    p->arm.custom_mount = d->integer[VR_custom_mount] != 0;
    p->arm.xi_D = R[VR_xi_D];
    p->arm.eta_D = R[VR_eta_D];
    p->strut.A_p = R[VR_A_p];
    p->strut.n_poly = R[VR_n_poly];
    p->strut.p_atm = R[VR_p_atm];
    p->strut.k_w_target = R[VR_k_w_target];
    p->strut.c1 = R[VR_c1];
    p->strut.c2_bump = R[VR_c2_bump];
    p->strut.c2_reb = R[VR_c2_reb];
    p->strut.V_min_frac = R[VR_V_min_frac];
    if (R[VR_p_s] != 0.0 || R[VR_V_s] != 0.0) {
        p->strut.design_mode = 0;
        p->strut.p_s = R[VR_p_s];
        p->strut.V_s = R[VR_V_s];
    }
    p->tyre.R0 = R[VR_R0];
    p->tyre.k_t = R[VR_k_t];
    p->tyre.c_t = R[VR_c_t];
    p->M_q = R[VR_M_q];
    p->g = R[VR_g];
    p->tau_max = fmi_limit(R[VR_tau_max]);
    return 0;
}

/* make_road_from (fmus/plant_vars.py) into key->shape (no tables yet) */
static int read_road(const Data *d, RoadKey *key, char *msg, size_t len)
{
    static const char *const kinds[] = {"bump", "ramp", "sine", "iso8608", "flat", "external"};
    static const int codes[] = {TP_ROAD_BUMP, TP_ROAD_RAMP, TP_ROAD_SINE, TP_ROAD_ISO8608, TP_ROAD_FLAT, -1};
    char kind[STR_LEN], sides[STR_LEN], mode[STR_LEN];
    int i, code = -2;
    TpRoad *r = &key->shape;
    memset(key, 0, sizeof(*key));
    norm(d->str[VR_road_kind], kind);
    for (i = 0; i < 6; ++i)
        if (strcmp(kind, kinds[i]) == 0) code = codes[i];
    if (code == -2) {
        snprintf(msg, len, "road_kind '%s' is unknown; use one of bump, ramp, sine, iso8608, flat, external",
                 d->str[VR_road_kind]);
        return -1;
    }
    norm(d->str[VR_road_sides], sides);
    if (strcmp(sides, "both") && strcmp(sides, "left") && strcmp(sides, "right")) {
        snprintf(msg, len, "road_sides '%s' is unknown; use one of both, left, right", d->str[VR_road_sides]);
        return -1;
    }
    key->external = code == -1;
    key->kind = code == -1 ? TP_ROAD_FLAT : code;
    tp_road_default(r, key->kind);
    if (code == -1 || code == TP_ROAD_FLAT) return 0;
    r->speed = d->real[VR_road_speed];
    if (code == TP_ROAD_ISO8608) {
        char cls[STR_LEN];
        const char *c = d->str[VR_road_class];
        size_t n;
        snprintf(cls, STR_LEN, "%s", c);
        for (n = 0; cls[n]; ++n) cls[n] = (char)toupper((unsigned char)cls[n]);
        if (strlen(cls) != 1 || cls[0] < 'A' || cls[0] > 'H') {
            snprintf(msg, len, "ISO8608Road.road_class must be one of ['A', 'B', 'C', 'D', 'E', 'F', 'G', 'H'] "
                     "(got '%s')", c);
            return -1;
        }
        r->road_class = cls[0] - 'A';
        if (!(d->real[VR_road_speed] > 0.0) || !isfinite(d->real[VR_road_speed])) {
            char b[32];
            if (!isfinite(d->real[VR_road_speed]))
                snprintf(msg, len, "ISO8608Road.speed must be finite (got %s)", tp_repr(d->real[VR_road_speed], b));
            else
                snprintf(msg, len, "ISO8608Road.speed must be > 0 m/s (got %s)", tp_repr(d->real[VR_road_speed], b));
            return -1;
        }
        if (d->integer[VR_road_seed] < 0) {
            snprintf(msg, len, "ISO8608Road.seed must be an integer >= 0 (got %d)", d->integer[VR_road_seed]);
            return -1;
        }
        r->seed = (unsigned long long)d->integer[VR_road_seed];
        if (strcmp(d->str[VR_road_lateral], "identical") == 0) r->independent = 0;
        else if (strcmp(d->str[VR_road_lateral], "independent") == 0) r->independent = 1;
        else {
            snprintf(msg, len, "ISO8608Road.lateral must be 'identical' or 'independent' (got '%s')",
                     d->str[VR_road_lateral]);
            return -1;
        }
    } else {
        const char *owner = code == TP_ROAD_BUMP ? "BumpRoad" : code == TP_ROAD_RAMP ? "RampRoad" : "SineRoad";
        r->h = d->real[VR_road_h];
        snprintf(mode, STR_LEN, "%s", d->str[VR_road_mode]);
        for (i = 0; mode[i]; ++i) mode[i] = (char)tolower((unsigned char)mode[i]);
        if (strcmp(mode, "time") == 0) r->space_mode = 0;
        else if (strcmp(mode, "space") == 0) r->space_mode = 1;
        else {
            snprintf(msg, len, "%s.mode must be 'time' or 'space' (or the codes {0: 'time', 1: 'space'}) (got '%s')",
                     owner, d->str[VR_road_mode]);
            return -1;
        }
        r->on[0] = strcmp(sides, "right") != 0;
        r->on[1] = strcmp(sides, "left") != 0;
    }
    r->t0 = d->real[VR_road_t0];
    return 0;
}

static int same_road(const RoadKey *a, const RoadKey *b)
{
    return a->built && b->built && memcmp(a, b, sizeof(*a)) == 0;
}

static int read_realism(const Data *d, TpRealism *r, char *msg, size_t len)
{
    tp_realism_default(r);
    r->acc_bias = d->real[VR_acc_bias];
    r->acc_noise_rms = d->real[VR_acc_noise_rms];
    r->sensor_seed = d->integer[VR_sensor_seed];
    r->angle_resolution = d->real[VR_angle_resolution];
    r->actuator_lag = d->real[VR_actuator_lag];
    r->actuator_rate_max = fmi_limit(d->real[VR_actuator_rate_max]);
    r->actuator_delay = d->real[VR_actuator_delay];
    r->payload_mass = d->real[VR_payload_mass];
    r->gas_precharge_scale = d->real[VR_gas_precharge_scale];
    r->damping_scale = d->real[VR_damping_scale];
    r->tyre_stiffness_scale = d->real[VR_tyre_stiffness_scale];
    r->road_grade = d->real[VR_road_grade];
    return tp_realism_validate(r, msg, len);
}

/* point the model at the instance's road (the Data may come from another instance's FMU state) */
static void attach_road(Instance *in)
{
    Data *d = &in->d;
    d->qc.road = (d->road_key.kind == TP_ROAD_FLAT || d->external) ? NULL : &in->road;
}

/* (re)build the instance's road for the key (ISO tables only when the selection changed) */
static int ensure_road(Instance *in, const RoadKey *key, char *msg, size_t len)
{
    if (same_road(&in->road_key, key)) return 0;
    tp_road_free(&in->road);
    in->road_key.built = 0;
    in->road = key->shape;
    if (tp_road_init(&in->road, msg, len) != 0) return -1;
    in->road_key = *key;
    in->road_key.built = 1;
    return 0;
}

/* QuarterCar.build_model */
static int build_model(Instance *in, char *msg, size_t len)
{
    Data *d = &in->d;
    TpQuarterCarParams p;
    TpRealism rl;
    RoadKey key;
    int has_start;
    d->built = 0;
    read_params(d, &p);
    if (tp_quarter_car_params_validate(&p, msg, len) != 0) return -1;
    if (read_road(d, &key, msg, len) != 0) return -1;
    if (ensure_road(in, &key, msg, len) != 0) return -1;
    d->road_key = in->road_key;
    d->external = key.external;
    if (read_realism(d, &rl, msg, len) != 0) return -1;
    has_start = d->real[VR_start_angle] != p.arm.a0;
    if (d->integer[VR_n_sub] < 1) {
        snprintf(msg, len, "QuarterCar.n_sub must be an integer >= 1 (got %d)", d->integer[VR_n_sub]);
        return -1;
    }
    if (tp_qc_init(&d->qc, &p, (key.kind == TP_ROAD_FLAT || key.external) ? NULL : &in->road,
                   d->integer[VR_n_sub], has_start, d->real[VR_start_angle], &rl, msg, len) != 0)
        return -1;
    memset(&d->env, 0, sizeof(d->env));
    d->env.acc_max = d->real[VR_env_acc_max];
    d->env.disp_max = d->real[VR_env_disp_max];
    d->env.stop_time = d->real[VR_env_stop_time];
    d->env.acc_on = d->env.acc_max < 1e29;
    d->env.disp_on = d->env.disp_max < 1e29;
    d->env.arm_on = d->env.stop_time < 1e29;
    d->env.a_lo = p.arm.a_stop_lo;
    d->env.a_hi = p.arm.a_stop_hi;
    d->built = 1;
    return 0;
}

static double output_value(const Data *d, int vr)
{
    const TpQuarterCar *m = &d->qc;
    if (!d->built) return 0.0;
    switch (vr) {
    case VR_arm_angle: return m->arm_angle;
    case VR_arm_rate: return m->arm_rate;
    case VR_acc_body: return m->acc_body;
    case VR_body_z: return m->body_z;
    case VR_wheel_z: return m->wheel_z;
    case VR_tyre_force: return m->tyre_force;
    case VR_strut_pressure: return m->strut_pressure;
    case VR_strut_length: return m->strut_length;
    case VR_suspension_deflection: return m->suspension_deflection;
    case VR_tau_applied: return m->tau_applied;
    case VR_road_z_used: return m->road_z_used;
    case VR_arm_angle_meas: return m->arm_angle_meas;
    case VR_acc_body_meas: return m->acc_body_meas;
    default: return 0.0;
    }
}

/* fmus/envelope.py Envelope.check */
static void envelope_check(Instance *in, double t)
{
    Envelope *e = &in->d.env;
    const TpQuarterCar *m = &in->d.qc;
    char r[32];
    if (e->acc_on) {
        double v = m->acc_body, amax = e->acc_max;
        if (!(-amax <= v && v <= amax)) {
            if (!isfinite(v)) {
                if (!e->warned_finite)
                    LOG_WARNING(in, "envelope: output acc_body is not finite (%s) at t = %.6g s (reported once)",
                                tp_repr(v, r), t);
                e->warned_finite = 1;
            } else if (!e->warned_acc) {
                LOG_WARNING(in, "envelope: hull acceleration acc_body = %.4g m/s2 exceeds env_acc_max = %.4g m/s2 at "
                            "t = %.6g s; the model is outside its physical range, results past this point are not a "
                            "vehicle's (reported once)", v, amax, t);
                e->warned_acc = 1;
            }
            e->acc_on = 0;
        }
    }
    if (e->disp_on) {
        double v = m->body_z, dmax = e->disp_max;
        if (!(-dmax <= v && v <= dmax)) {
            if (!isfinite(v)) {
                if (!e->warned_finite)
                    LOG_WARNING(in, "envelope: output body_z is not finite (%s) at t = %.6g s (reported once)",
                                tp_repr(v, r), t);
                e->warned_finite = 1;
            } else if (!e->warned_disp) {
                LOG_WARNING(in, "envelope: hull displacement body_z = %.4g m exceeds env_disp_max = %.4g m at t = "
                            "%.6g s; the model is outside its physical range, results past this point are not a "
                            "vehicle's (reported once)", v, dmax, t);
                e->warned_disp = 1;
            }
            e->disp_on = 0;
        }
    }
    if (e->arm_on) {
        double a = m->arm_angle;
        if (!(e->a_lo < a && a < e->a_hi)) {
            if (!isfinite(a)) {
                if (!e->warned_finite)
                    LOG_WARNING(in, "envelope: output arm_angle is not finite (%s) at t = %.6g s (reported once)",
                                tp_repr(a, r), t);
                e->warned_finite = 1;
                e->arm_on = 0;
                return;
            }
            if (!e->since_set) {
                e->since_set = 1;
                e->since = t;
            }
            if (t - e->since > e->stop_time) {
                if (!e->warned_stop)
                    LOG_WARNING(in, "envelope: arm arm_angle = %.4g rad has been at its end stop (%s) since t = %.6g s, "
                                "longer than env_stop_time = %.4g s (t = %.6g s) (reported once)", a,
                                a <= e->a_lo ? "bump" : "rebound", e->since, e->stop_time, t);
                e->warned_stop = 1;
                e->arm_on = 0;
            }
        } else {
            e->since_set = 0;
        }
    }
}

/* -------------------------------------------------------------------------------------------- FMI hooks */
static Instance *inst_of(Fmi2cInstance *b) { return (Instance *)b; }

static void hook_defaults(Fmi2cInstance *b) { set_defaults(&inst_of(b)->d); }

static int hook_build(Fmi2cInstance *b, int exiting, char *msg, size_t len)
{
    (void)exiting;
    return build_model(inst_of(b), msg, len);
}

static double hook_output(Fmi2cInstance *b, fmi2ValueReference vr) { return output_value(&inst_of(b)->d, (int)vr); }

/* one 1 ms model step from t with the inputs held, then the envelope checks at t + 1 ms */
static int hook_sample(Fmi2cInstance *b, double t)
{
    Instance *in = inst_of(b);
    Data *d = &in->d;
    char msg[MSG_LEN];
    attach_road(in);
    if (tp_qc_step(&d->qc, t, FMU_DT, d->real[VR_tau_cmd], d->external, d->real[VR_road_z],
                   d->real[VR_road_zdot], msg, sizeof(msg)) != 0) {
        char rb[32];
        const char *colon = strstr(msg, "Error: ");
        LOG_ERROR(in, "%s '%s': step at t=%s s failed: %s%s", MODEL, in->base.name, tp_repr(t, rb),
                  colon ? "" : "ValueError: ", msg);
        return -1;
    }
    envelope_check(in, t + FMU_DT);
    return 0;
}

/* after fmi2SetFMUstate: the state's road tables on this instance */
static int hook_restored(Fmi2cInstance *b)
{
    Instance *in = inst_of(b);
    char msg[MSG_LEN];
    if (in->d.built && in->d.road_key.built && ensure_road(in, &in->d.road_key, msg, sizeof(msg)) != 0) {
        LOG_ERROR(in, "fmi2SetFMUstate: the road of the state cannot be rebuilt: %s", msg);
        return -1;
    }
    attach_road(in);
    return 0;
}

static void hook_release(Fmi2cInstance *b) { tp_road_free(&inst_of(b)->road); }

const Fmi2cModel fmi2c_model = {
    NAME, QC_FMU_GUID, QC_FMU_NVARS, VAR_NAMES, VAR_TYPES, VAR_CAUS,
    sizeof(Instance), offsetof(Instance, d), sizeof(Data),
    offsetof(Data, real), offsetof(Data, integer), offsetof(Data, str),
    FMU_DT, "the model steps at 1 kHz", 1, {'Q', 'C', 'N', 'A', 'T', 'V', '0', '1'},
    hook_defaults, hook_build, hook_output, hook_sample, NULL, hook_restored, hook_release, NULL,
};
