/* A periodic discrete state space stepped in C: the compiled monolithic limit of orchestrator/bench.py.
 *
 *   y_n = C_j x_n + D_j u_n,   x_{n+1} = A_j x_n + B_j u_n,   j = n mod n_phases
 *
 * (orchestrator.linear_system.PeriodicSystem.simulate, in the same order). Dense row-major matrices,
 * phase after phase: A [n_phases][nx][nx], B [n_phases][nx][nu], C [n_phases][ny][nx], D [n_phases][ny][nu].
 * This is what a hand-written monolithic loop of the same closed loop costs without any co-simulation:
 * the floor against which the co-simulation kernel (kernel.c) is compared.
 */

#include <stddef.h>
#include <stdint.h>

#if defined(_WIN32)
#define RC_EXPORT __declspec(dllexport)
#else
#define RC_EXPORT __attribute__((visibility("default")))
#endif

/* x [nx] (in: initial state, out: final state), u [n_steps][nu], y [n_steps][ny], work [nx]. */
RC_EXPORT void rc_state_space_run(int64_t nx, int64_t nu, int64_t ny, int64_t n_phases, const double *A,
                                  const double *B, const double *C, const double *D, int64_t n_steps,
                                  double *x, const double *u, double *y, double *work) {
    for (int64_t n = 0; n < n_steps; ++n) {
        const int64_t j = n % n_phases;
        const double *Aj = A + j * nx * nx, *Bj = B + j * nx * nu;
        const double *Cj = C + j * ny * nx, *Dj = D + j * ny * nu;
        const double *un = u + n * nu;
        double *yn = y + n * ny;
        for (int64_t r = 0; r < ny; ++r) {
            double acc = 0.0;
            for (int64_t c = 0; c < nx; ++c) acc += Cj[r * nx + c] * x[c];
            for (int64_t c = 0; c < nu; ++c) acc += Dj[r * nu + c] * un[c];
            yn[r] = acc;
        }
        for (int64_t r = 0; r < nx; ++r) {
            double acc = 0.0;
            for (int64_t c = 0; c < nx; ++c) acc += Aj[r * nx + c] * x[c];
            for (int64_t c = 0; c < nu; ++c) acc += Bj[r * nu + c] * un[c];
            work[r] = acc;
        }
        for (int64_t r = 0; r < nx; ++r) x[r] = work[r];
    }
}
