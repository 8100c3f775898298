/* Small dense linear algebra of the ALQ channel: C port of controller/linalg.py (C99, no allocation).
 *
 * Matrices are row-major double arrays. Every function mirrors the Python function of the same name; the scalar
 * 3x3 kernels (lyap3, hurwitz3, pd3, kleinman3) perform the same floating-point operations in the same order as
 * the Python code, so with -ffp-contract=off they return the same bits. So do expm/zoh/foh: linalg.expm works in
 * plain Python floats with the loops of alq_expm (sequential sums, the same Gaussian elimination). care3 replaces
 * the Hamiltonian-eigenvector CARE of linalg.care (numpy eig) by Kleinman iterations from a Bass stabilising gain:
 * the same solution to rounding, not the same bits (it only gives the initial LQ gain; the first gain updates,
 * Kleinman from the last gain, return identical bits in both). */
#ifndef ALQ_LINALG_H
#define ALQ_LINALG_H

#include "alq_params.h"

/* largest matrix passed to alq_expm: 2 N_MAX = 10 (ZOH of the N-state observer with an identity input matrix); the
 * estimator's FOH needs n + 2 <= 6 */
#define ALQ_EXPM_MAX (2 * ALQ_NMAX)
#define ALQ_NSYM_MAX (ALQ_NMAX * (ALQ_NMAX + 1) / 2) /* unknowns of the symmetric N x N Lyapunov equation */
#define ALQ_CARE_MAX_ITER 100                          /* linalg.CARE_MAX_ITER */

/* e^A of the n x n matrix a (n <= ALQ_EXPM_MAX) into out; returns 0, or -1 for non-finite input / singular Pade
 * denominator. */
int alq_expm(int n, const double *a, double *out);

/* ZOH of x' = A x + B v (A n x n, B n x p): phi (n x n), gamma (n x p). Returns 0 or -1. */
int alq_zoh(int n, int p, const double *a, const double *b, double dt, double *phi, double *gamma);

/* FOH: x_{k+1} = phi x_k + gamma0 v_k + gamma1 v_{k+1} (see linalg.foh). Returns 0 or -1. */
int alq_foh(int n, int p, const double *a, const double *b, double dt, double *phi, double *gamma0,
            double *gamma1);

/* M^T P + P M + W = 0 for 3x3 M and symmetric W (upper triangle read). Returns 0, or -1 if singular. */
int alq_lyap3(const double m[9], const double w[9], double p[9]);

/* Every eigenvalue of M has real part < -margin (Routh-Hurwitz); NaN gives 0. */
int alq_hurwitz3(const double m[9], double margin);

/* Symmetric P positive definite (leading principal minors). */
int alq_pd3(const double p[9]);

/* One Kleinman step with Q = q00 e1 e1^T: k_new, P. Returns 0, or -1 if the Lyapunov system is singular. */
int alq_kleinman3(const double a[9], const double b[3], double q00, double r, const double k[3], double k_new[3],
                  double p[9]);

/* A - b k (3x3). */
void alq_closed_loop3(const double a[9], const double b[3], const double k[3], double out[9]);

/* Stabilising solution of A^T P + P A - P b b^T P / r + Q = 0 with Q = e1 e1^T (3 states, single input).
 * Returns 0, or -1 if no stabilising solution was found (not stabilisable, or no convergence). */
int alq_care3(const double a[9], const double b[3], double r, double p[9]);

/* -- general order N <= ALQ_NMAX (controller/linalg.py *N functions, same operations in the same order). Square
 * matrices are row-major n x n arrays (stride n). */

/* M^T P + P M + W = 0 (W symmetric, upper triangle read): Gaussian elimination with partial pivoting on the
 * N(N+1)/2 unknowns. Returns 0, or -1 if singular. */
int alq_lyapN(int n, const double *m, const double *w, double *p);

/* det(sI - M) = s^N + c[1] s^(N-1) + .. + c[N] (c[0] = 1): Hessenberg reduction (elmhes) + the Hessenberg
 * determinant recurrence. */
void alq_charpolyN(int n, const double *m, double c[ALQ_NMAX + 1]);

/* Routh-Hurwitz: every root of c[0] s^n + .. + c[n] in the open left half plane (first column > 0). */
int alq_routh(int n, const double *c);

/* Every eigenvalue of M has real part < -margin (Routh-Hurwitz of the characteristic polynomial of M + margin I). */
int alq_hurwitzN(int n, const double *m, double margin);

/* Symmetric P positive definite (Gaussian elimination without pivoting, every pivot > 0). */
int alq_pdN(int n, const double *p);

/* A - b k^T */
void alq_closed_loopN(int n, const double *a, const double *b, const double *k, double *out);

/* One Kleinman step with Q = q00 e1 e1^T. Returns 0, or -1 if the Lyapunov system is singular. */
int alq_kleinmanN(int n, const double *a, const double *b, double q00, double r, const double *k, double *k_new,
                  double *p);

/* A x = rhs by Gaussian elimination with partial pivoting. Returns 0, or -1 (singular or non-finite result). */
int alq_solveN(int n, const double *a, const double *rhs, double *x);

/* Stabilising CARE solution (Q = e1 e1^T): Bass gain + Kleinman, at most ALQ_CARE_MAX_ITER iterations. 0 or -1. */
int alq_careN(int n, const double *a, const double *b, double r, double *p);

#endif
