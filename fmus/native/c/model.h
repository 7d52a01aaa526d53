/*
 * model.h -- contract between the generic FMI 2.0 co-simulation glue (fmi2_glue.c)
 * and one native model kind (statespace.c, prony.c, amplifier.c, controller.c).
 *
 * One compiled binary per model KIND serves every FMU of that kind: the variable
 * tables (sizes, causality, variability, start values, names) and every matrix
 * come from resources/model.rcn, read at fmi2Instantiate.  A model file defines
 * exactly the seven model_* callbacks below and nothing else with external
 * linkage; the glue owns the variable arrays, the FMI state machine, the
 * setters/getters and the logging.
 *
 * Rules (enforced by review): C99, -Wall -Wextra -Werror, libc/libm only,
 * allocate ALL memory in model_instantiate (never in model_do_step), report
 * every error through rc_log(inst, fmi2Error, ...) with a one-line reason that
 * names the parameter/array.
 */
#ifndef RC_MODEL_H
#define RC_MODEL_H

#include <stddef.h>
#include <stdint.h>
#include "fmi2Functions.h"

/* Causality / variability codes used in the resource tables (vars.<type>.causality ...). */
enum rc_causality { RC_PARAMETER = 0, RC_CALCULATED_PARAMETER = 1, RC_INPUT = 2,
                    RC_OUTPUT = 3, RC_LOCAL = 4, RC_INDEPENDENT = 5 };
enum rc_variability { RC_CONSTANT = 0, RC_FIXED = 1, RC_TUNABLE = 2,
                      RC_DISCRETE = 3, RC_CONTINUOUS = 4 };

/* FMI state of an instance (FMI 2.0 CS state machine). */
enum rc_state { RC_INSTANTIATED = 1, RC_INIT = 2, RC_STEP = 4, RC_TERMINATED = 8, RC_ERROR = 16 };

/* Element types of a resource array. */
enum rc_dtype { RC_F64 = 1, RC_I64 = 2, RC_UTF8 = 3 };

/* One named array of the resource file (payload points into the loaded file, 8-byte aligned). */
typedef struct {
    const char *name;      /* NUL-terminated copy */
    int dtype;             /* enum rc_dtype */
    size_t count;          /* number of elements (bytes for RC_UTF8, without terminator) */
    const void *data;      /* f64 / i64 elements, or utf-8 bytes followed by a NUL */
} rc_array;

/* Per-type variable table. Variables of one type are stored in a flat array in the order of
 * their value references; `vr[k]` is the FMI value reference of element k (the glue maps vr ->
 * k; the twin's value references are kept, they need not be contiguous per type). */
typedef struct {
    size_t n;
    const int64_t *vr;           /* [n] */
    const int64_t *causality;    /* [n], enum rc_causality */
    const int64_t *variability;  /* [n], enum rc_variability */
    const char **names;          /* [n], for error messages */
} rc_vartable;

typedef struct rc_instance {
    /* host side */
    const char *instance_name;
    const fmi2CallbackFunctions *cb;
    int logging_on;
    int state;                     /* enum rc_state */
    double time;                   /* current communication point [s] */
    double start_time, stop_time;  /* from fmi2SetupExperiment; stop_time = +inf if undefined */

    /* variables: the model reads/writes these arrays directly by index k (see rc_*_index) */
    double *r;          rc_vartable rt;   /* Real, r[k] has value reference rt.vr[k] */
    int *i;             rc_vartable it;   /* Integer (fmi2Integer) */
    int *b;             rc_vartable bt;   /* Boolean (fmi2Boolean, 0/1) */
    char **s;           rc_vartable st;   /* String (NUL-terminated, glue-owned) */

    /* set by the glue whenever an input or parameter is set; the glue calls
     * model_outputs(inst) before a get if it is non-zero, then clears it. */
    int dirty;

    /* resource file */
    size_t n_arrays;
    rc_array *arrays;

    void *model;        /* model private data, allocated in model_instantiate */
    void *glue;         /* glue private data (start values, file buffer); do not touch */
} rc_instance;

/* ---- services of the glue, for models ---- */

/* Log through the host's logger: always for fmi2Error/fmi2Fatal, else only if logging is on.
 * category "logStatusError" / "logStatusWarning" / "logAll" (pythonfmu's categories). printf-style. */
void rc_log(rc_instance *inst, fmi2Status status, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;

/* Resource arrays by name. expected = required element count, or 0 for any (count >= 0).
 * On a missing array, a wrong dtype or a wrong count: logs "resource array 'name' ..." and
 * returns NULL. n_out (may be NULL) receives the count. */
const double  *rc_f64(rc_instance *inst, const char *name, size_t expected, size_t *n_out);
const int64_t *rc_i64(rc_instance *inst, const char *name, size_t expected, size_t *n_out);
const char    *rc_utf8(rc_instance *inst, const char *name);    /* NUL-terminated */
/* Like rc_f64 but missing -> NULL silently (optional arrays). */
const double  *rc_f64_opt(rc_instance *inst, const char *name, size_t *n_out);

/* Index k (into inst->r / i / b / s) of a variable by name, or -1 (logged as an error
 * "no Real variable 'name'" if required != 0). Look names up once, in model_instantiate. */
long rc_real_index(rc_instance *inst, const char *name, int required);
long rc_int_index(rc_instance *inst, const char *name, int required);
long rc_bool_index(rc_instance *inst, const char *name, int required);
long rc_string_index(rc_instance *inst, const char *name, int required);

/* Zeroed allocation (libc calloc; the FMU declares canNotUseMemoryManagementFunctions);
 * only from model_instantiate. rc_free(NULL) is a no-op. */
void *rc_calloc(rc_instance *inst, size_t n, size_t size);
void rc_free(rc_instance *inst, void *p);

/* ---- callbacks each model defines (one model per binary) ---- */

/* fmi2Instantiate, after the variable tables are built and start values applied.
 * Read the resource arrays, check their sizes, allocate all memory, set inst->model. */
fmi2Status model_instantiate(rc_instance *inst);

/* fmi2EnterInitializationMode (parameters and start values may still change after it). */
fmi2Status model_enter_initialization(rc_instance *inst);

/* fmi2ExitInitializationMode: validate parameters (NaN/out of range -> fmi2Error naming the
 * parameter), build derived matrices, set the initial state and the outputs at start_time. */
fmi2Status model_exit_initialization(rc_instance *inst);

/* fmi2DoStep from t over h (> 0). Inputs hold their values over the step (the model may use
 * its own input convention; document it). On return the outputs belong to t + h.
 * No allocation here. */
fmi2Status model_do_step(rc_instance *inst, double t, double h);

/* Recompute the outputs from the state and the current inputs (direct feedthrough), called
 * by the glue before a get when inst->dirty is set (after initialization). */
fmi2Status model_outputs(rc_instance *inst);

/* fmi2Reset: the glue has restored every variable to its start value and state to
 * RC_INSTANTIATED; the model drops its state (no free/alloc needed). */
fmi2Status model_reset(rc_instance *inst);

/* fmi2FreeInstance: release what model_instantiate allocated (inst->model may be NULL if
 * model_instantiate failed halfway). */
void model_free(rc_instance *inst);

#endif /* RC_MODEL_H */
