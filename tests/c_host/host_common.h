/* What the plain C system hosts (vehicle_host.c, qc_host.c) share: loading an FMU library with the platform's loader
 * (dlopen, or LoadLibrary when built with MinGW-w64 for Wine), its fmi2 functions, the FMU logger, and the parameter
 * file "component kind vr value" (kind r/i/b/s; reals in C99 hex) that the tests write from an SSP's bindings.
 * Header-only (static functions): each host is one C file plus this. */
#ifndef HOST_COMMON_H
#define HOST_COMMON_H

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifdef _WIN32
#include <windows.h>
static void *lib_open(const char *p) { return (void *)LoadLibraryA(p); }
static void *lib_sym(void *l, const char *n) { return (void *)GetProcAddress((HMODULE)l, n); }
static void lib_close(void *l) { FreeLibrary((HMODULE)l); }
#else
#include <dlfcn.h>
static void *lib_open(const char *p) { return dlopen(p, RTLD_NOW | RTLD_LOCAL); }
static void *lib_sym(void *l, const char *n) { return dlsym(l, n); }
static void lib_close(void *l) { dlclose(l); }
#endif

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
    void *p = lib_sym(lib, name);
    if (!p) {
        fprintf(stderr, "missing symbol %s\n", name);
        exit(2);
    }
    return p;
}

static void load(Api *a, const char *path)
{
    a->lib = lib_open(path);
    if (!a->lib) {
        fprintf(stderr, "cannot load %s\n", path);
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

typedef struct {
    int comp;
    char kind;
    fmi2ValueReference vr;
    char value[128];
} Param;

/* the parameters of the components named in comp[0..nc-1] (others skipped); *np set; exits 2 if unreadable */
static Param *read_params(const char *path, const char *const *comp, int nc, int *np)
{
    Param *params = NULL;
    int cap = 0, c;
    char line[512];
    FILE *f = fopen(path, "r");
    if (!f) {
        fprintf(stderr, "cannot open %s\n", path);
        exit(2);
    }
    *np = 0;
    while (fgets(line, sizeof line, f)) {
        char name[64], kind;
        unsigned vr;
        Param p;
        memset(&p, 0, sizeof p);
        if (sscanf(line, "%63s %c %u %127s", name, &kind, &vr, p.value) != 4) continue;
        for (p.comp = -1, c = 0; c < nc; ++c)
            if (strcmp(name, comp[c]) == 0) p.comp = c;
        if (p.comp < 0) continue;
        p.kind = kind;
        p.vr = vr;
        if (*np == cap) params = (Param *)realloc(params, sizeof(Param) * (size_t)(cap = cap ? 2 * cap : 64));
        params[(*np)++] = p;
    }
    fclose(f);
    return params;
}

/* set the parameters of component c on instance I (before fmi2EnterInitializationMode); 0 or 1 */
static int set_params(const Api *a, fmi2Component I, const Param *params, int np, int c)
{
    int i;
    for (i = 0; i < np; ++i) {
        const Param *p = &params[i];
        if (p->comp != c) continue;
        if (p->kind == 'r') {
            double v = strtod(p->value, NULL);
            CHECK(a->set_real(I, &p->vr, 1, &v), "set real parameter");
        } else if (p->kind == 'i') {
            int v = atoi(p->value);
            CHECK(a->set_int(I, &p->vr, 1, &v), "set integer parameter");
        } else if (p->kind == 'b') {
            int v = strcmp(p->value, "True") == 0 || strcmp(p->value, "true") == 0 || strcmp(p->value, "1") == 0;
            CHECK(a->set_bool(I, &p->vr, 1, &v), "set boolean parameter");
        } else {
            const char *v = p->value;
            CHECK(a->set_string(I, &p->vr, 1, &v), "set string parameter");
        }
    }
    return 0;
}

/* instance "<comp>_<s>" of component c, set up at t = 0 with its parameters; NULL after a message */
static fmi2Component make_instance(const Api *a, const char *comp, int s, int c, const char *guid,
                                   const Callbacks *cb, const Param *params, int np)
{
    char name[64];
    fmi2Component I;
    snprintf(name, sizeof name, "%s_%d", comp, s);
    I = a->instantiate(name, 1, guid, "", cb, 0, 0);
    if (!I || a->setup(I, 0, 0.0, 0.0, 0, 0.0) > 1 || set_params(a, I, params, np, c) != 0) {
        fprintf(stderr, "instantiating %s failed\n", name);
        return NULL;
    }
    return I;
}

/* every system's 2 * steps records equal system 0's; system 0's written as "%a %a" rows; 0, else 1 after a message */
static int check_and_write(const double *rec, int nsys, int steps, const char *path)
{
    int s, k;
    FILE *out;
    for (s = 1; s < nsys; ++s)
        if (memcmp(rec, rec + (size_t)s * (size_t)steps * 2, sizeof(double) * (size_t)steps * 2) != 0) {
            fprintf(stderr, "system %d differs from system 0\n", s);
            return 1;
        }
    out = fopen(path, "w");
    if (!out) {
        fprintf(stderr, "cannot write %s\n", path);
        return 1;
    }
    for (k = 0; k < steps; ++k) fprintf(out, "%a %a\n", rec[2 * k], rec[2 * k + 1]);
    fclose(out);
    return 0;
}

#endif
