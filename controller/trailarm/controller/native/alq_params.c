/* C port of controller/params.py; see alq_params.h. */
#include "alq_params.h"

#include <math.h>
#include <stdio.h>

void alq_params_default(AlqParams *p)
{
    p->dt = 1e-3;
    p->mode = ALQ_MODE_ALQ;
    p->r_min = 0.25;
    p->r_max = 0.70;
    p->r_init = 0.45;
    p->k_ref = 1.0;
    p->acc_scale = 1.5;
    p->lpf_cutoff = 2.0;
    p->hf_cutoff = 20.0;
    p->tau_max = INFINITY;
    p->theta0[0] = 0.0029226441165525517; /* DEFAULT_THETA0 of params.py */
    p->theta0[1] = 7.182116235129779;
    p->theta0[2] = 123.73765395545448;
    for (int i = 3; i < ALQ_THETA_MAX; ++i) p->theta0[i] = 0.0;
    p->n = 2;
    p->m = 0;
    p->tau0 = 0.0;
    p->lq_weight = 1e-4;
    p->q1 = 5.0;
    p->observer_pole = 30.0;
    p->filter_pole = 60.0;
    p->gamma = 1e3;
    p->alpha_n = 1.0;
    p->b0_min_frac = 0.2;
    p->box_frac = 0.9;
    p->sigma0 = 0.0;
    p->sigma_m0 = 0.5;
    p->dead_zone = 0.0;
    p->gain_update_steps = 10;
    p->gain_update = ALQ_GAIN_ARE;
    p->gain_bound = INFINITY;
    p->stability_margin = 1e-6;
    p->foh = 1;
    p->torque_scale = 0.0;
    p->ref_change_tol = 0.0;
    p->reference_form = ALQ_REF_EQ4;
    p->velocity_gain = 1.0;
    p->velocity_cutoff = 0.1;
    p->anchor_cutoff = 0.1;
    p->headroom = 0.9;
    p->skyhook_c = 0.0;
    p->arm_length = 0.5;
    p->strut_lever = 0.0;
    p->strut_c1 = 0.0;
    p->strut_c2_bump = 0.0;
    p->strut_c2_reb = 0.0;
    p->tau_rate_max = INFINITY;
    p->supervisor = 0;
    p->supervisor_power = INFINITY;
    p->supervisor_tracking = 1.5e3;
    p->supervisor_duty = INFINITY;
    p->supervisor_window = 0.05;
    p->supervisor_release = 0.25;
    p->supervisor_fade = 0.05;
    p->supervisor_hold = 2.0;
    p->supervisor_backoff = 2.0;
    p->supervisor_dissipative = 0;
    p->ride_gain = 0.0;
    p->ride_cutoff = 2.0;
    p->ride_cancel = 0.0;
    p->supervisor_verify = INFINITY;
    p->supervisor_verify_floor = 0.0;
    p->supervisor_verify_time = 0.01;
}

int alq_params_ride_active(const AlqParams *p)
{
    return p->mode == ALQ_MODE_RIDE || p->ride_gain != 0.0 || p->ride_cancel != 0.0;
}

double alq_params_torque_scale(const AlqParams *p)
{
    if (p->torque_scale != 0.0) return p->torque_scale;
    return p->theta0[p->m] != 0.0 ? fabs(p->theta0[p->m + p->n] / p->theta0[p->m]) : NAN;
}

#define FAIL(...)                                                                                                    \
    do {                                                                                                             \
        if (msg && len) snprintf(msg, len, __VA_ARGS__);                                                             \
        return -1;                                                                                                   \
    } while (0)

#define FINITE(name, v)                                                                                              \
    if (!isfinite(v)) FAIL("AlqParams.%s must be finite (got %.17g)", name, v)
#define POSITIVE(name, v, unit)                                                                                      \
    FINITE(name, v);                                                                                                 \
    if ((v) <= 0.0) FAIL("AlqParams.%s must be > 0%s (got %.17g)", name, unit, v)
#define NONNEGATIVE(name, v, unit)                                                                                   \
    FINITE(name, v);                                                                                                 \
    if ((v) < 0.0) FAIL("AlqParams.%s must be >= 0%s (got %.17g)", name, unit, v)
#define POSITIVE_OR_INF(name, v, unit, hint)                                                                         \
    if (isnan(v)) FAIL("AlqParams.%s must be a number > 0 or inf%s (got %.17g)", name, unit, v);                   \
    if ((v) <= 0.0) FAIL("AlqParams.%s must be > 0%s (%s; got %.17g)", name, unit, hint, v)

int alq_params_check(const AlqParams *p, char *msg, size_t len)
{
    double ts;
    int i;
    /* same order as AlqParams.__post_init__ (the first refused field is the one named) */
    if (p->reference_form != ALQ_REF_EQ4 && p->reference_form != ALQ_REF_ANCHORED)
        FAIL("AlqParams.reference_form must be one of ('eq4', 'anchored')");
    NONNEGATIVE("velocity_gain", p->velocity_gain, "");
    POSITIVE("velocity_cutoff", p->velocity_cutoff, " Hz");
    POSITIVE_OR_INF("anchor_cutoff", p->anchor_cutoff, " Hz", "use inf for the unfiltered arm angle");
    POSITIVE("headroom", p->headroom, "");
    if (p->headroom > 1.0) FAIL("AlqParams.headroom must be in (0, 1] (got %.17g)", p->headroom);
    NONNEGATIVE("skyhook_c", p->skyhook_c, "");
    NONNEGATIVE("strut_c1", p->strut_c1, "");
    NONNEGATIVE("strut_c2_bump", p->strut_c2_bump, "");
    NONNEGATIVE("strut_c2_reb", p->strut_c2_reb, "");
    POSITIVE("arm_length", p->arm_length, " m");
    FINITE("strut_lever", p->strut_lever);
    NONNEGATIVE("ride_gain", p->ride_gain, "");
    POSITIVE("ride_cutoff", p->ride_cutoff, " Hz");
    NONNEGATIVE("ride_cancel", p->ride_cancel, "");
    if (p->ride_cancel > 1.0)
        FAIL("AlqParams.ride_cancel must be in [0, 1] (a fraction of the strut's passive damping; got %.17g)",
             p->ride_cancel);
    if (p->mode < ALQ_MODE_ALQ || p->mode > ALQ_MODE_RIDE)
        FAIL("AlqParams.mode must be one of ('alq', 'ordinary_alq', 'passive', 'skyhook', 'ride')");
    if (p->gain_update != ALQ_GAIN_ARE && p->gain_update != ALQ_GAIN_NEWTON)
        FAIL("AlqParams.gain_update must be one of ('are', 'newton')");
    if (p->n < 1) FAIL("AlqParams.n must be >= 1 (got %d)", p->n);
    if (p->n > ALQ_N_MAX)
        FAIL("AlqParams.n must be <= %d in the native channel (its fixed-size arrays; got %d)", ALQ_N_MAX, p->n);
    if (!(0 <= p->m && p->m <= p->n - 1))
        FAIL("AlqParams.m must satisfy 0 <= m <= n-1 = %d (got %d)", p->n - 1, p->m);
    if (p->gain_update_steps < 1) FAIL("AlqParams.gain_update_steps must be >= 1 (got %d)", p->gain_update_steps);
    POSITIVE("dt", p->dt, " s");
    FINITE("r_min", p->r_min);
    FINITE("r_max", p->r_max);
    FINITE("r_init", p->r_init);
    FINITE("tau0", p->tau0);
    if (p->r_min >= p->r_max)
        FAIL("AlqParams.r_min must be < r_max (got r_min=%.17g, r_max=%.17g)", p->r_min, p->r_max);
    if (!(p->r_min <= p->r_init && p->r_init <= p->r_max))
        FAIL("AlqParams.r_init must lie in [r_min, r_max] = [%.17g, %.17g] rad (got %.17g)", p->r_min, p->r_max,
             p->r_init);
    NONNEGATIVE("k_ref", p->k_ref, "");
    POSITIVE("acc_scale", p->acc_scale, " m/s^2");
    POSITIVE("lpf_cutoff", p->lpf_cutoff, " Hz");
    POSITIVE_OR_INF("hf_cutoff", p->hf_cutoff, " Hz", "use inf to disable");
    POSITIVE_OR_INF("tau_max", p->tau_max, " N m", "use inf for no limit");
    POSITIVE("lq_weight", p->lq_weight, "");
    POSITIVE("q1", p->q1, "");
    POSITIVE("observer_pole", p->observer_pole, "");
    POSITIVE("filter_pole", p->filter_pole, "");
    POSITIVE("alpha_n", p->alpha_n, "");
    POSITIVE("sigma_m0", p->sigma_m0, "");
    NONNEGATIVE("gamma", p->gamma, "");
    NONNEGATIVE("box_frac", p->box_frac, "");
    NONNEGATIVE("sigma0", p->sigma0, "");
    NONNEGATIVE("dead_zone", p->dead_zone, "");
    NONNEGATIVE("stability_margin", p->stability_margin, "");
    NONNEGATIVE("ref_change_tol", p->ref_change_tol, "");
    POSITIVE("b0_min_frac", p->b0_min_frac, "");
    if (p->b0_min_frac > 1.0) FAIL("AlqParams.b0_min_frac must be <= 1 (got %.17g)", p->b0_min_frac);
    POSITIVE_OR_INF("gain_bound", p->gain_bound, "", "use inf for no bound");
    for (i = 0; i < p->m + 1 + p->n; ++i)
        if (!isfinite(p->theta0[i])) FAIL("AlqParams.theta0[%d] must be finite (got %.17g)", i, p->theta0[i]);
    if (p->theta0[p->m] == 0.0)
        FAIL("AlqParams.theta0: b0 (entry m) must be non-zero (static gain torque -> angle, control-spec 1.1)");
    if (p->torque_scale != 0.0) {
        POSITIVE("torque_scale", p->torque_scale, " N m");
    }
    ts = alq_params_torque_scale(p);
    if (!(ts > 0.0) || !isfinite(ts))
        FAIL("AlqParams.torque_scale could not be derived as |a0/b0| from theta0 (a0 = 0?); give torque_scale "
             "explicitly");
    /* issue 18: check_supervisor_params of supervisor.py */
    POSITIVE_OR_INF("tau_rate_max", p->tau_rate_max, " N m/s", "use inf for no rate limit");
    POSITIVE_OR_INF("supervisor_power", p->supervisor_power, " W", "use inf to disable this detector");
    POSITIVE_OR_INF("supervisor_tracking", p->supervisor_tracking, " N m", "use inf to disable this detector");
    POSITIVE_OR_INF("supervisor_duty", p->supervisor_duty, "", "use inf to disable this detector");
    POSITIVE("supervisor_window", p->supervisor_window, " s");
    POSITIVE("supervisor_release", p->supervisor_release, "");
    if (p->supervisor_release >= 1.0)
        FAIL("AlqParams.supervisor_release must be in (0, 1): the re-engagement level as a fraction of each trip "
             "threshold (got %.17g)", p->supervisor_release);
    NONNEGATIVE("supervisor_fade", p->supervisor_fade, " s");
    NONNEGATIVE("supervisor_hold", p->supervisor_hold, " s");
    FINITE("supervisor_backoff", p->supervisor_backoff);
    if (p->supervisor_backoff < 1.0)
        FAIL("AlqParams.supervisor_backoff must be >= 1 (the factor on the hold time per further trip; 1 = fixed "
             "hold) (got %.17g)", p->supervisor_backoff);
    POSITIVE_OR_INF("supervisor_verify", p->supervisor_verify, "",
                    "use inf for no verification (the supervisor starts engaged)");
    NONNEGATIVE("supervisor_verify_floor", p->supervisor_verify_floor, " N m");
    NONNEGATIVE("supervisor_verify_time", p->supervisor_verify_time, " s");
    if (p->supervisor && isinf(p->supervisor_power) && isinf(p->supervisor_tracking) && isinf(p->supervisor_duty) &&
        isinf(p->supervisor_verify))
        FAIL("AlqParams.supervisor is on but every detector is off (supervisor_power, supervisor_tracking, "
             "supervisor_duty and supervisor_verify are inf); give at least one finite threshold");
    return 0;
}
