/* C port of controller/linalg.py; see alq_linalg.h. */
#include "alq_linalg.h"

#include <math.h>
#include <string.h>

/* Diagonal [8/8] Pade coefficients c_k = (16-k)! 8! / (16! k! (8-k)!), exactly the doubles of linalg._PADE_C. */
static const double PADE_C[9] = {
    1.0, 0.5, 0.11666666666666667, 0.016666666666666666, 0.0016025641025641025, 0.00010683760683760684,
    4.856254856254856e-06, 1.3875013875013875e-07, 1.9270852604185937e-09,
};
#define PADE_NORM 0.5

static void matmul(int n, const double *a, const double *b, double *out)
{
    int i, j, k;
    for (i = 0; i < n; ++i) {
        for (j = 0; j < n; ++j) {
            double s = 0.0;
            for (k = 0; k < n; ++k) s += a[i * n + k] * b[k * n + j];
            out[i * n + j] = s;
        }
    }
}

/* Solve D X = N (n x n, right-hand sides n columns) by LU with partial pivoting; D, N overwritten, X into out. */
static int solve(int n, double *d, double *nmat, double *out)
{
    int c, r, j;
    for (c = 0; c < n; ++c) {
        int piv = c;
        double best = fabs(d[c * n + c]);
        for (r = c + 1; r < n; ++r) {
            double v = fabs(d[r * n + c]);
            if (v > best) {
                best = v;
                piv = r;
            }
        }
        if (!(best > 0.0)) return -1;
        if (piv != c) {
            for (j = 0; j < n; ++j) {
                double t = d[c * n + j];
                d[c * n + j] = d[piv * n + j];
                d[piv * n + j] = t;
                t = nmat[c * n + j];
                nmat[c * n + j] = nmat[piv * n + j];
                nmat[piv * n + j] = t;
            }
        }
        for (r = c + 1; r < n; ++r) {
            double f = d[r * n + c] / d[c * n + c];
            if (f == 0.0) continue;
            for (j = c; j < n; ++j) d[r * n + j] -= f * d[c * n + j];
            for (j = 0; j < n; ++j) nmat[r * n + j] -= f * nmat[c * n + j];
        }
    }
    for (j = 0; j < n; ++j) {
        for (r = n - 1; r >= 0; --r) {
            double s = nmat[r * n + j];
            for (c = r + 1; c < n; ++c) s -= d[r * n + c] * out[c * n + j];
            out[r * n + j] = s / d[r * n + r];
        }
    }
    return 0;
}

int alq_expm(int n, const double *a, double *out)
{
    double x[ALQ_EXPM_MAX * ALQ_EXPM_MAX], num[ALQ_EXPM_MAX * ALQ_EXPM_MAX], den[ALQ_EXPM_MAX * ALQ_EXPM_MAX];
    double power[ALQ_EXPM_MAX * ALQ_EXPM_MAX], tmp[ALQ_EXPM_MAX * ALQ_EXPM_MAX];
    double norm = 0.0, scale;
    int i, j, k, s = 0, nn = n * n;
    if (n < 1 || n > ALQ_EXPM_MAX) return -1;
    for (i = 0; i < nn; ++i)
        if (!isfinite(a[i])) return -1;
    for (j = 0; j < n; ++j) { /* 1-norm: largest column sum */
        double col = 0.0;
        for (i = 0; i < n; ++i) col += fabs(a[i * n + j]);
        if (col > norm) norm = col;
    }
    if (norm > PADE_NORM) s = (int)ceil(log2(norm / PADE_NORM));
    scale = pow(2.0, (double)s);
    for (i = 0; i < nn; ++i) {
        x[i] = a[i] / scale;
        power[i] = (i / n == i % n) ? 1.0 : 0.0;
        num[i] = PADE_C[0] * power[i];
        den[i] = num[i];
    }
    for (k = 1; k <= 8; ++k) {
        matmul(n, power, x, tmp);
        memcpy(power, tmp, sizeof(double) * (size_t)nn);
        for (i = 0; i < nn; ++i) {
            double term = PADE_C[k] * power[i];
            num[i] = num[i] + term;
            den[i] = (k % 2 == 0) ? den[i] + term : den[i] - term;
        }
    }
    if (solve(n, den, num, out) != 0) return -1;
    for (k = 0; k < s; ++k) {
        matmul(n, out, out, tmp);
        memcpy(out, tmp, sizeof(double) * (size_t)nn);
    }
    return 0;
}

int alq_zoh(int n, int p, const double *a, const double *b, double dt, double *phi, double *gamma)
{
    double m[ALQ_EXPM_MAX * ALQ_EXPM_MAX] = {0.0}, e[ALQ_EXPM_MAX * ALQ_EXPM_MAX];
    int i, j, big = n + p;
    if (big > ALQ_EXPM_MAX) return -1;
    for (i = 0; i < n; ++i) {
        for (j = 0; j < n; ++j) m[i * big + j] = a[i * n + j] * dt;
        for (j = 0; j < p; ++j) m[i * big + n + j] = b[i * p + j] * dt;
    }
    if (alq_expm(big, m, e) != 0) return -1;
    for (i = 0; i < n; ++i) {
        for (j = 0; j < n; ++j) phi[i * n + j] = e[i * big + j];
        for (j = 0; j < p; ++j) gamma[i * p + j] = e[i * big + n + j];
    }
    return 0;
}

int alq_foh(int n, int p, const double *a, const double *b, double dt, double *phi, double *gamma0,
            double *gamma1)
{
    double m[ALQ_EXPM_MAX * ALQ_EXPM_MAX] = {0.0}, e[ALQ_EXPM_MAX * ALQ_EXPM_MAX];
    int i, j, big = n + 2 * p;
    if (big > ALQ_EXPM_MAX) return -1;
    for (i = 0; i < n; ++i) {
        for (j = 0; j < n; ++j) m[i * big + j] = a[i * n + j] * dt;
        for (j = 0; j < p; ++j) m[i * big + n + j] = b[i * p + j] * dt;
    }
    for (i = 0; i < p; ++i) m[(n + i) * big + n + p + i] = 1.0;
    if (alq_expm(big, m, e) != 0) return -1;
    for (i = 0; i < n; ++i) {
        for (j = 0; j < n; ++j) phi[i * n + j] = e[i * big + j];
        for (j = 0; j < p; ++j) {
            double f0 = e[i * big + n + j], f1 = e[i * big + n + p + j];
            gamma0[i * p + j] = f0 - f1;
            gamma1[i * p + j] = f1;
        }
    }
    return 0;
}

int alq_lyap3(const double m[9], const double w[9], double p[9])
{
    const double m00 = m[0], m01 = m[1], m02 = m[2], m10 = m[3], m11 = m[4], m12 = m[5], m20 = m[6], m21 = m[7],
                 m22 = m[8];
    double rows[6][7] = {
        {2.0 * m00, 2.0 * m10, 2.0 * m20, 0.0, 0.0, 0.0, -w[0]},
        {m01, m00 + m11, m21, m10, m20, 0.0, -w[1]},
        {m02, m12, m00 + m22, 0.0, m10, m20, -w[2]},
        {0.0, 2.0 * m01, 0.0, 2.0 * m11, 2.0 * m21, 0.0, -w[4]},
        {0.0, m02, m01, m12, m11 + m22, m21, -w[5]},
        {0.0, 0.0, 2.0 * m02, 0.0, 2.0 * m12, 2.0 * m22, -w[8]},
    };
    double scale = fabs(m00), tiny, *r0, *r1, *r2, *r3, *r4, *r5;
    double p00, p01, p02, p11, p12, p22;
    int c, r, j, i;
    for (i = 1; i < 9; ++i) { /* Python max(): keeps the first, replaces only on '>' */
        double v = fabs(m[i]);
        if (v > scale) scale = v;
    }
    tiny = 1e-14 * scale;
    if (!(tiny > 0.0)) return -1;
    for (c = 0; c < 6; ++c) {
        int piv = c;
        double best = fabs(rows[c][c]), inv;
        for (r = c + 1; r < 6; ++r) {
            double v = fabs(rows[r][c]);
            if (v > best) {
                best = v;
                piv = r;
            }
        }
        if (!(best > tiny)) return -1;
        if (piv != c) {
            for (j = 0; j < 7; ++j) {
                double t = rows[c][j];
                rows[c][j] = rows[piv][j];
                rows[piv][j] = t;
            }
        }
        inv = 1.0 / rows[c][c];
        for (r = c + 1; r < 6; ++r) {
            double f = rows[r][c];
            if (f != 0.0) {
                f *= inv;
                for (j = 0; j < 7; ++j) rows[r][j] = rows[r][j] - f * rows[c][j];
            }
        }
    }
    r0 = rows[0]; r1 = rows[1]; r2 = rows[2]; r3 = rows[3]; r4 = rows[4]; r5 = rows[5];
    p22 = r5[6] / r5[5];
    p12 = (r4[6] - r4[5] * p22) / r4[4];
    p11 = (r3[6] - r3[4] * p12 - r3[5] * p22) / r3[3];
    p02 = (r2[6] - r2[3] * p11 - r2[4] * p12 - r2[5] * p22) / r2[2];
    p01 = (r1[6] - r1[2] * p02 - r1[3] * p11 - r1[4] * p12 - r1[5] * p22) / r1[1];
    p00 = (r0[6] - r0[1] * p01 - r0[2] * p02 - r0[3] * p11 - r0[4] * p12 - r0[5] * p22) / r0[0];
    p[0] = p00; p[1] = p01; p[2] = p02;
    p[3] = p01; p[4] = p11; p[5] = p12;
    p[6] = p02; p[7] = p12; p[8] = p22;
    return 0;
}

int alq_hurwitz3(const double m[9], double margin)
{
    double m00 = m[0], m01 = m[1], m02 = m[2], m10 = m[3], m11 = m[4], m12 = m[5], m20 = m[6], m21 = m[7],
           m22 = m[8], c2, c1, c0;
    m00 += margin;
    m11 += margin;
    m22 += margin;
    c2 = -(m00 + m11 + m22);
    c1 = (m00 * m11 - m01 * m10) + (m00 * m22 - m02 * m20) + (m11 * m22 - m12 * m21);
    c0 = -(m00 * (m11 * m22 - m12 * m21) - m01 * (m10 * m22 - m12 * m20) + m02 * (m10 * m21 - m11 * m20));
    return c2 > 0.0 && c1 > 0.0 && c0 > 0.0 && c2 * c1 > c0;
}

int alq_pd3(const double p[9])
{
    double p00 = p[0], p01 = p[1], p02 = p[2], p11 = p[4], p12 = p[5], p22 = p[8];
    double d2 = p00 * p11 - p01 * p01;
    double d3 = p00 * (p11 * p22 - p12 * p12) - p01 * (p01 * p22 - p12 * p02) + p02 * (p01 * p12 - p11 * p02);
    return p00 > 0.0 && d2 > 0.0 && d3 > 0.0;
}

void alq_closed_loop3(const double a[9], const double b[3], const double k[3], double out[9])
{
    int i, j;
    for (i = 0; i < 3; ++i)
        for (j = 0; j < 3; ++j) out[i * 3 + j] = a[i * 3 + j] - b[i] * k[j];
}

int alq_kleinman3(const double a[9], const double b[3], double q00, double r, const double k[3], double k_new[3],
                  double p[9])
{
    double ac[9], w[9], rk0, rk1;
    const double k0 = k[0], k1 = k[1], k2 = k[2], b0 = b[0], b1 = b[1], b2 = b[2];
    alq_closed_loop3(a, b, k, ac);
    rk0 = r * k0;
    rk1 = r * k1;
    w[0] = q00 + rk0 * k0; w[1] = rk0 * k1; w[2] = rk0 * k2;
    w[3] = 0.0; w[4] = r * k1 * k1; w[5] = rk1 * k2;
    w[6] = 0.0; w[7] = 0.0; w[8] = r * k2 * k2;
    if (alq_lyap3(ac, w, p) != 0) return -1;
    k_new[0] = (b0 * p[0] + b1 * p[1] + b2 * p[2]) / r;
    k_new[1] = (b0 * p[1] + b1 * p[4] + b2 * p[5]) / r;
    k_new[2] = (b0 * p[2] + b1 * p[5] + b2 * p[8]) / r;
    return 0;
}

/* Bass's stabilising gain: with beta > max |eig(A)|, (A + beta I) Z + Z (A + beta I)^T = 2 b b^T has Z > 0 for a
 * controllable (A, b), and k = b^T Z^-1 makes A - b k Hurwitz. */
static int bass_gain3(const double a[9], const double b[3], double k[3])
{
    double mt[9], w[9], z[9], inv[9], det, beta = 1.0;
    int i, j;
    for (i = 0; i < 9; ++i) beta += fabs(a[i]); /* >= 1 + max |eig| (entrywise norm bounds the spectral radius) */
    for (i = 0; i < 3; ++i) /* M = (A + beta I)^T, W = -2 b b^T: M^T Z + Z M + W = 0 is the Bass equation */
        for (j = 0; j < 3; ++j) mt[i * 3 + j] = a[j * 3 + i] + (i == j ? beta : 0.0);
    for (i = 0; i < 3; ++i)
        for (j = 0; j < 3; ++j) w[i * 3 + j] = -2.0 * b[i] * b[j];
    if (alq_lyap3(mt, w, z) != 0) return -1;
    inv[0] = z[4] * z[8] - z[5] * z[7];
    inv[1] = z[2] * z[7] - z[1] * z[8];
    inv[2] = z[1] * z[5] - z[2] * z[4];
    inv[3] = z[5] * z[6] - z[3] * z[8];
    inv[4] = z[0] * z[8] - z[2] * z[6];
    inv[5] = z[2] * z[3] - z[0] * z[5];
    inv[6] = z[3] * z[7] - z[4] * z[6];
    inv[7] = z[1] * z[6] - z[0] * z[7];
    inv[8] = z[0] * z[4] - z[1] * z[3];
    det = z[0] * inv[0] + z[1] * inv[3] + z[2] * inv[6];
    if (!(fabs(det) > 0.0) || !isfinite(det)) return -1;
    for (j = 0; j < 3; ++j) k[j] = (b[0] * inv[0 * 3 + j] + b[1] * inv[1 * 3 + j] + b[2] * inv[2 * 3 + j]) / det;
    return 0;
}

int alq_care3(const double a[9], const double b[3], double r, double p[9])
{
    double k[3], k_new[3], ac[9];
    int it;
    if (bass_gain3(a, b, k) != 0) return -1;
    alq_closed_loop3(a, b, k, ac);
    if (!alq_hurwitz3(ac, 0.0)) return -1;
    for (it = 0; it < 100; ++it) {
        double d0, d1, d2, kk;
        if (alq_kleinman3(a, b, 1.0, r, k, k_new, p) != 0) return -1;
        d0 = k_new[0] - k[0];
        d1 = k_new[1] - k[1];
        d2 = k_new[2] - k[2];
        kk = k_new[0] * k_new[0] + k_new[1] * k_new[1] + k_new[2] * k_new[2];
        k[0] = k_new[0];
        k[1] = k_new[1];
        k[2] = k_new[2];
        if (!isfinite(kk)) return -1;
        if (d0 * d0 + d1 * d1 + d2 * d2 <= 1e-28 * kk) { /* converged to rounding: one polishing step */
            return alq_kleinman3(a, b, 1.0, r, k, k_new, p);
        }
    }
    return -1;
}

/* ---------------------------------------------------------------------------------- general order N (linalg *N) */

static void sym_index(int n, int idx[ALQ_NMAX][ALQ_NMAX])
{
    int i, j, u = 0;
    for (i = 0; i < n; ++i)
        for (j = i; j < n; ++j) {
            idx[i][j] = u;
            idx[j][i] = u;
            ++u;
        }
}

int alq_lyapN(int n, const double *m, const double *w, double *p)
{
    double rows[ALQ_NSYM_MAX][ALQ_NSYM_MAX + 1], x[ALQ_NSYM_MAX], scale, tiny;
    int idx[ALQ_NMAX][ALQ_NMAX], nu = n * (n + 1) / 2, i, j, k, c, r, e = 0;
    if (n < 1 || n > ALQ_NMAX) return -1;
    sym_index(n, idx);
    for (i = 0; i < n; ++i)
        for (j = i; j < n; ++j, ++e) {
            double *row = rows[e];
            for (k = 0; k <= nu; ++k) row[k] = 0.0;
            for (k = 0; k < n; ++k) row[idx[k][j]] += m[k * n + i];
            for (k = 0; k < n; ++k) row[idx[i][k]] += m[k * n + j];
            row[nu] = -w[i * n + j];
        }
    scale = fabs(m[0]);
    for (i = 0; i < n * n; ++i) {
        double v = fabs(m[i]);
        if (v > scale) scale = v;
    }
    tiny = 1e-20 * scale; /* linalg.LYAPN_TINY */
    if (!(tiny > 0.0)) return -1;
    for (c = 0; c < nu; ++c) {
        int piv = c;
        double best = fabs(rows[c][c]), inv;
        for (r = c + 1; r < nu; ++r) {
            double v = fabs(rows[r][c]);
            if (v > best) {
                best = v;
                piv = r;
            }
        }
        if (!(best > tiny)) return -1;
        if (piv != c) {
            for (j = 0; j <= nu; ++j) {
                double t = rows[c][j];
                rows[c][j] = rows[piv][j];
                rows[piv][j] = t;
            }
        }
        inv = 1.0 / rows[c][c];
        for (r = c + 1; r < nu; ++r) {
            double f = rows[r][c];
            if (f != 0.0) {
                f *= inv;
                for (j = c + 1; j <= nu; ++j) rows[r][j] = rows[r][j] - f * rows[c][j];
            }
        }
    }
    for (i = nu - 1; i >= 0; --i) {
        double acc = rows[i][nu];
        for (c = i + 1; c < nu; ++c) acc -= rows[i][c] * x[c];
        x[i] = acc / rows[i][i];
    }
    for (i = 0; i < n; ++i)
        for (j = 0; j < n; ++j) p[i * n + j] = x[idx[i][j]];
    return 0;
}

void alq_charpolyN(int n, const double *m, double out[ALQ_NMAX + 1])
{
    double h[ALQ_NMAX][ALQ_NMAX], poly[ALQ_NMAX + 1][ALQ_NMAX + 1];
    int i, j, c, r, k;
    for (i = 0; i < n; ++i)
        for (j = 0; j < n; ++j) h[i][j] = m[i * n + j];
    for (c = 0; c < n - 2; ++c) {
        int piv = c + 1;
        double best = fabs(h[c + 1][c]);
        for (r = c + 2; r < n; ++r) {
            double v = fabs(h[r][c]);
            if (v > best) {
                best = v;
                piv = r;
            }
        }
        if (!(best > 0.0)) continue;
        if (piv != c + 1) {
            for (j = 0; j < n; ++j) { /* rows */
                double t = h[c + 1][j];
                h[c + 1][j] = h[piv][j];
                h[piv][j] = t;
            }
            for (i = 0; i < n; ++i) { /* columns */
                double t = h[i][c + 1];
                h[i][c + 1] = h[i][piv];
                h[i][piv] = t;
            }
        }
        for (r = c + 2; r < n; ++r) {
            double f = h[r][c] / h[c + 1][c];
            if (f == 0.0) continue;
            for (j = c; j < n; ++j) h[r][j] -= f * h[c + 1][j];
            for (i = 0; i < n; ++i) h[i][c + 1] += f * h[i][r];
        }
    }
    poly[0][0] = 1.0; /* poly[k]: k + 1 coefficients of det(sI - H[:k, :k]), descending */
    for (k = 0; k < n; ++k) {
        const double hk = h[k][k];
        double *cur = poly[k + 1], prod = 1.0;
        const double *prev = poly[k];
        for (i = 0; i <= k; ++i) cur[i] = prev[i];
        cur[k + 1] = 0.0;
        for (i = 0; i <= k; ++i) cur[i + 1] -= hk * prev[i];
        for (i = k - 1; i >= 0; --i) {
            double t;
            prod *= h[i + 1][i];
            t = h[i][k] * prod;
            if (t != 0.0) {
                const double *q = poly[i];
                const int off = k + 1 - i;
                for (j = 0; j <= i; ++j) cur[off + j] -= t * q[j];
            }
        }
    }
    for (i = 0; i <= n; ++i) out[i] = poly[n][i];
}

int alq_routh(int n, const double *c)
{
    double r0[ALQ_NMAX + 2] = {0.0}, r1[ALQ_NMAX + 2] = {0.0}, nxt[ALQ_NMAX + 2];
    int l0 = 0, l1 = 0, i, it, j;
    for (i = 0; i <= n; i += 2) r0[l0++] = c[i];
    for (i = 1; i <= n; i += 2) r1[l1++] = c[i];
    if (!(r0[0] > 0.0)) return 0;
    for (it = 0; it < n; ++it) {
        const double a = l1 > 0 ? r1[0] : 0.0, b0 = r0[0];
        int ln = 0;
        if (!(a > 0.0)) return 0;
        for (j = 0; j < l0 - 1; ++j) {
            const double u = j + 1 < l1 ? r1[j + 1] : 0.0;
            nxt[ln++] = (a * r0[j + 1] - b0 * u) / a;
        }
        for (j = 0; j < l1; ++j) r0[j] = r1[j];
        l0 = l1;
        for (j = 0; j < ln; ++j) r1[j] = nxt[j];
        l1 = ln;
    }
    return 1;
}

int alq_hurwitzN(int n, const double *m, double margin)
{
    double ms[ALQ_NMAX * ALQ_NMAX], c[ALQ_NMAX + 1];
    int i;
    for (i = 0; i < n * n; ++i) ms[i] = m[i];
    for (i = 0; i < n; ++i) ms[i * n + i] += margin;
    for (i = 0; i < n * n; ++i)
        if (!isfinite(ms[i])) return 0;
    alq_charpolyN(n, ms, c);
    return alq_routh(n, c);
}

int alq_pdN(int n, const double *p)
{
    double a[ALQ_NMAX * ALQ_NMAX];
    int i, c, r, j;
    for (i = 0; i < n * n; ++i) a[i] = p[i];
    for (c = 0; c < n; ++c) {
        const double d = a[c * n + c];
        if (!(d > 0.0)) return 0;
        for (r = c + 1; r < n; ++r) {
            const double f = a[r * n + c] / d;
            for (j = c + 1; j < n; ++j) a[r * n + j] -= f * a[c * n + j];
        }
    }
    return 1;
}

void alq_closed_loopN(int n, const double *a, const double *b, const double *k, double *out)
{
    int i, j;
    for (i = 0; i < n; ++i)
        for (j = 0; j < n; ++j) out[i * n + j] = a[i * n + j] - b[i] * k[j];
}

int alq_kleinmanN(int n, const double *a, const double *b, double q00, double r, const double *k, double *k_new,
                  double *p)
{
    double ac[ALQ_NMAX * ALQ_NMAX], w[ALQ_NMAX * ALQ_NMAX];
    int i, j;
    alq_closed_loopN(n, a, b, k, ac);
    for (i = 0; i < n * n; ++i) w[i] = 0.0;
    for (i = 0; i < n; ++i) {
        const double rki = r * k[i];
        for (j = i; j < n; ++j) w[i * n + j] = rki * k[j];
    }
    w[0] = q00 + w[0];
    if (alq_lyapN(n, ac, w, p) != 0) return -1;
    for (j = 0; j < n; ++j) {
        double acc = b[0] * p[j];
        for (i = 1; i < n; ++i) acc += b[i] * p[i * n + j];
        k_new[j] = acc / r;
    }
    return 0;
}

int alq_solveN(int n, const double *a, const double *rhs, double *x)
{
    double rows[ALQ_NMAX][ALQ_NMAX + 1];
    int i, j, c, r;
    for (i = 0; i < n; ++i) {
        for (j = 0; j < n; ++j) rows[i][j] = a[i * n + j];
        rows[i][n] = rhs[i];
    }
    for (c = 0; c < n; ++c) {
        int piv = c;
        double best = fabs(rows[c][c]);
        for (r = c + 1; r < n; ++r) {
            double v = fabs(rows[r][c]);
            if (v > best) {
                best = v;
                piv = r;
            }
        }
        if (!(best > 0.0)) return -1;
        if (piv != c) {
            for (j = 0; j <= n; ++j) {
                double t = rows[c][j];
                rows[c][j] = rows[piv][j];
                rows[piv][j] = t;
            }
        }
        for (r = c + 1; r < n; ++r) {
            double f = rows[r][c] / rows[c][c];
            if (f == 0.0) continue;
            for (j = c + 1; j <= n; ++j) rows[r][j] -= f * rows[c][j];
        }
    }
    for (i = n - 1; i >= 0; --i) {
        double acc = rows[i][n];
        for (c = i + 1; c < n; ++c) acc -= rows[i][c] * x[c];
        x[i] = acc / rows[i][i];
    }
    for (i = 0; i < n; ++i)
        if (!isfinite(x[i])) return -1;
    return 0;
}

/* linalg._bass_gainN: beta = the smallest power of two >= 2 with Re eig(A) > -beta/2 (doubling, at most 64). */
static int bass_gainN(int n, const double *a, const double *b, double *k)
{
    double neg[ALQ_NMAX * ALQ_NMAX], mt[ALQ_NMAX * ALQ_NMAX], w[ALQ_NMAX * ALQ_NMAX], z[ALQ_NMAX * ALQ_NMAX];
    double beta = 1.0;
    int i, j, it, found = 0;
    for (i = 0; i < n * n; ++i) neg[i] = -a[i];
    for (it = 0; it < 64; ++it) {
        if (alq_hurwitzN(n, neg, -beta)) {
            found = 1;
            break;
        }
        beta *= 2.0;
    }
    if (!found) return -1;
    beta *= 2.0;
    for (i = 0; i < n; ++i)
        for (j = 0; j < n; ++j) {
            mt[i * n + j] = a[j * n + i] + (i == j ? beta : 0.0);
            w[i * n + j] = -2.0 * b[i] * b[j];
        }
    if (alq_lyapN(n, mt, w, z) != 0) return -1;
    return alq_solveN(n, z, b, k);
}

int alq_careN(int n, const double *a, const double *b, double r, double *p)
{
    double k[ALQ_NMAX], k_new[ALQ_NMAX], ac[ALQ_NMAX * ALQ_NMAX], d_prev = INFINITY;
    int it, i;
    if (bass_gainN(n, a, b, k) != 0) return -1;
    alq_closed_loopN(n, a, b, k, ac);
    if (!alq_hurwitzN(n, ac, 0.0)) return -1;
    for (it = 0; it < ALQ_CARE_MAX_ITER; ++it) {
        double d = 0.0, kk = 0.0;
        if (alq_kleinmanN(n, a, b, 1.0, r, k, k_new, p) != 0) return -1;
        for (i = 0; i < n; ++i) {
            const double di = k_new[i] - k[i];
            d += di * di;
            kk += k_new[i] * k_new[i];
        }
        for (i = 0; i < n; ++i) k[i] = k_new[i];
        if (!isfinite(kk)) return -1;
        if (d <= 1e-28 * kk || (d <= 1e-16 * kk && d >= d_prev)) return alq_kleinmanN(n, a, b, 1.0, r, k, k_new, p);
        d_prev = d;
    }
    return -1;
}
