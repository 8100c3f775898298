/* Drives the pythonfmu status adapter over tests/c_host/mock_pythonfmu.c (tests/test_pyfmu_status.py):
 *   adapter_host <adapter library>
 * prints "status <call> <n>" and "log <status> <text>" lines; exit code 0 unless loading fails. */
#include "fmi2Functions.h"

#include <stdio.h>
#include <stdlib.h>

#ifdef _WIN32
#include <windows.h>
static void *lib_open(const char *p) { return (void *)LoadLibraryA(p); }
static void *lib_sym(void *l, const char *n) { return (void *)GetProcAddress((HMODULE)l, n); }
#else
#include <dlfcn.h>
static void *lib_open(const char *p) { return dlopen(p, RTLD_NOW | RTLD_LOCAL); }
static void *lib_sym(void *l, const char *n) { return dlsym(l, n); }
#endif

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...)
{
    (void)env; (void)name; (void)category;
    printf("log %d %s\n", (int)status, message); /* the text exactly as the host receives it */
}

int main(int argc, char **argv)
{
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    const fmi2ValueReference vr = 0;
    const fmi2Real bad = -1.0, good = 1.0;
    fmi2Real out = 0.0;
    void *lib;
    fmi2Component c;
    if (argc < 2) return 2;
    lib = lib_open(argv[1]);
    if (!lib) return printf("cannot load %s\n", argv[1]), 1;
#define FN(name) fmi2##name##TYPE *name = (fmi2##name##TYPE *)lib_sym(lib, "fmi2" #name)
    FN(Instantiate); FN(FreeInstance); FN(SetupExperiment); FN(EnterInitializationMode);
    FN(ExitInitializationMode); FN(SetReal); FN(GetReal); FN(DoStep); FN(Terminate);
    if (!Instantiate || !DoStep) return printf("missing functions\n"), 1;
    c = Instantiate("m", fmi2CoSimulation, "{guid}", "file:///x", &cb, fmi2False, fmi2False);
    if (!c) return printf("instantiate failed\n"), 1;
    printf("status setup %d\n", SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0));
    printf("status enter %d\n", EnterInitializationMode(c));
    printf("status set_good %d\n", SetReal(c, &vr, 1, &good));
    printf("status set_bad %d\n", SetReal(c, &vr, 1, &bad));
    printf("status exit %d\n", ExitInitializationMode(c));
    printf("status step_ok %d\n", DoStep(c, 0.0, 0.001, fmi2True));
    printf("status step_bad %d\n", DoStep(c, 0.001, 0.0005, fmi2True));
    printf("status get %d\n", GetReal(c, &vr, 1, &out));
    printf("value %g\n", out);
    printf("status terminate %d\n", Terminate(c));
    FreeInstance(c);
    return 0;
}
