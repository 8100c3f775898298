/* C port of controller/observer.py (the N = 3 unrolled branches); see alq_observer.h. */
#include "alq_observer.h"

#include "alq_linalg.h"

int alq_observer_init(AlqObserverBank *b, const double a_star[3], double dt, double r_min, double r_max)
{
    double a_o[9] = {0.0}, eye[9] = {1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0};
    int i, j;
    for (i = 0; i < 3; ++i) a_o[i * 3] = -a_star[i];
    a_o[0 * 3 + 1] = 1.0;
    a_o[1 * 3 + 2] = 1.0;
    if (alq_zoh(3, 3, a_o, eye, dt, b->phi, b->gam) != 0) return -1;
    b->r_grid[0] = r_min;
    b->r_grid[1] = 0.5 * (r_min + r_max);
    b->r_grid[2] = r_max;
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) b->x[i][j] = 0.0;
        b->x_hat[i] = 0.0;
    }
    return 0;
}

void alq_observer_reset(AlqObserverBank *b, const double v[3], double y, double r)
{
    int i, j;
    for (j = 0; j < 3; ++j)
        for (i = 0; i < 3; ++i) b->x[j][i] = v[i] * (y - b->r_grid[j]);
    for (i = 0; i < 3; ++i) b->x_hat[i] = v[i] * (y - r);
}

void alq_observer_propagate(AlqObserverBank *b, double u_bar, double y, double r, const double b_hat[3],
                            const double k_o[3])
{
    const double *g = b->gam, *p = b->phi;
    const double d0 = b_hat[0] * u_bar + k_o[0] * y;
    const double d1 = b_hat[1] * u_bar + k_o[1] * y;
    const double d2 = b_hat[2] * u_bar + k_o[2] * y;
    const double c0 = g[0] * d0 + g[1] * d1 + g[2] * d2;
    const double c1 = g[3] * d0 + g[4] * d1 + g[5] * d2;
    const double c2 = g[6] * d0 + g[7] * d1 + g[8] * d2;
    const double h0 = g[0] * k_o[0] + g[1] * k_o[1] + g[2] * k_o[2];
    const double h1 = g[3] * k_o[0] + g[4] * k_o[1] + g[5] * k_o[2];
    const double h2 = g[6] * k_o[0] + g[7] * k_o[1] + g[8] * k_o[2];
    int j;
    for (j = 0; j < 3; ++j) {
        const double x0 = b->x[j][0], x1 = b->x[j][1], x2 = b->x[j][2], rj = b->r_grid[j];
        b->x[j][0] = p[0] * x0 + p[1] * x1 + p[2] * x2 + c0 - h0 * rj;
        b->x[j][1] = p[3] * x0 + p[4] * x1 + p[5] * x2 + c1 - h1 * rj;
        b->x[j][2] = p[6] * x0 + p[7] * x1 + p[8] * x2 + c2 - h2 * rj;
    }
    {
        const double x0 = b->x_hat[0], x1 = b->x_hat[1], x2 = b->x_hat[2];
        b->x_hat[0] = p[0] * x0 + p[1] * x1 + p[2] * x2 + c0 - h0 * r;
        b->x_hat[1] = p[3] * x0 + p[4] * x1 + p[5] * x2 + c1 - h1 * r;
        b->x_hat[2] = p[6] * x0 + p[7] * x1 + p[8] * x2 + c2 - h2 * r;
    }
}

void alq_observer_interpolate(const AlqObserverBank *b, double r, double out[3])
{
    const double r_min = b->r_grid[0], r_mid = b->r_grid[1], r_max = b->r_grid[2];
    const double *a, *m = b->x[1];
    double w_hi, w_mid;
    r = r < r_min ? r_min : (r > r_max ? r_max : r);
    if (r >= r_mid) {
        w_hi = (r - r_mid) / (r_max - r_mid);
        w_mid = (r_max - r) / (r_max - r_mid);
        a = b->x[2];
    } else {
        w_hi = (r_mid - r) / (r_mid - r_min);
        w_mid = (r - r_min) / (r_mid - r_min);
        a = b->x[0];
    }
    out[0] = w_hi * a[0] + w_mid * m[0];
    out[1] = w_hi * a[1] + w_mid * m[1];
    out[2] = w_hi * a[2] + w_mid * m[2];
}

void alq_observer_switch_reference(AlqObserverBank *b, double r)
{
    double out[3];
    alq_observer_interpolate(b, r, out);
    b->x_hat[0] = out[0];
    b->x_hat[1] = out[1];
    b->x_hat[2] = out[2];
}
