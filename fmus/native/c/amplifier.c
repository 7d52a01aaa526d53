/*
 * amplifier.c -- native amplifier-actuator (4 axes): the arithmetic of fmus/amplifier executed in C.
 *
 * Per axis: coil current commands i*_1,2 = clip(i_b +/- k_a u, i_min, i_max) (held over a step); each
 * coil current follows its command through the first-order loop of bandwidth omega_a with the coil
 * voltage bounded by the supply (fmus/amplifier/current_loop.py):
 *     di/dt = clip(omega_a (i* - i), (-V_s - R i)/L, (V_s - R i)/L).
 * The exact exponential is used when the worst-case voltage need along the path stays within the
 * supply, else classical RK4 sub-steps of at most 0.05/omega_a -- the same branch test and the same
 * operation order as the Python code, so both agree to round-off.
 * Force (fmus/amplifier/actuator.py): push-pull law (eq. 17) or the linear law k_i i_c - k_x x (eq. 18).
 * Mean force over the step just taken (amplifier_actuator.py, CurrentLoop.step_with_means): the step also
 * yields the averages of i and i^2 of each coil (closed form on the exponential; two extra RK4 states on the
 * sub-steps), and with x held the force law applied to them is the exact mean (mean_force).
 * Outputs: axis_k.F and axis_k.F_mean (direct feedthrough of axis_k.x only), axis_k.i_c, axis_k.i_1,
 * axis_k.i_2.
 * Resources: only n_axes (= 4) besides the variable tables: every number is an FMI parameter.
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "model.h"

#define N_AXES 4
#define N_REAL_PARAMS 17

/* The Real parameters, in the order of fmus.amplifier.parameters.AmplifierParameters. */
static const char *const REAL_PARAMS[N_REAL_PARAMS] = {
    "amplifier_gain", "bandwidth_hz", "coil_current_max", "coil_current_min", "supply_voltage",
    "coil_inductance", "coil_resistance", "bias_current", "air_gap", "turns", "pole_area",
    "relative_permeability", "iron_path_length", "derating", "pole_angle", "current_gain",
    "position_stiffness"};
enum { P_KA, P_FA, P_IMAX, P_IMIN, P_VS, P_L, P_R, P_IB, P_G0, P_N, P_AG, P_MUR, P_LFE, P_ETA, P_POLE,
       P_KI, P_KX };

static const double MU0 = 4e-7 * 3.14159265358979323846; /* H/m, as fmus.amplifier.actuator.MU0 */

/* Constants of one parameter set, derived once at exitInitializationMode. */
typedef struct {
    double ka, ib, imin, imax;   /* A/V, A, A, A */
    double omega;                /* current-loop bandwidth [rad/s] */
    double v_over_l, r_over_l;   /* A/s, 1/s */
    double force_c;              /* eta cos(pole_angle) mu0 N^2 A_g [N m^2/A^2] */
    double g0, l_over_mur;       /* m, m */
    int linear;                  /* force law: 0 push-pull, 1 linear */
    double k_i, k_x;             /* linear-law gains [N/A], [N/m] */
} AmpParams;

typedef struct {
    long vr_par[N_REAL_PARAMS];
    long s_force_law;
    long vr_u[N_AXES], vr_x[N_AXES], vr_f[N_AXES], vr_fm[N_AXES], vr_ic[N_AXES], vr_i1[N_AXES],
        vr_i2[N_AXES];
    AmpParams p;
    double i[2][N_AXES];         /* coil currents [A]: row 0 +x coils, row 1 -x coils */
    double mean[2][N_AXES];      /* their averages over the last step [A] (present values before a step) */
    double mean_sq[2][N_AXES];   /* averages of their squares [A^2] */
    double cached_h, decay;      /* exp(-omega h) of the last step size */
    double w1, var;              /* w1 = (1 - e^{-omega h})/(omega h); var = (1 - e^{-2 omega h})/(2 omega h) - w1^2 */
    int ready;                   /* exitInitializationMode done */
} Amp;

/* numpy's minimum/maximum: NaN propagates (a NaN input stays visible to the master's checks). */
static double np_min(double a, double b) { return (isnan(a) || isnan(b)) ? NAN : (a < b ? a : b); }
static double np_max(double a, double b) { return (isnan(a) || isnan(b)) ? NAN : (a > b ? a : b); }

/* Coil current command [A] from the bias plus/minus the commanded control current, limits applied. */
static double amp_command(const AmpParams *p, double ic_signed)
{
    return np_min(np_max(p->ib + ic_signed, p->imin), p->imax);
}

/* Slope di/dt [A/s] of the voltage-bounded loop (CurrentLoop._slope). */
static double amp_slope(const AmpParams *p, double i, double target)
{
    double lo = -p->v_over_l - p->r_over_l * i;
    double hi = p->v_over_l - p->r_over_l * i;
    return np_min(np_max(p->omega * (target - i), lo), hi);
}

/* Current [A] after h [s] from i0 towards the held command target (CurrentLoop.step_with_means, one coil);
 * *mean [A] and *mean_sq [A^2]: the averages of i and i^2 over the step (w1, var as in Amp). */
static double amp_coil_step(const AmpParams *p, double i0, double target, double h, double decay, double w1,
                            double var, double *mean, double *mean_sq)
{
    double diff = i0 - target;
    if (h > 0) {
        *mean = target + diff * w1;
        *mean_sq = *mean * *mean + diff * diff * var; /* mean^2 + the variance over the step */
    } else {
        *mean = i0;
        *mean_sq = i0 * i0;
    }
    /* Worst-case headroom along the path: the largest |i| crossed lowers the available voltage. */
    double need = p->omega * fabs(diff) + p->r_over_l * np_max(fabs(i0), fabs(target));
    if (!(need > p->v_over_l))
        return target + diff * decay;
    double n = ceil(h * p->omega / 0.05);
    long n_sub = n < 1.0 ? 1 : (long)n;
    double dt = h / (double)n_sub, i = i0;
    double s1 = 0.0, s2 = 0.0; /* sums of the RK4-weighted stage values of i and i^2 */
    for (long s = 0; s < n_sub; s++) {
        double k1 = amp_slope(p, i, target);
        double i_b = i + 0.5 * dt * k1;
        double k2 = amp_slope(p, i_b, target);
        double i_c = i + 0.5 * dt * k2;
        double k3 = amp_slope(p, i_c, target);
        double i_d = i + dt * k3;
        double k4 = amp_slope(p, i_d, target);
        s1 += i + 2.0 * i_b + 2.0 * i_c + i_d;
        s2 += i * i + 2.0 * (i_b * i_b) + 2.0 * (i_c * i_c) + i_d * i_d;
        i += dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
    }
    if (h > 0) {
        *mean = s1 / (6.0 * (double)n_sub);
        *mean_sq = s2 / (6.0 * (double)n_sub);
    }
    return i;
}

/* Attractive force [N] of one electromagnet at current i [A] across gap [m] (eq. 16). */
static double amp_magnet(const AmpParams *p, double i, double gap)
{
    double ml = 2.0 * gap + p->l_over_mur;
    return p->force_c * (i * i) / (ml * ml);
}

/* Net force [N] on the rotor, positive towards +x, at displacement x [m] (eq. 17 or eq. 18). */
static double amp_force(const AmpParams *p, double i1, double i2, double x)
{
    if (p->linear)
        return p->k_i * 0.5 * (i1 - i2) - p->k_x * x;
    return amp_magnet(p, i1, p->g0 - x) - amp_magnet(p, i2, p->g0 + x);
}

/* Mean force [N] over a step with x [m] held, from the coils' averages of i [A] and i^2 [A^2] (mean_force). */
static double amp_mean_force(const AmpParams *p, double m1, double m2, double sq1, double sq2, double x)
{
    if (p->linear)
        return p->k_i * 0.5 * (m1 - m2) - p->k_x * x;
    double ml1 = 2.0 * (p->g0 - x) + p->l_over_mur, ml2 = 2.0 * (p->g0 + x) + p->l_over_mur;
    return p->force_c * sq1 / (ml1 * ml1) - p->force_c * sq2 / (ml2 * ml2);
}

static fmi2Status amp_fail(rc_instance *inst, int quiet, const char *name, const char *what, double v)
{
    if (!quiet)
        rc_log(inst, fmi2Error, "%s: must be %s, got %.17g", name, what, v);
    return fmi2Error;
}

/* Validate the parameters as AmplifierParameters.__post_init__ does and derive the constants into p
 * (errors logged unless quiet). */
static fmi2Status amp_build(rc_instance *inst, const Amp *m, AmpParams *p, int quiet)
{
    double v[N_REAL_PARAMS];
    for (int k = 0; k < N_REAL_PARAMS; k++) {
        v[k] = inst->r[m->vr_par[k]];
        if (!isfinite(v[k]))
            return amp_fail(inst, quiet, REAL_PARAMS[k], "a finite number", v[k]);
    }
    static const int positive[] = {P_KA, P_FA, P_IMAX, P_VS, P_G0, P_N, P_AG, P_MUR, P_ETA};
    for (size_t k = 0; k < sizeof positive / sizeof positive[0]; k++)
        if (v[positive[k]] <= 0)
            return amp_fail(inst, quiet, REAL_PARAMS[positive[k]], "> 0", v[positive[k]]);
    static const int nonneg[] = {P_L, P_R, P_IB, P_LFE};
    for (size_t k = 0; k < sizeof nonneg / sizeof nonneg[0]; k++)
        if (v[nonneg[k]] < 0)
            return amp_fail(inst, quiet, REAL_PARAMS[nonneg[k]], ">= 0", v[nonneg[k]]);
    if (!(v[P_IMIN] <= v[P_IB] && v[P_IB] <= v[P_IMAX])) {
        if (!quiet)
            rc_log(inst, fmi2Error, "bias_current: %.17g A lies outside the coil current range [%.17g, %.17g] A",
               v[P_IB], v[P_IMIN], v[P_IMAX]);
        return fmi2Error;
    }
    if (v[P_KX] > 0) {
        if (!quiet)
            rc_log(inst, fmi2Error, "position_stiffness: k_x is negative (F = k_i i - k_x x); got %.17g N/m",
               v[P_KX]);
        return fmi2Error;
    }
    const char *law = inst->s[m->s_force_law];
    int linear;
    if (strcmp(law, "nonlinear") == 0)
        linear = 0;
    else if (strcmp(law, "linear") == 0)
        linear = 1;
    else {
        if (!quiet)
            rc_log(inst, fmi2Error, "force_law: must be one of ('nonlinear', 'linear'), got '%s'", law);
        return fmi2Error;
    }

    p->ka = v[P_KA];
    p->ib = v[P_IB];
    p->imin = v[P_IMIN];
    p->imax = v[P_IMAX];
    p->omega = 2.0 * 3.14159265358979323846 * v[P_FA];
    p->l_over_mur = v[P_LFE] / v[P_MUR];
    p->g0 = v[P_G0];
    double d = 2.0 * v[P_G0] + p->l_over_mur; /* magnetic length at the nominal gap [m] */
    double inductance = v[P_L] > 0 ? v[P_L] : MU0 * pow(v[P_N], 2.0) * v[P_AG] / d;
    p->v_over_l = v[P_VS] / inductance;
    p->r_over_l = v[P_R] / inductance;
    p->force_c = v[P_ETA] * cos(v[P_POLE]) * MU0 * pow(v[P_N], 2.0) * v[P_AG];
    p->linear = linear;
    /* theoretical_gains (eqs. 19-20), replaced by the overrides when those are non-zero */
    double k_i = 4.0 * p->force_c * v[P_IB] / pow(d, 2.0);
    double k_x = -8.0 * p->force_c * pow(v[P_IB], 2.0) / pow(d, 3.0);
    p->k_i = v[P_KI] != 0 ? v[P_KI] : k_i;
    p->k_x = v[P_KX] != 0 ? v[P_KX] : k_x;
    return fmi2OK;
}

static void amp_write_outputs(rc_instance *inst, const Amp *m, const AmpParams *p)
{
    for (int k = 0; k < N_AXES; k++) {
        double i1 = m->i[0][k], i2 = m->i[1][k];
        double x = inst->r[m->vr_x[k]];
        inst->r[m->vr_f[k]] = amp_force(p, i1, i2, x);
        inst->r[m->vr_fm[k]] = amp_mean_force(p, m->mean[0][k], m->mean[1][k], m->mean_sq[0][k],
                                              m->mean_sq[1][k], x);
        inst->r[m->vr_ic[k]] = 0.5 * (i1 - i2);
        inst->r[m->vr_i1[k]] = i1;
        inst->r[m->vr_i2[k]] = i2;
    }
}

/* Currents at i_b, their averages the present values (before a step F_mean = F). */
static void amp_set_currents(Amp *m, double ib)
{
    for (int r = 0; r < 2; r++)
        for (int k = 0; k < N_AXES; k++) {
            m->i[r][k] = m->mean[r][k] = ib;
            m->mean_sq[r][k] = ib * ib;
        }
}

static void amp_set_bias(Amp *m)
{
    amp_set_currents(m, m->p.ib);
    m->cached_h = NAN;
}

fmi2Status model_instantiate(rc_instance *inst)
{
    Amp *m = rc_calloc(inst, 1, sizeof(Amp));
    if (!m)
        return fmi2Error;
    inst->model = m;
    const int64_t *n_axes = rc_i64(inst, "n_axes", 1, NULL);
    if (!n_axes)
        return fmi2Error;
    if (n_axes[0] != N_AXES) {
        rc_log(inst, fmi2Error, "resource array 'n_axes' holds %lld, this binary has %d axes",
               (long long)n_axes[0], N_AXES);
        return fmi2Error;
    }
    int ok = 1;
    for (int k = 0; k < N_REAL_PARAMS; k++)
        ok &= (m->vr_par[k] = rc_real_index(inst, REAL_PARAMS[k], 1)) >= 0;
    ok &= (m->s_force_law = rc_string_index(inst, "force_law", 1)) >= 0;
    char name[32];
    for (int k = 0; k < N_AXES; k++) {
        long *slots[7] = {&m->vr_u[k], &m->vr_x[k], &m->vr_f[k], &m->vr_fm[k], &m->vr_ic[k], &m->vr_i1[k],
                          &m->vr_i2[k]};
        static const char *const suffix[7] = {"u", "x", "F", "F_mean", "i_c", "i_1", "i_2"};
        for (int j = 0; j < 7; j++) {
            snprintf(name, sizeof name, "axis_%d.%s", k + 1, suffix[j]);
            ok &= (*slots[j] = rc_real_index(inst, name, 1)) >= 0;
        }
    }
    return ok ? fmi2OK : fmi2Error;
}

fmi2Status model_enter_initialization(rc_instance *inst)
{
    (void)inst;
    return fmi2OK;
}

fmi2Status model_exit_initialization(rc_instance *inst)
{
    Amp *m = inst->model;
    if (amp_build(inst, m, &m->p, 0) != fmi2OK)
        return fmi2Error;
    amp_set_bias(m);
    m->ready = 1;
    amp_write_outputs(inst, m, &m->p);
    return fmi2OK;
}

fmi2Status model_do_step(rc_instance *inst, double t, double h)
{
    (void)t;
    Amp *m = inst->model;
    const AmpParams *p = &m->p;
    if (!(h == m->cached_h)) {
        m->cached_h = h;
        m->decay = exp(-p->omega * h);
        double z = p->omega * h; /* expm1: no cancellation for small omega h (as CurrentLoop._mean_weights) */
        m->w1 = h > 0 ? -expm1(-z) / z : 0.0;
        m->var = h > 0 ? -expm1(-2.0 * z) / (2.0 * z) - m->w1 * m->w1 : 0.0;
    }
    for (int k = 0; k < N_AXES; k++) {
        double ic = p->ka * inst->r[m->vr_u[k]];
        double t1 = amp_command(p, ic), t2 = amp_command(p, -ic); /* ib + (-ic) == ib - ic exactly */
        m->i[0][k] = amp_coil_step(p, m->i[0][k], t1, h, m->decay, m->w1, m->var, &m->mean[0][k], &m->mean_sq[0][k]);
        m->i[1][k] = amp_coil_step(p, m->i[1][k], t2, h, m->decay, m->w1, m->var, &m->mean[1][k], &m->mean_sq[1][k]);
    }
    amp_write_outputs(inst, m, p);
    return fmi2OK;
}

fmi2Status model_outputs(rc_instance *inst)
{
    Amp *m = inst->model;
    if (m->ready) {
        amp_write_outputs(inst, m, &m->p); /* the force follows a new x at once (direct feedthrough) */
    } else {
        /* initialization mode: the currents rest at the bias of the parameters set so far (the Python
         * twin answers the same); invalid parameters are reported at exitInitializationMode */
        AmpParams p;
        if (amp_build(inst, m, &p, 1) == fmi2OK) {
            amp_set_currents(m, p.ib);
            amp_write_outputs(inst, m, &p);
        }
    }
    return fmi2OK;
}

fmi2Status model_reset(rc_instance *inst)
{
    Amp *m = inst->model;
    m->ready = 0;
    memset(m->i, 0, sizeof m->i);
    memset(m->mean, 0, sizeof m->mean);
    memset(m->mean_sq, 0, sizeof m->mean_sq);
    return fmi2OK;
}

void model_free(rc_instance *inst)
{
    rc_free(inst, inst->model);
    inst->model = NULL;
}
