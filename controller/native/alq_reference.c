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
