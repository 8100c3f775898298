/* Filtered-regressor normalised gradient estimator with projection: C counterpart of controller/model.py
 * (GradientEstimator, projection_bounds) for model orders n <= ALQ_N_MAX, 0 <= m <= n - 1: the "_n2" / "_n2m0"
 * unrolled branches of the Python code for n = 2 and its general branches otherwise (same operations, same order). */
#ifndef ALQ_ESTIMATOR_H
#define ALQ_ESTIMATOR_H

#include "alq_params.h"

typedef struct AlqEstimator {
    /* constants */
    int n, m, nth, ib;                /* orders, m + 1 + n, index of s^m/Lambda in xi */
    double theta0[ALQ_THETA_MAX], lower[ALQ_THETA_MAX], upper[ALQ_THETA_MAX], gain[ALQ_THETA_MAX];
    double inv_abs_theta0[ALQ_THETA_MAX];
    double lam[ALQ_N_MAX];            /* (s + l)^n = s^n + lam[0] s^(n-1) + .. + lam[n-1] */
    double phi[ALQ_N_MAX * ALQ_N_MAX], gam_u[ALQ_N_MAX], gam_y0[ALQ_N_MAX], gam_y1[ALQ_N_MAX];
    double dt, alpha_n, sigma0, sigma_m0, dead_zone, ss;
    /* state */
    double xi_u[ALQ_N_MAX], xi_y[ALQ_N_MAX], theta[ALQ_THETA_MAX], y_prev, eps;
} AlqEstimator;

/* projection_bounds(theta0, m, box_frac, b0_min_frac) for nth = m + 1 + n entries */
void alq_projection_bounds(int nth, int m, const double *theta0, double box_frac, double b0_min_frac, double *lower,
                           double *upper);

/* GradientEstimator.__init__; returns 0, or -1 if a discretisation failed. */
int alq_estimator_init(AlqEstimator *e, int n, int m, const double *theta0, double filter_pole, double dt,
                       double gamma, double alpha_n, const double *lower, const double *upper, int foh, double sigma0,
                       double sigma_m0, double dead_zone);
void alq_estimator_reset(AlqEstimator *e, double y_dev, double u_dev);
void alq_estimator_propagate_u(AlqEstimator *e, double u_dev);
void alq_estimator_propagate_y(AlqEstimator *e, double y_dev);
double alq_estimator_adapt(AlqEstimator *e, double y_dev);

#endif
