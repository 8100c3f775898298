/* C port of plant/roads.py (same operation order on the per-call path). The ISO 8608 tables are the inverse DFTs
 * of numpy's construction computed by our own mixed-radix FFT (numpy uses pocketfft, whose rounding we do not
 * reproduce): table entries differ from numpy's by a few ulps, the per-call interpolation is the same arithmetic. */
#include "tp_roads.h"

#include "tp_params.h"
#include "tp_rng.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

void tp_road_default(TpRoad *r, int kind)
{
    memset(r, 0, sizeof(*r));
    r->kind = kind;
    r->h = 0.04;
    r->duration = 0.25;
    r->t_start = 1.0;
    r->t_rise = 0.1;
    r->period = 2.0;
    r->space_mode = 0;
    r->speed = TP_V_REF;
    r->v_ref = TP_V_REF;
    r->on[0] = r->on[1] = 1;
    r->road_class = 2;
    r->n1 = 0.011;
    r->n2 = 2.83;
    r->length = 1000.0;
    r->fade_in = 5.0;
    r->table_dx = 0.02;
}

void tp_road_free(TpRoad *r)
{
    free(r->storage);
    r->storage = NULL;
    r->g[0] = r->g[1] = r->dg[0] = r->dg[1] = NULL;
}

static const char *owner_of(int kind)
{
    switch (kind) {
    case TP_ROAD_BUMP: return "BumpRoad";
    case TP_ROAD_RAMP: return "RampRoad";
    case TP_ROAD_SINE: return "SineRoad";
    case TP_ROAD_ISO8608: return "ISO8608Road";
    default: return "FlatRoad";
    }
}

static int finite_(const char *owner, const char *name, double v, char *msg, size_t len)
{
    char b[32];
    if (isfinite(v)) return 0;
    snprintf(msg, len, "%s.%s must be finite (got %s)", owner, name, tp_repr(v, b));
    return -1;
}

static int positive_(const char *owner, const char *name, double v, const char *unit, char *msg, size_t len)
{
    char b[32];
    if (finite_(owner, name, v, msg, len)) return -1;
    if (v <= 0.0) {
        snprintf(msg, len, "%s.%s must be > 0 %s (got %s)", owner, name, unit, tp_repr(v, b));
        return -1;
    }
    return 0;
}

/* ------------------------------------------------------------------------------------------ FFT */
/* out[j] = sum_k in[k] e^{+2 pi i k j / n} (unnormalised inverse DFT), mixed radix 2/3/5, decimation in time.
 * W[t] = e^{2 pi i t / M} for the top size M; step = M / n. */
static void idft_rec(const double *in, size_t stride, double *out, size_t n, size_t step, size_t M, const double *W)
{
    size_t p, m, k, q, r;
    double tr[5], ti[5];
    if (n == 1) {
        out[0] = in[0];
        out[1] = in[1];
        return;
    }
    p = (n % 2 == 0) ? 2 : (n % 3 == 0) ? 3 : 5;
    m = n / p;
    for (r = 0; r < p; ++r) idft_rec(in + 2 * r * stride, stride * p, out + 2 * r * m, m, step * p, M, W);
    for (k = 0; k < m; ++k) {
        for (r = 0; r < p; ++r) {
            tr[r] = out[2 * (r * m + k)];
            ti[r] = out[2 * (r * m + k) + 1];
        }
        for (q = 0; q < p; ++q) {
            size_t j = k + q * m;
            double sr = tr[0], si = ti[0];
            for (r = 1; r < p; ++r) {
                size_t t = ((r * j) % n) * step;
                double wr = W[2 * t], wi = W[2 * t + 1];
                sr += wr * tr[r] - wi * ti[r];
                si += wr * ti[r] + wi * tr[r];
            }
            out[2 * j] = sr;
            out[2 * j + 1] = si;
        }
    }
    (void)M;
}

/* _smooth_size: smallest 2^a 3^b 5^c >= n */
static long long smooth_size(long long n)
{
    long long best = 1, p5, p35, m;
    while (best < n) best <<= 1;
    if (n <= 1) best = 1;
    for (p5 = 1; p5 < best; p5 *= 5)
        for (p35 = p5; p35 < best; p35 *= 3) {
            m = p35;
            while (m < n) m *= 2;
            if (m < best) best = m;
        }
    return best;
}

static int iso_init(TpRoad *r, char *msg, size_t len)
{
    const char *owner = "ISO8608Road";
    double n1 = r->n1, n2 = r->n2, dn, period, c0, gd_n0, dx;
    long long cells, need;
    int N, i, side, nsides;
    double *amp, *nn, *ph, *W, *coef, *s, *d;
    size_t M, m;
    TpPcg64 rng;
    char b[32];
    if (positive_(owner, "speed", r->speed, "m/s", msg, len) || positive_(owner, "n1", n1, "cycles/m", msg, len) ||
        positive_(owner, "n2", n2, "cycles/m", msg, len))
        return -1;
    if (n2 <= n1) {
        snprintf(msg, len, "%s.n2 must be > n1 = %s cycles/m", owner, tp_repr(n1, b));
        return -1;
    }
    if (positive_(owner, "length", r->length, "m", msg, len)) return -1;
    if (finite_(owner, "fade_in", r->fade_in, msg, len)) return -1;
    if (r->fade_in < 0.0) {
        snprintf(msg, len, "%s.fade_in must be >= 0 m (got %s)", owner, tp_repr(r->fade_in, b));
        return -1;
    }
    if (positive_(owner, "table_dx", r->table_dx, "m", msg, len)) return -1;
    if (r->table_dx > 0.1 / n2) {
        snprintf(msg, len, "%s.table_dx must be <= 0.1/n2 = %.4g m (got %s)", owner, 0.1 / n2, tp_repr(r->table_dx, b));
        return -1;
    }
    N = (int)ceil((n2 - n1) * r->length);
    r->n_waves = N;
    dn = (n2 - n1) / (double)N;
    gd_n0 = 16e-6 * pow(4.0, (double)r->road_class);
    amp = (double *)malloc(sizeof(double) * (size_t)N * 4);
    if (!amp) {
        snprintf(msg, len, "%s: out of memory for %d waves", owner, N);
        return -1;
    }
    nn = amp + N;
    ph = nn + N; /* 2 N phases: row 0 left, row 1 right */
    for (i = 0; i < N; ++i) {
        double ni = n1 + ((double)i + 0.5) * dn;
        double psd = gd_n0 * pow(ni / 0.1, -2.0);
        nn[i] = ni;
        amp[i] = sqrt(2.0 * psd * dn);
    }
    tp_pcg64_seed(&rng, r->seed);
    for (i = 0; i < 2 * N; ++i) ph[i] = 0.0 + (2.0 * TP_PI) * tp_next_double(&rng);
    period = 1.0 / dn;
    need = (long long)ceil(period / r->table_dx);
    cells = smooth_size(N > need ? N : need);
    dx = period / (double)cells;
    c0 = n1 + 0.5 * dn;
    M = (size_t)cells;
    nsides = r->independent ? 2 : 1;
    r->storage = (double *)malloc(sizeof(double) * 2 * (M + 1) * 2 * (size_t)nsides);
    W = (double *)malloc(sizeof(double) * 2 * M * 4);
    if (!r->storage || !W) {
        free(amp);
        free(W);
        tp_road_free(r);
        snprintf(msg, len, "%s: out of memory for a table of %lld cells", owner, cells);
        return -1;
    }
    coef = W + 2 * M;
    s = coef + 2 * M;
    d = s + 2 * M;
    for (m = 0; m < M; ++m) {
        double t = (2.0 * TP_PI) * ((double)m / (double)M);
        W[2 * m] = cos(t);
        W[2 * m + 1] = sin(t);
    }
    for (side = 0; side < nsides; ++side) {
        const double *phs = ph + (size_t)side * (size_t)N;
        double *g = r->storage + (size_t)side * 4 * (M + 1), *dg = g + 2 * (M + 1);
        memset(coef, 0, sizeof(double) * 2 * M);
        for (i = 0; i < N; ++i) {
            coef[2 * i] = amp[i] * cos(phs[i]);
            coef[2 * i + 1] = amp[i] * sin(phs[i]);
        }
        idft_rec(coef, 1, s, M, 1, M, W);
        for (i = 0; i < N; ++i) { /* coef *= 2j pi n */
            double k = (2.0 * TP_PI) * nn[i], cr = coef[2 * i], ci = coef[2 * i + 1];
            coef[2 * i] = cr * 0.0 - ci * k;
            coef[2 * i + 1] = cr * k + ci * 0.0;
        }
        idft_rec(coef, 1, d, M, 1, M, W);
        for (m = 0; m <= M; ++m) {
            size_t mm = m == M ? 0 : m;
            double x = (double)m * dx;
            double th = ((2.0 * TP_PI) * c0) * x, cr = cos(th), ci = sin(th);
            double sr = s[2 * mm], si = s[2 * mm + 1], dr = d[2 * mm], di = d[2 * mm + 1];
            double pr, pi;
            g[2 * m] = cr * sr - ci * si;
            g[2 * m + 1] = cr * si + ci * sr;
            pr = cr * dr - ci * di;
            pi = cr * di + ci * dr;
            dg[2 * m] = pr * dx;
            dg[2 * m + 1] = pi * dx;
        }
        r->g[side] = g;
        r->dg[side] = dg;
    }
    if (nsides == 1) {
        r->g[1] = r->g[0];
        r->dg[1] = r->dg[0];
    }
    free(W);
    free(amp);
    r->cells = (int)cells;
    r->dx = dx;
    r->iso_period = period;
    r->wrap = fmod(((2.0 * TP_PI) * c0) * period, 2.0 * TP_PI);
    return 0;
}

int tp_road_init(TpRoad *r, char *msg, size_t len)
{
    const char *owner = owner_of(r->kind);
    r->storage = NULL;
    if (r->kind == TP_ROAD_FLAT) return 0;
    if (r->kind == TP_ROAD_ISO8608) return iso_init(r, msg, len);
    if (finite_(owner, "h", r->h, msg, len)) return -1;
    if (r->kind == TP_ROAD_BUMP && positive_(owner, "duration", r->duration, "s", msg, len)) return -1;
    if (r->kind == TP_ROAD_RAMP) {
        char b[32];
        if (finite_(owner, "t_start", r->t_start, msg, len)) return -1;
        if (r->t_start < 0.0) {
            snprintf(msg, len, "%s.t_start must be >= 0 s (got %s)", owner, tp_repr(r->t_start, b));
            return -1;
        }
        if (positive_(owner, "t_rise", r->t_rise, "s", msg, len)) return -1;
    }
    if (r->kind == TP_ROAD_SINE && positive_(owner, "period", r->period, "s", msg, len)) return -1;
    if (positive_(owner, "speed", r->speed, "m/s", msg, len) || positive_(owner, "v_ref", r->v_ref, "m/s", msg, len))
        return -1;
    r->scale = r->space_mode ? r->speed / r->v_ref : 1.0;
    switch (r->kind) {
    case TP_ROAD_BUMP:
        r->omega = 2.0 * TP_PI / r->duration;
        r->rate = r->h / 2.0 * r->omega * r->scale;
        break;
    case TP_ROAD_RAMP:
        r->t_end = r->t_start + r->t_rise;
        r->slope = r->h / r->t_rise;
        r->rate = r->h / r->t_rise * r->scale;
        break;
    default:
        r->omega = 2.0 * TP_PI / r->period;
        r->rate = r->h / 2.0 * r->omega * r->scale;
        break;
    }
    return 0;
}

/* Python divmod(x, y) for finite x >= 0, y > 0 */
static void py_divmod(double x, double y, double *q, double *rem)
{
    double mod = fmod(x, y), div = (x - mod) / y, fl;
    if (mod == 0.0) mod = copysign(0.0, y);
    if (div != 0.0) {
        fl = floor(div);
        if (div - fl > 0.5) fl += 1.0;
    } else {
        fl = copysign(0.0, x / y);
    }
    *q = fl;
    *rem = mod;
}

static void iso_z_zdot(const TpRoad *r, double t, double delay, int side, double *z, double *zd)
{
    double x = r->speed * (t - delay), q, rem, u, u2, u3, a, b, c, e, vr, vi, dr, di, h, dh;
    const double *g, *dg;
    long m;
    if (x < 0.0) {
        *z = 0.0;
        *zd = 0.0;
        return;
    }
    py_divmod(x, r->iso_period, &q, &rem);
    u = rem / r->dx;
    m = (long)u;
    if (m >= r->cells) m = r->cells - 1;
    u -= (double)m;
    g = r->g[side] + 2 * m;
    dg = r->dg[side] + 2 * m;
    u2 = u * u;
    u3 = u2 * u;
    a = (2.0 * u3 - 3.0 * u2) + 1.0;
    b = (u3 - 2.0 * u2) + u;
    c = 3.0 * u2 - 2.0 * u3;
    e = u3 - u2;
    vr = ((a * g[0] + b * dg[0]) + c * g[2]) + e * dg[2];
    vi = ((a * g[1] + b * dg[1]) + c * g[3]) + e * dg[3];
    a = 6.0 * u2 - 6.0 * u;
    b = (3.0 * u2 - 4.0 * u) + 1.0;
    c = 3.0 * u2 - 2.0 * u;
    dr = ((a * (g[0] - g[2]) + b * dg[0]) + c * dg[2]) / r->dx;
    di = ((a * (g[1] - g[3]) + b * dg[1]) + c * dg[3]) / r->dx;
    if (q != 0.0) {
        double cr = cos(r->wrap * q), ci = sin(r->wrap * q);
        h = vr * cr - vi * ci;
        dh = dr * cr - di * ci;
    } else {
        h = vr;
        dh = dr;
    }
    if (x >= r->fade_in) {
        *z = h;
        *zd = r->speed * dh;
        return;
    }
    {
        double aa = TP_PI / r->fade_in;
        double w = 0.5 * (1.0 - cos(aa * x));
        double dw = 0.5 * aa * sin(aa * x);
        *z = w * h;
        *zd = r->speed * (dw * h + w * dh);
    }
}

void tp_road_z_zdot(const TpRoad *r, double t, double delay, int side, double *z, double *zd)
{
    double tau, arg;
    if (r->t0 != 0.0) delay = delay + r->t0;
    switch (r->kind) {
    case TP_ROAD_FLAT:
        *z = 0.0;
        *zd = 0.0;
        return;
    case TP_ROAD_ISO8608:
        iso_z_zdot(r, t, delay, side, z, zd);
        return;
    default:
        break;
    }
    if (!r->on[side]) {
        *z = 0.0;
        *zd = 0.0;
        return;
    }
    tau = (t - delay) * r->scale;
    if (r->kind == TP_ROAD_RAMP) {
        if (tau < r->t_start) {
            *z = 0.0;
            *zd = 0.0;
        } else if (tau < r->t_end) {
            *z = r->slope * (tau - r->t_start);
            *zd = r->rate;
        } else {
            *z = r->h;
            *zd = 0.0;
        }
        return;
    }
    if (tau < 0.0 || (r->kind == TP_ROAD_BUMP && tau > r->duration)) {
        *z = 0.0;
        *zd = 0.0;
        return;
    }
    arg = r->omega * tau;
    *z = r->h * (1.0 - cos(arg)) / 2.0;
    *zd = r->rate * sin(arg);
}
