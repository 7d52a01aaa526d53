/*
 * host.c -- a minimal FMI 2.0 co-simulation host with no Python: dlopen + the fmi2 calls.
 *
 * usage: host [-n] LIB RESOURCE_URI GUID N_STEPS H IN_VR OUT_VR [OUT_VR ...]
 * (-n: a nonlinear model, skip only the doubled-input check)
 * Runs instance A (instantiate, setup, init, N steps with input 10 sin(0.05 k) on IN_VR, terminate,
 * free), re-instantiates B and checks it reproduces A, runs C and D at once (D driven by twice the
 * input: outputs exactly twice C's for a linear model from rest), resets C and re-runs it (must
 * reproduce A). Prints "RESULT" and A's final outputs (%.17g). Exit 0 on success, >0 naming the check.
 */
#include <dlfcn.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#define MAXOUT 64

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    (void)env;
    fprintf(stderr, "[%s] %s (status %d): %s\n", category, name, (int)status, message);
}

static fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};

static fmi2InstantiateTYPE *instantiate;
static fmi2SetupExperimentTYPE *setup;
static fmi2EnterInitializationModeTYPE *enter_init;
static fmi2ExitInitializationModeTYPE *exit_init;
static fmi2SetRealTYPE *set_real;
static fmi2GetRealTYPE *get_real;
static fmi2DoStepTYPE *do_step;
static fmi2TerminateTYPE *terminate;
static fmi2ResetTYPE *reset;
static fmi2FreeInstanceTYPE *free_instance;

static const char *uri, *guid;
static int n_steps, n_out;
static double h;
static fmi2ValueReference in_vr, out_vr[MAXOUT];

static fmi2Component make(const char *name) {
    fmi2Component c = instantiate(name, fmi2CoSimulation, guid, uri, &callbacks, fmi2False, fmi2False);
    if (c == NULL) {
        fprintf(stderr, "fmi2Instantiate failed\n");
        exit(10);
    }
    return c;
}

static void init(fmi2Component c) {
    if (setup(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) != fmi2OK || enter_init(c) != fmi2OK ||
        exit_init(c) != fmi2OK) {
        fprintf(stderr, "initialization failed\n");
        exit(11);
    }
}

/* One step of instance c with input gain g at step k; outputs into y. */
static void step(fmi2Component c, int k, double g, double *y) {
    double u = g * 10.0 * sin(0.05 * k);
    if (set_real(c, &in_vr, 1, &u) != fmi2OK || do_step(c, k * h, h, fmi2True) != fmi2OK ||
        get_real(c, out_vr, (size_t)n_out, y) != fmi2OK) {
        fprintf(stderr, "step %d failed\n", k);
        exit(12);
    }
}

static void run(fmi2Component c, double *y) {
    int k;
    init(c);
    for (k = 0; k < n_steps; k++) step(c, k, 1.0, y);
}

static int same(const double *a, const double *b) {
    int k;
    for (k = 0; k < n_out; k++)
        if (a[k] != b[k]) return 0;
    return 1;
}

#define SYM(var, name)                                              \
    if ((*(void **)&var = dlsym(lib, name)) == NULL) {              \
        fprintf(stderr, "missing symbol %s\n", name);               \
        return 2;                                                   \
    }

int main(int argc, char **argv) {
    void *lib;
    double ya[MAXOUT], yb[MAXOUT], yc[MAXOUT], yd[MAXOUT];
    fmi2Component a, b, c, d;
    int k, nonlinear = argc > 1 && strcmp(argv[1], "-n") == 0;
    argc -= nonlinear;
    argv += nonlinear;
    if (argc < 8 || argc - 7 > MAXOUT) {
        fprintf(stderr, "usage: host [-n] LIB RESOURCE_URI GUID N_STEPS H IN_VR OUT_VR...\n");
        return 1;
    }
    uri = argv[2];
    guid = argv[3];
    n_steps = atoi(argv[4]);
    h = atof(argv[5]);
    in_vr = (fmi2ValueReference)atoi(argv[6]);
    n_out = argc - 7;
    for (k = 0; k < n_out; k++) out_vr[k] = (fmi2ValueReference)atoi(argv[7 + k]);
    if ((lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL)) == NULL) {
        fprintf(stderr, "dlopen: %s\n", dlerror());
        return 2;
    }
    SYM(instantiate, "fmi2Instantiate");
    SYM(setup, "fmi2SetupExperiment");
    SYM(enter_init, "fmi2EnterInitializationMode");
    SYM(exit_init, "fmi2ExitInitializationMode");
    SYM(set_real, "fmi2SetReal");
    SYM(get_real, "fmi2GetReal");
    SYM(do_step, "fmi2DoStep");
    SYM(terminate, "fmi2Terminate");
    SYM(reset, "fmi2Reset");
    SYM(free_instance, "fmi2FreeInstance");

    a = make("A");
    run(a, ya);
    if (terminate(a) != fmi2OK) return 13;
    free_instance(a);

    b = make("B"); /* re-instantiate after free */
    run(b, yb);
    if (!same(ya, yb)) return 3;

    c = make("C"); /* two more instances alive at once (three with B) */
    d = make("D");
    init(c);
    init(d);
    for (k = 0; k < n_steps; k++) {
        step(c, k, 1.0, yc);
        step(d, k, 2.0, yd);
    }
    for (k = 0; k < n_out && !nonlinear; k++)
        if (yd[k] != 2.0 * yc[k]) return 4;
    if (!same(yc, ya)) return 4;

    if (reset(c) != fmi2OK) return 14; /* reset and re-run */
    run(c, yc);
    if (!same(yc, ya)) return 5;

    terminate(b);
    terminate(c);
    terminate(d);
    free_instance(b);
    free_instance(c);
    free_instance(d);
    dlclose(lib);
    printf("RESULT");
    for (k = 0; k < n_out; k++) printf(" %.17g", ya[k]);
    printf("\n");
    return 0;
}
