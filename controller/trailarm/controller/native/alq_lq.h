/* Certainty-equivalence construction and the guarded LQ gain: C counterpart of controller/lq.py (N = 3). */
#ifndef ALQ_LQ_H
#define ALQ_LQ_H

enum { /* LqGainScheduler.last_reason */
    ALQ_LQ_OK = 0,
    ALQ_LQ_NON_FINITE,     /* "non-finite solution" */
    ALQ_LQ_NOT_PD,         /* "P not positive definite" */
    ALQ_LQ_GAIN_BOUND,     /* "gain bound exceeded" */
    ALQ_LQ_NOT_HURWITZ,    /* "closed loop not Hurwitz" */
    ALQ_LQ_SOLVER_FAILED,  /* "solver failed: ..." */
};
enum { ALQ_PATH_SCALAR = 0, ALQ_PATH_CARE = 1 };

/* Coefficients of (s + pole)^degree after the leading 1 (degree <= 3), like lq.poly_power. */
void alq_poly_power(double pole, int degree, double *out);

/* e_system_vectors for n = 2, m = 0: B = (0, b0, b0 q1), Ko = (a*0 - a1, a*1 - a0, a*2). */
void alq_e_system_vectors(const double theta[3], double q1, const double a_star[3], double b_hat[3],
                          double k_o[3]);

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
    int newton, every;
    double k[3], p[9];
    long accepted, rejected;
    int last_reason, last_path;
} AlqLqScheduler;

void alq_lq_scheduler_init(AlqLqScheduler *s, double lam, int newton, int every, double gain_bound, double margin);
/* initialise(): full CARE for the initial model; returns 0, or the rejection reason (the design is refused). */
int alq_lq_scheduler_initialise(AlqLqScheduler *s, const double a[9], const double b[3]);
int alq_lq_scheduler_update(AlqLqScheduler *s, const double a[9], const double b[3]);
const char *alq_lq_reason_text(int reason);

#endif
