/* C port of controller/model.py (n = 2, m = 0); see alq_estimator.h. Same operations in the same order. */
#include "alq_estimator.h"

#include "alq_linalg.h"
#include "alq_lq.h"

#include <math.h>

void alq_projection_bounds(const double theta0[3], double box_frac, double b0_min_frac, double lower[3],
                           double upper[3])
{
    int i;
    double b0 = theta0[0], bmin;
    for (i = 0; i < 3; ++i) {
        lower[i] = theta0[i] - box_frac * fabs(theta0[i]);
        upper[i] = theta0[i] + box_frac * fabs(theta0[i]);
    }
    bmin = b0_min_frac * fabs(b0);
    if (b0 > 0) { /* Python max(a, b) = b if b > a else a; min(a, b) = b if b < a else a */
        if (bmin > lower[0]) lower[0] = bmin;
        if (lower[0] > upper[0]) upper[0] = lower[0];
    } else {
        if (-bmin < upper[0]) upper[0] = -bmin;
        if (upper[0] < lower[0]) lower[0] = upper[0];
    }
}

int alq_estimator_init(AlqEstimator *e, const double theta0[3], double filter_pole, double dt, double gamma,
                       double alpha_n, const double lower[3], const double upper[3], int foh, double sigma0,
                       double sigma_m0, double dead_zone)
{
    double a_l[4], e1[2] = {1.0, 0.0}, phi_f[4];
    int i;
    for (i = 0; i < 3; ++i) {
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
    alq_poly_power(filter_pole, 2, e->lam);
    a_l[0] = -e->lam[0];
    a_l[1] = -e->lam[1];
    a_l[2] = 1.0;
    a_l[3] = 0.0;
    if (alq_zoh(2, 1, a_l, e1, dt, e->phi, e->gam_u) != 0) return -1;
    if (foh) {
        if (alq_foh(2, 1, a_l, e1, dt, phi_f, e->gam_y0, e->gam_y1) != 0) return -1;
    } else {
        e->gam_y0[0] = e->gam_u[0];
        e->gam_y0[1] = e->gam_u[1];
        e->gam_y1[0] = 0.0;
        e->gam_y1[1] = 0.0;
    }
    e->ss = 1.0 / e->lam[1];
    alq_estimator_reset(e, 0.0, 0.0);
    return 0;
}

void alq_estimator_reset(AlqEstimator *e, double y_dev, double u_dev)
{
    e->xi_u[0] = 0.0;
    e->xi_u[1] = u_dev * e->ss;
    e->xi_y[0] = 0.0;
    e->xi_y[1] = y_dev * e->ss;
    e->theta[0] = e->theta0[0];
    e->theta[1] = e->theta0[1];
    e->theta[2] = e->theta0[2];
    e->y_prev = y_dev;
    e->eps = 0.0;
}

void alq_estimator_propagate_u(AlqEstimator *e, double u_dev)
{
    const double *p = e->phi, *g = e->gam_u;
    double x0 = e->xi_u[0], x1 = e->xi_u[1];
    e->xi_u[0] = p[0] * x0 + p[1] * x1 + g[0] * u_dev;
    e->xi_u[1] = p[2] * x0 + p[3] * x1 + g[1] * u_dev;
}

void alq_estimator_propagate_y(AlqEstimator *e, double y_dev)
{
    const double *p = e->phi, *a = e->gam_y0, *c = e->gam_y1;
    double x0 = e->xi_y[0], x1 = e->xi_y[1], yp = e->y_prev;
    e->xi_y[0] = p[0] * x0 + p[1] * x1 + a[0] * yp + c[0] * y_dev;
    e->xi_y[1] = p[2] * x0 + p[3] * x1 + a[1] * yp + c[1] * y_dev;
    e->y_prev = y_dev;
}

double alq_estimator_adapt(AlqEstimator *e, double y_dev)
{
    const double l0 = e->lam[0], l1 = e->lam[1], y0 = e->xi_y[0], y1 = e->xi_y[1];
    const double z = y_dev - (l0 * y0 + l1 * y1);
    double phi[3], pred, pp, pgp, m2, eps, drive, sigma = 0.0, dt = e->dt;
    const double *th = e->theta, *g = e->gain;
    int i;
    phi[0] = e->xi_u[1];
    phi[1] = -y0;
    phi[2] = -y1;
    pred = th[0] * phi[0] + th[1] * phi[1] + th[2] * phi[2];
    pp = phi[0] * phi[0] + phi[1] * phi[1] + phi[2] * phi[2];
    pgp = g[0] * phi[0] * phi[0] + g[1] * phi[1] * phi[1] + g[2] * phi[2] * phi[2];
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
        for (i = 1; i < 3; ++i) {
            double v = fabs(th[i] - e->theta0[i]) * e->inv_abs_theta0[i];
            if (v > d) d = v;
        }
        if (d > 2.0 * mz)
            sigma = e->sigma0;
        else if (d > mz)
            sigma = e->sigma0 * (d / mz - 1.0);
    }
    {
        double nt[3];
        for (i = 0; i < 3; ++i) {
            double t = th[i];
            t = t + dt * (g[i] * phi[i] * drive - sigma * (t - e->theta0[i]));
            nt[i] = t < e->lower[i] ? e->lower[i] : (t > e->upper[i] ? e->upper[i] : t);
        }
        for (i = 0; i < 3; ++i) e->theta[i] = nt[i];
    }
    return eps;
}
