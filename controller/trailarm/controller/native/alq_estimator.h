/* Filtered-regressor normalised gradient estimator with projection: C counterpart of controller/model.py
 * (GradientEstimator, projection_bounds) for n = 2, m = 0 (the "_n2m0" branches of the Python code). */
#ifndef ALQ_ESTIMATOR_H
#define ALQ_ESTIMATOR_H

typedef struct AlqEstimator {
    /* constants */
    double theta0[3], lower[3], upper[3], gain[3], inv_abs_theta0[3];
    double lam[2];                    /* (s + l)^2 = s^2 + lam[0] s + lam[1] */
    double phi[4], gam_u[2], gam_y0[2], gam_y1[2];
    double dt, alpha_n, sigma0, sigma_m0, dead_zone, ss;
    /* state */
    double xi_u[2], xi_y[2], theta[3], y_prev, eps;
} AlqEstimator;

/* projection_bounds(theta0, m=0, box_frac, b0_min_frac) */
void alq_projection_bounds(const double theta0[3], double box_frac, double b0_min_frac, double lower[3],
                           double upper[3]);

/* GradientEstimator.__init__ (n = 2, m = 0); returns 0, or -1 if a discretisation failed. */
int alq_estimator_init(AlqEstimator *e, const double theta0[3], double filter_pole, double dt, double gamma,
                       double alpha_n, const double lower[3], const double upper[3], int foh, double sigma0,
                       double sigma_m0, double dead_zone);
void alq_estimator_reset(AlqEstimator *e, double y_dev, double u_dev);
void alq_estimator_propagate_u(AlqEstimator *e, double u_dev);
void alq_estimator_propagate_y(AlqEstimator *e, double y_dev);
double alq_estimator_adapt(AlqEstimator *e, double y_dev);

#endif
