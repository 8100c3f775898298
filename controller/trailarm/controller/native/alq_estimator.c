/* C port of controller/model.py; see alq_estimator.h. Same operations in the same order. */
#include "alq_estimator.h"

#include "alq_linalg.h"
#include "alq_lq.h"

#include <math.h>

void alq_projection_bounds(int nth, int m, const double *theta0, double box_frac, double b0_min_frac, double *lower,
                           double *upper)
{
    int i;
    double b0 = theta0[m], bmin;
    for (i = 0; i < nth; ++i) {
        lower[i] = theta0[i] - box_frac * fabs(theta0[i]);
        upper[i] = theta0[i] + box_frac * fabs(theta0[i]);
    }
    bmin = b0_min_frac * fabs(b0);
    if (b0 > 0) { /* Python max(a, b) = b if b > a else a; min(a, b) = b if b < a else a */
        if (bmin > lower[m]) lower[m] = bmin;
        if (lower[m] > upper[m]) upper[m] = lower[m];
    } else {
        if (-bmin < upper[m]) upper[m] = -bmin;
        if (upper[m] < lower[m]) lower[m] = upper[m];
    }
}

int alq_estimator_init(AlqEstimator *e, int n, int m, const double *theta0, double filter_pole, double dt,
                       double gamma, double alpha_n, const double *lower, const double *upper, int foh, double sigma0,
                       double sigma_m0, double dead_zone)
{
    double a_l[ALQ_N_MAX * ALQ_N_MAX] = {0.0}, e1[ALQ_N_MAX] = {1.0}, phi_f[ALQ_N_MAX * ALQ_N_MAX];
    int i;
    e->n = n;
    e->m = m;
    e->nth = m + 1 + n;
    e->ib = n - 1 - m;
    for (i = 0; i < e->nth; ++i) {
        e->theta0[i] = theta0[i];
        e->lower[i] = lower[i];
        e->upper[i] = upper[i];
        e->gain[i] = gamma * theta0[i] * theta0[i];
        e->inv_abs_theta0[i] = theta0[i] != 0.0 ? 1.0 / fabs(theta0[i]) : 0.0;
    }
    e->dt = dt;
    e->alpha_n = alpha_n;
    e->sigma0 = sigma0;
    e->sigma_m0 = sigma_m0;
    e->dead_zone = dead_zone;
    alq_poly_power(filter_pole, n, e->lam);
    for (i = 0; i < n; ++i) a_l[i] = -e->lam[i]; /* first row -lam, sub-diagonal identity */
    for (i = 1; i < n; ++i) a_l[i * n + i - 1] = 1.0;
    if (alq_zoh(n, 1, a_l, e1, dt, e->phi, e->gam_u) != 0) return -1;
    if (foh) {
        if (alq_foh(n, 1, a_l, e1, dt, phi_f, e->gam_y0, e->gam_y1) != 0) return -1;
    } else {
        for (i = 0; i < n; ++i) {
            e->gam_y0[i] = e->gam_u[i];
            e->gam_y1[i] = 0.0;
        }
    }
    e->ss = 1.0 / e->lam[n - 1];
    alq_estimator_reset(e, 0.0, 0.0);
    return 0;
}

void alq_estimator_reset(AlqEstimator *e, double y_dev, double u_dev)
{
    int i;
    for (i = 0; i < e->n - 1; ++i) {
        e->xi_u[i] = 0.0;
        e->xi_y[i] = 0.0;
    }
    e->xi_u[e->n - 1] = u_dev * e->ss;
    e->xi_y[e->n - 1] = y_dev * e->ss;
    for (i = 0; i < e->nth; ++i) e->theta[i] = e->theta0[i];
    e->y_prev = y_dev;
    e->eps = 0.0;
}

void alq_estimator_propagate_u(AlqEstimator *e, double u_dev)
{
    const double *p = e->phi, *g = e->gam_u;
    const int n = e->n;
    double x[ALQ_N_MAX];
    int i, j;
    if (n == 2) {
        const double x0 = e->xi_u[0], x1 = e->xi_u[1];
        e->xi_u[0] = p[0] * x0 + p[1] * x1 + g[0] * u_dev;
        e->xi_u[1] = p[2] * x0 + p[3] * x1 + g[1] * u_dev;
        return;
    }
    for (i = 0; i < n; ++i) x[i] = e->xi_u[i];
    for (i = 0; i < n; ++i) { /* sum(map(mul, row, x)) + g u */
        double s = 0.0;
        for (j = 0; j < n; ++j) s += p[i * n + j] * x[j];
        e->xi_u[i] = s + g[i] * u_dev;
    }
}

void alq_estimator_propagate_y(AlqEstimator *e, double y_dev)
{
    const double *p = e->phi, *a = e->gam_y0, *c = e->gam_y1, yp = e->y_prev;
    const int n = e->n;
    double x[ALQ_N_MAX];
    int i, j;
    if (n == 2) {
        const double x0 = e->xi_y[0], x1 = e->xi_y[1];
        e->xi_y[0] = p[0] * x0 + p[1] * x1 + a[0] * yp + c[0] * y_dev;
        e->xi_y[1] = p[2] * x0 + p[3] * x1 + a[1] * yp + c[1] * y_dev;
        e->y_prev = y_dev;
        return;
    }
    for (i = 0; i < n; ++i) x[i] = e->xi_y[i];
    for (i = 0; i < n; ++i) {
        double s = 0.0;
        for (j = 0; j < n; ++j) s += p[i * n + j] * x[j];
        e->xi_y[i] = s + a[i] * yp + c[i] * y_dev;
    }
    e->y_prev = y_dev;
}

double alq_estimator_adapt(AlqEstimator *e, double y_dev)
{
    const int n = e->n, nth = e->nth;
    double phi[ALQ_THETA_MAX], z, pred, pp, pgp, m2, eps, drive, sigma = 0.0, dt = e->dt;
    const double *th = e->theta, *g = e->gain;
    int i;
    if (n == 2 && e->m == 0) { /* the _n2m0 branch */
        const double l0 = e->lam[0], l1 = e->lam[1], y0 = e->xi_y[0], y1 = e->xi_y[1];
        z = y_dev - (l0 * y0 + l1 * y1);
        phi[0] = e->xi_u[1];
        phi[1] = -y0;
        phi[2] = -y1;
        pred = th[0] * phi[0] + th[1] * phi[1] + th[2] * phi[2];
        pp = phi[0] * phi[0] + phi[1] * phi[1] + phi[2] * phi[2];
        pgp = g[0] * phi[0] * phi[0] + g[1] * phi[1] * phi[1] + g[2] * phi[2] * phi[2];
    } else { /* general branch: sum(map(mul, ...)) sequential sums from 0 */
        double s = 0.0;
        for (i = 0; i < n; ++i) s += e->lam[i] * e->xi_y[i];
        z = y_dev - s;
        for (i = 0; i < n - e->ib; ++i) phi[i] = e->xi_u[e->ib + i];
        for (i = 0; i < n; ++i) phi[n - e->ib + i] = -e->xi_y[i];
        pred = 0.0;
        for (i = 0; i < nth; ++i) pred += th[i] * phi[i];
        pp = 0.0;
        pgp = 0.0;
        for (i = 0; i < nth; ++i) {
            pp += phi[i] * phi[i];
            pgp += g[i] * phi[i] * phi[i];
        }
    }
    m2 = 1.0 + e->alpha_n * pp + dt * pgp;
    eps = (z - pred) / m2;
    e->eps = eps;
    drive = eps;
    if (e->dead_zone > 0.0) {
        double mm = sqrt(m2), em = eps * mm, g0 = e->dead_zone;
        if (em > g0)
            drive = eps - g0 / mm;
        else if (em < -g0)
            drive = eps + g0 / mm;
        else
            drive = 0.0;
    }
    if (e->sigma0 > 0.0) {
        double d = fabs(th[0] - e->theta0[0]) * e->inv_abs_theta0[0], mz = e->sigma_m0;
        for (i = 1; i < nth; ++i) {
            double v = fabs(th[i] - e->theta0[i]) * e->inv_abs_theta0[i];
            if (v > d) d = v;
        }
        if (d > 2.0 * mz)
            sigma = e->sigma0;
        else if (d > mz)
            sigma = e->sigma0 * (d / mz - 1.0);
    }
    {
        double nt[ALQ_THETA_MAX];
        for (i = 0; i < nth; ++i) {
            double t = th[i];
            t = t + dt * (g[i] * phi[i] * drive - sigma * (t - e->theta0[i]));
            nt[i] = t < e->lower[i] ? e->lower[i] : (t > e->upper[i] ? e->upper[i] : t);
        }
        for (i = 0; i < nth; ++i) e->theta[i] = nt[i];
    }
    return eps;
}
