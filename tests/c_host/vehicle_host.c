/* A plain C host for the all-native vehicle (tests/test_native_vehicle.py): no Python, no FMI library.
 *
 * Loads VehicleNative and AlqControllerNative with dlopen, builds N systems of one vehicle and four ALQ channels
 * (ctrl_FL, ctrl_FR, ctrl_ML, ctrl_MR) wired as ssp/vehicle/SystemStructure.ssd, sets the parameters the SSP binds
 * (a text file "component kind vr value", reals in C99 hex), initializes like the project's master
 * (setupExperiment, parameters, enterInitializationMode, propagate, exitInitializationMode controllers then vehicle,
 * propagate) and runs Gauss-Seidel at 1 ms, controllers first. Writes ctrl_FL.tau_cmd and vehicle.acc_driver of
 * system 0 per step (hex) and checks that every system computed the same bits; frees everything and exits 0.
 *
 * usage: vehicle_host VEH.so VEH_GUID CTRL.so CTRL_GUID params.txt STEPS NSYS out.txt  <29 value references:
 *   a_meas x4, acc_meas_driver, acc_meas_hull_mid, tau_app x4, vel_body x4, adot x4, tau_in x4 (vehicle);
 *   arm_angle, acc_vertical, tau_applied, body_velocity, arm_rate, tau_cmd (controller); acc_driver (vehicle)> */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef void *fmi2Component;
typedef unsigned int fmi2ValueReference;
typedef int fmi2Status;
typedef struct {
    void (*logger)(void *, const char *, fmi2Status, const char *, const char *, ...);
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(void *, fmi2Status);
    void *componentEnvironment;
} Callbacks;

typedef struct {
    void *lib;
    fmi2Component (*instantiate)(const char *, int, const char *, const char *, const Callbacks *, int, int);
    void (*free_instance)(fmi2Component);
    fmi2Status (*setup)(fmi2Component, int, double, double, int, double);
    fmi2Status (*enter)(fmi2Component);
    fmi2Status (*exit_)(fmi2Component);
    fmi2Status (*terminate)(fmi2Component);
    fmi2Status (*set_real)(fmi2Component, const fmi2ValueReference *, size_t, const double *);
    fmi2Status (*get_real)(fmi2Component, const fmi2ValueReference *, size_t, double *);
    fmi2Status (*set_int)(fmi2Component, const fmi2ValueReference *, size_t, const int *);
    fmi2Status (*set_bool)(fmi2Component, const fmi2ValueReference *, size_t, const int *);
    fmi2Status (*set_string)(fmi2Component, const fmi2ValueReference *, size_t, const char *const *);
    fmi2Status (*do_step)(fmi2Component, double, double, int);
} Api;

static void logger(void *env, const char *name, fmi2Status st, const char *cat, const char *msg, ...)
{
    (void)env;
    (void)cat;
    if (st >= 2) fprintf(stderr, "[%s] status %d: %s\n", name, st, msg);
}

static void *sym(void *lib, const char *name)
{
    void *p = dlsym(lib, name);
    if (!p) {
        fprintf(stderr, "missing symbol %s\n", name);
        exit(2);
    }
    return p;
}

static void load(Api *a, const char *path)
{
    a->lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!a->lib) {
        fprintf(stderr, "dlopen %s: %s\n", path, dlerror());
        exit(2);
    }
    *(void **)&a->instantiate = sym(a->lib, "fmi2Instantiate");
    *(void **)&a->free_instance = sym(a->lib, "fmi2FreeInstance");
    *(void **)&a->setup = sym(a->lib, "fmi2SetupExperiment");
    *(void **)&a->enter = sym(a->lib, "fmi2EnterInitializationMode");
    *(void **)&a->exit_ = sym(a->lib, "fmi2ExitInitializationMode");
    *(void **)&a->terminate = sym(a->lib, "fmi2Terminate");
    *(void **)&a->set_real = sym(a->lib, "fmi2SetReal");
    *(void **)&a->get_real = sym(a->lib, "fmi2GetReal");
    *(void **)&a->set_int = sym(a->lib, "fmi2SetInteger");
    *(void **)&a->set_bool = sym(a->lib, "fmi2SetBoolean");
    *(void **)&a->set_string = sym(a->lib, "fmi2SetString");
    *(void **)&a->do_step = sym(a->lib, "fmi2DoStep");
}

#define CHECK(call, what)                                                                                            \
    do {                                                                                                             \
        if ((call) > 1) {                                                                                            \
            fprintf(stderr, "%s failed\n", what);                                                                    \
            return 1;                                                                                                \
        }                                                                                                            \
    } while (0)

enum { NC = 5 }; /* ctrl_FL, ctrl_FR, ctrl_ML, ctrl_MR, vehicle */
static const char *const COMP[NC] = {"ctrl_FL", "ctrl_FR", "ctrl_ML", "ctrl_MR", "vehicle"};

typedef struct {
    int comp;
    char kind;
    fmi2ValueReference vr;
    char value[128];
} Param;

int main(int argc, char **argv)
{
    Api veh, ctrl;
    Callbacks cb = {logger, calloc, free, NULL, NULL};
    fmi2ValueReference w[29];
    Param *params = NULL;
    int np = 0, cap = 0, steps, nsys, s, c, k, n, i;
    FILE *f, *out;
    char line[512];
    fmi2Component (*inst)[NC];
    double *rec, (*tau)[4];
    if (argc != 9 + 29) {
        fprintf(stderr, "usage: %s VEH.so VEH_GUID CTRL.so CTRL_GUID params.txt STEPS NSYS out.txt <29 vrs>\n",
                argv[0]);
        return 2;
    }
    load(&veh, argv[1]);
    load(&ctrl, argv[3]);
    steps = atoi(argv[6]);
    nsys = atoi(argv[7]);
    for (i = 0; i < 29; ++i) w[i] = (fmi2ValueReference)strtoul(argv[9 + i], NULL, 10);
    f = fopen(argv[5], "r");
    if (!f) return 2;
    while (fgets(line, sizeof line, f)) {
        char comp[64], kind;
        unsigned vr;
        Param p;
        memset(&p, 0, sizeof p);
        if (sscanf(line, "%63s %c %u %127s", comp, &kind, &vr, p.value) != 4) continue;
        for (p.comp = -1, c = 0; c < NC; ++c)
            if (strcmp(comp, COMP[c]) == 0) p.comp = c;
        if (p.comp < 0) continue;
        p.kind = kind;
        p.vr = vr;
        if (np == cap) params = (Param *)realloc(params, sizeof(Param) * (size_t)(cap = cap ? 2 * cap : 64));
        params[np++] = p;
    }
    fclose(f);
    inst = calloc((size_t)nsys, sizeof *inst);
    rec = calloc((size_t)nsys * (size_t)steps * 2, sizeof(double));
    tau = calloc((size_t)nsys, sizeof *tau);
    for (s = 0; s < nsys; ++s)
        for (c = 0; c < NC; ++c) {
            Api *a = c == 4 ? &veh : &ctrl;
            char name[32];
            snprintf(name, sizeof name, "%s_%d", COMP[c], s);
            inst[s][c] = a->instantiate(name, 1, argv[c == 4 ? 2 : 4], "", &cb, 0, 0);
            if (!inst[s][c]) {
                fprintf(stderr, "instantiate %s failed\n", name);
                return 1;
            }
            CHECK(a->setup(inst[s][c], 0, 0.0, 0.0, 0, 0.0), "setup");
            for (i = 0; i < np; ++i) {
                Param *p = &params[i];
                if (p->comp != c) continue;
                if (p->kind == 'r') {
                    double v = strtod(p->value, NULL);
                    CHECK(a->set_real(inst[s][c], &p->vr, 1, &v), "set real parameter");
                } else if (p->kind == 'i') {
                    int v = atoi(p->value);
                    CHECK(a->set_int(inst[s][c], &p->vr, 1, &v), "set integer parameter");
                } else if (p->kind == 'b') {
                    int v = strcmp(p->value, "True") == 0 || strcmp(p->value, "true") == 0 || strcmp(p->value, "1") == 0;
                    CHECK(a->set_bool(inst[s][c], &p->vr, 1, &v), "set boolean parameter");
                } else {
                    const char *v = p->value;
                    CHECK(a->set_string(inst[s][c], &p->vr, 1, &v), "set string parameter");
                }
            }
        }
    for (n = -2; n < steps; ++n) { /* n = -2: initialization sweep, -1: after exitInitializationMode */
        for (s = 0; s < nsys; ++s) {
            fmi2Component *I = inst[s];
            double vo[18];
            if (n == -2)
                for (c = 0; c < NC; ++c) CHECK((c == 4 ? &veh : &ctrl)->enter(I[c]), "enter");
            if (n == -1)
                for (c = 0; c < NC; ++c) CHECK((c == 4 ? &veh : &ctrl)->exit_(I[c]), "exitInitializationMode");
            CHECK(veh.get_real(I[4], w, 18, vo), "get vehicle outputs"); /* the first 18 vrs: vehicle outputs */
            for (c = 0; c < 4; ++c) {
                double in[5];
                in[0] = vo[c];
                in[1] = vo[c < 2 ? 4 : 5];
                in[2] = vo[6 + c];
                in[3] = vo[10 + c];
                in[4] = vo[14 + c];
                CHECK(ctrl.set_real(I[c], w + 22, 5, in), "set controller inputs");
                if (n >= 0) CHECK(ctrl.do_step(I[c], (double)n * 1e-3, 1e-3, 1), "controller doStep");
                CHECK(ctrl.get_real(I[c], w + 27, 1, &tau[s][c]), "get tau_cmd");
            }
            CHECK(veh.set_real(I[4], w + 18, 4, tau[s]), "set vehicle torques");
            if (n >= 0) {
                double acc;
                CHECK(veh.do_step(I[4], (double)n * 1e-3, 1e-3, 1), "vehicle doStep");
                CHECK(veh.get_real(I[4], w + 28, 1, &acc), "get acc_driver");
                rec[((size_t)s * (size_t)steps + (size_t)n) * 2] = tau[s][0];
                rec[((size_t)s * (size_t)steps + (size_t)n) * 2 + 1] = acc;
            }
        }
    }
    for (s = 1; s < nsys; ++s)
        if (memcmp(rec, rec + (size_t)s * (size_t)steps * 2, sizeof(double) * (size_t)steps * 2) != 0) {
            fprintf(stderr, "system %d differs from system 0\n", s);
            return 1;
        }
    out = fopen(argv[8], "w");
    if (!out) return 2;
    for (k = 0; k < steps; ++k) fprintf(out, "%a %a\n", rec[2 * k], rec[2 * k + 1]);
    fclose(out);
    for (s = 0; s < nsys; ++s)
        for (c = 0; c < NC; ++c) {
            Api *a = c == 4 ? &veh : &ctrl;
            a->terminate(inst[s][c]);
            a->free_instance(inst[s][c]);
        }
    free(inst);
    free(rec);
    free(tau);
    free(params);
    dlclose(veh.lib);
    dlclose(ctrl.lib);
    printf("%d systems x %d steps ok\n", nsys, steps);
    return 0;
}
