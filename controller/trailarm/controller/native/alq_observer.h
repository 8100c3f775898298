/* Reference-switching observer bank of [JL] III.B: C counterpart of controller/observer.py for N <= ALQ_NMAX
 * (its unrolled N = 3 branches for N = 3, its general branches otherwise). */
#ifndef ALQ_OBSERVER_H
#define ALQ_OBSERVER_H

#include "alq_params.h"

typedef struct AlqObserverBank {
    int nst;                                        /* N */
    double phi[ALQ_NMAX * ALQ_NMAX], gam[ALQ_NMAX * ALQ_NMAX]; /* Phi_o = e^{A_o dt}, Gamma_o (N x N, row-major) */
    double r_grid[3];                               /* r_min, r_mid, r_max */
    double x[3][ALQ_NMAX];                          /* X_min, X_mid, X_max */
    double x_hat[ALQ_NMAX];                         /* active observer */
} AlqObserverBank;

/* a_star: coeff((s + observer_pole)^N - s^N). Returns 0, or -1 if the discretisation failed. */
int alq_observer_init(AlqObserverBank *b, int nst, const double *a_star, double dt, double r_min, double r_max);
void alq_observer_reset(AlqObserverBank *b, const double *v, double y, double r);
void alq_observer_propagate(AlqObserverBank *b, double u_bar, double y, double r, const double *b_hat,
                            const double *k_o);
void alq_observer_interpolate(const AlqObserverBank *b, double r, double *out);
void alq_observer_switch_reference(AlqObserverBank *b, double r);

#endif
