/* The project's minimal FMI 2.0 co-simulation host for AlqControllerNative (tests/test_native_fmu.py): no Python,
 * no FMI library, only the platform's dynamic loader -- what a plain C importer (a test bench, an embedded target's
 * simulation) does.
 *
 *   fmu_host <library> <guid> <inputs.csv> <outputs.csv> [instances]
 *
 * inputs.csv: one line per 1 ms step, "arm_angle,acc_vertical,tau_applied". `instances` instances (default 1, at
 * most 64) live at once: each is instantiated with tau_max = 50 N m and use_measured_torque = true and initialized
 * at the first arm angle; all are stepped interleaved through the inputs (set 3 inputs, doStep 1 ms, get tau_cmd)
 * and must give the same bits as instance 0; then all are freed. tau_cmd is written to outputs.csv as "%a" hex
 * floats (exact).
 * Exit code 0 on success, 1 with a message on stderr otherwise. Builds with cc (POSIX dlopen) and MinGW-w64
 * (LoadLibrary). */
#include "fmi2Functions.h"

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifdef _WIN32
#include <windows.h>
typedef HMODULE Lib;
static Lib lib_open(const char *p) { return LoadLibraryA(p); }
static void *lib_sym(Lib l, const char *n) { return (void *)GetProcAddress(l, n); }
#else
#include <dlfcn.h>
typedef void *Lib;
static Lib lib_open(const char *p) { return dlopen(p, RTLD_NOW | RTLD_LOCAL); }
static void *lib_sym(Lib l, const char *n) { return dlsym(l, n); }
#endif

#define MAX_STEPS 200000
#define MAX_INSTANCES 64
/* value references of modelDescription.xml (tests/test_native_fmu.py checks them against it) */
enum { VR_TAU_MAX = 38, VR_USE_MEASURED = 41, VR_ARM = 42, VR_ACC = 43, VR_TAU_APPLIED = 44, VR_TAU_CMD = 47 };

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...)
{
    (void)env;
    fprintf(stderr, "[%s] %s: %s\n", category ? category : "", name ? name : "", message ? message : "");
    (void)status;
}

static int die(const char *what)
{
    fprintf(stderr, "fmu_host: %s\n", what);
    return 1;
}

int main(int argc, char **argv)
{
    static double in[MAX_STEPS][3], out[MAX_STEPS];
    const fmi2ValueReference vr_in[3] = {VR_ARM, VR_ACC, VR_TAU_APPLIED}, vr_tau_max = VR_TAU_MAX,
                             vr_meas = VR_USE_MEASURED, vr_arm = VR_ARM, vr_out = VR_TAU_CMD;
    fmi2Real tau_max = 50.0;
    const fmi2Boolean yes = fmi2True;
    fmi2Component comps[MAX_INSTANCES];
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2InstantiateTYPE *instantiate;
    fmi2FreeInstanceTYPE *free_instance;
    fmi2SetupExperimentTYPE *setup;
    fmi2EnterInitializationModeTYPE *enter_init;
    fmi2ExitInitializationModeTYPE *exit_init;
    fmi2SetRealTYPE *set_real;
    fmi2GetRealTYPE *get_real;
    fmi2SetBooleanTYPE *set_boolean;
    fmi2DoStepTYPE *do_step;
    fmi2TerminateTYPE *terminate;
    int n = 0, instances = 1, i, k;
    FILE *f;
    Lib lib;
    if (argc < 5) return die("usage: fmu_host <library> <guid> <inputs.csv> <outputs.csv> [instances] [tau_max]");
    if (argc > 5) instances = atoi(argv[5]);
    if (argc > 6) tau_max = atof(argv[6]);
    f = fopen(argv[3], "r");
    if (!f) return die("cannot open the input file");
    while (n < MAX_STEPS && fscanf(f, "%lf,%lf,%lf", &in[n][0], &in[n][1], &in[n][2]) == 3) ++n;
    fclose(f);
    if (n == 0) return die("no input rows");
    lib = lib_open(argv[1]);
    if (!lib) return die("cannot load the FMU library");
    instantiate = (fmi2InstantiateTYPE *)lib_sym(lib, "fmi2Instantiate");
    free_instance = (fmi2FreeInstanceTYPE *)lib_sym(lib, "fmi2FreeInstance");
    setup = (fmi2SetupExperimentTYPE *)lib_sym(lib, "fmi2SetupExperiment");
    enter_init = (fmi2EnterInitializationModeTYPE *)lib_sym(lib, "fmi2EnterInitializationMode");
    exit_init = (fmi2ExitInitializationModeTYPE *)lib_sym(lib, "fmi2ExitInitializationMode");
    set_real = (fmi2SetRealTYPE *)lib_sym(lib, "fmi2SetReal");
    get_real = (fmi2GetRealTYPE *)lib_sym(lib, "fmi2GetReal");
    set_boolean = (fmi2SetBooleanTYPE *)lib_sym(lib, "fmi2SetBoolean");
    do_step = (fmi2DoStepTYPE *)lib_sym(lib, "fmi2DoStep");
    terminate = (fmi2TerminateTYPE *)lib_sym(lib, "fmi2Terminate");
    if (!instantiate || !free_instance || !setup || !enter_init || !exit_init || !set_real || !get_real ||
        !set_boolean || !do_step || !terminate)
        return die("an FMI 2.0 function is missing in the library");
    if (instances < 1 || instances > MAX_INSTANCES) return die("instances must be 1..64");
    for (i = 0; i < instances; ++i) { /* all instances alive at once, stepped interleaved: no shared state */
        char name[32];
        snprintf(name, sizeof(name), "ctrl%d", i);
        comps[i] = instantiate(name, fmi2CoSimulation, argv[2], "file:///nonexistent", &cb, fmi2False, fmi2False);
        if (!comps[i]) return die("fmi2Instantiate failed");
        if (setup(comps[i], fmi2False, 0.0, 0.0, fmi2False, 0.0) != fmi2OK || enter_init(comps[i]) != fmi2OK ||
            set_real(comps[i], &vr_tau_max, 1, &tau_max) != fmi2OK ||
            set_boolean(comps[i], &vr_meas, 1, &yes) != fmi2OK ||
            set_real(comps[i], &vr_arm, 1, &in[0][0]) != fmi2OK || exit_init(comps[i]) != fmi2OK)
            return die("initialization failed");
    }
    for (k = 0; k < n; ++k) {
        for (i = 0; i < instances; ++i) {
            double y;
            if (set_real(comps[i], vr_in, 3, in[k]) != fmi2OK) return die("fmi2SetReal failed");
            if (do_step(comps[i], k * 1e-3, 1e-3, fmi2True) != fmi2OK) return die("fmi2DoStep failed");
            if (get_real(comps[i], &vr_out, 1, &y) != fmi2OK) return die("fmi2GetReal failed");
            if (i == 0) out[k] = y;
            else if (memcmp(&y, &out[k], sizeof(double)) != 0) return die("instances differ");
        }
    }
    for (i = 0; i < instances; ++i) {
        if (terminate(comps[i]) != fmi2OK) return die("fmi2Terminate failed");
        free_instance(comps[i]);
    }
    f = fopen(argv[4], "w");
    if (!f) return die("cannot write the output file");
    for (k = 0; k < n; ++k) fprintf(f, "%a\n", out[k]);
    fclose(f);
    printf("fmu_host: %d instances x %d steps ok\n", instances, n);
    return 0;
}
