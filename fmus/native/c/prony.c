/*
 * prony.c -- native viscoelastic ring support: the arithmetic of fmus/support/element.py
 * (ViscoelasticElement) behind the variables of fmus/support/slave.py.
 *
 * Per direction d (x, y, tilt_x, tilt_y) and active Maxwell term n (modulus_n > 0, in order):
 *   q_n' = (u - q_n) / tau_n(T),   F_d = -( g_d E_inst(T) u_d - sum_n g_d E_n(T) q_dn )
 * with tau_n(T) = a_T tau_n (WLF or Arrhenius), E(T) = k_T E (kinetic factor), g_d the ring's
 * radial / tilt factors (fmus/support/ring.py). A step integrates q exactly for the cubic Hermite
 * input through (u, v) of the previous step and the inputs present at the call (taken as t + h),
 * with the weights of element.hermite_weights. Resources: support.n_max [1] (16),
 * support.gas_constant [1] J/(mol K).
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "model.h"

#define NDIR 4
#define NMAX 16

typedef struct {
    int n_max, n;                  /* declared terms, active terms */
    double R;                      /* gas constant */
    long iD, id, ih, iE0, iE[NMAX], itau[NMAX], iTref, iTg, ic1, ic2, iEa, iTmin, iTmax, iT;
    long ikin, ilaw;               /* Boolean / Integer indices */
    long iu[NDIR], iv[NDIR], iF[NDIR];
    double g[NDIR];                /* geometric factors [m, m, m^3, m^3] */
    double E0, E[NMAX], tau[NMAX]; /* master curve (active terms) */
    double T;                      /* temperature the series below belong to */
    double k_inst[NDIR], k_term[NDIR][NMAX], tau_T[NMAX];
    double q[NDIR][NMAX];
    double u0[NDIR], v0[NDIR];     /* inputs the state is integrated to */
    double key_h, key_T;           /* weights below are for (h, T) */
    int key_valid, out_of_range, ready;
    double a[NMAX], cu0[NMAX], cv0[NMAX], cu1[NMAX], cv1[NMAX];
} support;

#define S(inst) ((support *)(inst)->model)

static const char *DISP[NDIR] = {"x", "y", "tilt_x", "tilt_y"};
static const char *VEL[NDIR] = {"vx", "vy", "tilt_rate_x", "tilt_rate_y"};
static const char *OUT[NDIR] = {"Fx", "Fy", "Mx", "My"};

fmi2Status model_instantiate(rc_instance *inst) {
    support *s;
    const int64_t *nm;
    const double *gas;
    char name[64];
    int k;
    if ((nm = rc_i64(inst, "support.n_max", 1, NULL)) == NULL) return fmi2Error;
    if ((gas = rc_f64(inst, "support.gas_constant", 1, NULL)) == NULL) return fmi2Error;
    if (nm[0] < 1 || nm[0] > NMAX) {
        rc_log(inst, fmi2Error, "resource array 'support.n_max' = %lld is outside 1..%d", (long long)nm[0], NMAX);
        return fmi2Error;
    }
    if ((s = (support *)rc_calloc(inst, 1, sizeof(support))) == NULL) return fmi2Error;
    inst->model = s;
    s->n_max = (int)nm[0];
    s->R = gas[0];
#define IDX(field, nm_)                                          \
    if ((s->field = rc_real_index(inst, nm_, 1)) < 0) return fmi2Error;
    IDX(iD, "outer_diameter");
    IDX(id, "inner_diameter");
    IDX(ih, "height");
    IDX(iE0, "equilibrium_modulus");
    IDX(iTref, "reference_temperature");
    IDX(iTg, "glass_transition_temperature");
    IDX(ic1, "wlf_c1");
    IDX(ic2, "wlf_c2");
    IDX(iEa, "activation_energy");
    IDX(iTmin, "temperature_min");
    IDX(iTmax, "temperature_max");
    IDX(iT, "temperature");
    for (k = 0; k < s->n_max; k++) {
        snprintf(name, sizeof name, "modulus_%d", k + 1);
        IDX(iE[k], name);
        snprintf(name, sizeof name, "relaxation_time_%d", k + 1);
        IDX(itau[k], name);
    }
    for (k = 0; k < NDIR; k++) {
        IDX(iu[k], DISP[k]);
        IDX(iv[k], VEL[k]);
        IDX(iF[k], OUT[k]);
    }
#undef IDX
    if ((s->ikin = rc_bool_index(inst, "kinetic_factor", 1)) < 0) return fmi2Error;
    if ((s->ilaw = rc_int_index(inst, "shift_law", 1)) < 0) return fmi2Error;
    return fmi2OK;
}

/* ---- parameters -> master curve and geometry (fmus/support/slave.py:support) ---- */

static fmi2Status bad(rc_instance *inst, long k, const char *what) {
    rc_log(inst, fmi2Error, "FMU instance %s: parameter %s = %g: %s", inst->instance_name, inst->rt.names[k],
           inst->r[k], what);
    return fmi2Error;
}

static fmi2Status read_parameters(rc_instance *inst, support *s) {
    const double *r = inst->r;
    double D, d, h, area, I, S, eb, sum = 0.0;
    int k, law = inst->i[s->ilaw];
    long temps[4] = {s->iTref, s->iTg, s->iTmin, s->iTmax};
    s->n = 0;
    for (k = 0; k < s->n_max; k++) {
        double e = r[s->iE[k]], t = r[s->itau[k]];
        if (!(isfinite(e) && e >= 0)) return bad(inst, s->iE[k], "Prony modulus must be finite and >= 0 Pa");
        if (e > 0) {
            if (!(isfinite(t) && t > 0)) return bad(inst, s->itau[k], "relaxation time must be finite and > 0 s");
            s->E[s->n] = e;
            s->tau[s->n] = t;
            s->n++;
        }
    }
    s->E0 = r[s->iE0];
    if (!isfinite(s->E0)) return bad(inst, s->iE0, "must be finite");
    if (s->E0 < 0) return bad(inst, s->iE0, "equilibrium modulus must be >= 0 Pa");
    for (k = 0; k < s->n; k++) sum += s->E[k];
    if (s->E0 + sum <= 0) return bad(inst, s->iE0, "all moduli are zero: the material has no stiffness");
    for (k = 0; k < 4; k++)
        if (!(isfinite(r[temps[k]]) && r[temps[k]] > 0)) return bad(inst, temps[k], "absolute temperature must be > 0 K");
    if (law == 0) {
        if (!(r[s->ic1] > 0 && r[s->ic2] > 0)) return bad(inst, s->ic1, "WLF constants wlf_c1, wlf_c2 must be > 0");
    } else if (law == 1) {
        if (!(r[s->iEa] > 0)) return bad(inst, s->iEa, "must be > 0 J/mol");
    } else {
        rc_log(inst, fmi2Error, "FMU instance %s: parameter shift_law = %d: expected 0 (WLF) or 1 (Arrhenius)",
               inst->instance_name, law);
        return fmi2Error;
    }
    if (!(r[s->iTmin] < r[s->iTmax])) return bad(inst, s->iTmin, "temperature_min must be below temperature_max");
    D = r[s->iD];
    d = r[s->id];
    h = r[s->ih];
    if (!isfinite(D)) return bad(inst, s->iD, "must be finite");
    if (!isfinite(d)) return bad(inst, s->id, "must be finite");
    if (!isfinite(h)) return bad(inst, s->ih, "must be finite");
    if (h <= 0) return bad(inst, s->ih, "ring height must be > 0 m");
    if (D <= 0) return bad(inst, s->iD, "outer diameter must be > 0 m");
    if (d < 0) return bad(inst, s->id, "inner diameter must be >= 0 m");
    if (d >= D) return bad(inst, s->id, "inner diameter must be smaller than the outer diameter");
    area = 3.14159265358979323846 * (pow(D, 2) - pow(d, 2)) / 4.0;
    I = 3.14159265358979323846 * (pow(D, 4) - pow(d, 4)) / 64.0;
    S = (D - d) / (4.0 * h);
    eb = 1.0 + 2.0 / 3.0 * pow(S, 2);
    s->g[0] = s->g[1] = 1.0 / (h / (area / 3.0) + pow(h, 3) / (12.0 * eb * I));
    s->g[2] = s->g[3] = eb * I / h;
    return fmi2OK;
}

/* ---- temperature (fmus/support/temperature.py, material.py) ---- */

static double shift_factor(rc_instance *inst, support *s, double T) {
    const double *r = inst->r;
    double Tref = r[s->iTref];
    if (inst->i[s->ilaw] == 0) {
        double dt = T - Tref, den = r[s->ic2] + dt;
        return den > 0 ? pow(10.0, -r[s->ic1] * dt / den) : NAN;
    }
    return pow(10.0, r[s->iEa] / (s->R * log(10.0)) * (1.0 / T - 1.0 / Tref));
}

static fmi2Status set_temperature(rc_instance *inst, support *s, double T) {
    const double *r = inst->r;
    double aT, kT = 1.0, inst_mod;
    int inside, k, d;
    if (s->ready && s->T == T) return fmi2OK;
    inside = r[s->iTmin] <= T && T <= r[s->iTmax];
    if (!inside && !s->out_of_range)
        rc_log(inst, fmi2Warning, "temperature %.1f degC is outside the fitted master-curve range "
               "%.1f..%.1f degC", T - 273.15, r[s->iTmin] - 273.15, r[s->iTmax] - 273.15);
    s->out_of_range = !inside;
    aT = shift_factor(inst, s, T);
    if (!isfinite(aT)) {
        rc_log(inst, fmi2Error, "shift law undefined at %.1f degC (WLF needs T > T_ref - C2)", T - 273.15);
        return fmi2Error;
    }
    if (inst->b[s->ikin]) kT = T >= r[s->iTg] ? T / r[s->iTref] : 1.0;
    inst_mod = s->E0 * kT;
    for (k = 0; k < s->n; k++) inst_mod += s->E[k] * kT;
    for (d = 0; d < NDIR; d++) {
        s->k_inst[d] = s->g[d] * inst_mod;
        for (k = 0; k < s->n; k++) s->k_term[d][k] = s->g[d] * (s->E[k] * kT);
    }
    for (k = 0; k < s->n; k++) s->tau_T[k] = s->tau[k] * aT;
    s->T = T;
    s->key_valid = 0;
    return fmi2OK;
}

/* W_j = tau^j gamma(j+1, h/tau), j = 0..3 (element.hermite_weights): series for h/tau < 1. */
static void hermite_weights(double h, double tau, double w[4]) {
    double r = h / tau;
    int j, k;
    if (r < 1.0) {
        for (j = 0; j < 4; j++) {
            double sum = 0.0, fact = 1.0;
            for (k = 0; k < 25; k++) {
                if (k) fact *= k;
                sum += pow(-r, k) / fact / (double)(j + 1 + k);
            }
            w[j] = pow(r, j + 1) * sum;
        }
    } else {
        double e = exp(-r), partial = 0.0, rpow = 1.0, jfact = 1.0;
        for (j = 0; j < 4; j++) {
            if (j) {
                jfact *= j;
                rpow = rpow * r / j;
            }
            partial += rpow;
            w[j] = jfact * (1.0 - e * partial);
        }
    }
    for (j = 0; j < 4; j++) w[j] *= pow(tau, j);
}

static void weights(support *s, double h) {
    int k;
    if (s->key_valid && s->key_h == h && s->key_T == s->T) return;
    for (k = 0; k < s->n; k++) {
        double w[4], tau = s->tau_T[k];
        hermite_weights(h, tau, w);
        s->a[k] = exp(-h / tau);
        s->cu0[k] = 3.0 * w[2] / pow(h, 2) - 2.0 * w[3] / pow(h, 3);
        s->cv0[k] = w[2] / h - w[3] / pow(h, 2);
        s->cu1[k] = w[0] - 3.0 * w[2] / pow(h, 2) + 2.0 * w[3] / pow(h, 3);
        s->cv1[k] = -w[1] + 2.0 * w[2] / h - w[3] / pow(h, 2);
    }
    s->key_h = h;
    s->key_T = s->T;
    s->key_valid = 1;
}

/* ---- callbacks ---- */

fmi2Status model_outputs(rc_instance *inst) {
    support *s = S(inst);
    int d, k;
    for (d = 0; d < NDIR; d++) {
        double f = 0.0, u = inst->r[s->iu[d]], m = 0.0;
        if (s->ready) {
            for (k = 0; k < s->n; k++) m += s->k_term[d][k] * s->q[d][k];
            f = -(s->k_inst[d] * u - m);
        }
        inst->r[s->iF[d]] = f;
    }
    return fmi2OK;
}

fmi2Status model_enter_initialization(rc_instance *inst) {
    (void)inst;
    return fmi2OK;
}

fmi2Status model_exit_initialization(rc_instance *inst) {
    support *s = S(inst);
    int d, k;
    s->ready = 0;
    s->out_of_range = 0;
    if (read_parameters(inst, s) != fmi2OK) return fmi2Error;
    if (set_temperature(inst, s, inst->r[s->iT]) != fmi2OK) return fmi2Error;
    s->ready = 1;
    for (d = 0; d < NDIR; d++) {
        s->u0[d] = inst->r[s->iu[d]];
        s->v0[d] = inst->r[s->iv[d]];
        for (k = 0; k < s->n; k++) s->q[d][k] = s->u0[d]; /* relaxed at the initial displacement */
    }
    return fmi2OK;
}

fmi2Status model_do_step(rc_instance *inst, double t, double h) {
    support *s = S(inst);
    double u[NDIR], v[NDIR], T = inst->r[s->iT];
    int d, k;
    for (d = 0; d < NDIR; d++) {
        u[d] = inst->r[s->iu[d]];
        v[d] = inst->r[s->iv[d]];
    }
    for (d = 0; d < NDIR; d++)
        if (!isfinite(u[d]) || !isfinite(v[d]) || !isfinite(T)) {
            rc_log(inst, fmi2Error, "non-finite input at t=%g: %s = %g, %s = %g, temperature %g", t, DISP[d], u[d],
                   VEL[d], v[d], T);
            return fmi2Error;
        }
    if (T != s->T && set_temperature(inst, s, T) != fmi2OK) return fmi2Error;
    weights(s, h);
    for (d = 0; d < NDIR; d++) {
        for (k = 0; k < s->n; k++)
            s->q[d][k] = s->a[k] * s->q[d][k] + s->cu0[k] * s->u0[d] + s->cv0[k] * s->v0[d] + s->cu1[k] * u[d] +
                         s->cv1[k] * v[d];
        s->u0[d] = u[d];
        s->v0[d] = v[d];
    }
    return fmi2OK;
}

fmi2Status model_reset(rc_instance *inst) {
    support *s = S(inst);
    s->ready = 0;
    s->key_valid = 0;
    memset(s->q, 0, sizeof s->q);
    return fmi2OK;
}

void model_free(rc_instance *inst) {
    rc_free(inst, inst->model);
    inst->model = NULL;
}
