/* FMI 2.0 co-simulation wrapper of the native 9-DOF vehicle (VehicleNative.fmu), written for this project.
 *
 * Behaviour = Vehicle.fmu (fmus/faces/vehicle.py on fmus/layer.py): the variables of vh_fmu_vars.h;
 * parameters are read at fmi2ExitInitializationMode (a refused set fails that call with fmi2Error and the message of
 * the Python model); non-finite inputs are refused by fmi2SetReal with fmi2Error; a communication step that is an
 * integer multiple of 1 ms runs that many 1 ms model steps with the inputs held, any other step is refused; the
 * envelope warnings of fmus/envelope.py. No allocation per step (the ISO 8608 tables are built at initialization),
 * no global state but the read-only ziggurat tables, no dependency but libc and libm. Log messages contain no '%'. */
#include "fmi2Functions.h"

#include "tp_vehicle.h"
#include "vh_fmu_guid.h"
#include "vh_fmu_vars.h"

#include <ctype.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define STR_LEN 32
#define MSG_LEN 1024
#define STEP_TOL 1e-9
#define FMU_DT 1e-3
#define UNLIMITED 1e30
#define NAME "VehicleNative"
#define MODEL "Vehicle" /* the model name in messages, as the Python face writes it */

enum { M_INSTANTIATED = 0, M_INIT, M_STEP, M_TERMINATED, M_ERROR };
enum { T_Real, T_Integer, T_Boolean, T_String };
enum { C_parameter, C_input, C_output };

static const char *const VAR_NAMES[VH_FMU_NVARS] = {
#define X(vr, name, type, causality, start) #name,
    VH_FMU_VARIABLES(X)
#undef X
};
static const int VAR_TYPES[VH_FMU_NVARS] = {
#define X(vr, name, type, causality, start) T_##type,
    VH_FMU_VARIABLES(X)
#undef X
};
static const int VAR_CAUS[VH_FMU_NVARS] = {
#define X(vr, name, type, causality, start) C_##causality,
    VH_FMU_VARIABLES(X)
#undef X
};

typedef struct Envelope {
    int acc_on, disp_on, arm_on, warned_acc, warned_disp, warned_stop, warned_finite, since_set[4];
    double acc_max, disp_max, stop_time, a_lo, a_hi, since[4];
} Envelope;

/* the road selection the tables were built for (compared on fmi2SetFMUstate) */
typedef struct RoadKey {
    int kind, external, built;
    TpRoad shape; /* pointers zeroed */
} RoadKey;

/* Everything an FMU state holds (copied by value). */
typedef struct Data {
    int mode, built;
    double real[VH_FMU_NVARS];
    int integer[VH_FMU_NVARS];
    char str[VH_FMU_NVARS][STR_LEN];
    double t0;
    long long n_steps;
    int external;
    RoadKey road_key;
    Envelope env;
    TpVehicle veh;
} Data;

typedef struct Instance {
    fmi2CallbackFunctions cb;
    char name[128];
    int logging_on;
    TpRoad road; /* owns the ISO 8608 tables */
    RoadKey road_key;
    Data d;
} Instance;

typedef struct State {
    char magic[8];
    Data d;
} State;

static const char STATE_MAGIC[8] = {'V', 'H', 'N', 'A', 'T', 'V', '0', '1'};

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
#define LOG_WARNING(in, ...) log_msg(in, fmi2Warning, "logStatusWarning", __VA_ARGS__)

/* -------------------------------------------------------------------------------------------- parameters */
static void set_defaults(Data *d)
{
    memset(d, 0, sizeof(*d));
#define X_Real(vr, start) d->real[vr] = (start);
#define X_Integer(vr, start) d->integer[vr] = (start);
#define X_Boolean(vr, start) d->integer[vr] = (start);
#define X_String(vr, start) snprintf(d->str[vr], STR_LEN, "%s", (start));
#define X(vr, name, type, causality, start) X_##type(vr, start)
    VH_FMU_VARIABLES(X)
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

static int read_params(const Data *d, TpVehicleParams *p)
{
    const double *R = d->real;
    tp_vehicle_params_default(p);
    p->m_total = R[VR_m_total];
    p->I_yy = R[VR_I_yy];
    p->I_xx = R[VR_I_xx];
    p->h_cg = R[VR_h_cg];
    p->half_track = R[VR_half_track];
    p->g = R[VR_g];
    p->x_axles[0] = R[VR_x_axle_front];
    p->x_axles[1] = R[VR_x_axle_middle];
    p->x_axles[2] = R[VR_x_axle_rear];
    p->driver_seat[0] = R[VR_driver_seat_x];
    p->driver_seat[1] = R[VR_driver_seat_y];
    p->driver_seat[2] = R[VR_driver_seat_z];
    p->crew_seat[0] = R[VR_crew_seat_x];
    p->crew_seat[1] = R[VR_crew_seat_y];
    p->crew_seat[2] = R[VR_crew_seat_z];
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
    p->strut.A_p = R[VR_A_p];
    p->strut.n_poly = R[VR_n_poly];
    p->strut.p_atm = R[VR_p_atm];
    p->strut.k_w_target = R[VR_k_w_target];
    p->strut.c1 = R[VR_c1];
    p->strut.c2_bump = R[VR_c2_bump];
    p->strut.c2_reb = R[VR_c2_reb];
    p->strut.V_min_frac = R[VR_V_min_frac];
    p->tyre.R0 = R[VR_R0];
    p->tyre.k_t = R[VR_k_t];
    p->tyre.c_t = R[VR_c_t];
    p->rear.m_r = R[VR_m_r];
    p->rear.k_r = R[VR_k_r];
    p->rear.c_r_bump = R[VR_c_r_bump];
    p->rear.c_r_reb = R[VR_c_r_reb];
    p->rear.s_lo = R[VR_s_lo];
    p->rear.s_hi = R[VR_s_hi];
    p->rear.k_rstop = R[VR_k_rstop];
    p->tau_max = fmi_limit(R[VR_tau_max]);
    return 0;
}

/* make_road_from (fmus/plant_vars.py) into key->shape (no tables yet) */
static int read_road(const Data *d, RoadKey *key, char *msg, size_t len)
{
    static const char *const kinds[] = {"bump", "ramp", "sine", "iso8608", "flat"};
    static const int codes[] = {TP_ROAD_BUMP, TP_ROAD_RAMP, TP_ROAD_SINE, TP_ROAD_ISO8608, TP_ROAD_FLAT};
    char kind[STR_LEN], sides[STR_LEN], mode[STR_LEN];
    int i, code = -2;
    TpRoad *r = &key->shape;
    memset(key, 0, sizeof(*key));
    norm(d->str[VR_road_kind], kind);
    for (i = 0; i < 5; ++i)
        if (strcmp(kind, kinds[i]) == 0) code = codes[i];
    if (code == -2) {
        snprintf(msg, len, "road_kind '%s' is unknown; use one of bump, ramp, sine, iso8608, flat",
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
    r->payload_x = d->real[VR_payload_x];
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
    d->veh.road = d->road_key.kind == TP_ROAD_FLAT ? NULL : &in->road;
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

/* Vehicle.build_model */
static int build_model(Instance *in, char *msg, size_t len)
{
    Data *d = &in->d;
    TpVehicleParams p;
    TpRealism rl;
    RoadKey key;
    int i;
    d->built = 0;
    if (read_road(d, &key, msg, len) != 0) return -1;
    read_params(d, &p);
    if (tp_vehicle_params_validate(&p, msg, len) != 0) return -1;
    if (read_realism(d, &rl, msg, len) != 0) return -1;
    if (ensure_road(in, &key, msg, len) != 0) return -1;
    d->road_key = in->road_key;
    d->external = 0;
    if (tp_vehicle_init(&d->veh, &p, key.kind == TP_ROAD_FLAT ? NULL : &in->road, d->integer[VR_n_sub],
                        d->real[VR_road_speed], &rl, msg, len) != 0)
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
    for (i = 0; i < 4; ++i) d->env.since_set[i] = 0;
    d->built = 1;
    return 0;
}

static double output_value(const Data *d, int vr)
{
    if (!d->built) return 0.0;
    return d->veh.out[vr - VH_FMU_FIRST_OUTPUT];
}

/* fmus/envelope.py Envelope.check with the Vehicle face's signal lists */
static void envelope_check(Instance *in, double t)
{
    static const int acc_idx[4] = {TV_acc_heave, TV_acc_driver, TV_acc_crew, TV_acc_hull_mid};
    static const char *const acc_names[4] = {"acc_heave", "acc_driver", "acc_crew", "acc_hull_mid"};
    static const int disp_idx[3] = {TV_heave, TV_driver_z, TV_crew_z};
    static const char *const disp_names[3] = {"heave", "driver_z", "crew_z"};
    static const char *const arm_names[4] = {"a_FL", "a_FR", "a_ML", "a_MR"};
    Envelope *e = &in->d.env;
    const double *o = in->d.veh.out;
    char r[32];
    int k;
    if (e->acc_on) {
        double amax = e->acc_max;
        for (k = 0; k < 4; ++k) {
            double v = o[acc_idx[k]];
            if (!(-amax <= v && v <= amax)) {
                if (!isfinite(v)) {
                    if (!e->warned_finite)
                        LOG_WARNING(in, "envelope: output %s is not finite (%s) at t = %.6g s (reported once)",
                                    acc_names[k], tp_repr(v, r), t);
                    e->warned_finite = 1;
                } else if (!e->warned_acc) {
                    LOG_WARNING(in, "envelope: hull acceleration %s = %.4g m/s2 exceeds env_acc_max = %.4g m/s2 at "
                                "t = %.6g s; the model is outside its physical range, results past this point are not "
                                "a vehicle's (reported once)", acc_names[k], v, amax, t);
                    e->warned_acc = 1;
                }
                e->acc_on = 0;
                break;
            }
        }
    }
    if (e->disp_on) {
        double dmax = e->disp_max;
        for (k = 0; k < 3; ++k) {
            double v = o[disp_idx[k]];
            if (!(-dmax <= v && v <= dmax)) {
                if (!isfinite(v)) {
                    if (!e->warned_finite)
                        LOG_WARNING(in, "envelope: output %s is not finite (%s) at t = %.6g s (reported once)",
                                    disp_names[k], tp_repr(v, r), t);
                    e->warned_finite = 1;
                } else if (!e->warned_disp) {
                    LOG_WARNING(in, "envelope: hull displacement %s = %.4g m exceeds env_disp_max = %.4g m at t = "
                                "%.6g s; the model is outside its physical range, results past this point are not a "
                                "vehicle's (reported once)", disp_names[k], v, dmax, t);
                    e->warned_disp = 1;
                }
                e->disp_on = 0;
                break;
            }
        }
    }
    if (e->arm_on) {
        int any_since = 0;
        for (k = 0; k < 4; ++k) any_since |= e->since_set[k];
        for (k = 0; k < 4; ++k) {
            double a = o[TV_a_FL + k];
            if (!(e->a_lo < a && a < e->a_hi)) {
                if (!isfinite(a)) {
                    if (!e->warned_finite)
                        LOG_WARNING(in, "envelope: output %s is not finite (%s) at t = %.6g s (reported once)",
                                    arm_names[k], tp_repr(a, r), t);
                    e->warned_finite = 1;
                    e->arm_on = 0;
                    break;
                }
                if (!e->since_set[k]) {
                    e->since_set[k] = 1;
                    e->since[k] = t;
                    any_since = 1;
                }
                if (t - e->since[k] > e->stop_time) {
                    if (!e->warned_stop)
                        LOG_WARNING(in, "envelope: arm %s = %.4g rad has been at its end stop (%s) since t = %.6g s, "
                                    "longer than env_stop_time = %.4g s (t = %.6g s) (reported once)", arm_names[k], a,
                                    a <= e->a_lo ? "bump" : "rebound", e->since[k], e->stop_time, t);
                    e->warned_stop = 1;
                    e->arm_on = 0;
                    break;
                }
            } else if (any_since) {
                e->since_set[k] = 0;
            }
        }
    }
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
    if (vr >= VH_FMU_NVARS) {
        LOG_ERROR(in, "%s: unknown value reference %u (this FMU has 0..%d)", fn, vr, VH_FMU_NVARS - 1);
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
    snprintf(in->name, sizeof(in->name), "%s", instanceName ? instanceName : "VehicleNative");
    in->logging_on = loggingOn ? 1 : 0;
    if (fmuType != fmi2CoSimulation) {
        LOG_ERROR(in, "fmi2Instantiate: VehicleNative supports co-simulation only (fmuType = fmi2CoSimulation)");
        free(in);
        return NULL;
    }
    if (!fmuGUID || strcmp(fmuGUID, VH_FMU_GUID) != 0) {
        LOG_ERROR(in, "fmi2Instantiate: GUID mismatch: the binary is %s, the modelDescription.xml says %s",
                  VH_FMU_GUID, fmuGUID ? fmuGUID : "(null)");
        free(in);
        return NULL;
    }
    set_defaults(&in->d);
    in->d.mode = M_INSTANTIATED;
    return in;
}

void fmi2FreeInstance(fmi2Component c)
{
    Instance *in = inst_of(c);
    if (!in) return;
    tp_road_free(&in->road);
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
    build_model(in, msg, sizeof(msg)); /* initial outputs readable; a refusal is reported at exit */
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    char msg[MSG_LEN];
    NEED(c);
    if (in->d.mode != M_INIT) return fail(in, "fmi2ExitInitializationMode", "only allowed in initialization mode", 0);
    if (build_model(in, msg, sizeof(msg)) != 0) {
        LOG_ERROR(in, "VehicleNative '%s': invalid parameters: %s", in->name, msg);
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
            LOG_ERROR(in, "VehicleNative '%s': input %s = %g refused at t = %.17g s: inputs must be finite "
                      "(check the sensor signal or the connection feeding it)", in->name, VAR_NAMES[vr[i]],
                      value[i], in->d.t0 + (double)in->d.n_steps * FMU_DT);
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
        LOG_ERROR(in, "VehicleNative '%s': fmi2DoStep is only allowed after fmi2ExitInitializationMode "
                  "(and before fmi2Terminate or an error)", in->name);
        return fmi2Error;
    }
    k_real = floor(h / FMU_DT + 0.5);
    if (!(h > 0.0) || !isfinite(h) || k_real < 1.0 || fabs(h - k_real * FMU_DT) > STEP_TOL * h ||
        k_real > 1e15) {
        LOG_ERROR(in, "VehicleNative '%s': communication step size %.17g s refused at t = %.17g s: the "
                  "model steps at 1 kHz, so the step must be an integer multiple of 0.001 s (e.g. 0.001, "
                  "0.002, 0.01). Fix: set the master's step (fmpy simulate: --output-interval 0.001).", in->name, h,
                  currentCommunicationPoint);
        return fmi2Error;
    }
    expected = d->t0 + (double)d->n_steps * FMU_DT;
    if (currentCommunicationPoint != expected &&
        !(fabs(currentCommunicationPoint - expected) <= fmax(STEP_TOL * fmax(fabs(currentCommunicationPoint),
                                                                         fabs(expected)), 1e-12))) {
        LOG_ERROR(in, "VehicleNative '%s': expected currentCommunicationPoint = %.17g s but got %.17g s "
                  "(communication points must continue the last one).", in->name, expected,
                  currentCommunicationPoint);
        return fmi2Error;
    }
    k = (long long)k_real;
    attach_road(in);
    for (i = 0; i < k; ++i) {
        char msg[MSG_LEN];
        double t = d->t0 + (double)d->n_steps * FMU_DT;
        double tau[4];
        tau[0] = d->real[VR_tau_FL];
        tau[1] = d->real[VR_tau_FR];
        tau[2] = d->real[VR_tau_ML];
        tau[3] = d->real[VR_tau_MR];
        if (tp_vehicle_step(&d->veh, t, FMU_DT, tau, msg, sizeof(msg)) != 0) {
            char b[32];
            const char *colon = strstr(msg, "Error: ");
            LOG_ERROR(in, "%s '%s': step at t=%s s failed: %s%s", MODEL, in->name, tp_repr(t, b),
                      colon ? "" : "ValueError: ", msg);
            d->mode = M_ERROR;
            return fmi2Error;
        }
        d->n_steps += 1;
        envelope_check(in, t + FMU_DT);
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
        *value = in->d.t0 + (double)in->d.n_steps * FMU_DT;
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
        return fail(in, "fmi2SetFMUstate", "not an FMU state of VehicleNative", 0);
    {
        char msg[MSG_LEN];
        in->d = s->d;
        if (in->d.built && in->d.road_key.built && ensure_road(in, &in->d.road_key, msg, sizeof(msg)) != 0) {
            LOG_ERROR(in, "fmi2SetFMUstate: the road of the state cannot be rebuilt: %s", msg);
            return fmi2Error;
        }
        attach_road(in);
    }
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
        return fail(in, "fmi2SerializeFMUstate", "not an FMU state of VehicleNative", 0);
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
        return fail(in, "fmi2DeSerializeFMUstate", "not a serialized state of this VehicleNative build "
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
