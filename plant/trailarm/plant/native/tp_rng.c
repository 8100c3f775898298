/* SeedSequence, PCG64 and the 256-layer ziggurat normal sampler, written for this project from the published
 * algorithms (O'Neill's PCG XSL-RR 128/64 and seed_seq mixing; Marsaglia & Tsang's ziggurat with numpy's layout of
 * the tables: 52-bit mantissa, 8-bit layer index, one sign bit). The ziggurat tables are computed once, in long
 * double, from the defining recurrence. */
#include "tp_rng.h"

#include <math.h>

/* ------------------------------------------------------------------------------------------ 128-bit helpers */
static void mul64(uint64_t a, uint64_t b, uint64_t *hi, uint64_t *lo)
{
    uint64_t a0 = a & 0xffffffffu, a1 = a >> 32, b0 = b & 0xffffffffu, b1 = b >> 32;
    uint64_t p00 = a0 * b0, p01 = a0 * b1, p10 = a1 * b0, p11 = a1 * b1;
    uint64_t mid = (p00 >> 32) + (p01 & 0xffffffffu) + (p10 & 0xffffffffu);
    *lo = (mid << 32) | (p00 & 0xffffffffu);
    *hi = p11 + (p01 >> 32) + (p10 >> 32) + (mid >> 32);
}

/* (hi, lo) = (ah, al) * (bh, bl) + (ch, cl) mod 2^128 */
static void muladd128(uint64_t ah, uint64_t al, uint64_t bh, uint64_t bl, uint64_t ch, uint64_t cl, uint64_t *hi,
                      uint64_t *lo)
{
    uint64_t h, l;
    mul64(al, bl, &h, &l);
    h += al * bh + ah * bl;
    l += cl;
    h += ch + (l < cl);
    *hi = h;
    *lo = l;
}

#define PCG_MULT_HI 2549297995355413924ULL
#define PCG_MULT_LO 4865540595714422341ULL

static void pcg_step(TpPcg64 *g)
{
    muladd128(g->state_hi, g->state_lo, PCG_MULT_HI, PCG_MULT_LO, g->inc_hi, g->inc_lo, &g->state_hi, &g->state_lo);
}

uint64_t tp_pcg64_next64(TpPcg64 *g)
{
    uint64_t x;
    unsigned rot;
    pcg_step(g);
    x = g->state_hi ^ g->state_lo;
    rot = (unsigned)(g->state_hi >> 58);
    return (x >> rot) | (x << ((64u - rot) & 63u));
}

double tp_next_double(TpPcg64 *g) { return (double)(tp_pcg64_next64(g) >> 11) * (1.0 / 9007199254740992.0); }

/* ------------------------------------------------------------------------------------------ SeedSequence */
#define SS_INIT_A 0x43b0d7e5u
#define SS_MULT_A 0x931e8875u
#define SS_INIT_B 0x8b51f9ddu
#define SS_MULT_B 0x58f38dedu
#define SS_MIX_L 0xca01f9ddu
#define SS_MIX_R 0x4973f715u
#define SS_POOL 4

static uint32_t hashmix(uint32_t value, uint32_t *hc)
{
    value ^= *hc;
    *hc *= SS_MULT_A;
    value *= *hc;
    value ^= value >> 16;
    return value;
}

static uint32_t mix(uint32_t x, uint32_t y)
{
    uint32_t r = SS_MIX_L * x - SS_MIX_R * y;
    r ^= r >> 16;
    return r;
}

void tp_pcg64_seed(TpPcg64 *g, unsigned long long seed)
{
    uint32_t entropy[2], pool[SS_POOL], hc = SS_INIT_A, words[8];
    uint64_t v[4];
    int n = 0, i, j;
    /* the seed as little-endian 32-bit words (0 -> one word) */
    do {
        entropy[n++] = (uint32_t)(seed & 0xffffffffu);
        seed >>= 32;
    } while (seed && n < 2);
    for (i = 0; i < SS_POOL; ++i) pool[i] = hashmix(i < n ? entropy[i] : 0u, &hc);
    for (i = 0; i < SS_POOL; ++i)
        for (j = 0; j < SS_POOL; ++j)
            if (i != j) pool[j] = mix(pool[j], hashmix(pool[i], &hc));
    for (i = SS_POOL; i < n; ++i)
        for (j = 0; j < SS_POOL; ++j) pool[j] = mix(pool[j], hashmix(entropy[i], &hc));
    hc = SS_INIT_B;
    for (i = 0; i < 8; ++i) {
        uint32_t d = pool[i % SS_POOL];
        d ^= hc;
        hc *= SS_MULT_B;
        d *= hc;
        d ^= d >> 16;
        words[i] = d;
    }
    for (i = 0; i < 4; ++i) v[i] = (uint64_t)words[2 * i] | ((uint64_t)words[2 * i + 1] << 32);
    /* pcg_setseq_128_srandom_r(initstate = (v0, v1), initseq = (v2, v3)) */
    g->state_hi = 0;
    g->state_lo = 0;
    g->inc_hi = (v[2] << 1) | (v[3] >> 63);
    g->inc_lo = (v[3] << 1) | 1u;
    pcg_step(g);
    {
        uint64_t lo = g->state_lo + v[1];
        g->state_hi = g->state_hi + v[0] + (lo < v[1]);
        g->state_lo = lo;
    }
    pcg_step(g);
}

/* ------------------------------------------------------------------------------------------ ziggurat */
#define ZIG_R 3.6541528853610087963519472518
#define ZIG_INV_R 0.27366123732975827203338247596
#define ZIG_V 4.92867323399e-3L

typedef struct {
    int ready;
    uint64_t ki[256];
    double wi[256], fi[256];
} ZigTables;

static ZigTables zig; /* read-only after the first build; identical for every instance */

static void zig_build(void)
{
    const long double m1 = 4503599627370496.0L; /* 2^52 */
    long double dn = 3.6541528853610087963519472518L, tn = dn;
    long double vn = dn * expl(-0.5L * dn * dn) + sqrtl(0.5L * 3.14159265358979323846264338327950288L) * erfcl(dn / sqrtl(2.0L));
    long double q = vn / expl(-0.5L * dn * dn);
    int i;
    zig.ki[0] = (uint64_t)((dn / q) * m1);
    zig.ki[1] = 0;
    zig.wi[0] = (double)(q / m1);
    zig.wi[255] = (double)(dn / m1);
    zig.fi[0] = 1.0;
    zig.fi[255] = (double)expl(-0.5L * dn * dn);
    for (i = 254; i >= 1; --i) {
        dn = sqrtl(-2.0L * logl(vn / dn + expl(-0.5L * dn * dn)));
        zig.ki[i + 1] = (uint64_t)((dn / tn) * m1);
        tn = dn;
        zig.fi[i] = (double)expl(-0.5L * dn * dn);
        zig.wi[i] = (double)(dn / m1);
    }
    zig.ready = 1;
}

double tp_standard_normal(TpPcg64 *g)
{
    if (!zig.ready) zig_build();
    for (;;) {
        uint64_t r = tp_pcg64_next64(g), rabs;
        int idx = (int)(r & 0xff), sign;
        double x;
        r >>= 8;
        sign = (int)(r & 0x1);
        rabs = (r >> 1) & 0x000fffffffffffffULL;
        x = (double)rabs * zig.wi[idx];
        if (sign) x = -x;
        if (rabs < zig.ki[idx]) return x;
        if (idx == 0) {
            for (;;) {
                double xx = -ZIG_INV_R * log1p(-tp_next_double(g));
                double yy = -log1p(-tp_next_double(g));
                if (yy + yy > xx * xx) return ((rabs >> 8) & 0x1) ? -(ZIG_R + xx) : ZIG_R + xx;
            }
        } else if ((zig.fi[idx - 1] - zig.fi[idx]) * tp_next_double(g) + zig.fi[idx] < exp(-0.5 * x * x)) {
            return x;
        }
    }
}
