/* Compiled stepping kernel of the rotorcosim master (orchestrator/master.py).
 *
 * Runs macro steps of a plan that orchestrator/kernel/plan.py builds from a Master: per component the
 * FMI 2.0 function pointers the FMU's shared library exports (fmi2Set*, fmi2DoStep, fmi2Get*), the
 * value-reference arrays and value buffers of its ports, the signal-vector slot of every value with the
 * (factor, offset) pair of its connection (LinearTransformation and unit conversion folded together), its
 * step multiple, and which components step at which macro step (multi-rate schedule, in execution order).
 *
 * It makes exactly the calls and the floating-point operations of Master.step (same order, same values,
 * no fused multiply-add: compile with -ffp-contract=off), so a run gives the Python path's results bit for
 * bit. The Python side keeps every message: on a failure the kernel stops and reports what (status or
 * non-finite value), where (component, function, port type) and when; plan.py turns that into the same
 * exception the Python path raises.
 *
 * No allocation, no libc beyond the clock; every buffer belongs to the caller.
 */

#if !defined(_WIN32) && !defined(_POSIX_C_SOURCE)
#define _POSIX_C_SOURCE 199309L /* clock_gettime under -std=c99 */
#endif

#include <stddef.h>
#include <stdint.h>

#if defined(_WIN32)
#include <windows.h>
#define RC_EXPORT __declspec(dllexport)
#else
#include <time.h>
#define RC_EXPORT __attribute__((visibility("default")))
#endif

/* ABI version: plan.py refuses a library whose rc_kernel_version differs. */
#define RC_KERNEL_VERSION 1

typedef int (*rc_set_real_fn)(void *, const unsigned int *, size_t, const double *);
typedef int (*rc_get_real_fn)(void *, const unsigned int *, size_t, double *);
typedef int (*rc_set_int_fn)(void *, const unsigned int *, size_t, const int *);
typedef int (*rc_get_int_fn)(void *, const unsigned int *, size_t, int *);
typedef int (*rc_do_step_fn)(void *, double, double, int);

enum { RC_REAL = 0, RC_INTEGER = 1, RC_BOOLEAN = 2 };
enum { RC_OK = 0, RC_STATUS = 1, RC_NONFINITE = 2 };
enum { RC_FN_SET = 0, RC_FN_DO_STEP = 1, RC_FN_GET = 2 };

/* One fmi2Set* (input port) or fmi2Get* (output port) call and the copies around it. */
typedef struct {
    void *fn;                 /* fmi2SetReal/Integer/Boolean or fmi2GetReal/Integer/Boolean */
    const unsigned int *vr;   /* [n] value references */
    void *buffer;             /* [n] double (Real) or int (Integer, Boolean) */
    const int64_t *slots;     /* [n] signal slot: source of an input value, destination of an output */
    const double *factor;     /* [n] inputs with transform != 0: value = signal * factor + offset */
    const double *offset;     /* [n] */
    int64_t n;
    int32_t type;             /* RC_REAL, RC_INTEGER, RC_BOOLEAN */
    int32_t transform;        /* Real inputs: 1 = apply factor/offset (as Master._push does), 0 = copy */
} rc_port;

typedef struct {
    void *instance;           /* fmi2Component */
    void *do_step;            /* fmi2DoStep */
    const rc_port *inputs;    /* [n_inputs] */
    const rc_port *outputs;   /* [n_outputs] */
    int64_t n_inputs;
    int64_t n_outputs;
    int64_t multiple;         /* steps every multiple-th macro step, over multiple * h */
} rc_component;

typedef struct {
    const rc_component *components; /* [n_components], in execution order */
    const int32_t *schedule;        /* component indices active at n % period, concatenated */
    const int64_t *schedule_start;  /* [period + 1] offsets into schedule */
    double *signals;                /* the master's signal vector */
    volatile double *crumb;         /* Master.crumb: [rows, call code 3 i + {0 set, 1 doStep, 2 get}, t, -] */
    const int64_t *record_slots;    /* [n_record] */
    const double *record_factor;    /* [n_record] or NULL (identity) */
    const double *record_offset;    /* [n_record] or NULL */
    double t0;                      /* start time [s] */
    double h;                       /* macro step [s] */
    int64_t n_components;
    int64_t period;
    int64_t n_inputs;               /* system inputs: signal slots 0 .. n_inputs - 1 */
    int64_t n_record;
    int32_t gauss_seidel;           /* 0: Jacobi, 1: Gauss-Seidel */
    int32_t reserved;
} rc_plan;

/* What stopped a run (code RC_OK: nothing). */
typedef struct {
    int64_t steps_done;       /* macro steps completed in this call */
    int64_t component;        /* index into components */
    double time;              /* time passed to the failing call's check (Master.step's t or t + h) */
    int32_t code;             /* RC_OK, RC_STATUS, RC_NONFINITE */
    int32_t function;         /* RC_FN_SET, RC_FN_DO_STEP, RC_FN_GET */
    int32_t type;             /* port type of a failing set/get */
    int32_t status;           /* fmi2Status returned */
} rc_report;

static double rc_clock(void) {
#if defined(_WIN32)
    static LARGE_INTEGER freq;
    LARGE_INTEGER now;
    if (!freq.QuadPart) QueryPerformanceFrequency(&freq);
    QueryPerformanceCounter(&now);
    return (double)now.QuadPart / (double)freq.QuadPart;
#else
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
#endif
}

/* Finite test on the bit pattern: independent of the compiler's floating-point mode. */
static int rc_finite(double x) {
    union { double d; uint64_t u; } v;
    v.d = x;
    return (v.u & 0x7ff0000000000000ULL) != 0x7ff0000000000000ULL;
}

static int rc_status_bad(int status) { return status != 0 && status != 1; }

/* Set the inputs of one component. Returns 0, or 1 + the failing port's index with *status set. */
static int64_t rc_push(const rc_component *c, const double *sig, int *status) {
    for (int64_t p = 0; p < c->n_inputs; ++p) {
        const rc_port *port = &c->inputs[p];
        if (port->type == RC_REAL) {
            double *buf = (double *)port->buffer;
            if (port->transform) {
                for (int64_t j = 0; j < port->n; ++j) {
                    double v = sig[port->slots[j]] * port->factor[j];
                    buf[j] = v + port->offset[j];
                }
            } else {
                for (int64_t j = 0; j < port->n; ++j) buf[j] = sig[port->slots[j]];
            }
            *status = ((rc_set_real_fn)port->fn)(c->instance, port->vr, (size_t)port->n, buf);
        } else {
            int *buf = (int *)port->buffer;
            for (int64_t j = 0; j < port->n; ++j) buf[j] = (int)sig[port->slots[j]];
            *status = ((rc_set_int_fn)port->fn)(c->instance, port->vr, (size_t)port->n, buf);
        }
        if (rc_status_bad(*status)) return p + 1;
    }
    return 0;
}

/* Read the outputs of one component into the signal vector; *nonfinite |= a non-finite Real came in.
 * Returns 0, or 1 + the failing port's index with *status set. */
static int64_t rc_pull(const rc_component *c, double *sig, int *nonfinite, int *status) {
    for (int64_t p = 0; p < c->n_outputs; ++p) {
        const rc_port *port = &c->outputs[p];
        if (port->type == RC_REAL) {
            double *buf = (double *)port->buffer;
            *status = ((rc_get_real_fn)port->fn)(c->instance, port->vr, (size_t)port->n, buf);
            if (rc_status_bad(*status)) return p + 1;
            for (int64_t j = 0; j < port->n; ++j) {
                double v = buf[j];
                *nonfinite |= !rc_finite(v);
                sig[port->slots[j]] = v;
            }
        } else {
            int *buf = (int *)port->buffer;
            *status = ((rc_get_int_fn)port->fn)(c->instance, port->vr, (size_t)port->n, buf);
            if (rc_status_bad(*status)) return p + 1;
            for (int64_t j = 0; j < port->n; ++j) sig[port->slots[j]] = (double)buf[j];
        }
    }
    return 0;
}

static int rc_fail(rc_report *r, int64_t done, int64_t comp, int function, int type, int status, double t) {
    r->steps_done = done;
    r->component = comp;
    r->time = t;
    r->code = RC_STATUS;
    r->function = function;
    r->type = type;
    r->status = status;
    return RC_STATUS;
}

static int rc_set_inputs(double *sig, const double *row, int64_t n) {
    int bad = 0;
    for (int64_t j = 0; j < n; ++j) {
        bad |= !rc_finite(row[j]);
        sig[j] = row[j];
    }
    return bad;
}

/* Run macro steps n0 .. n0 + n_steps - 1.
 *
 * inputs: NULL (hold the system inputs) or [n_steps][n_inputs], row j = the system inputs at t_{n0+j+1}.
 * record: NULL or [n_steps][n_record], row j = the recorded values after step n0 + j.
 * do_step_time: [n_components] doStep wall time, accumulated [s].
 * Returns report->code; report->steps_done steps were completed (a failing step does not count).
 */
RC_EXPORT int rc_run(const rc_plan *p, int64_t n0, int64_t n_steps, const double *inputs, double *record,
                     double *do_step_time, rc_report *report) {
    double *sig = p->signals;
    const double h = p->h;
    report->code = RC_OK;
    report->steps_done = 0;
    for (int64_t s = 0; s < n_steps; ++s) {
        const int64_t n = n0 + s;
        const double t = p->t0 + (double)n * h;
        const double t_end = t + h;
        const int64_t m = n % p->period;
        const int32_t *active = p->schedule + p->schedule_start[m];
        const int64_t n_active = p->schedule_start[m + 1] - p->schedule_start[m];
        const double *row = inputs ? inputs + s * p->n_inputs : NULL;
        int nonfinite = 0, status = 0;
        int64_t bad;
        volatile double *crumb = p->crumb;
        crumb[2] = t;
        if (!p->gauss_seidel) {
            for (int64_t a = 0; a < n_active; ++a) {
                const rc_component *c = &p->components[active[a]];
                crumb[1] = 3.0 * (double)active[a];
                if ((bad = rc_push(c, sig, &status)))
                    return rc_fail(report, s, active[a], RC_FN_SET, c->inputs[bad - 1].type, status, t);
            }
            if (row) nonfinite |= rc_set_inputs(sig, row, p->n_inputs);
            for (int64_t a = 0; a < n_active; ++a) {
                const rc_component *c = &p->components[active[a]];
                crumb[1] = 3.0 * (double)active[a] + 1.0;
                double c0 = rc_clock();
                status = ((rc_do_step_fn)c->do_step)(c->instance, t, (double)c->multiple * h, 1);
                do_step_time[active[a]] += rc_clock() - c0;
                if (rc_status_bad(status)) return rc_fail(report, s, active[a], RC_FN_DO_STEP, 0, status, t);
            }
            for (int64_t a = 0; a < n_active; ++a) {
                const rc_component *c = &p->components[active[a]];
                crumb[1] = 3.0 * (double)active[a] + 2.0;
                if ((bad = rc_pull(c, sig, &nonfinite, &status)))
                    return rc_fail(report, s, active[a], RC_FN_GET, c->outputs[bad - 1].type, status, t_end);
            }
        } else {
            if (row) nonfinite |= rc_set_inputs(sig, row, p->n_inputs);
            for (int64_t a = 0; a < n_active; ++a) {
                const rc_component *c = &p->components[active[a]];
                const double i3 = 3.0 * (double)active[a];
                crumb[1] = i3;
                if ((bad = rc_push(c, sig, &status)))
                    return rc_fail(report, s, active[a], RC_FN_SET, c->inputs[bad - 1].type, status, t);
                crumb[1] = i3 + 1.0;
                double c0 = rc_clock();
                status = ((rc_do_step_fn)c->do_step)(c->instance, t, (double)c->multiple * h, 1);
                do_step_time[active[a]] += rc_clock() - c0;
                if (rc_status_bad(status)) return rc_fail(report, s, active[a], RC_FN_DO_STEP, 0, status, t);
                crumb[1] = i3 + 2.0;
                if ((bad = rc_pull(c, sig, &nonfinite, &status)))
                    return rc_fail(report, s, active[a], RC_FN_GET, c->outputs[bad - 1].type, status, t_end);
            }
        }
        if (nonfinite) {
            /* Master.step checks after the whole step: the Python side names the first bad slot. */
            report->steps_done = s;
            report->time = t_end;
            report->code = RC_NONFINITE;
            return RC_NONFINITE;
        }
        if (record) {
            double *out = record + s * p->n_record;
            for (int64_t j = 0; j < p->n_record; ++j) out[j] = sig[p->record_slots[j]];
            if (p->record_factor) {
                for (int64_t j = 0; j < p->n_record; ++j) out[j] *= p->record_factor[j];
                for (int64_t j = 0; j < p->n_record; ++j) out[j] += p->record_offset[j];
            }
            crumb[0] = (double)(n + 1); /* rows 0 .. n + 1 are whole: an isolated run's parent keeps them */
        }
    }
    report->steps_done = n_steps;
    return RC_OK;
}

RC_EXPORT int rc_kernel_version(void) { return RC_KERNEL_VERSION; }
