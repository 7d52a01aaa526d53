/* Test probe: exposes statespace.c's matrix exponential to ctypes (tests/native/test_native_rotor.py). */
#include "../../fmus/native/c/statespace.c"

__attribute__((visibility("default"))) int probe_expm(int n, double *A, double *E) {
    static double work[9][64 * 64];
    static int piv[64];
    double *w[7];
    int k;
    if (n > 64) return -2;
    for (k = 0; k < 7; k++) w[k] = work[k];
    return expm((size_t)n, A, E, w, piv);
}
