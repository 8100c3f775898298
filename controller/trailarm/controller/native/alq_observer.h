/* Reference-switching observer bank of [JL] III.B: C counterpart of controller/observer.py (N = 3). */
#ifndef ALQ_OBSERVER_H
#define ALQ_OBSERVER_H

typedef struct AlqObserverBank {
    double phi[9], gam[9]; /* Phi_o = e^{A_o dt}, Gamma_o (row-major) */
    double r_grid[3];      /* r_min, r_mid, r_max */
    double x[3][3];        /* X_min, X_mid, X_max */
    double x_hat[3];       /* active observer */
} AlqObserverBank;

/* a_star: coeff((s + observer_pole)^3 - s^3). Returns 0, or -1 if the discretisation failed. */
int alq_observer_init(AlqObserverBank *b, const double a_star[3], double dt, double r_min, double r_max);
void alq_observer_reset(AlqObserverBank *b, const double v[3], double y, double r);
void alq_observer_propagate(AlqObserverBank *b, double u_bar, double y, double r, const double b_hat[3],
                            const double k_o[3]);
void alq_observer_interpolate(const AlqObserverBank *b, double r, double out[3]);
void alq_observer_switch_reference(AlqObserverBank *b, double r);

#endif
