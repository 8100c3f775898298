/* Minimal FMI 2.0 co-simulation host in C (issue 13, item 7): no Python of its own.
 *
 *   fmu_host UNZIPPED_FMU_DIR MODEL_IDENTIFIER GUID STEPS [unload|finalize]
 *
 * dlopen()s binaries/linux64/<id>.so, instantiates one co-simulation instance with a printf logger, sets up the
 * experiment, initializes, takes STEPS steps of 1 ms, terminates and frees the instance; with "unload" it also
 * dlclose()s the library before returning from main; with "finalize" it calls the FMU's exported
 * finalizePythonInterpreter() (pythonfmu >= 0.6.3) after the last fmi2FreeInstance, which ends the embedded
 * interpreter before exit instead of during it (docs/reliability.md, "FMUs in C hosts"). Prints "steps=N status=OK" and exits 0 when every call returned
 * fmi2OK/fmi2Warning (with FMU_HOST_REAL_VRS="vr,..." set, also "real[vr]=value" of those Reals after the last step);
 * any failure prints the call and exits 2. What happens *after* main returns (exit handlers,
 * library destructors) is what the test looks at.
 */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef void *fmi2Component;
typedef void *fmi2ComponentEnvironment;
typedef int fmi2Status;
typedef int fmi2Boolean;
typedef double fmi2Real;
typedef void (*logger_t)(fmi2ComponentEnvironment, const char *, fmi2Status, const char *, const char *, ...);
typedef struct {
    logger_t logger;
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(fmi2ComponentEnvironment, fmi2Status);
    fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

typedef fmi2Component (*instantiate_t)(const char *, int, const char *, const char *, const fmi2CallbackFunctions *,
                                       fmi2Boolean, fmi2Boolean);
typedef fmi2Status (*setup_t)(fmi2Component, fmi2Boolean, fmi2Real, fmi2Real, fmi2Boolean, fmi2Real);
typedef fmi2Status (*comp_t)(fmi2Component);
typedef void (*free_t)(fmi2Component);
typedef fmi2Status (*step_t)(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean);
typedef fmi2Status (*get_real_t)(fmi2Component, const unsigned int[], size_t, fmi2Real[]);

static void logger(fmi2ComponentEnvironment env, const char *name, fmi2Status status, const char *category,
                   const char *message, ...) {
    va_list ap;
    (void)env;
    va_start(ap, message);
    fprintf(stderr, "[%s %d %s] ", name ? name : "?", status, category ? category : "");
    vfprintf(stderr, message, ap);
    fputc('\n', stderr);
    va_end(ap);
}

static void *sym(void *lib, const char *name) {
    void *f = dlsym(lib, name);
    if (!f) {
        fprintf(stderr, "missing symbol %s\n", name);
        exit(2);
    }
    return f;
}

#define CHECK(call, what)                                                   \
    do {                                                                    \
        fmi2Status s_ = (call);                                             \
        if (s_ > 1) {                                                       \
            fprintf(stderr, "%s returned status %d\n", what, s_);           \
            return 2;                                                       \
        }                                                                   \
    } while (0)

int main(int argc, char **argv) {
    if (argc < 5) {
        fprintf(stderr, "usage: %s UNZIPPED_FMU_DIR MODEL_IDENTIFIER GUID STEPS [unload|finalize]\n", argv[0]);
        return 64;
    }
    const char *dir = argv[1], *id = argv[2], *guid = argv[3];
    long steps = atol(argv[4]);
    int unload = argc > 5 && strcmp(argv[5], "unload") == 0;
    int finalize = argc > 5 && strcmp(argv[5], "finalize") == 0;
    char lib_path[4096], uri[4096];
    snprintf(lib_path, sizeof lib_path, "%s/binaries/linux64/%s.so", dir, id);
    snprintf(uri, sizeof uri, "file://%s/resources", dir);
    void *lib = dlopen(lib_path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        fprintf(stderr, "dlopen: %s\n", dlerror());
        return 2;
    }
    instantiate_t instantiate = (instantiate_t)sym(lib, "fmi2Instantiate");
    setup_t setup = (setup_t)sym(lib, "fmi2SetupExperiment");
    comp_t enter = (comp_t)sym(lib, "fmi2EnterInitializationMode");
    comp_t leave = (comp_t)sym(lib, "fmi2ExitInitializationMode");
    step_t do_step = (step_t)sym(lib, "fmi2DoStep");
    comp_t terminate = (comp_t)sym(lib, "fmi2Terminate");
    free_t free_instance = (free_t)sym(lib, "fmi2FreeInstance");
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2Component c = instantiate("host", 1, guid, uri, &cb, 0, 0);
    if (!c) {
        fprintf(stderr, "fmi2Instantiate returned NULL\n");
        return 2;
    }
    CHECK(setup(c, 0, 0.0, 0.0, 1, steps * 1e-3), "fmi2SetupExperiment");
    CHECK(enter(c), "fmi2EnterInitializationMode");
    CHECK(leave(c), "fmi2ExitInitializationMode");
    long n;
    for (n = 0; n < steps; n++)
        CHECK(do_step(c, n * 1e-3, 1e-3, 1), "fmi2DoStep");
    /* FMU_HOST_REAL_VRS="vr,vr,...": print those Real values after the last step (compared with a Python host) */
    const char *vrs = getenv("FMU_HOST_REAL_VRS");
    if (vrs) {
        get_real_t get_real = (get_real_t)sym(lib, "fmi2GetReal");
        char *end;
        for (const char *p = vrs; *p; p = *end ? end + 1 : end) {
            unsigned int vr = (unsigned int)strtoul(p, &end, 10);
            fmi2Real v;
            if (end == p) break;
            CHECK(get_real(c, &vr, 1, &v), "fmi2GetReal");
            printf("real[%u]=%.17g\n", vr, v);
        }
    }
    CHECK(terminate(c), "fmi2Terminate");
    free_instance(c);
    if (finalize) {
        void (*fin)(void) = (void (*)(void))dlsym(lib, "finalizePythonInterpreter");
        if (fin)
            fin();
        else
            fprintf(stderr, "no finalizePythonInterpreter in %s (not a pythonfmu FMU)\n", lib_path);
    }
    if (unload && dlclose(lib) != 0) {
        fprintf(stderr, "dlclose: %s\n", dlerror());
        return 2;
    }
    printf("steps=%ld status=OK\n", n);
    fflush(stdout);
    return 0;
}
