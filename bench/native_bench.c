/* native_channel_step_us (bench/run.py): the C channel step alone, timed in C.
 *
 *   native_bench <inputs.bin> <passes>
 *
 * inputs.bin: little-endian doubles, rows of (arm_angle, acc_vertical, tau_applied) of a recorded closed-loop run
 * (>= 100,000 rows). Each pass initialises a channel with the default parameters (use_measured_torque off, as in
 * quarter_car.ssp) and steps through every row; prints one JSON line: the median over passes of (wall ns / steps)
 * in microseconds, and the final torque (checked by the caller against the Python channel). */
#define _POSIX_C_SOURCE 200809L
#include "alq_channel.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

static int cmp(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

int main(int argc, char **argv)
{
    FILE *f;
    long n, k;
    int passes, p;
    double *in, us[64], tau = 0.0;
    AlqParams par;
    static AlqChannel ch;
    char msg[256];
    if (argc < 3) return fprintf(stderr, "usage: native_bench <inputs.bin> <passes>\n"), 1;
    passes = atoi(argv[2]);
    if (passes < 1 || passes > 64) return fprintf(stderr, "passes must be 1..64\n"), 1;
    f = fopen(argv[1], "rb");
    if (!f) return fprintf(stderr, "cannot open %s\n", argv[1]), 1;
    fseek(f, 0, SEEK_END);
    n = ftell(f) / (long)(3 * sizeof(double));
    fseek(f, 0, SEEK_SET);
    in = (double *)malloc((size_t)n * 3 * sizeof(double));
    if (!in || fread(in, sizeof(double) * 3, (size_t)n, f) != (size_t)n) return fprintf(stderr, "read failed\n"), 1;
    fclose(f);
    alq_params_default(&par);
    for (p = 0; p < passes; ++p) {
        struct timespec t0, t1;
        if (alq_channel_init(&ch, &par, msg, sizeof(msg)) != ALQ_OK) return fprintf(stderr, "%s\n", msg), 1;
        alq_channel_reset(&ch, in[0], NAN, msg, sizeof(msg));
        clock_gettime(CLOCK_MONOTONIC, &t0);
        for (k = 0; k < n; ++k) alq_channel_step(&ch, in[3 * k], in[3 * k + 1], NAN, NAN, 0.0, 0.0, msg, sizeof(msg));
        clock_gettime(CLOCK_MONOTONIC, &t1);
        us[p] = ((double)(t1.tv_sec - t0.tv_sec) * 1e9 + (double)(t1.tv_nsec - t0.tv_nsec)) / (double)n / 1e3;
        tau = ch.tau_cmd;
    }
    qsort(us, (size_t)passes, sizeof(double), cmp);
    printf("{\"median_us\": %.6f, \"min_us\": %.6f, \"steps\": %ld, \"passes\": %d, \"final_tau\": %.17g}\n",
           us[passes / 2], us[0], n, passes, tau);
    free(in);
    return 0;
}
