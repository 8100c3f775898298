/* C port of controller/channel.py (its n = 2 unrolled paths and its general-order paths); see alq_channel.h. The per-sample update order and every
 * floating-point operation follow AlqChannel.step. */
#include "alq_channel.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

static double clip_ref(const AlqChannel *c, double r)
{
    return r < c->params.r_min ? c->params.r_min : (r > c->params.r_max ? c->params.r_max : r);
}

/* the channel's a_rows (build(theta) of lq.py): A = [-theta1 | I; 0] with theta1 = (a_(n-1) .. a_0, 0), N x N */
static void a_hat_rows(const AlqChannel *c, const double *theta, double *a)
{
    const int big_n = c->nst;
    int i;
    for (i = 0; i < big_n * big_n; ++i) a[i] = 0.0;
    for (i = 0; i < c->n; ++i) {
        a[i * big_n] = -theta[c->nb + i];
        a[i * big_n + i + 1] = 1.0;
    }
}

int alq_channel_init(AlqChannel *c, const AlqParams *p, char *msg, size_t len)
{
    double lower[ALQ_THETA_MAX], upper[ALQ_THETA_MAX], a[ALQ_NMAX * ALQ_NMAX], b_hat[ALQ_NMAX], k_o[ALQ_NMAX];
    int r, i, nth;
    memset(c, 0, sizeof(*c));
    if (alq_params_check(p, msg, len) != 0) return ALQ_ERR_PARAMS;
    c->params = *p;
    c->n = p->n;
    c->m = p->m;
    c->nb = p->m + 1;
    c->nst = p->n + 1;
    nth = c->nb + c->n;
    c->u_scale = alq_params_torque_scale(p);
    for (i = 0; i < nth; ++i) c->theta0[i] = i < c->nb ? p->theta0[i] * c->u_scale : p->theta0[i];
    alq_poly_power(p->observer_pole, c->nst, c->a_star);
    c->q1 = p->q1;
    c->dt = p->dt;
    c->y_op = p->r_init;
    c->u_op = p->tau0;
    c->tau_lim = p->mode == ALQ_MODE_PASSIVE ? 0.0 : p->tau_max;
    c->switching = p->mode == ALQ_MODE_ALQ;
    c->skyhook = p->mode == ALQ_MODE_SKYHOOK;
    c->ride_only = p->mode == ALQ_MODE_RIDE;
    c->ride_on = alq_params_ride_active(p);
    if (c->ride_on)
        alq_ride_init(&c->ride, p->ride_gain, p->ride_cutoff, p->velocity_cutoff, p->hf_cutoff, p->dt, p->arm_length,
                      p->ride_cancel, p->strut_lever, p->strut_c1, p->strut_c2_bump, p->strut_c2_reb);
    c->anchored = p->reference_form == ALQ_REF_ANCHORED;
    if (c->anchored)
        alq_anchored_init(&c->aref, p->r_min, p->r_max, p->r_init, p->velocity_gain, p->velocity_cutoff,
                          p->anchor_cutoff, p->dt, p->hf_cutoff);
    c->rate = isfinite(p->tau_rate_max);
    c->rate_d = p->tau_rate_max * p->dt;
    c->sup_on = p->supervisor && p->mode != ALQ_MODE_PASSIVE;
    if (c->sup_on) alq_supervisor_init(&c->sup, p);
    c->verify = c->sup_on && isfinite(p->supervisor_verify);
    c->governor = c->anchored && c->switching && (isfinite(p->tau_max) || c->rate);
    if (p->theta0[nth - 1] == 0.0) { /* Python: ZeroDivisionError in AlqChannel.__init__ for every form (both FMUs refuse) */
        if (msg && len) snprintf(msg, len, "AlqParams.theta0: a0 must be non-zero (the channel needs the static "
                                 "compliance b0/a0; got a0 = 0 with an explicit torque_scale)");
        return ALQ_ERR_PARAMS;
    }
    c->compliance = p->theta0[c->m] / p->theta0[nth - 1]; /* th0_si[m] / th0_si[-1] */
    alq_projection_bounds(nth, c->m, c->theta0, p->box_frac, p->b0_min_frac, lower, upper);
    if (alq_estimator_init(&c->est, c->n, c->m, c->theta0, p->filter_pole, p->dt, p->gamma, p->alpha_n, lower, upper,
                           p->foh, p->sigma0, p->sigma_m0, p->dead_zone) != 0 ||
        alq_observer_init(&c->bank, c->nst, c->a_star, p->dt, p->r_min, p->r_max) != 0) {
        if (msg && len) snprintf(msg, len, "AlqParams: the filter or observer discretisation failed (check dt, "
                                 "filter_pole and observer_pole)");
        return ALQ_ERR_PARAMS;
    }
    alq_reference_init(&c->ref, p->r_init, p->r_min, p->r_max, p->k_ref, p->acc_scale, p->lpf_cutoff, p->dt,
                       p->hf_cutoff);
    alq_lq_scheduler_init(&c->lq, c->nst, p->lq_weight, p->gain_update == ALQ_GAIN_NEWTON, p->gain_update_steps,
                          p->gain_bound, p->stability_margin);
    a_hat_rows(c, c->theta0, a);
    alq_e_system_vectors(c->n, c->m, c->theta0, p->q1, c->a_star, b_hat, k_o);
    r = alq_lq_scheduler_initialise(&c->lq, a, b_hat);
    if (r != ALQ_LQ_OK) {
        if (msg && len)
            snprintf(msg, len, "initial LQ design failed (%s); check theta0 (b0 must be non-zero), lq_weight > 0 and "
                     "gain_bound", alq_lq_reason_text(r));
        return ALQ_ERR_PARAMS;
    }
    memcpy(c->lq_initial_k, c->lq.k, sizeof(c->lq_initial_k));
    memcpy(c->lq_initial_p, c->lq.p, sizeof(c->lq_initial_p));
    return alq_channel_reset(c, p->r_init, NAN, msg, len) == ALQ_OK ? ALQ_OK : ALQ_ERR_PARAMS;
}

int alq_channel_reset(AlqChannel *c, double arm_angle, double reference, char *msg, size_t len)
{
    const AlqParams *p = &c->params;
    double y0 = arm_angle, r0, v[ALQ_NMAX];
    int i;
    if (!isfinite(y0)) {
        if (msg && len) snprintf(msg, len, "AlqChannel: arm_angle must be finite (got %.17g)", y0);
        return ALQ_ERR_INPUT;
    }
    if (isinf(reference)) {
        if (msg && len) snprintf(msg, len, "AlqChannel: reference must be finite (got %.17g)", reference);
        return ALQ_ERR_INPUT;
    }
    r0 = isnan(reference) ? p->r_init : clip_ref(c, reference);
    alq_estimator_reset(&c->est, y0 - c->y_op, 0.0);
    memcpy(c->lq.k, c->lq_initial_k, sizeof(c->lq.k));
    memcpy(c->lq.p, c->lq_initial_p, sizeof(c->lq.p));
    c->lq.accepted = 0;
    c->lq.rejected = 0;
    c->lq.last_reason = ALQ_LQ_OK;
    alq_e_system_vectors(c->n, c->m, c->theta0, p->q1, c->a_star, c->b_hat, c->k_o);
    v[0] = 1.0; /* steady_state_direction(theta0) = (1, a_(n-1) .. a_0) */
    for (i = 0; i < c->n; ++i) v[i + 1] = c->theta0[c->nb + i];
    alq_observer_reset(&c->bank, v, y0, r0);
    alq_reference_reset(&c->ref, 0.0);
    if (c->anchored) alq_anchored_reset(&c->aref, y0);
    if (c->ride_on) alq_ride_reset(&c->ride, y0);
    if (c->sup_on) alq_supervisor_reset(&c->sup);
    c->u_base = p->tau0;
    c->w = (p->tau0 / c->u_scale) / p->q1;
    c->y_prev = y0;
    c->r_prev = r0;
    c->tau_prev = p->tau0;
    c->tau_cmd = p->tau0;
    c->tau_unsat = p->tau0;
    c->reference = r0;
    c->estimation_error = 0.0;
    c->step_index = 0;
    return ALQ_OK;
}

/* _govern of channel.py: move r so that the unsaturated command stays within +-headroom tau_max (the command is
 * affine in r on each interpolation segment; slope from a second evaluation at r + delta). Updates *r, *u_bar,
 * *tau_r and, when r moves, the active observer. */
static void govern(AlqChannel *c, double *r, double *u_bar, double *tau_r)
{
    const double hl = c->params.headroom * c->tau_lim, us = c->u_scale, w_term = c->q1 * c->w;
    const double *k = c->lq.k;
    double delta, x2[ALQ_NMAX], tau2, slope, target, r_new, x_new[ALQ_NMAX], u_new, s, lo = -hl, hi = hl;
    int i;
    if (c->rate) { /* the torque-rate limit: aim inside +-headroom tau_rate_max dt of the applied torque */
        const double hd = c->params.headroom * c->rate_d;
        const double lo_r = c->u_base - hd, hi_r = c->u_base + hd;
        lo = lo_r > lo ? lo_r : lo; /* Python max(lo, lo_r) */
        hi = hi_r < hi ? hi_r : hi; /* Python min(hi, hi_r) */
        if (lo > hi) lo = hi = c->u_base > 0.0 ? hi : lo;
    }
    if (lo <= *tau_r && *tau_r <= hi) return;
    delta = *r + 1e-3 <= c->params.r_max ? 1e-3 : -1e-3;
    alq_observer_interpolate(&c->bank, *r + delta, x2);
    s = 0.0; /* sum(k * x): sequential from 0 */
    for (i = 0; i < c->nst; ++i) s += k[i] * x2[i];
    tau2 = (-s + w_term) * us;
    slope = (tau2 - *tau_r) / delta;
    if (!(fabs(slope) > 1e-9 * (fabs(*tau_r) + 1.0))) return;
    target = *tau_r > hi ? hi : lo;
    r_new = clip_ref(c, *r + (target - *tau_r) / slope);
    alq_observer_interpolate(&c->bank, r_new, x_new);
    s = 0.0;
    for (i = 0; i < c->nst; ++i) {
        c->bank.x_hat[i] = x_new[i];
        s += k[i] * x_new[i];
    }
    u_new = -s;
    *r = r_new;
    *u_bar = u_new;
    *tau_r = (u_new + w_term) * us;
}

/* _skyhook_step of channel.py: tau = -c v_body L_a cos a + the strut's passive damping torque (cancellation). */
static int skyhook_step(AlqChannel *c, double y, double v_body, double arm_rate, char *msg, size_t len)
{
    const AlqParams *p = &c->params;
    double tau, lever, lim;
    if (!isfinite(v_body)) {
        if (msg && len) snprintf(msg, len, "AlqChannel: body_velocity must be finite (got %.17g)", v_body);
        return ALQ_ERR_INPUT;
    }
    if (!isfinite(arm_rate)) {
        if (msg && len) snprintf(msg, len, "AlqChannel: arm_rate must be finite (got %.17g)", arm_rate);
        return ALQ_ERR_INPUT;
    }
    tau = -p->skyhook_c * v_body * p->arm_length * cos(y);
    lever = p->strut_lever;
    if (lever != 0.0) {
        const double ldot = lever * arm_rate;
        const double c2 = ldot > 0.0 ? p->strut_c2_reb : p->strut_c2_bump;
        tau += (p->strut_c1 + c2 * fabs(ldot)) * ldot * lever;
    }
    lim = c->tau_lim;
    c->tau_unsat = tau;
    tau = tau > lim ? lim : (tau < -lim ? -lim : tau);
    c->step_index += 1;
    c->y_prev = y;
    c->tau_prev = tau;
    c->tau_cmd = tau;
    return ALQ_OK;
}

/* _ride_step of channel.py: mode ride, the band-limited ride path alone, clipped to +-tau_max. */
static int ride_step(AlqChannel *c, double y, double acc)
{
    double tau = c->ride_on ? alq_ride_update(&c->ride, y, acc) : 0.0;
    const double lim = c->tau_lim;
    c->tau_unsat = tau;
    tau = tau > lim ? lim : (tau < -lim ? -lim : tau);
    c->step_index += 1;
    c->y_prev = y;
    c->tau_prev = tau;
    c->tau_cmd = tau;
    return ALQ_OK;
}

int alq_channel_step(AlqChannel *c, double arm_angle, double acc_vertical, double tau_applied, double reference,
                     double body_velocity, double arm_rate, char *msg, size_t len)
{
    const double y = arm_angle, acc = acc_vertical, q1 = c->q1, us = c->u_scale;
    double u_prev = c->tau_prev, u_app, fallback, u_bar_prev, y_dev, r, eps, u_bar, tau_unsat, lim, tau, s, req;
    int switched, i;
    const double *theta;
    if (!isfinite(y)) {
        if (msg && len) snprintf(msg, len, "AlqChannel: arm_angle must be finite (got %.17g)", y);
        return ALQ_ERR_INPUT;
    }
    if (!isfinite(acc)) {
        if (msg && len) snprintf(msg, len, "AlqChannel: acc_vertical must be finite (got %.17g)", acc);
        return ALQ_ERR_INPUT;
    }
    if (isinf(tau_applied)) {
        if (msg && len) snprintf(msg, len, "AlqChannel: tau_applied must be finite or NaN (got %.17g)", tau_applied);
        return ALQ_ERR_INPUT;
    }
    if (isinf(reference)) {
        if (msg && len) snprintf(msg, len, "AlqChannel: reference must be finite (got %.17g)", reference);
        return ALQ_ERR_INPUT;
    }
    if (tau_applied == tau_applied) u_prev = tau_applied;
    if (c->skyhook) return skyhook_step(c, y, body_velocity, arm_rate, msg, len);
    u_app = u_prev; /* the whole applied torque (the supervisor and the rate window act on the whole command) */
    if (c->ride_on) {
        if (c->ride_only) return ride_step(c, y, acc);
        if (!c->verify) u_prev -= c->ride.torque; /* the servo's read-back: applied less the ride torque commanded */
    }
    /* 1. finish [t_{k-1}, t_k) with the applied torque (steps 10-11 of the previous sample) */
    u_bar_prev = u_prev / us - q1 * c->w;
    alq_observer_propagate(&c->bank, u_bar_prev, c->y_prev, c->r_prev, c->b_hat, c->k_o);
    c->w += c->dt * u_bar_prev;
    alq_estimator_propagate_u(&c->est, (u_prev - c->u_op) / us);
    y_dev = y - c->y_op;
    alq_estimator_propagate_y(&c->est, y_dev);
    /* 2. reference (step 1) */
    r = alq_reference_update(&c->ref, acc);
    if (c->anchored) r = clip_ref(c, alq_anchored_update(&c->aref, y - u_prev * c->compliance, acc, NULL));
    if (reference == reference) r = clip_ref(c, reference);
    /* 3. adaptive law and certainty-equivalence vectors (steps 2-5) */
    eps = alq_estimator_adapt(&c->est, y_dev);
    theta = c->est.theta;
    alq_e_system_vectors(c->n, c->m, theta, q1, c->a_star, c->b_hat, c->k_o);
    /* 4. LQ gain (step 6) */
    c->step_index += 1;
    if (c->step_index % c->lq.every == 0) {
        double a[ALQ_NMAX * ALQ_NMAX];
        a_hat_rows(c, theta, a);
        alq_lq_scheduler_update(&c->lq, a, c->b_hat);
    }
    /* 5. reference switching (step 7) */
    switched = 0;
    if (c->switching && fabs(r - c->r_prev) > c->params.ref_change_tol) {
        alq_observer_switch_reference(&c->bank, r);
        switched = 1;
    }
    /* 6. control law and saturation (step 8) */
    s = 0.0; /* -sum(k * x), sequential from 0 (the n = 2 branch of Python writes the same sum unrolled) */
    for (i = 0; i < c->nst; ++i) s += c->lq.k[i] * c->bank.x_hat[i];
    u_bar = -s;
    tau_unsat = (u_bar + q1 * c->w) * us;
    c->u_base = u_prev;
    if (c->governor && switched && reference != reference) govern(c, &r, &u_bar, &tau_unsat);
    fallback = 0.0;
    if (c->ride_on) {
        if (c->verify) fallback = alq_ride_update(&c->ride, y, acc);
        else tau_unsat += alq_ride_update(&c->ride, y, acc);
    }
    req = tau_unsat;
    if (c->sup_on) /* issue 18 item 4: fail-soft supervisor (alq_supervisor.c) */
        req = alq_supervisor_step(&c->sup, tau_unsat, c->tau_prev, u_app, (y - c->y_prev) / c->dt, fallback);
    if (c->rate) { /* issue 18 item 3: the command stays within reach of the applied torque */
        const double lo = u_app - c->rate_d, hi = u_app + c->rate_d;
        req = req < lo ? lo : (req > hi ? hi : req);
    }
    lim = c->tau_lim;
    tau = req > lim ? lim : (req < -lim ? -lim : req);
    c->y_prev = y;
    c->r_prev = r;
    c->tau_prev = tau;
    c->tau_cmd = tau;
    c->tau_unsat = tau_unsat;
    c->reference = r;
    c->estimation_error = eps;
    return ALQ_OK;
}

void alq_channel_theta_hat(const AlqChannel *c, double *out)
{
    int i;
    for (i = 0; i < c->nb + c->n; ++i) out[i] = i < c->nb ? c->est.theta[i] / c->u_scale : c->est.theta[i];
}

void alq_channel_lq_gain(const AlqChannel *c, double *out)
{
    int i;
    for (i = 0; i < c->nst; ++i) out[i] = c->lq.k[i] * c->u_scale;
}
