/* C port of controller/reference.py; see alq_reference.h. */
#include "alq_reference.h"

#include <math.h>

#define ALQ_PI 3.141592653589793 /* math.pi */

void alq_reference_init(AlqReference *r, double r_init, double r_min, double r_max, double k_ref, double acc_scale,
                        double lpf_cutoff, double dt, double hf_cutoff)
{
    double up = r_max - r_init, down = r_init - r_min;
    r->r_init = r_init;
    r->r_min = r_min;
    r->r_max = r_max;
    r->k_ref = k_ref;
    r->acc_scale = acc_scale;
    r->alpha = 1.0 - exp(-2.0 * ALQ_PI * lpf_cutoff * dt);
    r->span = down < up ? down : up; /* Python min(a, b) */
    r->alpha_hf = isfinite(hf_cutoff) ? 1.0 - exp(-2.0 * ALQ_PI * hf_cutoff * dt) : 1.0;
    alq_reference_reset(r, 0.0);
}

void alq_reference_reset(AlqReference *r, double acc_filtered)
{
    r->stages[0] = acc_filtered;
    r->stages[1] = acc_filtered;
}

double alq_reference_update(AlqReference *r, double acc)
{
    double g = r->stages[0] + r->alpha_hf * (acc - r->stages[0]);
    double x = r->stages[1] + r->alpha * (g - r->stages[1]);
    double ref;
    r->stages[0] = g;
    r->stages[1] = x;
    ref = r->r_init + r->k_ref * tanh(-x / r->acc_scale) * r->span;
    return ref < r->r_min ? r->r_min : (ref > r->r_max ? r->r_max : ref);
}

/* ---------------------------------------------------------------------------------- AnchoredReference */
void alq_anchored_init(AlqAnchoredReference *a, double r_min, double r_max, double r_init, double velocity_gain,
                       double velocity_cutoff, double anchor_cutoff, double dt, double hf_cutoff)
{
    double up, down, w;
    a->r_min = r_min;
    a->r_max = r_max;
    up = a->r_max - r_init;
    down = r_init - a->r_min;
    a->span = down < up ? down : up; /* Python min(a, b) */
    a->k_v = velocity_gain;
    w = 2.0 * ALQ_PI * velocity_cutoff;
    a->w = w;
    a->e = exp(-w * dt);
    a->e_anchor = isfinite(anchor_cutoff) ? exp(-2.0 * ALQ_PI * anchor_cutoff * dt) : 0.0;
    a->alpha_hf = isfinite(hf_cutoff) ? 1.0 - exp(-2.0 * ALQ_PI * hf_cutoff * dt) : 1.0;
    a->stages[0] = 0.0;
    a->stages[1] = 0.0;
    a->stages[2] = 0.0;
    a->stages[3] = 0.0;
    a->started = 0;
    a->velocity = 0.0;
}

void alq_anchored_reset(AlqAnchoredReference *a, double y0)
{
    a->stages[0] = 0.0;
    a->stages[1] = 0.0;
    a->stages[2] = 0.0;
    a->stages[3] = y0;
    a->started = 0;
    a->velocity = 0.0;
}

double alq_anchored_update(AlqAnchoredReference *a, double y, double acc, double *anchor)
{
    double *st = a->stages;
    const double e = a->e, ea = a->e_anchor;
    double g, p, lp, a_bar, v, span;
    if (!a->started) { /* at rest: the first reading is the offset */
        p = acc / a->w;
        st[0] = acc;
        st[1] = p;
        st[2] = p;
        a->started = 1;
    }
    g = st[0] + a->alpha_hf * (acc - st[0]);
    p = e * st[1] + (1.0 - e) / a->w * g;
    lp = e * st[2] + (1.0 - e) * p;
    a_bar = ea == 0.0 ? y : ea * st[3] + (1.0 - ea) * y;
    st[0] = g;
    st[1] = p;
    st[2] = lp;
    st[3] = a_bar;
    v = p - lp;
    a->velocity = v;
    span = a->span;
    if (anchor) *anchor = a_bar;
    return a_bar - span * tanh(a->k_v * v / span);
}
