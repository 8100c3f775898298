/* The FMI 2.0 co-simulation layer shared by the project's C FMU wrappers (AlqControllerNative, QuarterCarNative,
 * VehicleNative, the master-test FMUs TsMass / TsLoopGain), written for this project.
 *
 * fmi2_common.c defines every fmi2* function of FMI 2.0 CS once: instantiate / free (with the GUID and fmuType
 * checks), logging (messages sanitised: no '%', printable ASCII), the mode machine (instantiated -> initialization ->
 * step -> terminated, error), the getters and setters (value reference, type and causality checks; a refused call
 * changes nothing; non-finite inputs refused), the communication-step checks, the status queries, and the FMU state
 * (get / set / free / serialize / deserialize: a copy of the wrapper's Data behind an 8-byte magic).
 *
 * A wrapper supplies the model: its variable tables (names, types, causalities), a Data struct whose first member is
 * an Fmi2cCore (everything in Data is the FMU state, copied by value), an Instance struct whose first member is an
 * Fmi2cInstance, and one `const Fmi2cModel fmi2c_model` with the offsets and the hooks below. No allocation per step
 * (instances and FMU states are allocated by fmi2Instantiate / fmi2GetFMUstate / fmi2DeSerializeFMUstate), no global
 * state, libc and libm only. C99. */
#ifndef FMI2_COMMON_H
#define FMI2_COMMON_H

#include "fmi2Functions.h"

#include <stddef.h>

#define FMI2C_STR_LEN 32   /* capacity of a String variable (with the terminating 0) */
#define FMI2C_MSG_LEN 1024 /* longest log message / hook message */
#define FMI2C_STEP_TOL 1e-9 /* relative tolerance on the communication step and point (fmus/layer.py _STEP_TOL) */

enum { FMI2C_INSTANTIATED = 0, FMI2C_INIT, FMI2C_STEP, FMI2C_TERMINATED, FMI2C_ERROR }; /* modes */
/* variable types and causalities; a wrapper's X-macro tables map its words onto these (T_Real -> FMI2C_T_Real) */
enum { FMI2C_T_Real = 0, FMI2C_T_Integer, FMI2C_T_Boolean, FMI2C_T_String };
enum { FMI2C_C_parameter = 0, FMI2C_C_input, FMI2C_C_output };

/* The layer's part of the FMU state: the first member of every wrapper's Data. */
typedef struct Fmi2cCore {
    int mode;
    double t0;         /* startTime of fmi2SetupExperiment */
    long long n_steps; /* fixed-rate models: samples since fmi2ExitInitializationMode (time = t0 + n_steps dt) */
    double time;       /* variable-step models: the FMU's time */
} Fmi2cCore;

struct Fmi2cModel;

/* The layer's part of an instance: the first member of every wrapper's Instance. */
typedef struct Fmi2cInstance {
    fmi2CallbackFunctions cb;
    char name[128];
    int logging_on;
    const struct Fmi2cModel *model;
    Fmi2cCore *core; /* the wrapper's Data (at model->data_offset in the instance) */
} Fmi2cInstance;

typedef struct Fmi2cModel {
    const char *name; /* model identifier, as messages name it */
    const char *guid;
    int nvars;        /* value references are 0 .. nvars - 1 */
    const char *const *var_names;
    const int *var_types;  /* FMI2C_T_* per value reference */
    const int *var_caus;   /* FMI2C_C_* per value reference */
    size_t instance_size;  /* sizeof(the wrapper's Instance) */
    size_t data_offset;    /* offsetof(Instance, Data member) */
    size_t data_size;      /* sizeof(Data): the FMU state */
    /* where the values live inside Data, indexed by value reference; (size_t)-1 = no variable of that kind */
    size_t real_offset;    /* double[nvars] */
    size_t integer_offset; /* int[nvars]: Integer and Boolean (0/1) */
    size_t string_offset;  /* char[][FMI2C_STR_LEN], indexed by the value reference of the String variable */
    /* > 0: the model runs at this fixed rate; a communication step must be an integer multiple of it and is run as
     * that many calls of sample() with the inputs held. 0: any step > 0, one call of advance(). */
    double dt;
    const char *rate_text;  /* fixed rate: "the controller samples at 1 kHz" (the refusal message's reason) */
    int can_get_set_state;  /* 0: the FMU state functions refuse (canGetAndSetFMUstate = false) */
    char state_magic[8];    /* first bytes of an FMU state / serialized state of this model */
    /* hooks (NULL: nothing to do, except where said) */
    void (*defaults)(Fmi2cInstance *in); /* required: Data (core included) to the start values, mode 0 */
    /* fmi2EnterInitializationMode (exiting = 0, a failure is ignored: outputs readable, reported at exit) and
     * fmi2ExitInitializationMode (exiting = 1: 0 or -1 with msg, which refuses the exit with fmi2Error) */
    int (*build)(Fmi2cInstance *in, int exiting, char *msg, size_t len);
    double (*output)(Fmi2cInstance *in, fmi2ValueReference vr); /* required: value of an output */
    int (*sample)(Fmi2cInstance *in, double t); /* fixed rate: one sample from t; 0, or -1 after logging why */
    int (*advance)(Fmi2cInstance *in, double t, double h); /* variable step: from t to t + h; 0 or -1 as above */
    int (*restored)(Fmi2cInstance *in); /* after fmi2SetFMUstate copied a state in: 0, or -1 after logging why */
    void (*release)(Fmi2cInstance *in); /* fmi2FreeInstance, before the instance is freed */
    /* fmi2SetRealInputDerivatives (NULL: refused, canInterpolateInputs = false) */
    fmi2Status (*set_input_derivatives)(Fmi2cInstance *in, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], const fmi2Real value[]);
} Fmi2cModel;

/* Defined by the wrapper compiled with this layer (one model per shared library). */
extern const Fmi2cModel fmi2c_model;

/* A message to the host's logger (printf-style; fmi2OK messages only when logging is on). */
void fmi2c_log(Fmi2cInstance *in, fmi2Status status, const char *category, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 4, 5)))
#endif
    ;
/* Log "<fn>: <what>" as an error and return fmi2Error. */
fmi2Status fmi2c_fail(Fmi2cInstance *in, const char *fn, const char *what);
/* The FMU's time: t0 + n_steps dt (fixed rate) or the variable-step time. */
double fmi2c_time(const Fmi2cInstance *in);

/* wrapper-side logging: `in` is the wrapper's Instance (its first member is `Fmi2cInstance base`) */
#define FMI2C_LOG_ERROR(in, ...) fmi2c_log(&(in)->base, fmi2Error, "logStatusError", __VA_ARGS__)
#define FMI2C_LOG_WARNING(in, ...) fmi2c_log(&(in)->base, fmi2Warning, "logStatusWarning", __VA_ARGS__)

#endif
