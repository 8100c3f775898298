/* C port of plant/realism.py (same operation order). */
#include "tp_realism.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

void tp_realism_default(TpRealism *r)
{
    memset(r, 0, sizeof(*r));
    r->actuator_rate_max = INFINITY;
    r->gas_precharge_scale = 1.0;
    r->damping_scale = 1.0;
    r->tyre_stiffness_scale = 1.0;
}

int tp_realism_validate(const TpRealism *r, char *msg, size_t len)
{
    /* Realism.__post_init__: the fields in order, with trailarm.validate's texts (unit "1" printed as none) */
    static const char *const names[] = {"acc_bias", "acc_noise_rms", "sensor_seed", "angle_resolution",
                                        "actuator_lag", "actuator_rate_max", "actuator_delay", "payload_mass",
                                        "payload_x", "gas_precharge_scale", "damping_scale", "tyre_stiffness_scale",
                                        "road_grade"};
    static const char *const units[] = {" m/s2", " m/s2", "", " rad", " s", " N.m/s", " s", " kg", " m", "", "", "",
                                        " rad"};
    /* 0 finite, 1 non-negative, 2 positive, 3 positive or inf, 4 the seed */
    static const int kind[] = {0, 1, 4, 1, 1, 3, 1, 0, 0, 2, 2, 2, 0};
    double v[13];
    char b[32];
    int i;
    v[0] = r->acc_bias; v[1] = r->acc_noise_rms; v[2] = 0.0; v[3] = r->angle_resolution; v[4] = r->actuator_lag;
    v[5] = r->actuator_rate_max; v[6] = r->actuator_delay; v[7] = r->payload_mass; v[8] = r->payload_x;
    v[9] = r->gas_precharge_scale; v[10] = r->damping_scale; v[11] = r->tyre_stiffness_scale; v[12] = r->road_grade;
    for (i = 0; i < 13; ++i) {
        if (kind[i] == 4) {
            if (r->sensor_seed < 0) {
                snprintf(msg, len, "Realism.sensor_seed must be an integer >= 0 (got %lld)", r->sensor_seed);
                return -1;
            }
            continue;
        }
        if (kind[i] == 3) {
            if (isnan(v[i])) {
                snprintf(msg, len, "Realism.%s must be a number > 0 or inf%s (got nan)", names[i], units[i]);
                return -1;
            }
            if (v[i] <= 0.0) {
                snprintf(msg, len, "Realism.%s must be > 0%s (inf = no limit; got %s)", names[i], units[i],
                         tp_repr(v[i], b));
                return -1;
            }
            continue;
        }
        if (!isfinite(v[i])) {
            snprintf(msg, len, "Realism.%s must be finite (got %s)", names[i], tp_repr(v[i], b));
            return -1;
        }
        if (kind[i] == 1 && v[i] < 0.0) {
            snprintf(msg, len, "Realism.%s must be >= 0%s (got %s)", names[i], units[i], tp_repr(v[i], b));
            return -1;
        }
        if (kind[i] == 2 && v[i] <= 0.0) {
            snprintf(msg, len, "Realism.%s must be > 0%s (got %s)", names[i], units[i], tp_repr(v[i], b));
            return -1;
        }
    }
    if (!(fabs(r->road_grade) < 0.5)) {
        snprintf(msg, len, "Realism.road_grade must lie within +-0.5 rad (got %s)", tp_repr(r->road_grade, b));
        return -1;
    }
    return 0;
}

int tp_realism_ideal_sensors(const TpRealism *r)
{
    return r->acc_bias == 0.0 && r->acc_noise_rms == 0.0 && r->angle_resolution == 0.0 && r->road_grade == 0.0;
}

int tp_realism_ideal_actuator(const TpRealism *r)
{
    return r->actuator_lag == 0.0 && r->actuator_rate_max == INFINITY && r->actuator_delay == 0.0;
}

int tp_realism_nominal_plant(const TpRealism *r)
{
    return r->payload_mass == 0.0 && r->gas_precharge_scale == 1.0 && r->damping_scale == 1.0 &&
           r->tyre_stiffness_scale == 1.0 && r->road_grade == 0.0;
}

/* ------------------------------------------------------------------------------------------------ actuator */
void tp_actuator_init(TpActuator *a, int n, const TpRealism *r)
{
    memset(a, 0, sizeof(*a));
    a->n = n;
    a->lag = r->actuator_lag;
    a->rate_max = r->actuator_rate_max;
    a->delay = r->actuator_delay;
    a->dt = 0.0;
    tp_actuator_reset(a);
}

void tp_actuator_reset(TpActuator *a)
{
    int i;
    for (i = 0; i < TP_ACT_MAX; ++i) a->x[i] = 0.0;
    a->fifo_len = 0;
    a->fifo_head = 0;
}

static int configure(TpActuator *a, double dt, char *msg, size_t len)
{
    char r1[32], r2[32];
    double nd = nearbyint(a->delay / dt); /* Python round(): half to even */
    if (fabs(nd * dt - a->delay) > 1e-9 * fmax(1.0, a->delay)) {
        snprintf(msg, len, "actuator_delay = %s s must be a whole number of steps of %s s", tp_repr(a->delay, r1),
                 tp_repr(dt, r2));
        return -1;
    }
    if (nd > TP_ACT_FIFO_MAX) {
        snprintf(msg, len, "actuator_delay = %s s is longer than the native plant's limit of %d steps of %s s; "
                 "use a shorter delay", tp_repr(a->delay, r1), TP_ACT_FIFO_MAX,
                 tp_repr(dt, r2));
        return -1;
    }
    a->nd = (int)nd;
    if (a->lag > 0.0) {
        double e = exp(-dt / a->lag);
        a->e = e;
        a->m = (a->lag / dt) * (1.0 - e);
    }
    a->dmax = a->rate_max * dt;
    a->dt = dt;
    return 0;
}

int tp_actuator_apply(TpActuator *a, const double *u_in, double dt, double *out, char *msg, size_t len)
{
    double u[TP_ACT_MAX];
    int i, n = a->n, lag, limited;
    if (dt != a->dt && configure(a, dt, msg, len) != 0) return -1;
    for (i = 0; i < n; ++i) u[i] = u_in[i];
    if (a->nd) {
        /* append u; pop the oldest if more than nd are queued, else 0 */
        int tail = (a->fifo_head + a->fifo_len) % TP_ACT_FIFO_MAX;
        for (i = 0; i < n; ++i) a->fifo[tail][i] = u[i];
        a->fifo_len += 1;
        if (a->fifo_len > a->nd) {
            for (i = 0; i < n; ++i) u[i] = a->fifo[a->fifo_head][i];
            a->fifo_head = (a->fifo_head + 1) % TP_ACT_FIFO_MAX;
            a->fifo_len -= 1;
        } else {
            for (i = 0; i < n; ++i) u[i] = 0.0;
        }
    }
    lag = a->lag > 0.0;
    limited = isfinite(a->rate_max);
    if (!lag && !limited) {
        for (i = 0; i < n; ++i) {
            a->x[i] = u[i];
            out[i] = u[i];
        }
        return 0;
    }
    for (i = 0; i < n; ++i) {
        double x = a->x[i], ui = u[i], xn, mean;
        if (lag) {
            xn = ui + (x - ui) * a->e;
            mean = ui + (x - ui) * a->m;
        } else {
            xn = ui;
            mean = ui;
        }
        if (limited) {
            if (fabs(xn - x) > a->dmax) {
                xn = x + copysign(a->dmax, xn - x);
                mean = 0.5 * (x + xn);
            } else if (!lag) {
                mean = 0.5 * (x + xn);
            }
        }
        a->x[i] = xn;
        out[i] = mean;
    }
    return 0;
}

/* ------------------------------------------------------------------------------------------------ sensors */
void tp_sensors_init(TpSensors *s, const TpRealism *r, double g)
{
    double gamma = r->road_grade;
    s->bias = r->acc_bias;
    s->noise = r->acc_noise_rms;
    s->res = r->angle_resolution;
    s->seed = (unsigned long long)r->sensor_seed;
    s->grade_const = gamma != 0.0 ? g * (cos(gamma) - 1.0) : 0.0;
    s->grade_pitch = gamma != 0.0 ? g * sin(gamma) : 0.0;
    tp_sensors_reset(s);
}

void tp_sensors_reset(TpSensors *s) { tp_pcg64_seed(&s->rng, s->seed); }

double tp_sensors_angle(const TpSensors *s, double a)
{
    double res = s->res;
    return res > 0.0 ? res * floor(a / res + 0.5) : a;
}

void tp_sensors_accelerations(TpSensors *s, double *v, int n, double pitch)
{
    double offset = (s->bias + s->grade_const) + s->grade_pitch * pitch;
    int i;
    if (offset != 0.0)
        for (i = 0; i < n; ++i) v[i] = v[i] + offset;
    if (s->noise > 0.0)
        for (i = 0; i < n; ++i) v[i] = v[i] + s->noise * tp_standard_normal(&s->rng);
}
