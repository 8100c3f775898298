/* C port of controller/supervisor.py; see alq_supervisor.h. */
#include "alq_supervisor.h"

#include <math.h>

static const double PI = 3.14159265358979323846; /* math.pi */

static double alpha(double f, double dt) { return 1.0 - exp(-2.0 * PI * f * dt); }

void alq_supervisor_init(AlqSupervisor *s, const AlqParams *p)
{
    const double dt = p->dt, rel = p->supervisor_release;
    s->ap_lo = alpha(4.0, dt);  /* SUPERVISOR_BANDS["power"] */
    s->ap_hi = alpha(20.0, dt);
    s->at_lo = alpha(5.0, dt);  /* SUPERVISOR_BANDS["tracking"] */
    s->at_hi = alpha(50.0, dt);
    s->aw = 1.0 - exp(-dt / p->supervisor_window);
    s->p_on = p->supervisor_power;
    s->e_on = p->supervisor_tracking * p->supervisor_tracking;
    s->d_on = p->supervisor_duty;
    s->p_off = rel * p->supervisor_power;
    s->e_off = (rel * p->supervisor_tracking) * (rel * p->supervisor_tracking);
    s->d_off = rel * p->supervisor_duty;
    s->fstep = p->supervisor_fade > 0.0 ? dt / p->supervisor_fade : 1.0;
    s->hold0 = p->supervisor_hold / dt;
    s->backoff = p->supervisor_backoff;
    s->dissipative = p->supervisor_dissipative != 0;
    s->tau0 = p->tau0;
    s->verify = isfinite(p->supervisor_verify);
    s->rho = p->supervisor_verify;
    s->floor_ = p->supervisor_verify_floor;
    s->verify_hold = p->supervisor_verify_time / dt;
    alq_supervisor_reset(s);
}

void alq_supervisor_reset(AlqSupervisor *s)
{
    int i;
    for (i = 0; i < 6; ++i) s->st[i] = 0.0;
    s->st[0] = s->tau0;
    s->power = 0.0;
    s->tracking_ms = 0.0;
    s->duty = 0.0;
    s->active = 0;
    s->trips = 0;
    s->weight = 1.0;
    s->held = 0;
    s->hold = s->hold0;
    s->request = s->tau0;
    s->cmd_pp = s->tau0;
    if (s->verify) { /* verify, then engage: start at the fallback */
        s->active = 1;
        s->weight = 0.0;
        s->hold = s->verify_hold;
    }
}

double alq_supervisor_step(AlqSupervisor *s, double tau, double cmd_prev, double u_prev, double rate,
                           double fallback)
{
    double *st = s->st, e, g, fs, req;
    int mismatch = 0, excited = 1;
    const double a_lo = s->ap_lo, a_hi = s->ap_hi, aw = s->aw;
    st[0] += a_lo * (u_prev - st[0]);
    st[1] += a_hi * ((u_prev - st[0]) - st[1]);
    st[2] += a_lo * (rate - st[2]);
    st[3] += a_hi * ((rate - st[2]) - st[3]);
    e = cmd_prev - u_prev;
    st[4] += s->at_lo * (e - st[4]);
    st[5] += s->at_hi * ((e - st[4]) - st[5]);
    s->power += aw * (st[1] * st[3] - s->power);
    s->tracking_ms += aw * (st[5] * st[5] - s->tracking_ms);
    s->duty += aw * ((s->request != cmd_prev ? 1.0 : 0.0) - s->duty);
    if (s->verify) {
        const double step = fabs(cmd_prev - s->cmd_pp);
        mismatch = fabs(u_prev - cmd_prev) > s->rho * step + s->floor_;
        excited = step > s->floor_; /* a held command shows nothing: only a moving one counts as verified */
        s->cmd_pp = cmd_prev;
    }
    if (!s->active) {
        if (s->power > s->p_on || s->tracking_ms > s->e_on || s->duty > s->d_on || mismatch) {
            s->active = 1;
            s->trips += 1;
            s->held = 0;
            if (s->trips > 1) s->hold = s->hold * s->backoff;
            else if (s->verify) s->hold = s->hold0; /* the first trip after the verified start: the hold proper */
        }
    } else {
        if (excited) s->held += 1;
        if (mismatch) s->held = 0; /* not verified: the hold restarts */
        if ((double)s->held >= s->hold && s->power < s->p_off && s->tracking_ms < s->e_off && s->duty < s->d_off)
            s->active = 0;
    }
    g = s->weight;
    fs = s->fstep;
    if (s->active) g = g > fs ? g - fs : 0.0;
    else g = g < 1.0 - fs ? g + fs : 1.0;
    s->weight = g;
    if (g == 1.0) {
        req = tau;
    } else {
        double fb = (s->dissipative && tau * rate < 0.0) ? tau : 0.0;
        if (s->verify) fb += fallback;
        req = g * tau + (1.0 - g) * fb;
    }
    s->request = req;
    return req;
}
