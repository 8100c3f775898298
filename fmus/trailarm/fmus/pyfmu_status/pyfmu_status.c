/* Status adapter for the project's pythonfmu FMUs (fmus/build.py puts it in front of pythonfmu's library).
 *
 * pythonfmu 0.7.0 can only report fmi2OK / fmi2Discard (do_step's return value) or fmi2Fatal (any Python exception)
 * -- never fmi2Error (docs/design.md, "pythonfmu status mapping"). This small library is the FMU's
 * binaries/linux64/<id>.so (and win64/<id>.dll when MinGW-w64 is installed): it loads pythonfmu's library (renamed
 * <id>_pythonfmu.so / .dll, next to it), forwards every
 * FMI 2.0 co-simulation call, and returns fmi2Error where the FMU refused the call:
 *   - fmi2DoStep returning fmi2Discard (the layer refused the step, a non-finite input, or the model failed);
 *   - any call during which the FMU logged a message with status fmi2Error (e.g. a refused parameter set at
 *     fmi2ExitInitializationMode).
 * Log messages reach the host with status >= fmi2Warning always, others when the host enabled logging; every '%'
 * is doubled so that hosts that use the text as a printf format print it unchanged. Per-instance state only, but for
 * the handle of pythonfmu's library, whose finalizePythonInterpreter() the adapter exports too (issue 21: a C host
 * that calls it after its last fmi2FreeInstance found nothing in <id>.so once the adapter took that name). */
#ifndef _GNU_SOURCE
#define _GNU_SOURCE /* dladdr */
#endif
#include "fmi2Functions.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifdef _WIN32
#include <windows.h>
#define LIB_EXT ".dll"
/* the path of this DLL (the module that contains fmi2Instantiate) */
static int own_path(char *buf, size_t len)
{
    HMODULE self = NULL;
    DWORD n;
    if (!GetModuleHandleExA(GET_MODULE_HANDLE_EX_FLAG_FROM_ADDRESS | GET_MODULE_HANDLE_EX_FLAG_UNCHANGED_REFCOUNT,
                            (LPCSTR)(void *)&fmi2Instantiate, &self))
        return 0;
    n = GetModuleFileNameA(self, buf, (DWORD)len);
    return n > 0 && n < len;
}
/* dependencies of pythonfmu's DLL (python3.dll) are searched from its own folder first, then as usual */
static void *lib_open(const char *path) { return (void *)LoadLibraryExA(path, NULL, LOAD_WITH_ALTERED_SEARCH_PATH); }
static void *lib_sym(void *lib, const char *name) { return (void *)GetProcAddress((HMODULE)lib, name); }
static const char *lib_error(void) { return "LoadLibraryEx failed"; }
#else
#include <dlfcn.h>
#define LIB_EXT ".so"
static int own_path(char *buf, size_t len)
{
    Dl_info info;
    if (!dladdr((void *)&fmi2Instantiate, &info) || !info.dli_fname || strlen(info.dli_fname) >= len) return 0;
    strcpy(buf, info.dli_fname);
    return 1;
}
static void *lib_open(const char *path) { return dlopen(path, RTLD_NOW | RTLD_LOCAL); }
static void *lib_sym(void *lib, const char *name) { return dlsym(lib, name); }
static const char *lib_error(void) { return dlerror(); }
#endif

static void *inner_lib = NULL; /* pythonfmu's library once loaded (never closed) */

#ifdef _WIN32
#define ADAPTER_EXPORT __declspec(dllexport)
#else
#define ADAPTER_EXPORT __attribute__((visibility("default")))
#endif

typedef struct Shim {
    fmi2Component inner;
    fmi2CallbackFunctions host_cb;
    fmi2CallbackFunctions inner_cb;
    int host_logging;
    fmi2Status worst; /* worst status logged during the current call */
#define F(name) fmi2##name##TYPE *name;
    F(Instantiate) F(FreeInstance) F(SetDebugLogging) F(SetupExperiment) F(EnterInitializationMode)
    F(ExitInitializationMode) F(Terminate) F(Reset) F(GetReal) F(GetInteger) F(GetBoolean) F(GetString)
    F(SetReal) F(SetInteger) F(SetBoolean) F(SetString) F(GetFMUstate) F(SetFMUstate) F(FreeFMUstate)
    F(SerializedFMUstateSize) F(SerializeFMUstate) F(DeSerializeFMUstate) F(GetDirectionalDerivative)
    F(SetRealInputDerivatives) F(GetRealOutputDerivatives) F(DoStep) F(CancelStep) F(GetStatus)
    F(GetRealStatus) F(GetIntegerStatus) F(GetBooleanStatus) F(GetStringStatus)
#undef F
} Shim;

static void shim_logger(fmi2ComponentEnvironment env, fmi2String instanceName, fmi2Status status,
                        fmi2String category, fmi2String message, ...)
{
    Shim *s = (Shim *)env;
    char out[8192];
    size_t i, j = 0;
    if (!s) return;
    if (status > s->worst) s->worst = status;
    if (!s->host_cb.logger || (!s->host_logging && status < fmi2Warning)) return;
    /* pythonfmu passes the text as a format without arguments. It is never formatted here (a stray '%' in an
     * exception text would read missing arguments): "%%" (fmus/layer.py escape_log) and a lone '%' both mean one
     * '%', which is doubled again for the host. */
    for (i = 0; message && message[i] && j + 2 < sizeof(out); ++i) {
        if (message[i] == '%' && message[i + 1] == '%') ++i;
        if (message[i] == '%') out[j++] = '%';
        out[j++] = message[i];
    }
    out[j] = '\0';
    s->host_cb.logger(s->host_cb.componentEnvironment, instanceName, status, category, out);
}

static void host_log(const fmi2CallbackFunctions *cb, fmi2String name, const char *text)
{
    if (cb && cb->logger) cb->logger(cb->componentEnvironment, name, fmi2Error, "logStatusError", text);
}

static fmi2Status adjust(Shim *s, fmi2Status r)
{
    if (r < fmi2Error && s->worst >= fmi2Error) return fmi2Error;
    return r;
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn)
{
    char path[4096];
    size_t n, e = strlen(LIB_EXT);
    void *lib;
    Shim *s;
    if (!functions) return NULL;
    if (!own_path(path, sizeof(path) - 16) || (n = strlen(path)) <= e) {
        host_log(functions, instanceName, "pythonfmu status adapter: cannot locate its own library file");
        return NULL;
    }
    strcpy(path + n - e, "_pythonfmu" LIB_EXT); /* <dir>/<id>.so -> <dir>/<id>_pythonfmu.so (.dll on Windows) */
    lib = lib_open(path); /* never closed: pythonfmu's library must stay loaded */
    if (lib && !inner_lib) inner_lib = lib;
    if (!lib) {
        char msg[4600];
        snprintf(msg, sizeof(msg), "pythonfmu status adapter: cannot load %s: %s", path, lib_error());
        for (n = 0; msg[n]; ++n)
            if (msg[n] == '%') msg[n] = '#';
        host_log(functions, instanceName, msg);
        return NULL;
    }
    s = (Shim *)calloc(1, sizeof(Shim));
    if (!s) return NULL;
#define F(name)                                                                                                      \
    s->name = (fmi2##name##TYPE *)lib_sym(lib, "fmi2" #name);                                                          \
    if (!s->name) {                                                                                                  \
        host_log(functions, instanceName, "pythonfmu status adapter: fmi2" #name " missing in pythonfmu's library"); \
        free(s);                                                                                                     \
        return NULL;                                                                                                 \
    }
    F(Instantiate) F(FreeInstance) F(SetDebugLogging) F(SetupExperiment) F(EnterInitializationMode)
    F(ExitInitializationMode) F(Terminate) F(Reset) F(GetReal) F(GetInteger) F(GetBoolean) F(GetString)
    F(SetReal) F(SetInteger) F(SetBoolean) F(SetString) F(GetFMUstate) F(SetFMUstate) F(FreeFMUstate)
    F(SerializedFMUstateSize) F(SerializeFMUstate) F(DeSerializeFMUstate) F(GetDirectionalDerivative)
    F(SetRealInputDerivatives) F(GetRealOutputDerivatives) F(DoStep) F(CancelStep) F(GetStatus)
    F(GetRealStatus) F(GetIntegerStatus) F(GetBooleanStatus) F(GetStringStatus)
#undef F
    s->host_cb = *functions;
    s->inner_cb = *functions;
    s->inner_cb.logger = shim_logger;
    s->inner_cb.componentEnvironment = s;
    s->host_logging = loggingOn ? 1 : 0;
    s->worst = fmi2OK;
    /* the inner FMU always logs (pythonfmu drops every message, errors included, when logging is off); the
     * adapter filters for the host */
    s->inner = s->Instantiate(instanceName, fmuType, fmuGUID, fmuResourceLocation, &s->inner_cb, visible, fmi2True);
    if (!s->inner) {
        free(s);
        return NULL;
    }
    return s;
}

void fmi2FreeInstance(fmi2Component c)
{
    Shim *s = (Shim *)c;
    if (!s) return;
    s->FreeInstance(s->inner);
    free(s);
}

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    Shim *s = (Shim *)c;
    (void)nCategories;
    (void)categories;
    if (!s) return fmi2Error;
    s->host_logging = loggingOn ? 1 : 0;
    return fmi2OK;
}

#define CALL(expr)                                                                                                   \
    Shim *s = (Shim *)c;                                                                                             \
    fmi2Status r;                                                                                                    \
    if (!s) return fmi2Error;                                                                                        \
    s->worst = fmi2OK;                                                                                               \
    r = (expr);                                                                                                      \
    return adjust(s, r)

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean a, fmi2Real b, fmi2Real d, fmi2Boolean e, fmi2Real f)
{ CALL(s->SetupExperiment(s->inner, a, b, d, e, f)); }
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { CALL(s->EnterInitializationMode(s->inner)); }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) { CALL(s->ExitInitializationMode(s->inner)); }
fmi2Status fmi2Terminate(fmi2Component c) { CALL(s->Terminate(s->inner)); }
fmi2Status fmi2Reset(fmi2Component c) { CALL(s->Reset(s->inner)); }
fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[])
{ CALL(s->GetReal(s->inner, vr, n, v)); }
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[])
{ CALL(s->GetInteger(s->inner, vr, n, v)); }
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[])
{ CALL(s->GetBoolean(s->inner, vr, n, v)); }
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[])
{ CALL(s->GetString(s->inner, vr, n, v)); }
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[])
{ CALL(s->SetReal(s->inner, vr, n, v)); }
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[])
{ CALL(s->SetInteger(s->inner, vr, n, v)); }
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[])
{ CALL(s->SetBoolean(s->inner, vr, n, v)); }
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[])
{ CALL(s->SetString(s->inner, vr, n, v)); }
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *st) { CALL(s->GetFMUstate(s->inner, st)); }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate st) { CALL(s->SetFMUstate(s->inner, st)); }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *st) { CALL(s->FreeFMUstate(s->inner, st)); }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate st, size_t *n)
{ CALL(s->SerializedFMUstateSize(s->inner, st, n)); }
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate st, fmi2Byte b[], size_t n)
{ CALL(s->SerializeFMUstate(s->inner, st, b, n)); }
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *st)
{ CALL(s->DeSerializeFMUstate(s->inner, b, n, st)); }
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference k[], size_t nk, const fmi2Real dk[], fmi2Real du[])
{ CALL(s->GetDirectionalDerivative(s->inner, u, nu, k, nk, dk, du)); }
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer o[], const fmi2Real v[])
{ CALL(s->SetRealInputDerivatives(s->inner, vr, n, o, v)); }
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer o[], fmi2Real v[])
{ CALL(s->GetRealOutputDerivatives(s->inner, vr, n, o, v)); }
fmi2Status fmi2CancelStep(fmi2Component c) { CALL(s->CancelStep(s->inner)); }
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind k, fmi2Status *v) { CALL(s->GetStatus(s->inner, k, v)); }
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real *v)
{ CALL(s->GetRealStatus(s->inner, k, v)); }
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind k, fmi2Integer *v)
{ CALL(s->GetIntegerStatus(s->inner, k, v)); }
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v)
{ CALL(s->GetBooleanStatus(s->inner, k, v)); }
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind k, fmi2String *v)
{ CALL(s->GetStringStatus(s->inner, k, v)); }

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_set_prior)
{
    Shim *s = (Shim *)c;
    fmi2Status r;
    if (!s) return fmi2Error;
    s->worst = fmi2OK;
    r = s->DoStep(s->inner, t, h, no_set_prior);
    if (r == fmi2Discard) return fmi2Error; /* refused or failed step: the importer must not go on quietly */
    return adjust(s, r);
}

/* pythonfmu's finalizePythonInterpreter() (>= 0.6.3), forwarded: a C host may call it after its last fmi2FreeInstance
 * to end the embedded interpreter before exit rather than during it (docs/reliability.md, "FMUs in C hosts"). A
 * no-op before pythonfmu's library was loaded. */
ADAPTER_EXPORT void finalizePythonInterpreter(void);
ADAPTER_EXPORT void finalizePythonInterpreter(void)
{
    void (*finalize)(void);
    if (!inner_lib) return;
    finalize = (void (*)(void))lib_sym(inner_lib, "finalizePythonInterpreter");
    if (finalize) finalize();
}
