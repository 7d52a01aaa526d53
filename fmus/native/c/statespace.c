/*
 * statespace.c -- native rotor: x' = (A0 + speed A1) x + B u, y = C x + D u, exact zero-order hold
 * over each communication step (the model fmus/rotor/slave.py executes, without the moving base).
 *
 * Everything numeric comes from resources/model.rcn (written by fmus/native/rotor.py):
 *   ss.dims [n, m, p]; A0, A1 (n x n), B (n x m), C (p x n), D (p x m), row-major;
 *   in.kind [m]  0: force u_j = main + ext   1: frame translation u_j = a - (g - g0)   2: direct
 *   in.speed [1] Real index of speed; in.idx [3m] Real indices (main, ext or -1, -) / (a, g, g0) / (v, -, -)
 *   out.idx [p]  Real index of each output
 *   x0.idx [nd], x0.P (n x nd): initial state x = P x0 (minimum norm, zero velocity outputs)
 *   base.idx [12] (ax ay az wx wy wz alphax alphay alphaz gx gy gz), base.limit [12], base.g0 [3],
 *   base.rotation [1] (1: the model has moving-base rotation terms: refused natively)
 *   mod.modal [2] (n/2 if modal form else 0, Real index of modal_damping_scale or -1)
 *   mod.mass [3k] (Real index of added_mass.<st>, input column, velocity output row)
 *   mod.ped  per force station: mass, frequency, damping indices, n_axes, then per axis:
 *            input column, n_rows, n_rows x (output row, 0 = displacement | 1 = velocity)
 * The modifications are the algebra of fmus/rotor/modifications.py, applied at initialization.
 *
 * ZOH: (Ad, Bd) from the exponential of the Van Loan block [[A, B], [0, 0]] h (scaling and squaring,
 * Pade degree 3..13, Al-Mohy and Higham 2009), cached per (speed, h) in CACHE slots.
 */
#include <math.h>
#include <string.h>

#include "model.h"

#define CACHE 8
#define NBASE 12

typedef struct {
    double speed, h;
    int valid;
    double *Ad, *Bd; /* nmax x nmax, nmax x m */
} zoh_entry;

typedef struct {
    size_t n0, m, p, nmax, n; /* nominal states, inputs, outputs, capacity, current states */
    const double *A0n, *A1n, *Bn, *Cn, *D;
    const int64_t *in_kind, *in_idx, *out_idx, *x0_idx, *base_idx, *base_limit, *base_g0;
    const double *x0_P;
    size_t nd;
    int rotation;
    const int64_t *modal, *mass, *ped;
    size_t n_mass, n_ped;
    /* current (modified) model, row-major with leading dimension nmax */
    double *A0, *A1, *B, *C;
    double *x, *xn, *u, *y;
    zoh_entry cache[CACHE];
    int next_slot;
    /* expm workspace, (nmax + m)^2 each */
    double *w[9]; /* expm: w[0..6] work, w[7] the block matrix, w[8] its exponential */
    int *piv;
    long speed_idx;
    int built;
} rotor;

/* ------------------------------------------------------------------ dense helpers (ld = leading dim) */

static void matmul(size_t N, const double *a, const double *b, double *c) {
    size_t i, j, k;
    for (i = 0; i < N; i++) {
        double *ci = c + i * N;
        for (j = 0; j < N; j++) ci[j] = 0.0;
        for (k = 0; k < N; k++) {
            double aik = a[i * N + k];
            const double *bk = b + k * N;
            if (aik == 0.0) continue;
            for (j = 0; j < N; j++) ci[j] += aik * bk[j];
        }
    }
}

static double norm1(size_t N, const double *a) {
    double best = 0.0;
    size_t i, j;
    for (j = 0; j < N; j++) {
        double s = 0.0;
        for (i = 0; i < N; i++) s += fabs(a[i * N + j]);
        if (s > best) best = s;
    }
    return best;
}

/* Solve P X = Q in place (Q <- X) by LU with partial pivoting; P is overwritten. 0 = ok. */
static int solve(size_t N, double *P, double *Q, int *piv) {
    size_t i, j, k;
    for (k = 0; k < N; k++) {
        size_t best = k;
        double bv = fabs(P[k * N + k]);
        for (i = k + 1; i < N; i++)
            if (fabs(P[i * N + k]) > bv) {
                bv = fabs(P[i * N + k]);
                best = i;
            }
        if (bv == 0.0) return -1;
        piv[k] = (int)best;
        if (best != k) {
            for (j = 0; j < N; j++) {
                double t = P[k * N + j];
                P[k * N + j] = P[best * N + j];
                P[best * N + j] = t;
                t = Q[k * N + j];
                Q[k * N + j] = Q[best * N + j];
                Q[best * N + j] = t;
            }
        }
        for (i = k + 1; i < N; i++) {
            double f = P[i * N + k] / P[k * N + k];
            if (f == 0.0) continue;
            P[i * N + k] = f;
            for (j = k + 1; j < N; j++) P[i * N + j] -= f * P[k * N + j];
            for (j = 0; j < N; j++) Q[i * N + j] -= f * Q[k * N + j];
        }
    }
    for (k = N; k-- > 0;) {
        for (j = 0; j < N; j++) {
            double s = Q[k * N + j];
            for (i = k + 1; i < N; i++) s -= P[k * N + i] * Q[i * N + j];
            Q[k * N + j] = s / P[k * N + k];
        }
    }
    return 0;
}

/* ||abs(A)^p||_1 exactly, by p products of the row vector 1^T with abs(A) (O(p N^2)). v, t: N each. */
static double abs_power_norm1(size_t N, const double *A, int p, double *v, double *t) {
    size_t i, j;
    int q;
    double best = 0.0;
    for (j = 0; j < N; j++) v[j] = 1.0;
    for (q = 0; q < p; q++) {
        for (j = 0; j < N; j++) t[j] = 0.0;
        for (i = 0; i < N; i++)
            for (j = 0; j < N; j++) t[j] += v[i] * fabs(A[i * N + j]);
        memcpy(v, t, N * sizeof(double));
    }
    for (j = 0; j < N; j++)
        if (v[j] > best) best = v[j];
    return best;
}

/* Extra squarings needed so that the Pade [m/m] backward error of A (scaled by 2^-s) stays below
 * the unit roundoff (Al-Mohy and Higham 2009, eq. (5.1)): max(ceil(log2(alpha/u)/(2m)), 0) with
 * alpha = |c_{2m+1}| ||abs(A)^(2m+1)||_1 / ||A||_1, c_{2m+1} = (m!)^2 / ((2m)! (2m+1)!). */
static int ell(size_t N, const double *A, double scale, int m, double *v, double *t) {
    double nA = norm1(N, A) * scale, nP, alpha, val;
    double c = 2.0 * lgamma((double)m + 1.0) - lgamma(2.0 * m + 1.0) - lgamma(2.0 * m + 2.0); /* log c */
    if (nA == 0.0) return 0;
    nP = abs_power_norm1(N, A, 2 * m + 1, v, t) * pow(scale, 2 * m + 1);
    if (nP == 0.0) return 0;
    alpha = exp(c) * nP / nA;
    val = ceil(log2(alpha / 1.1102230246251565e-16) / (2.0 * m));
    return val > 0.0 ? (int)val : 0;
}

/* E = exp(A) for N x N A (A is overwritten). w: 7 work arrays of N*N. Scaling and squaring with
 * Pade approximants (Al-Mohy and Higham 2009, Algorithm 3.1: degree and scaling chosen from
 * ||A^k||^(1/k), which is what keeps badly scaled matrices such as the Van Loan block of a stiff
 * rotor accurate; here the norms are exact, not estimated). Returns 0, or -1 for a non-finite
 * input or a singular Pade denominator. */
static int expm(size_t N, double *A, double *E, double **w, int *piv) {
    static const double theta[5] = {1.495585217958292e-2, 2.539398330063230e-1, 9.504178996162932e-1,
                                    2.097847961257068e0, 5.371920351148152e0};
    static const double b3[] = {120., 60., 12., 1.};
    static const double b5[] = {30240., 15120., 3360., 420., 30., 1.};
    static const double b7[] = {17297280., 8648640., 1995840., 277200., 25200., 1512., 56., 1.};
    static const double b9[] = {17643225600., 8821612800., 2075673600., 302702400., 30270240.,
                                2162160., 110880., 3960., 90., 1.};
    static const double b13[] = {64764752532480000., 32382376266240000., 7771770303897600.,
                                 1187353796428800., 129060195264000., 10559470521600.,
                                 670442572800., 33522128640., 1323241920., 40840800., 960960.,
                                 16380., 182., 1.};
    double *A2 = w[0], *A4 = w[1], *A6 = w[2], *U = w[3], *V = w[4], *T = w[5], *P = w[6];
    double *v = P, *t = P + N; /* vectors for ell (P is free until the solve) */
    size_t NN = N * N, k;
    double d4, d6, d8, d10, eta1, eta3, eta5;
    int s = 0, m = 13, i;
    const double *b = b13;
    for (k = 0; k < NN; k++)
        if (!isfinite(A[k])) return -1;
    matmul(N, A, A, A2);
    matmul(N, A2, A2, A4);
    matmul(N, A4, A2, A6);
    d4 = pow(norm1(N, A4), 0.25);
    d6 = pow(norm1(N, A6), 1.0 / 6.0);
    eta1 = d4 > d6 ? d4 : d6;
    if (eta1 <= theta[0] && ell(N, A, 1.0, 3, v, t) == 0) {
        m = 3; b = b3;
    } else if (eta1 <= theta[1] && ell(N, A, 1.0, 5, v, t) == 0) {
        m = 5; b = b5;
    } else {
        matmul(N, A4, A4, T);
        d8 = pow(norm1(N, T), 0.125);
        eta3 = d6 > d8 ? d6 : d8;
        if (eta3 <= theta[2] && ell(N, A, 1.0, 7, v, t) == 0) {
            m = 7; b = b7;
        } else if (eta3 <= theta[3] && ell(N, A, 1.0, 9, v, t) == 0) {
            m = 9; b = b9;
        } else {
            double sc;
            matmul(N, A4, A6, T);
            d10 = pow(norm1(N, T), 0.1);
            eta5 = d8 > d10 ? d8 : d10;
            if (eta3 < eta5) eta5 = eta3;
            s = eta5 > theta[4] ? (int)ceil(log2(eta5 / theta[4])) : 0;
            if (s < 0) s = 0;
            s += ell(N, A, ldexp(1.0, -s), 13, v, t);
            if (s > 1000) return -1;
            sc = ldexp(1.0, -s);
            for (k = 0; k < NN; k++) {
                A[k] *= sc;
                A2[k] *= sc * sc;
                A4[k] *= sc * sc * sc * sc;
                A6[k] *= sc * sc * sc * sc * sc * sc;
            }
        }
    }
    if (m == 13) {
        for (k = 0; k < NN; k++) T[k] = b[13] * A6[k] + b[11] * A4[k] + b[9] * A2[k];
        matmul(N, A6, T, U);
        for (k = 0; k < NN; k++) U[k] += b[7] * A6[k] + b[5] * A4[k] + b[3] * A2[k];
        for (k = 0; k < N; k++) U[k * N + k] += b[1];
        memcpy(T, U, NN * sizeof(double));
        matmul(N, A, T, U);
        for (k = 0; k < NN; k++) T[k] = b[12] * A6[k] + b[10] * A4[k] + b[8] * A2[k];
        matmul(N, A6, T, V);
        for (k = 0; k < NN; k++) V[k] += b[6] * A6[k] + b[4] * A4[k] + b[2] * A2[k];
        for (k = 0; k < N; k++) V[k * N + k] += b[0];
    } else {
        /* U = A sum_{j odd} b_j A^(j-1), V = sum_{j even} b_j A^j, with A^2, A^4, A^6 */
        const double *pw[4] = {NULL, A2, A4, A6};
        int j;
        memset(T, 0, NN * sizeof(double));
        memset(V, 0, NN * sizeof(double));
        for (k = 0; k < N; k++) {
            T[k * N + k] = b[1];
            V[k * N + k] = b[0];
        }
        for (j = 2; j <= m - 1 && j <= 6; j += 2)
            for (k = 0; k < NN; k++) {
                T[k] += b[j + 1] * pw[j / 2][k];
                V[k] += b[j] * pw[j / 2][k];
            }
        if (m == 9) { /* the A^8 term */
            matmul(N, A4, A4, P);
            for (k = 0; k < NN; k++) {
                T[k] += b[9] * P[k];
                V[k] += b[8] * P[k];
            }
        }
        matmul(N, A, T, U);
    }
    /* (V - U) E = (V + U) */
    for (k = 0; k < NN; k++) {
        P[k] = V[k] - U[k];
        E[k] = V[k] + U[k];
    }
    if (solve(N, P, E, piv) != 0) return -1;
    for (i = 0; i < s; i++) {
        matmul(N, E, E, T);
        memcpy(E, T, NN * sizeof(double));
    }
    return 0;
}

/* ------------------------------------------------------------------ model */

#define R(inst) ((rotor *)(inst)->model)

fmi2Status model_instantiate(rc_instance *inst) {
    rotor *r;
    const int64_t *dims;
    size_t k, n, m, p, N, extra = 0, pos;
    if ((dims = rc_i64(inst, "ss.dims", 3, NULL)) == NULL) return fmi2Error;
    if (dims[0] <= 0 || dims[1] < 0 || dims[2] <= 0 || dims[0] > 100000 || dims[1] > 100000 || dims[2] > 100000) {
        rc_log(inst, fmi2Error, "resource array 'ss.dims' is invalid");
        return fmi2Error;
    }
    if ((r = (rotor *)rc_calloc(inst, 1, sizeof(rotor))) == NULL) return fmi2Error;
    inst->model = r;
    n = r->n0 = r->n = (size_t)dims[0];
    m = r->m = (size_t)dims[1];
    p = r->p = (size_t)dims[2];
    if (!(r->A0n = rc_f64(inst, "A0", n * n, NULL)) || !(r->A1n = rc_f64(inst, "A1", n * n, NULL)) ||
        !(r->Bn = rc_f64(inst, "B", n * m, NULL)) || !(r->Cn = rc_f64(inst, "C", p * n, NULL)) ||
        !(r->D = rc_f64(inst, "D", p * m, NULL)) || !(r->in_kind = rc_i64(inst, "in.kind", m, NULL)) ||
        !(r->in_idx = rc_i64(inst, "in.idx", 3 * m, NULL)) || !(r->out_idx = rc_i64(inst, "out.idx", p, NULL)) ||
        !(r->x0_idx = rc_i64(inst, "x0.idx", 0, &r->nd)) || !(r->x0_P = rc_f64(inst, "x0.P", n * r->nd, NULL)) ||
        !(r->base_idx = rc_i64(inst, "base.idx", NBASE, NULL)) ||
        !(r->base_limit = rc_i64(inst, "base.limit", NBASE, NULL)) ||
        !(r->base_g0 = rc_i64(inst, "base.g0", 3, NULL)) || !(r->modal = rc_i64(inst, "mod.modal", 2, NULL)) ||
        !(r->mass = rc_i64(inst, "mod.mass", 0, &r->n_mass)) || !(r->ped = rc_i64(inst, "mod.ped", 0, &r->n_ped)))
        return fmi2Error;
    {
        const int64_t *rot = rc_i64(inst, "base.rotation", 1, NULL), *sp = rc_i64(inst, "in.speed", 1, NULL);
        if (rot == NULL || sp == NULL) return fmi2Error;
        r->rotation = rot[0] != 0;
        r->speed_idx = (long)sp[0];
    }
    if (r->n_mass % 3 != 0) {
        rc_log(inst, fmi2Error, "resource array 'mod.mass' has %zu elements, expected a multiple of 3", r->n_mass);
        return fmi2Error;
    }
    /* every Real index must exist */
#define CHECK_IDX(v, allow_neg, what)                                                                \
    if ((v) >= (int64_t)inst->rt.n || (v) < ((allow_neg) ? -1 : 0)) {                                \
        rc_log(inst, fmi2Error, "resource array '%s' has a variable index out of range", what);     \
        return fmi2Error;                                                                            \
    }
    for (k = 0; k < 3 * m; k++) CHECK_IDX(r->in_idx[k], 1, "in.idx");
    for (k = 0; k < m; k++)
        if (r->in_kind[k] < 0 || r->in_kind[k] > 2) {
            rc_log(inst, fmi2Error, "resource array 'in.kind' is invalid");
            return fmi2Error;
        }
    for (k = 0; k < p; k++) CHECK_IDX(r->out_idx[k], 0, "out.idx");
    for (k = 0; k < r->nd; k++) CHECK_IDX(r->x0_idx[k], 0, "x0.idx");
    for (k = 0; k < NBASE; k++) {
        CHECK_IDX(r->base_idx[k], 0, "base.idx");
        CHECK_IDX(r->base_limit[k], 0, "base.limit");
    }
    for (k = 0; k < 3; k++) CHECK_IDX(r->base_g0[k], 0, "base.g0");
    CHECK_IDX(r->speed_idx, 0, "in.speed");
    CHECK_IDX(r->modal[1], 1, "mod.modal");
    for (k = 0; k < r->n_mass; k += 3) {
        CHECK_IDX(r->mass[k], 0, "mod.mass");
        if (r->mass[k + 1] < 0 || (size_t)r->mass[k + 1] >= m || r->mass[k + 2] < 0 || (size_t)r->mass[k + 2] >= p) {
            rc_log(inst, fmi2Error, "resource array 'mod.mass' is invalid");
            return fmi2Error;
        }
    }
    /* walk mod.ped once: bounds, and the number of states pedestals can add */
    for (pos = 0; pos < r->n_ped;) {
        int64_t axes, a;
        if (pos + 4 > r->n_ped) goto bad_ped;
        CHECK_IDX(r->ped[pos], 0, "mod.ped");
        CHECK_IDX(r->ped[pos + 1], 0, "mod.ped");
        CHECK_IDX(r->ped[pos + 2], 0, "mod.ped");
        axes = r->ped[pos + 3];
        pos += 4;
        if (axes < 0 || axes > 2) goto bad_ped;
        for (a = 0; a < axes; a++) {
            int64_t rows, q;
            if (pos + 2 > r->n_ped) goto bad_ped;
            if (r->ped[pos] < 0 || (size_t)r->ped[pos] >= m) goto bad_ped;
            rows = r->ped[pos + 1];
            pos += 2;
            if (rows < 0 || pos + 2 * (size_t)rows > r->n_ped) goto bad_ped;
            for (q = 0; q < rows; q++)
                if (r->ped[pos + 2 * q] < 0 || (size_t)r->ped[pos + 2 * q] >= p || r->ped[pos + 2 * q + 1] < 0 ||
                    r->ped[pos + 2 * q + 1] > 1)
                    goto bad_ped;
            pos += 2 * (size_t)rows;
            extra += 2;
        }
    }
    if (r->modal[0] < 0 || 2 * (size_t)r->modal[0] > n) {
        rc_log(inst, fmi2Error, "resource array 'mod.modal' is invalid");
        return fmi2Error;
    }
    r->nmax = n + extra;
    n = r->nmax;
    N = n + m;
    if (!(r->A0 = rc_calloc(inst, n * n, sizeof(double))) || !(r->A1 = rc_calloc(inst, n * n, sizeof(double))) ||
        !(r->B = rc_calloc(inst, n * (m ? m : 1), sizeof(double))) || !(r->C = rc_calloc(inst, p * n, sizeof(double))) ||
        !(r->x = rc_calloc(inst, n, sizeof(double))) || !(r->xn = rc_calloc(inst, n, sizeof(double))) ||
        !(r->u = rc_calloc(inst, m ? m : 1, sizeof(double))) || !(r->y = rc_calloc(inst, p, sizeof(double))) ||
        !(r->piv = rc_calloc(inst, N, sizeof(int))))
        return fmi2Error;
    for (k = 0; k < 9; k++)
        if (!(r->w[k] = rc_calloc(inst, N * N, sizeof(double)))) return fmi2Error;
    for (k = 0; k < CACHE; k++)
        if (!(r->cache[k].Ad = rc_calloc(inst, n * n, sizeof(double))) ||
            !(r->cache[k].Bd = rc_calloc(inst, n * (m ? m : 1), sizeof(double))))
            return fmi2Error;
    return fmi2OK;
bad_ped:
    rc_log(inst, fmi2Error, "resource array 'mod.ped' is invalid");
    return fmi2Error;
#undef CHECK_IDX
}

/* Assemble the model inputs u from the FMU variables. */
static void gather_inputs(rc_instance *inst, rotor *r) {
    size_t j;
    const double *v = inst->r;
    for (j = 0; j < r->m; j++) {
        const int64_t *ix = r->in_idx + 3 * j;
        switch (r->in_kind[j]) {
        case 0: r->u[j] = v[ix[0]] + (ix[1] >= 0 ? v[ix[1]] : 0.0); break;
        case 1: r->u[j] = v[ix[0]] - (v[ix[1]] - v[ix[2]]); break;
        default: r->u[j] = v[ix[0]]; break;
        }
    }
}

static int param_ok(rc_instance *inst, long k) {
    if (!isfinite(inst->r[k])) {
        rc_log(inst, fmi2Error, "parameter %s = %g is not finite", inst->rt.names[k], inst->r[k]);
        return 0;
    }
    return 1;
}

/* The modified model (fmus/rotor/modifications.py:apply_modifications) into r->A0, A1, B, C. */
static fmi2Status build_model(rc_instance *inst, rotor *r) {
    size_t n0 = r->n0, m = r->m, p = r->p, L = r->nmax, n, i, j, k, pos;
    double *A0 = r->A0, *A1 = r->A1, *B = r->B, *C = r->C;
    memset(A0, 0, L * L * sizeof(double));
    memset(A1, 0, L * L * sizeof(double));
    memset(B, 0, L * m * sizeof(double));
    memset(C, 0, p * L * sizeof(double));
    for (i = 0; i < n0; i++) {
        memcpy(A0 + i * L, r->A0n + i * n0, n0 * sizeof(double));
        memcpy(A1 + i * L, r->A1n + i * n0, n0 * sizeof(double));
        memcpy(B + i * m, r->Bn + i * m, m * sizeof(double));
    }
    for (i = 0; i < p; i++) memcpy(C + i * L, r->Cn + i * n0, n0 * sizeof(double));
    n = n0;
    /* modal damping scale: A0[h:, h:] *= factor */
    if (r->modal[1] >= 0) {
        double f = inst->r[r->modal[1]];
        size_t h = (size_t)r->modal[0];
        if (!param_ok(inst, r->modal[1])) return fmi2Error;
        if (f != 1.0)
            for (i = h; i < n0; i++)
                for (j = h; j < n0; j++) A0[i * L + j] *= f;
    }
    /* point masses: (I + mass b c^T) x' = ..., M^-1 = I - mass b c^T / (1 + mass c.b) */
    for (k = 0; k < r->n_mass; k += 3) {
        long par = (long)r->mass[k];
        size_t col = (size_t)r->mass[k + 1], row = (size_t)r->mass[k + 2];
        double mass = inst->r[par], cb = 0.0, denom, *w = r->w[0], *bb = r->w[1];
        if (!param_ok(inst, par)) return fmi2Error;
        if (mass == 0.0) continue;
        for (i = 0; i < n; i++) {
            bb[i] = B[i * m + col];
            cb += C[row * L + i] * bb[i];
        }
        denom = 1.0 + mass * cb;
        if (denom <= 0.0) {
            rc_log(inst, fmi2Error, "parameter %s = %g kg makes the mass matrix singular", inst->rt.names[par], mass);
            return fmi2Error;
        }
        /* X <- X - b (mass/denom) (c^T X) for X = A0, A1, B */
        {
            double *mats[3] = {A0, A1, B};
            size_t cols[3] = {n, n, m}, lds[3] = {L, L, m}, q;
            for (q = 0; q < 3; q++) {
                double *X = mats[q];
                for (j = 0; j < cols[q]; j++) {
                    double s = 0.0;
                    for (i = 0; i < n; i++) s += C[row * L + i] * X[i * lds[q] + j];
                    w[j] = s * mass / denom;
                }
                for (i = 0; i < n; i++)
                    for (j = 0; j < cols[q]; j++) X[i * lds[q] + j] -= bb[i] * w[j];
            }
        }
    }
    /* pedestals: 2 states per axis, m_h x_h'' + c_h x_h' + k_h x_h = -F */
    for (pos = 0; pos < r->n_ped;) {
        long im = (long)r->ped[pos], iff = (long)r->ped[pos + 1], iz = (long)r->ped[pos + 2];
        int64_t axes = r->ped[pos + 3], a;
        double mass = inst->r[im], fh = inst->r[iff], zeta = inst->r[iz], wn;
        pos += 4;
        if (!param_ok(inst, im) || !param_ok(inst, iff) || !param_ok(inst, iz)) return fmi2Error;
        if (mass > 0.0 && (fh <= 0.0 || zeta < 0.0)) {
            rc_log(inst, fmi2Error, "%s: frequency_hz must be > 0 and damping_ratio >= 0 (got %g Hz, %g)",
                   inst->rt.names[im], fh, zeta);
            return fmi2Error;
        }
        wn = 2.0 * 3.14159265358979323846 * fh;
        for (a = 0; a < axes; a++) {
            size_t col = (size_t)r->ped[pos], rows = (size_t)r->ped[pos + 1], q;
            pos += 2;
            if (mass > 0.0) {
                A0[n * L + n + 1] = 1.0;
                A0[(n + 1) * L + n] = -wn * wn;
                A0[(n + 1) * L + n + 1] = -2.0 * zeta * wn;
                B[(n + 1) * m + col] = -1.0 / mass;
                for (q = 0; q < rows; q++) {
                    size_t row = (size_t)r->ped[pos + 2 * q], off = (size_t)r->ped[pos + 2 * q + 1];
                    C[row * L + n + off] -= 1.0;
                }
                n += 2;
            }
            pos += 2 * rows;
        }
    }
    r->n = n;
    r->built = 1;
    for (k = 0; k < CACHE; k++) r->cache[k].valid = 0;
    return fmi2OK;
}

/* x = P x0 (minimum-norm state with the requested displacements, zero velocity outputs). */
static fmi2Status initial_state(rc_instance *inst, rotor *r) {
    size_t i, j;
    int any = 0;
    memset(r->x, 0, r->nmax * sizeof(double));
    for (j = 0; j < r->nd; j++) {
        if (!param_ok(inst, (long)r->x0_idx[j])) return fmi2Error;
        if (inst->r[r->x0_idx[j]] != 0.0) any = 1;
    }
    if (!any) return fmi2OK;
    if (r->n != r->n0) {
        rc_log(inst, fmi2Error, "initial displacements with an active pedestal are not supported natively "
                                "(set the initial.* parameters to 0 or use the Python rotor FMU)");
        return fmi2Error;
    }
    for (i = 0; i < r->n0; i++) {
        double s = 0.0;
        for (j = 0; j < r->nd; j++) s += r->x0_P[i * r->nd + j] * inst->r[r->x0_idx[j]];
        r->x[i] = s;
    }
    return fmi2OK;
}

fmi2Status model_outputs(rc_instance *inst) {
    rotor *r = R(inst);
    size_t i, j, L = r->nmax;
    const double *C = r->built ? r->C : NULL;
    if (!r->built && initial_state(inst, r) != fmi2OK) return fmi2Error; /* initialization mode: nominal model */
    gather_inputs(inst, r);
    for (i = 0; i < r->p; i++) {
        double s = 0.0;
        if (C)
            for (j = 0; j < r->n; j++) s += C[i * L + j] * r->x[j];
        else
            for (j = 0; j < r->n0; j++) s += r->Cn[i * r->n0 + j] * r->x[j];
        for (j = 0; j < r->m; j++) s += r->D[i * r->m + j] * r->u[j];
        r->y[i] = s;
        inst->r[r->out_idx[i]] = s;
    }
    return fmi2OK;
}

fmi2Status model_enter_initialization(rc_instance *inst) {
    (void)inst;
    return fmi2OK;
}

fmi2Status model_exit_initialization(rc_instance *inst) {
    rotor *r = R(inst);
    size_t k;
    for (k = 0; k < NBASE; k++)
        if (!param_ok(inst, (long)r->base_limit[k])) return fmi2Error;
    for (k = 0; k < 3; k++)
        if (!param_ok(inst, (long)r->base_g0[k])) return fmi2Error;
    if (build_model(inst, r) != fmi2OK) return fmi2Error;
    return initial_state(inst, r);
}

fmi2Status model_reset(rc_instance *inst) {
    rotor *r = R(inst);
    r->built = 0;
    r->n = r->n0;
    memset(r->x, 0, r->nmax * sizeof(double));
    return fmi2OK;
}

void model_free(rc_instance *inst) {
    rotor *r = R(inst);
    size_t k;
    if (r == NULL) return;
    rc_free(inst, r->A0);
    rc_free(inst, r->A1);
    rc_free(inst, r->B);
    rc_free(inst, r->C);
    rc_free(inst, r->x);
    rc_free(inst, r->xn);
    rc_free(inst, r->u);
    rc_free(inst, r->y);
    rc_free(inst, r->piv);
    for (k = 0; k < 9; k++) rc_free(inst, r->w[k]);
    for (k = 0; k < CACHE; k++) {
        rc_free(inst, r->cache[k].Ad);
        rc_free(inst, r->cache[k].Bd);
    }
    rc_free(inst, r);
    inst->model = NULL;
}

/* The frame-motion inputs: declared validity, and rotation refused (needs the Python FMU). */
static fmi2Status check_base(rc_instance *inst, rotor *r, double t) {
    size_t k;
    for (k = 0; k < NBASE; k++) {
        double v = inst->r[r->base_idx[k]], lim = inst->r[r->base_limit[k]];
        if (v == 0.0) continue;
        if (!isfinite(v)) {
            rc_log(inst, fmi2Error, "rotor FMU: input %s is not finite at t = %g s", inst->rt.names[r->base_idx[k]], t);
            return fmi2Error;
        }
        if (k >= 9) v -= inst->r[r->base_g0[k - 9]];
        if (!(fabs(v) <= lim)) {
            rc_log(inst, fmi2Error, "rotor FMU: input %s = %g at t = %g s is beyond the declared validity %s = %g",
                   inst->rt.names[r->base_idx[k]], v, t, inst->rt.names[r->base_limit[k]], lim);
            return fmi2Error;
        }
        if (r->rotation && ((k >= 3 && k <= 5) || k == 8)) {
            rc_log(inst, fmi2Error, "rotor FMU: input %s = %g at t = %g s: moving-base rotation needs the Python "
                   "rotor FMU (build-fmus --python)", inst->rt.names[r->base_idx[k]], inst->r[r->base_idx[k]], t);
            return fmi2Error;
        }
    }
    return fmi2OK;
}

/* (Ad, Bd) for the present speed and h, from the cache or one block exponential. */
static zoh_entry *discretization(rc_instance *inst, rotor *r, double speed, double h) {
    size_t n = r->n, m = r->m, N = n + m, L = r->nmax, i, j, k;
    double *M = r->w[7], *E = r->w[8];
    zoh_entry *e;
    for (k = 0; k < CACHE; k++)
        if (r->cache[k].valid && r->cache[k].speed == speed && r->cache[k].h == h) return &r->cache[k];
    memset(M, 0, N * N * sizeof(double));
    for (i = 0; i < n; i++) {
        for (j = 0; j < n; j++) {
            double a = speed != 0.0 ? r->A0[i * L + j] + speed * r->A1[i * L + j] : r->A0[i * L + j];
            M[i * N + j] = a * h;
        }
        for (j = 0; j < m; j++) M[i * N + n + j] = r->B[i * m + j] * h;
    }
    e = &r->cache[r->next_slot];
    r->next_slot = (r->next_slot + 1) % CACHE;
    e->valid = 0;
    if (expm(N, M, E, r->w, r->piv) != 0) {
        rc_log(inst, fmi2Error, "rotor FMU: matrix exponential failed at speed %g rad/s, step %g s "
               "(non-finite model or inputs)", speed, h);
        return NULL;
    }
    for (i = 0; i < n; i++) {
        memcpy(e->Ad + i * L, E + i * N, n * sizeof(double));
        memcpy(e->Bd + i * m, E + i * N + n, m * sizeof(double));
    }
    e->speed = speed;
    e->h = h;
    e->valid = 1;
    return e;
}

fmi2Status model_do_step(rc_instance *inst, double t, double h) {
    rotor *r = R(inst);
    size_t i, j, n = r->n, m = r->m, L = r->nmax;
    double speed;
    zoh_entry *e;
    if (check_base(inst, r, t) != fmi2OK) return fmi2Error;
    speed = inst->r[r->speed_idx];
    if (!isfinite(speed)) {
        rc_log(inst, fmi2Error, "rotor FMU: input speed is not finite at t = %g s", t);
        return fmi2Error;
    }
    gather_inputs(inst, r);
    for (j = 0; j < m; j++)
        if (!isfinite(r->u[j])) {
            rc_log(inst, fmi2Error, "rotor FMU: model input %zu is not finite at t = %g s", j, t);
            return fmi2Error;
        }
    if ((e = discretization(inst, r, speed, h)) == NULL) return fmi2Error;
    for (i = 0; i < n; i++) {
        double s = 0.0, su = 0.0;
        for (j = 0; j < n; j++) s += e->Ad[i * L + j] * r->x[j];
        for (j = 0; j < m; j++) su += e->Bd[i * m + j] * r->u[j];
        r->xn[i] = s + su;
    }
    memcpy(r->x, r->xn, n * sizeof(double));
    return fmi2OK;
}
