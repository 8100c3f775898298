/* C port of controller/lq.py; see alq_lq.h. */
#include "alq_lq.h"

#include "alq_linalg.h"

#include <math.h>

#define NEWTON_TOL 1e-10 /* lq._NEWTON_TOL */
#define NEWTON_MAX_ITER 8 /* lq._NEWTON_MAX_ITER */

void alq_poly_power(double pole, int degree, double *out)
{
    double c[ALQ_NMAX + 1] = {1.0};
    int d, i;
    for (d = 1; d <= degree; ++d) { /* np.convolve(c, [1, pole]): c'[i] = c[i] + c[i-1] pole */
        c[d] = c[d - 1] * pole;
        for (i = d - 1; i >= 1; --i) c[i] = c[i] + c[i - 1] * pole;
    }
    for (i = 0; i < degree; ++i) out[i] = c[i + 1];
}

void alq_e_system_vectors(int n, int m, const double *theta, double q1, const double *a_star, double *b_hat,
                          double *k_o)
{
    const int nb = m + 1, big_n = n + 1, off = big_n - nb - 1;
    int i;
    for (i = 0; i < big_n; ++i) b_hat[i] = 0.0;
    for (i = 0; i < nb; ++i) {
        const double bi = theta[i];
        b_hat[off + i] += bi;
        b_hat[off + i + 1] += bi * q1;
    }
    for (i = 0; i < n; ++i) k_o[i] = a_star[i] - theta[nb + i];
    k_o[n] = a_star[n];
}

static int check(const double a[9], const double b[3], const double k[3], const double p[9], double gain_bound,
                 double margin)
{
    double ks = k[0] + k[1] + k[2], ps = 0.0, cl[9];
    int i;
    for (i = 0; i < 9; ++i) ps += p[i];
    if (!isfinite(ks + ps)) return ALQ_LQ_NON_FINITE;
    if (!alq_pd3(p)) return ALQ_LQ_NOT_PD;
    if (sqrt(k[0] * k[0] + k[1] * k[1] + k[2] * k[2]) > gain_bound) return ALQ_LQ_GAIN_BOUND;
    alq_closed_loop3(a, b, k, cl);
    if (!alq_hurwitz3(cl, margin)) return ALQ_LQ_NOT_HURWITZ;
    return ALQ_LQ_OK;
}

int alq_safe_lq_care(const double a[9], const double b[3], double lam, double gain_bound, double margin,
                     double k_out[3], double p_out[9])
{
    int j;
    if (alq_care3(a, b, lam, p_out) != 0) return ALQ_LQ_SOLVER_FAILED;
    for (j = 0; j < 3; ++j) k_out[j] = (b[0] * p_out[0 * 3 + j] + b[1] * p_out[1 * 3 + j] + b[2] * p_out[2 * 3 + j]) / lam;
    return check(a, b, k_out, p_out, gain_bound, margin);
}

int alq_safe_lq3(const double a[9], const double b[3], double lam, const double k_prev[3], const double p_prev[9],
                 int newton, double gain_bound, double margin, double k_out[3], double p_out[9], int *reason,
                 int *path)
{
    double k[3] = {k_prev[0], k_prev[1], k_prev[2]}, cl[9], kc[3], pc[9];
    int i, r;
    alq_closed_loop3(a, b, k, cl);
    if (alq_hurwitz3(cl, 0.0)) {
        int n_iter = newton ? 1 : NEWTON_MAX_ITER, it;
        double k0 = k[0], k1 = k[1], k2 = k[2];
        for (it = 0; it < n_iter; ++it) {
            double k_new[3], p[9], n0, n1, n2, d0, d1, d2, kk;
            if (alq_kleinman3(a, b, 1.0, lam, k, k_new, p) != 0) break;
            n0 = k_new[0];
            n1 = k_new[1];
            n2 = k_new[2];
            d0 = n0 - k0;
            d1 = n1 - k1;
            d2 = n2 - k2;
            kk = n0 * n0 + n1 * n1 + n2 * n2;
            k[0] = n0;
            k[1] = n1;
            k[2] = n2;
            k0 = n0;
            k1 = n1;
            k2 = n2;
            if (newton || d0 * d0 + d1 * d1 + d2 * d2 <= NEWTON_TOL * NEWTON_TOL * kk) {
                alq_closed_loop3(a, b, k, cl);
                if (isfinite(kk + p[0] + p[1] + p[2] + p[4] + p[5] + p[8]) && alq_pd3(p) && sqrt(kk) <= gain_bound &&
                    alq_hurwitz3(cl, margin)) {
                    for (i = 0; i < 3; ++i) k_out[i] = k[i];
                    for (i = 0; i < 9; ++i) p_out[i] = p[i];
                    *reason = ALQ_LQ_OK;
                    *path = ALQ_PATH_SCALAR;
                    return 1;
                }
                break;
            }
        }
    }
    *path = ALQ_PATH_CARE;
    r = alq_safe_lq_care(a, b, lam, gain_bound, margin, kc, pc);
    *reason = r;
    if (r == ALQ_LQ_OK) {
        for (i = 0; i < 3; ++i) k_out[i] = kc[i];
        for (i = 0; i < 9; ++i) p_out[i] = pc[i];
        return 1;
    }
    for (i = 0; i < 3; ++i) k_out[i] = k_prev[i];
    for (i = 0; i < 9; ++i) p_out[i] = p_prev[i];
    return 0;
}

/* lq._checkN */
static int checkN(int n, const double *a, const double *b, const double *k, const double *p, double gain_bound,
                  double margin)
{
    double ks = k[0], kk = k[0] * k[0], ps = 0.0, cl[ALQ_NMAX * ALQ_NMAX];
    int i;
    for (i = 1; i < n; ++i) {
        ks += k[i];
        kk += k[i] * k[i];
    }
    for (i = 0; i < n * n; ++i) ps += p[i];
    if (!isfinite(ks + ps)) return ALQ_LQ_NON_FINITE;
    if (!alq_pdN(n, p)) return ALQ_LQ_NOT_PD;
    if (sqrt(kk) > gain_bound) return ALQ_LQ_GAIN_BOUND;
    alq_closed_loopN(n, a, b, k, cl);
    if (!alq_hurwitzN(n, cl, margin)) return ALQ_LQ_NOT_HURWITZ;
    return ALQ_LQ_OK;
}

int alq_safe_lq_careN(int n, const double *a, const double *b, double lam, double gain_bound, double margin,
                      double *k_out, double *p_out)
{
    int i, j;
    if (alq_careN(n, a, b, lam, p_out) != 0) return ALQ_LQ_SOLVER_FAILED;
    for (j = 0; j < n; ++j) {
        double acc = b[0] * p_out[j];
        for (i = 1; i < n; ++i) acc += b[i] * p_out[i * n + j];
        k_out[j] = acc / lam;
    }
    return checkN(n, a, b, k_out, p_out, gain_bound, margin);
}

int alq_safe_lqN(int n, const double *a, const double *b, double lam, const double *k_prev, const double *p_prev,
                 int newton, double gain_bound, double margin, double *k_out, double *p_out, int *reason, int *path)
{
    double k[ALQ_NMAX], cl[ALQ_NMAX * ALQ_NMAX], kc[ALQ_NMAX], pc[ALQ_NMAX * ALQ_NMAX];
    int i, r;
    for (i = 0; i < n; ++i) k[i] = k_prev[i];
    alq_closed_loopN(n, a, b, k, cl);
    if (alq_hurwitzN(n, cl, 0.0)) {
        const int n_iter = newton ? 1 : NEWTON_MAX_ITER;
        int it;
        for (it = 0; it < n_iter; ++it) {
            double k_new[ALQ_NMAX], p[ALQ_NMAX * ALQ_NMAX], d = 0.0, kk = 0.0;
            if (alq_kleinmanN(n, a, b, 1.0, lam, k, k_new, p) != 0) break;
            for (i = 0; i < n; ++i) {
                const double di = k_new[i] - k[i];
                d += di * di;
                kk += k_new[i] * k_new[i];
            }
            for (i = 0; i < n; ++i) k[i] = k_new[i];
            if (newton || d <= NEWTON_TOL * NEWTON_TOL * kk) {
                if (checkN(n, a, b, k, p, gain_bound, margin) == ALQ_LQ_OK) {
                    for (i = 0; i < n; ++i) k_out[i] = k[i];
                    for (i = 0; i < n * n; ++i) p_out[i] = p[i];
                    *reason = ALQ_LQ_OK;
                    *path = ALQ_PATH_SCALAR;
                    return 1;
                }
                break;
            }
        }
    }
    *path = ALQ_PATH_CARE;
    r = alq_safe_lq_careN(n, a, b, lam, gain_bound, margin, kc, pc);
    *reason = r;
    if (r == ALQ_LQ_OK) {
        for (i = 0; i < n; ++i) k_out[i] = kc[i];
        for (i = 0; i < n * n; ++i) p_out[i] = pc[i];
        return 1;
    }
    for (i = 0; i < n; ++i) k_out[i] = k_prev[i];
    for (i = 0; i < n * n; ++i) p_out[i] = p_prev[i];
    return 0;
}

void alq_lq_scheduler_init(AlqLqScheduler *s, int nst, double lam, int newton, int every, double gain_bound,
                           double margin)
{
    int i;
    s->nst = nst;
    s->lam = lam;
    s->newton = newton;
    s->every = every;
    s->gain_bound = gain_bound;
    s->margin = margin;
    for (i = 0; i < ALQ_NMAX; ++i) s->k[i] = 0.0;
    for (i = 0; i < ALQ_NMAX * ALQ_NMAX; ++i) s->p[i] = 0.0;
    s->accepted = 0;
    s->rejected = 0;
    s->last_reason = ALQ_LQ_OK;
    s->last_path = ALQ_PATH_CARE;
}

int alq_lq_scheduler_initialise(AlqLqScheduler *s, const double *a, const double *b)
{
    double k[ALQ_NMAX], p[ALQ_NMAX * ALQ_NMAX];
    const int n = s->nst;
    int i, r = n == 3 ? alq_safe_lq_care(a, b, s->lam, s->gain_bound, s->margin, k, p)
                      : alq_safe_lq_careN(n, a, b, s->lam, s->gain_bound, s->margin, k, p);
    if (r != ALQ_LQ_OK) return r;
    for (i = 0; i < n; ++i) s->k[i] = k[i];
    for (i = 0; i < n * n; ++i) s->p[i] = p[i];
    s->last_reason = r;
    s->last_path = ALQ_PATH_CARE;
    s->accepted = 0;
    s->rejected = 0;
    return ALQ_LQ_OK;
}

int alq_lq_scheduler_update(AlqLqScheduler *s, const double *a, const double *b)
{
    double k[ALQ_NMAX], p[ALQ_NMAX * ALQ_NMAX];
    const int n = s->nst;
    int i, ok = n == 3 ? alq_safe_lq3(a, b, s->lam, s->k, s->p, s->newton, s->gain_bound, s->margin, k, p,
                                      &s->last_reason, &s->last_path)
                       : alq_safe_lqN(n, a, b, s->lam, s->k, s->p, s->newton, s->gain_bound, s->margin, k, p,
                                      &s->last_reason, &s->last_path);
    if (ok) {
        s->accepted += 1;
        for (i = 0; i < n; ++i) s->k[i] = k[i];
        for (i = 0; i < n * n; ++i) s->p[i] = p[i];
    } else {
        s->rejected += 1;
    }
    return ok;
}

const char *alq_lq_reason_text(int reason)
{
    switch (reason) {
    case ALQ_LQ_OK: return "ok";
    case ALQ_LQ_NON_FINITE: return "non-finite solution";
    case ALQ_LQ_NOT_PD: return "P not positive definite";
    case ALQ_LQ_GAIN_BOUND: return "gain bound exceeded";
    case ALQ_LQ_NOT_HURWITZ: return "closed loop not Hurwitz";
    default: return "solver failed";
    }
}
