/* C port of controller/ride.py; see alq_ride.h. */
#include "alq_ride.h"

#include <math.h>

static const double PI = 3.14159265358979323846; /* math.pi */

void alq_ride_init(AlqRide *r, double gain, double cutoff, double velocity_cutoff, double hf_cutoff, double dt,
                   double arm_length, double cancel, double strut_lever, double strut_c1, double strut_c2_bump,
                   double strut_c2_reb)
{
    double w;
    r->gain = gain;
    r->cancel = cancel;
    r->arm_length = arm_length;
    r->lever = strut_lever;
    r->c1 = strut_c1;
    r->c2_bump = strut_c2_bump;
    r->c2_reb = strut_c2_reb;
    r->dt = dt;
    w = 2.0 * PI * velocity_cutoff;
    r->w = w;
    r->e_v = exp(-w * dt);
    r->e_r = exp(-2.0 * PI * cutoff * dt);
    r->alpha_hf = isfinite(hf_cutoff) ? 1.0 - exp(-2.0 * PI * hf_cutoff * dt) : 1.0;
    alq_ride_reset(r, 0.0);
}

void alq_ride_reset(AlqRide *r, double y0)
{
    int i;
    for (i = 0; i < 6; ++i) r->stages[i] = 0.0;
    r->stages[6] = y0;
    r->started = 0;
    r->velocity = 0.0;
    r->torque = 0.0;
}

double alq_ride_update(AlqRide *r, double y, double acc)
{
    double *st = r->stages, g, p, lp, v, rate, tau0, s1, s2;
    const double ev = r->e_v, er = r->e_r;
    if (!r->started) {
        const double p0 = acc / r->w;
        st[0] = acc;
        st[1] = p0;
        st[2] = p0;
        r->started = 1;
    }
    g = st[0] + r->alpha_hf * (acc - st[0]);
    p = ev * st[1] + (1.0 - ev) / r->w * g;
    lp = ev * st[2] + (1.0 - ev) * p;
    v = p - lp;
    rate = er * st[3] + (1.0 - er) * (y - st[6]) / r->dt;
    tau0 = -r->gain * v * r->arm_length * cos(y);
    if (r->cancel != 0.0 && r->lever != 0.0) {
        const double ldot = r->lever * rate;
        const double c2 = ldot > 0.0 ? r->c2_reb : r->c2_bump;
        tau0 += r->cancel * (r->c1 + c2 * fabs(ldot)) * ldot * r->lever;
    }
    s1 = er * st[4] + (1.0 - er) * tau0;
    s2 = er * st[5] + (1.0 - er) * s1;
    st[0] = g;
    st[1] = p;
    st[2] = lp;
    st[3] = rate;
    st[4] = s1;
    st[5] = s2;
    st[6] = y;
    r->velocity = v;
    r->torque = s2;
    return s2;
}
