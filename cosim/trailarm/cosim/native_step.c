/* One Gauss-Seidel step of the master in C (cosim/native_step.py): the same transfers, FMI calls, order and status
 * checks as stepping.gauss_seidel's per-step body, so a run gives the same bits; one ctypes crossing per step
 * instead of ~3 per component. Transfers: in[d] = out[s] (Real), in[d] = g*out[s] + b (Real, linear), in[d] = out[s]
 * (Integer/Boolean). Compiled -std=c99 -O2 -ffp-contract=off (no FMA: g*out + b rounds like Python).
 *
 * tl_gauss_seidel_run: a batch of such steps in one crossing, t_n = t0 + n*h computed as Python does (float(n)*h,
 * then + t0), with the raw-snapshot rows of the every-step recorders (cosim/recorder.py Recorder._record: one copy
 * per bus into the row, the step counter beside it) written here for every step of the batch but the last; the
 * master runs its observers in Python at the batch's last step, so their order and what they see are unchanged. */
#include <stddef.h>
#include <string.h>

typedef int (*ValuesFn)(void *, const void *, size_t, void *);
typedef int (*StepFn)(void *, double, double, int);

typedef struct { int d, s; } Pair;
typedef struct { int d, s; double g, b; } Lin;
typedef struct { ValuesFn fn; const void *vr; size_t n; void *values; } Call;
typedef struct {
    void *c;
    int n_rid, n_rlin, n_iid, n_sets, n_gets;
    const Pair *rid;
    const Lin *rlin;
    const Pair *iid;
    const Call *sets;
    StepFn step;
    const Call *gets;
} SlotPlan;

#if defined(_WIN32)
#define EXPORT __declspec(dllexport)
#else
#define EXPORT __attribute__((visibility("default")))
#endif

typedef struct {
    const SlotPlan *plan;
    int n_slots;
    const double *ob;
    double *ib;
    const int *oi;
    int *ii;
    double t, h;
    int fail[2];
    long long n; /* tl_gauss_seidel_run: the step counter (in: first step; out: steps completed) */
    double t0;
} Ctx;

/* one recorder's raw-snapshot rows: row r is rows + r * stride; segment j copies nbytes from src to offset */
typedef struct { size_t offset; const void *src; size_t nbytes; } Seg;
typedef struct {
    char *rows;
    size_t stride;
    long long *steps; /* step counter of each row */
    const Seg *segs;
    int n_segs;
    long long decimation; /* record the steps n with n % decimation == 0 */
    long long row;        /* in: next row to fill; out: rows filled (the caller leaves room for the batch) */
} Rec;

/* 0 when every call returned <= fmi2Warning; else the failing status, with fail[0] = slot index and fail[1] = the
 * call: 0..n_sets-1 a set block, -1 fmi2DoStep, 1000 + i get block i. */
EXPORT int tl_gauss_seidel_step(Ctx *ctx)
{
    const SlotPlan *plan = ctx->plan;
    const double *ob = ctx->ob;
    double *ib = ctx->ib, t = ctx->t, h = ctx->h;
    const int *oi = ctx->oi;
    int *ii = ctx->ii, *fail = ctx->fail, n_slots = ctx->n_slots;
    int k, j, st;
    for (k = 0; k < n_slots; ++k) {
        const SlotPlan *p = &plan[k];
        for (j = 0; j < p->n_rid; ++j) ib[p->rid[j].d] = ob[p->rid[j].s];
        for (j = 0; j < p->n_rlin; ++j) ib[p->rlin[j].d] = p->rlin[j].g * ob[p->rlin[j].s] + p->rlin[j].b;
        for (j = 0; j < p->n_iid; ++j) ii[p->iid[j].d] = oi[p->iid[j].s];
        for (j = 0; j < p->n_sets; ++j) {
            st = p->sets[j].fn(p->c, p->sets[j].vr, p->sets[j].n, p->sets[j].values);
            if (st > 1) {
                fail[0] = k;
                fail[1] = j;
                return st;
            }
        }
        st = p->step(p->c, t, h, 1);
        if (st > 1) {
            fail[0] = k;
            fail[1] = -1;
            return st;
        }
        for (j = 0; j < p->n_gets; ++j) {
            st = p->gets[j].fn(p->c, p->gets[j].vr, p->gets[j].n, p->gets[j].values);
            if (st > 1) {
                fail[0] = k;
                fail[1] = 1000 + j;
                return st;
            }
        }
    }
    return 0;
}

/* Steps ctx->n .. n_stop - 1 (ctx->n ends at n_stop, or at the failing step with the status of
 * tl_gauss_seidel_step); after each step but the last, the rows of the recorders whose decimation divides the new
 * step counter. */
EXPORT int tl_gauss_seidel_run(Ctx *ctx, long long n_stop, Rec *recs, int n_recs)
{
    int st, r, j;
    while (ctx->n < n_stop) {
        ctx->t = ctx->t0 + (double)ctx->n * ctx->h;
        st = tl_gauss_seidel_step(ctx);
        if (st) return st;
        ctx->n += 1;
        if (ctx->n == n_stop) break;
        for (r = 0; r < n_recs; ++r) {
            Rec *rc = &recs[r];
            char *row;
            if (ctx->n % rc->decimation != 0) continue;
            row = rc->rows + (size_t)rc->row * rc->stride;
            for (j = 0; j < rc->n_segs; ++j) memcpy(row + rc->segs[j].offset, rc->segs[j].src, rc->segs[j].nbytes);
            rc->steps[rc->row] = ctx->n;
            rc->row += 1;
        }
    }
    return 0;
}
