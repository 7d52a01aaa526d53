/*
 * controller.c -- native sampled AMB controller (4 channels): executes the discrete state space that
 * fmus/controller designed with python-control at build time, with the sampled-data timing convention
 * of docs/fmus.md ("Native FMUs"):
 *
 *  - samples at t_k = t0 + k Ts from an integer counter (t0 from fmi2SetupExperiment);
 *  - doStep(t, h) takes every sample with t_k < t + h - eps (eps = 1e-6 Ts), in order, each from the
 *    inputs set before the doStep: v_k = ADC(k_s y), e_k = exc, w_k = Cd x_k + Dd v_k,
 *    x_{k+1} = Ad x_k + Bd v_k; command c_k = DAC(w_k + e_k) on a channel the law drives, c_k = e_k on
 *    the others (ADC/DAC = clip + mid-tread rounding when quantization is on, identity otherwise);
 *  - the analog command a(s) = c_k on [t_k + D, t_{k+1} + D), 0 before t_0 + D, with
 *    D = computation_delay Ts + extra_delay;
 *  - ch_k.u after doStep(t, h) is the average of a(s) over [t, t + h] (no direct feedthrough);
 *    ch_k.v = k_s y (direct feedthrough of ch_k.y).
 *
 * Resources (written by fmus/native/controller.py): one or more designs d<j>, each keyed by the exact
 * law strings it was built from and its sample period. A design stores the law's matrices without the
 * factors that depend on sensor_gain; those (gain_units "A/m": inputs times 1/(k_a k_s); modal
 * kx_compensation: D minus k_x/(k_a k_i k_s) T T_s^-1) are applied here at exitInitializationMode,
 * in the operation order of fmus/controller/laws.py, so sensor_gain stays a free parameter.
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "model.h"

#define N_CH 4
#define RING 16          /* c_j kept for the samples of earlier steps; D <= 11 Ts needs <= 13 */
#define MAX_KEYS 64

typedef struct {
    long n, m;                       /* states, used channels */
    const double *A, *B, *C, *D;     /* restoring law G (no feedback sign, no k_s-dependent factors) */
    const int64_t *channels;         /* [m], 1-based */
    double Ts;                       /* s */
    const double *comp, *comp_T, *comp_Tsinv;  /* [k_x, k_a, k_i], T (2x2), T_s^-1 (2x2), or NULL */
    const double *am_ka;             /* k_a [A/V] of gain_units "A/m", or NULL */
    long n_keys;
    const char *keys[MAX_KEYS];      /* law strings this design answers to */
} Design;

typedef struct {
    long n_designs;
    Design *designs;
    long nmax, mmax;
    /* variable indices */
    long r_ts, r_ks, r_adc_range, r_dac_range, r_extra;
    long i_adc_bits, i_dac_bits, i_cdelay, b_quant, s_law;
    long r_y[N_CH], r_exc[N_CH], r_u[N_CH], r_v[N_CH];
    /* the chosen design, sensor_gain applied: x+ = Ad x + Bd v, w = Cd x + Dd v */
    const Design *d;
    double *Ad, *Bd, *Cd, *Dd;       /* preallocated for nmax, mmax */
    long n, m, ch[N_CH];             /* ch: 0-based channel of law input/output i */
    double *x, *xn, *v, *w;
    /* run-time parameters */
    double Ts, ks, t0, eps, delta;   /* delta = D / Ts */
    int quant;
    double adc_lsb, adc_fs, dac_lsb, dac_fs;
    /* sample history: c of sample j in ring[j % RING] */
    long long k_next;
    double ring[RING][N_CH];
    int ready;
} Ctl;

/* ---- kernels on plain arrays ---- */

/* Clip to [-fs, fs] after rounding to the LSB, as fmus.controller.converters.quantize (NaN stays NaN). */
static double quantize(double v, double lsb, double fs)
{
    double out = rint(v * (1.0 / lsb)) * lsb;
    if (out > fs)
        out = fs;
    if (out < -fs)
        out = -fs;
    return out;
}

/* One controller sample from the held inputs y [m], exc [V] (N_CH each): commands c [V] (N_CH). */
static void ctl_sample(Ctl *m, const double *y, const double *exc, double *c)
{
    const long n = m->n, nu = m->m;
    for (long i = 0; i < nu; i++) {
        double v = m->ks * y[m->ch[i]];
        m->v[i] = m->quant ? quantize(v, m->adc_lsb, m->adc_fs) : v;
    }
    for (long i = 0; i < nu; i++) {
        double a = 0.0, b = 0.0;
        for (long j = 0; j < n; j++)
            a += m->Cd[i * n + j] * m->x[j];
        for (long j = 0; j < nu; j++)
            b += m->Dd[i * nu + j] * m->v[j];
        m->w[i] = a + b;
    }
    for (long i = 0; i < n; i++) {
        double a = 0.0, b = 0.0;
        for (long j = 0; j < n; j++)
            a += m->Ad[i * n + j] * m->x[j];
        for (long j = 0; j < nu; j++)
            b += m->Bd[i * nu + j] * m->v[j];
        m->xn[i] = a + b;
    }
    memcpy(m->x, m->xn, (size_t)n * sizeof(double));
    for (int k = 0; k < N_CH; k++)
        c[k] = exc[k];
    for (long i = 0; i < nu; i++) {
        double s = m->w[i] + exc[m->ch[i]];
        c[m->ch[i]] = m->quant ? quantize(s, m->dac_lsb, m->dac_fs) : s;
    }
}

/* Length (in units of Ts) of [j + delta, j + 1 + delta) within the window [ta, tb]; an overlap within
 * 1e-6 Ts of nothing or of the whole window is snapped (the sampling tolerance eps), so a value held
 * over a whole step comes out exactly. */
static double overlap(double ta, double tb, long long j, double delta)
{
    double lo = (double)j + delta, hi = lo + 1.0;
    double ov = (hi < tb ? hi : tb) - (lo > ta ? lo : ta);
    double w = tb - ta, tol = 1e-6 < 1e-3 * w ? 1e-6 : 1e-3 * w;
    if (ov <= tol)
        return 0.0;
    if (ov >= w - tol)
        return w;
    return ov;
}

/* ---- FMI model callbacks ---- */

static fmi2Status ctl_err_array(rc_instance *inst, const char *name, const char *what)
{
    rc_log(inst, fmi2Error, "resource array '%s' %s", name, what);
    return fmi2Error;
}

static fmi2Status read_design(rc_instance *inst, long j, Design *d)
{
    char name[64];
#define KEY(suffix) (snprintf(name, sizeof name, "d%ld.%s", j, suffix), name)
    const int64_t *dims = rc_i64(inst, KEY("dims"), 2, NULL);
    const double *ts = rc_f64(inst, KEY("sample_period"), 1, NULL);
    const int64_t *nk = rc_i64(inst, KEY("n_keys"), 1, NULL);
    if (!dims || !ts || !nk)
        return fmi2Error;
    d->n = (long)dims[0];
    d->m = (long)dims[1];
    d->Ts = ts[0];
    if (d->n < 0 || d->n > 4096 || d->m < 1 || d->m > N_CH)
        return ctl_err_array(inst, KEY("dims"), "holds an impossible size");
    if (!(d->A = rc_f64(inst, KEY("A"), (size_t)(d->n * d->n), NULL)) && d->n)
        return fmi2Error;
    if (!(d->B = rc_f64(inst, KEY("B"), (size_t)(d->n * d->m), NULL)) && d->n)
        return fmi2Error;
    if (!(d->C = rc_f64(inst, KEY("C"), (size_t)(d->m * d->n), NULL)) && d->n)
        return fmi2Error;
    if (!(d->D = rc_f64(inst, KEY("D"), (size_t)(d->m * d->m), NULL)))
        return fmi2Error;
    if (!(d->channels = rc_i64(inst, KEY("channels"), (size_t)d->m, NULL)))
        return fmi2Error;
    for (long i = 0; i < d->m; i++)
        if (d->channels[i] < 1 || d->channels[i] > N_CH)
            return ctl_err_array(inst, KEY("channels"), "holds a channel outside 1..4");
    size_t count = 0;
    d->comp = rc_f64_opt(inst, KEY("comp"), &count);
    if (d->comp) {
        if (count != 3 || d->m != 2)
            return ctl_err_array(inst, KEY("comp"), "must hold [k_x, k_a, k_i] of a two-channel law");
        if (!(d->comp_T = rc_f64(inst, KEY("comp_T"), 4, NULL)) ||
            !(d->comp_Tsinv = rc_f64(inst, KEY("comp_Tsinv"), 4, NULL)))
            return fmi2Error;
    }
    d->am_ka = rc_f64_opt(inst, KEY("am_ka"), &count);
    if (d->am_ka && count != 1)
        return ctl_err_array(inst, KEY("am_ka"), "must hold one number");
    d->n_keys = (long)nk[0];
    if (d->n_keys < 1 || d->n_keys > MAX_KEYS)
        return ctl_err_array(inst, KEY("n_keys"), "must be in 1..64");
    for (long k = 0; k < d->n_keys; k++) {
        snprintf(name, sizeof name, "d%ld.key%ld", j, k);
        if (!(d->keys[k] = rc_utf8(inst, name)))
            return fmi2Error;
    }
#undef KEY
    return fmi2OK;
}

fmi2Status model_instantiate(rc_instance *inst)
{
    Ctl *m = rc_calloc(inst, 1, sizeof(Ctl));
    if (!m)
        return fmi2Error;
    inst->model = m;
    const int64_t *nd = rc_i64(inst, "n_designs", 1, NULL);
    if (!nd)
        return fmi2Error;
    if (nd[0] < 1 || nd[0] > 1024)
        return ctl_err_array(inst, "n_designs", "must be in 1..1024");
    m->n_designs = (long)nd[0];
    if (!(m->designs = rc_calloc(inst, (size_t)m->n_designs, sizeof(Design))))
        return fmi2Error;
    for (long j = 0; j < m->n_designs; j++) {
        if (read_design(inst, j, &m->designs[j]) != fmi2OK)
            return fmi2Error;
        if (m->designs[j].n > m->nmax)
            m->nmax = m->designs[j].n;
        if (m->designs[j].m > m->mmax)
            m->mmax = m->designs[j].m;
    }
    size_t n = (size_t)m->nmax, nu = (size_t)m->mmax;
    m->Ad = rc_calloc(inst, n * n + 1, sizeof(double));
    m->Bd = rc_calloc(inst, n * nu + 1, sizeof(double));
    m->Cd = rc_calloc(inst, nu * n + 1, sizeof(double));
    m->Dd = rc_calloc(inst, nu * nu, sizeof(double));
    m->x = rc_calloc(inst, n + 1, sizeof(double));
    m->xn = rc_calloc(inst, n + 1, sizeof(double));
    m->v = rc_calloc(inst, nu, sizeof(double));
    m->w = rc_calloc(inst, nu, sizeof(double));
    if (!m->Ad || !m->Bd || !m->Cd || !m->Dd || !m->x || !m->xn || !m->v || !m->w)
        return fmi2Error;

    int ok = 1;
    ok &= (m->r_ts = rc_real_index(inst, "sample_period", 1)) >= 0;
    ok &= (m->r_ks = rc_real_index(inst, "sensor_gain", 1)) >= 0;
    ok &= (m->r_adc_range = rc_real_index(inst, "adc_range", 1)) >= 0;
    ok &= (m->r_dac_range = rc_real_index(inst, "dac_range", 1)) >= 0;
    ok &= (m->r_extra = rc_real_index(inst, "extra_delay", 1)) >= 0;
    ok &= (m->i_adc_bits = rc_int_index(inst, "adc_bits", 1)) >= 0;
    ok &= (m->i_dac_bits = rc_int_index(inst, "dac_bits", 1)) >= 0;
    ok &= (m->i_cdelay = rc_int_index(inst, "computation_delay", 1)) >= 0;
    ok &= (m->b_quant = rc_bool_index(inst, "quantization", 1)) >= 0;
    ok &= (m->s_law = rc_string_index(inst, "law", 1)) >= 0;
    char name[32];
    for (int k = 0; k < N_CH; k++) {
        snprintf(name, sizeof name, "ch_%d.y", k + 1);
        ok &= (m->r_y[k] = rc_real_index(inst, name, 1)) >= 0;
        snprintf(name, sizeof name, "ch_%d.exc", k + 1);
        ok &= (m->r_exc[k] = rc_real_index(inst, name, 1)) >= 0;
        snprintf(name, sizeof name, "ch_%d.u", k + 1);
        ok &= (m->r_u[k] = rc_real_index(inst, name, 1)) >= 0;
        snprintf(name, sizeof name, "ch_%d.v", k + 1);
        ok &= (m->r_v[k] = rc_real_index(inst, name, 1)) >= 0;
    }
    return ok ? fmi2OK : fmi2Error;
}

fmi2Status model_enter_initialization(rc_instance *inst)
{
    (void)inst;
    return fmi2OK;
}

static fmi2Status bad(rc_instance *inst, const char *name, const char *what, double v)
{
    rc_log(inst, fmi2Error, "%s: must be %s, got %.17g", name, what, v);
    return fmi2Error;
}

/* Validate the parameters (ControllerParameters and the timing convention's rules). */
static fmi2Status check_parameters(rc_instance *inst, Ctl *m)
{
    const long reals[4] = {m->r_ts, m->r_ks, m->r_adc_range, m->r_dac_range};
    static const char *const names[4] = {"sample_period", "sensor_gain", "adc_range", "dac_range"};
    for (int k = 0; k < 4; k++) {
        double v = inst->r[reals[k]];
        if (!isfinite(v) || v <= 0)
            return bad(inst, names[k], "a finite number > 0", v);
    }
    const long bits[2] = {m->i_adc_bits, m->i_dac_bits};
    static const char *const bit_names[2] = {"adc_bits", "dac_bits"};
    for (int k = 0; k < 2; k++)
        if (inst->i[bits[k]] < 1 || inst->i[bits[k]] > 32)
            return bad(inst, bit_names[k], "an integer in 1..32", inst->i[bits[k]]);
    int cd = inst->i[m->i_cdelay];
    if (cd != 0 && cd != 1)
        return bad(inst, "computation_delay", "0 or 1", cd);
    double ts = inst->r[m->r_ts], extra = inst->r[m->r_extra];
    if (!isfinite(extra) || extra < 0)
        return bad(inst, "extra_delay", "a finite number >= 0", extra);
    if (extra > 10.0 * ts * (1.0 + 1e-12)) /* as fmus.controller.sampled.total_delay */
        return bad(inst, "extra_delay", "at most 10 sample periods", extra);
    return fmi2OK;
}

/* The design whose key equals (law, sample_period); fmi2Error naming the parameter otherwise. */
static const Design *choose_design(rc_instance *inst, Ctl *m)
{
    const char *law = inst->s[m->s_law];
    double ts = inst->r[m->r_ts];
    int law_known = 0;
    for (long j = 0; j < m->n_designs; j++) {
        const Design *d = &m->designs[j];
        for (long k = 0; k < d->n_keys; k++)
            if (strcmp(d->keys[k], law) == 0) {
                law_known = 1;
                if (d->Ts == ts)
                    return d;
            }
    }
    if (law_known)
        rc_log(inst, fmi2Error,
               "%s.sample_period: this native FMU holds the law only for other sample periods (not %.17g s); "
               "rebuild with rotorcosim build-fmus --ssp YOUR_SYSTEM", inst->instance_name, ts);
    else
        rc_log(inst, fmi2Error,
               "%s.law: this native FMU holds %ld design%s built for other laws; rebuild with rotorcosim "
               "build-fmus --ssp YOUR_SYSTEM", inst->instance_name, m->n_designs, m->n_designs == 1 ? "" : "s");
    return NULL;
}

/* Ad, Bd, Cd, Dd of the chosen design with sensor_gain applied, as fmus.controller.laws does it. */
static void apply_design(Ctl *m, const Design *d)
{
    const long n = d->n, nu = d->m;
    m->d = d;
    m->n = n;
    m->m = nu;
    for (long i = 0; i < nu; i++)
        m->ch[i] = (long)d->channels[i] - 1;
    if (n) {
        memcpy(m->Ad, d->A, (size_t)(n * n) * sizeof(double));
        memcpy(m->Bd, d->B, (size_t)(n * nu) * sizeof(double));
    }
    memcpy(m->Dd, d->D, (size_t)(nu * nu) * sizeof(double));
    if (d->comp) {
        /* K = (k_x / (k_a k_i k_s)) T T_s^-1 (modal.compensation_gain); G gets D - K */
        double coef = d->comp[0] / (d->comp[1] * d->comp[2] * m->ks);
        double cT[4];
        for (int k = 0; k < 4; k++)
            cT[k] = coef * d->comp_T[k];
        for (int r = 0; r < 2; r++)
            for (int c = 0; c < 2; c++)
                m->Dd[r * 2 + c] -= cT[r * 2] * d->comp_Tsinv[c] + cT[r * 2 + 1] * d->comp_Tsinv[2 + c];
    }
    if (d->am_ka) {
        /* gain_units "A/m": G times 1 / (k_a k_s), an input scaling (python-control scales B and D) */
        double s = 1.0 / (d->am_ka[0] * m->ks);
        for (long k = 0; k < n * nu; k++)
            m->Bd[k] *= s;
        for (long k = 0; k < nu * nu; k++)
            m->Dd[k] *= s;
    }
    /* negative feedback u = -G v */
    for (long k = 0; k < nu * n; k++)
        m->Cd[k] = -d->C[k];
    for (long k = 0; k < nu * nu; k++)
        m->Dd[k] = -m->Dd[k];
}

static void ctl_restart(Ctl *m)
{
    m->k_next = 0;
    memset(m->ring, 0, sizeof m->ring);
    if (m->n)
        memset(m->x, 0, (size_t)m->n * sizeof(double));
}

fmi2Status model_exit_initialization(rc_instance *inst)
{
    Ctl *m = inst->model;
    if (check_parameters(inst, m) != fmi2OK)
        return fmi2Error;
    const Design *d = choose_design(inst, m);
    if (!d)
        return fmi2Error;
    m->Ts = inst->r[m->r_ts];
    m->ks = inst->r[m->r_ks];
    m->t0 = inst->start_time;
    m->eps = 1e-6 * m->Ts;
    m->delta = (double)inst->i[m->i_cdelay] + inst->r[m->r_extra] / m->Ts;
    m->quant = inst->b[m->b_quant] != 0;
    m->adc_fs = inst->r[m->r_adc_range];
    m->dac_fs = inst->r[m->r_dac_range];
    m->adc_lsb = ldexp(2.0 * m->adc_fs, -inst->i[m->i_adc_bits]); /* 2 fs / 2**bits, exact */
    m->dac_lsb = ldexp(2.0 * m->dac_fs, -inst->i[m->i_dac_bits]);
    apply_design(m, d);
    ctl_restart(m);
    for (int k = 0; k < N_CH; k++) {
        inst->r[m->r_u[k]] = 0.0; /* before the first doStep: a(s) = 0 */
        inst->r[m->r_v[k]] = m->ks * inst->r[m->r_y[k]];
    }
    m->ready = 1;
    return fmi2OK;
}

fmi2Status model_do_step(rc_instance *inst, double t, double h)
{
    Ctl *m = inst->model;
    double y[N_CH], exc[N_CH], acc[N_CH] = {0.0, 0.0, 0.0, 0.0};
    for (int k = 0; k < N_CH; k++) {
        y[k] = inst->r[m->r_y[k]];
        exc[k] = inst->r[m->r_exc[k]];
    }
    const double ta = (t - m->t0) / m->Ts, tb = (t + h - m->t0) / m->Ts;
    /* commands of earlier steps that are still (or already) active in [t, t + h] */
    long long first = m->k_next - RING < 0 ? 0 : m->k_next - RING;
    for (long long j = first; j < m->k_next; j++) {
        double ov = overlap(ta, tb, j, m->delta);
        if (ov != 0.0)
            for (int k = 0; k < N_CH; k++)
                acc[k] += m->ring[j % RING][k] * ov;
    }
    /* the samples of this step, from the inputs set before it */
    while (m->t0 + (double)m->k_next * m->Ts < t + h - m->eps) {
        double *c = m->ring[m->k_next % RING];
        ctl_sample(m, y, exc, c);
        double ov = overlap(ta, tb, m->k_next, m->delta);
        if (ov != 0.0)
            for (int k = 0; k < N_CH; k++)
                acc[k] += c[k] * ov;
        m->k_next++;
    }
    const double width = tb - ta;
    for (int k = 0; k < N_CH; k++) {
        inst->r[m->r_u[k]] = acc[k] / width;
        inst->r[m->r_v[k]] = m->ks * y[k];
    }
    return fmi2OK;
}

fmi2Status model_outputs(rc_instance *inst)
{
    Ctl *m = inst->model;
    double ks = m->ready ? m->ks : inst->r[m->r_ks];
    for (int k = 0; k < N_CH; k++)
        inst->r[m->r_v[k]] = ks * inst->r[m->r_y[k]]; /* u has no direct feedthrough */
    return fmi2OK;
}

fmi2Status model_reset(rc_instance *inst)
{
    Ctl *m = inst->model;
    m->ready = 0;
    ctl_restart(m);
    return fmi2OK;
}

void model_free(rc_instance *inst)
{
    Ctl *m = inst->model;
    if (m) {
        rc_free(inst, m->designs);
        rc_free(inst, m->Ad);
        rc_free(inst, m->Bd);
        rc_free(inst, m->Cd);
        rc_free(inst, m->Dd);
        rc_free(inst, m->x);
        rc_free(inst, m->xn);
        rc_free(inst, m->v);
        rc_free(inst, m->w);
    }
    rc_free(inst, m);
    inst->model = NULL;
}
