/* C port of controller/observer.py (the N = 3 unrolled branches and the general ones); see alq_observer.h. */
#include "alq_observer.h"

#include "alq_linalg.h"

int alq_observer_init(AlqObserverBank *b, int nst, const double *a_star, double dt, double r_min, double r_max)
{
    double a_o[ALQ_NMAX * ALQ_NMAX] = {0.0}, eye[ALQ_NMAX * ALQ_NMAX] = {0.0};
    int i, j;
    b->nst = nst;
    for (i = 0; i < nst; ++i) {
        a_o[i * nst] = -a_star[i];
        if (i + 1 < nst) a_o[i * nst + i + 1] = 1.0;
        eye[i * nst + i] = 1.0;
    }
    if (alq_zoh(nst, nst, a_o, eye, dt, b->phi, b->gam) != 0) return -1;
    b->r_grid[0] = r_min;
    b->r_grid[1] = 0.5 * (r_min + r_max);
    b->r_grid[2] = r_max;
    for (i = 0; i < ALQ_NMAX; ++i) {
        for (j = 0; j < 3; ++j) b->x[j][i] = 0.0;
        b->x_hat[i] = 0.0;
    }
    return 0;
}

void alq_observer_reset(AlqObserverBank *b, const double *v, double y, double r)
{
    int i, j;
    for (j = 0; j < 3; ++j)
        for (i = 0; i < b->nst; ++i) b->x[j][i] = v[i] * (y - b->r_grid[j]);
    for (i = 0; i < b->nst; ++i) b->x_hat[i] = v[i] * (y - r);
}

/* ObserverBank.propagate, general branch: sequential sums (sum(map(mul, ...))) in the order of the Python code */
static void propagate_general(AlqObserverBank *b, double u_bar, double y, double r, const double *b_hat,
                              const double *k_o)
{
    const int n = b->nst;
    const double *g = b->gam, *p = b->phi;
    double drive[ALQ_NMAX], gv[ALQ_NMAX], hv[ALQ_NMAX], old[ALQ_NMAX];
    int i, j, o;
    for (i = 0; i < n; ++i) drive[i] = b_hat[i] * u_bar + k_o[i] * y;
    for (i = 0; i < n; ++i) {
        double s = 0.0, t = 0.0;
        for (j = 0; j < n; ++j) s += g[i * n + j] * drive[j];
        for (j = 0; j < n; ++j) t += g[i * n + j] * k_o[j];
        gv[i] = s;
        hv[i] = t;
    }
    for (o = 0; o < 4; ++o) { /* X_min, X_mid, X_max, then the active observer */
        double *x = o < 3 ? b->x[o] : b->x_hat;
        const double rj = o < 3 ? b->r_grid[o] : r;
        for (i = 0; i < n; ++i) old[i] = x[i];
        for (i = 0; i < n; ++i) {
            double s = 0.0;
            for (j = 0; j < n; ++j) s += p[i * n + j] * old[j];
            x[i] = s + gv[i] - hv[i] * rj;
        }
    }
}

void alq_observer_propagate(AlqObserverBank *b, double u_bar, double y, double r, const double *b_hat,
                            const double *k_o)
{
    const double *g = b->gam, *p = b->phi;
    if (b->nst != 3) {
        propagate_general(b, u_bar, y, r, b_hat, k_o);
        return;
    }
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

void alq_observer_interpolate(const AlqObserverBank *b, double r, double *out)
{
    const double r_min = b->r_grid[0], r_mid = b->r_grid[1], r_max = b->r_grid[2];
    const double *a, *m = b->x[1];
    double w_hi, w_mid;
    int i;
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
    for (i = 0; i < b->nst; ++i) out[i] = w_hi * a[i] + w_mid * m[i];
}

void alq_observer_switch_reference(AlqObserverBank *b, double r)
{
    double out[ALQ_NMAX];
    int i;
    alq_observer_interpolate(b, r, out);
    for (i = 0; i < b->nst; ++i) b->x_hat[i] = out[i];
}
