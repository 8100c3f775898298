/* Certainty-equivalence construction and the guarded LQ gain: C counterpart of controller/lq.py (N = 3: the scalar
 * 3x3 path safe_lq3 / care3; any other N <= ALQ_NMAX: the plain-float general path safe_lqN / care_lqN). */
#ifndef ALQ_LQ_H
#define ALQ_LQ_H

#include "alq_params.h"

enum { /* LqGainScheduler.last_reason */
    ALQ_LQ_OK = 0,
    ALQ_LQ_NON_FINITE,     /* "non-finite solution" */
    ALQ_LQ_NOT_PD,         /* "P not positive definite" */
    ALQ_LQ_GAIN_BOUND,     /* "gain bound exceeded" */
    ALQ_LQ_NOT_HURWITZ,    /* "closed loop not Hurwitz" */
    ALQ_LQ_SOLVER_FAILED,  /* "solver failed: ..." */
};
enum { ALQ_PATH_SCALAR = 0, ALQ_PATH_CARE = 1 };

/* Coefficients of (s + pole)^degree after the leading 1 (degree <= ALQ_NMAX), like lq.poly_power. */
void alq_poly_power(double pole, int degree, double *out);

/* lq.e_system_vectors: B = coeff(Zp Q1) left-padded to N = n + 1, Ko = a* - (a_(n-1) .. a_0, 0). */
void alq_e_system_vectors(int n, int m, const double *theta, double q1, const double *a_star, double *b_hat,
                          double *k_o);

/* lq.care_lqN / safe_lqN for N != 3 (k, p: N and N x N). */
int alq_safe_lq_careN(int n, const double *a, const double *b, double lam, double gain_bound, double margin,
                      double *k_out, double *p_out);
int alq_safe_lqN(int n, const double *a, const double *b, double lam, const double *k_prev, const double *p_prev,
                 int newton, double gain_bound, double margin, double *k_out, double *p_out, int *reason, int *path);

/* The numpy-path safe_lq with method "are": full CARE solve and the guards of lq._check. Returns the reason. */
int alq_safe_lq_care(const double a[9], const double b[3], double lam, double gain_bound, double margin,
                     double k_out[3], double p_out[9]);

/* safe_lq3: returns 1 if accepted (k_out, p_out the new gain), 0 if rejected (k_out, p_out = k_prev, p_prev);
 * *reason and *path as in Python. */
int alq_safe_lq3(const double a[9], const double b[3], double lam, const double k_prev[3], const double p_prev[9],
                 int newton, double gain_bound, double margin, double k_out[3], double p_out[9], int *reason,
                 int *path);

typedef struct AlqLqScheduler {
    double lam, gain_bound, margin;
    int newton, every, nst;          /* nst = N, the error-system order */
    double k[ALQ_NMAX], p[ALQ_NMAX * ALQ_NMAX]; /* p: N x N, row-major (stride N) */
    long accepted, rejected;
    int last_reason, last_path;
} AlqLqScheduler;

void alq_lq_scheduler_init(AlqLqScheduler *s, int nst, double lam, int newton, int every, double gain_bound,
                           double margin);
/* initialise(): full CARE for the initial model; returns 0, or the rejection reason (the design is refused). */
int alq_lq_scheduler_initialise(AlqLqScheduler *s, const double *a, const double *b);
int alq_lq_scheduler_update(AlqLqScheduler *s, const double *a, const double *b);
const char *alq_lq_reason_text(int reason);

#endif
