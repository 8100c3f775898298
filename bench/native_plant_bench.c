/* Step time of a native plant FMU (QuarterCarNative / VehicleNative) in a plain C host (bench/native_plants.py):
 * dlopen, instantiate with the default parameters (the paper's bump at 25 km/h), then per 1 ms step fmi2SetReal of
 * the torque inputs (a deterministic 2 Hz torque), fmi2DoStep, fmi2GetReal of one output; median over passes of the
 * mean step time. Prints one JSON line.
 *
 * usage: native_plant_bench LIB.so GUID STEPS PASSES OUT_VR IN_VR... */
#include <dlfcn.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

typedef void *C;
typedef unsigned int VR;
typedef struct {
    void (*logger)(void *, const char *, int, const char *, const char *, ...);
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(void *, int);
    void *env;
} Callbacks;

static void logger(void *e, const char *n, int st, const char *cat, const char *msg, ...)
{
    (void)e;
    (void)cat;
    if (st >= 2) fprintf(stderr, "[%s] %d: %s\n", n, st, msg);
}

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int cmp(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

int main(int argc, char **argv)
{
    void *lib;
    C (*inst)(const char *, int, const char *, const char *, const Callbacks *, int, int);
    int (*setup)(C, int, double, double, int, double), (*enter)(C), (*exit_)(C), (*term)(C);
    void (*freei)(C);
    int (*setr)(C, const VR *, size_t, const double *), (*getr)(C, const VR *, size_t, double *);
    int (*dostep)(C, double, double, int);
    Callbacks cb = {logger, calloc, free, NULL, NULL};
    int steps, passes, nin, p, k, i;
    VR out_vr, in_vr[8];
    double *means, sink = 0.0;
    if (argc < 7) {
        fprintf(stderr, "usage: %s LIB GUID STEPS PASSES OUT_VR IN_VR...\n", argv[0]);
        return 2;
    }
    lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        fprintf(stderr, "%s\n", dlerror());
        return 2;
    }
    *(void **)&inst = dlsym(lib, "fmi2Instantiate");
    *(void **)&setup = dlsym(lib, "fmi2SetupExperiment");
    *(void **)&enter = dlsym(lib, "fmi2EnterInitializationMode");
    *(void **)&exit_ = dlsym(lib, "fmi2ExitInitializationMode");
    *(void **)&term = dlsym(lib, "fmi2Terminate");
    *(void **)&freei = dlsym(lib, "fmi2FreeInstance");
    *(void **)&setr = dlsym(lib, "fmi2SetReal");
    *(void **)&getr = dlsym(lib, "fmi2GetReal");
    *(void **)&dostep = dlsym(lib, "fmi2DoStep");
    steps = atoi(argv[3]);
    passes = atoi(argv[4]);
    out_vr = (VR)strtoul(argv[5], NULL, 10);
    nin = argc - 6;
    if (nin > 8) nin = 8;
    for (i = 0; i < nin; ++i) in_vr[i] = (VR)strtoul(argv[6 + i], NULL, 10);
    means = calloc((size_t)passes, sizeof(double));
    for (p = 0; p < passes; ++p) {
        C c = inst("bench", 1, argv[2], "", &cb, 0, 0);
        double t0, tau[8];
        if (!c || setup(c, 0, 0.0, 0.0, 0, 0.0) > 1 || enter(c) > 1 || exit_(c) > 1) return 1;
        t0 = now();
        for (k = 0; k < steps; ++k) {
            double y;
            for (i = 0; i < nin; ++i) tau[i] = 800.0 * sin(0.004 * 3.141592653589793 * (double)k + (double)i);
            if (setr(c, in_vr, (size_t)nin, tau) > 1 || dostep(c, (double)k * 1e-3, 1e-3, 1) > 1 ||
                getr(c, &out_vr, 1, &y) > 1)
                return 1;
            sink += y;
        }
        means[p] = (now() - t0) / (double)steps * 1e6;
        term(c);
        freei(c);
    }
    qsort(means, (size_t)passes, sizeof(double), cmp);
    printf("{\"median_us\": %.6f, \"min_us\": %.6f, \"max_us\": %.6f, \"steps\": %d, \"passes\": %d, \"check\": %.17g}\n",
           means[passes / 2], means[0], means[passes - 1], steps, passes, sink);
    free(means);
    dlclose(lib);
    return 0;
}
