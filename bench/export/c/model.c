/*
 * model.c - the innovations model of an identified engine model as an FMI 2.0 CS FMU
 * (bench/export; the numbers of the model are in the generated config.h).
 *
 *   w_j(t) = z_j(t - d_j),   z_j = (prod_c ue_c^p_jc - term_offset_j) / term_scale_j
 *   ue_c   = gain_<c> * (u_c - bias_<c>)              (input-gain / input-bias faults)
 * and, with a delay schedule (HAS_SCHEDULE, identification/_schedule.py), for a scheduled term
 * (SCHED[j]: it reads a scheduled input)
 *   w_j(t) = (1 - f) z_j(s - i) + f z_j(s - i - 1),  s = t - d_j, i = floor(v(s)), f = v(s) - i,
 *   v(s)   = clip(sum_k c_k feature_k(ue(s)), 0, v_max)       (eval_delay of config.h)
 * zero for a position < 0 (identification._schedule.fractional_delay); v is the schedule of
 * the faulted channels ue, as reference_simulation / model.simulate of the faulted inputs.
 *   y(t)   = H x(t) + A w(t) + nu(t) + output_offset + bias_<y>       (output-bias fault)
 *   x(t+1) = Phi x(t) + G w(t) + K nu(t),    x(0) = 0, z = 0 before the start
 *   nu(t)  = L e(t), R = L L', e(t) ~ N(0, I): xoshiro256** seeded by splitmix64(seed),
 *            Box-Muller, p deviates per sample in output order (fmus/common/prng.h);
 *            nu = 0 with noise_enable = false.
 *
 * Sample k lives on the communication point t_k = startTime + k Ts: an output read at t_k is
 * y(k) of the inputs set at t_k (the glue calls model_refresh after a set), and
 * fmi2DoStep(t_k, Ts) commits sample k and moves to k + 1.  Only h = Ts is accepted.
 */
#include <math.h>
#include <stddef.h>
#include <string.h>
#include "fmi2_glue.h"
#include "config.h"
#include "prng.h"

const char *const MODEL_IDENTIFIER_STRING = MODEL_ID_STRING;

typedef struct {
    double r[N_REAL];
    fmi2Integer i[N_INTEGER];
    fmi2Boolean b[N_BOOLEAN];
    double x[N_STATES_1];          /* x(k) */
    double zring[RING * N_TERMS_1]; /* z(k - RING + 1 .. k), slot k % RING */
    double vring[RING];            /* v(k - RING + 1 .. k) of the schedule (0 without one) */
    double nu[N_OUT];              /* nu(k) */
    long long k;                   /* current sample */
    Prng rng;
} ModelData;

/* the variable table, model_data_size, model_variables, model_reset, model_free */
#include "model_data.h"

/* z(k) and v(k) of the current inputs: the faulted channels, the terms (eval_terms of
 * config.h), standardised as identification's model_inputs does it, and the schedule's v of
 * the same channels (eval_delay; 0 without a schedule, NaN where a feature is not finite) */
static void current_terms(const ModelData *m, double *z, double *v)
{
    double ue[N_CH];
    int c, j;
    for (c = 0; c < N_CH; c++)
        ue[c] = m->r[R_GAIN + c] * (m->r[R_U + c] - m->r[R_UBIAS + c]);
    eval_terms(ue, z);
    for (j = 0; j < N_TERMS; j++) z[j] = (z[j] - TOFF[j]) * (1.0 / TSCALE[j]);
#if HAS_SCHEDULE
    *v = eval_delay(ue);
#else
    *v = 0.0;
#endif
}

/* z_j at sample pos (0 <= pos <= k): the current z(k) (not yet in the ring while
 * model_refresh runs), an earlier one from the ring */
static double z_at(const ModelData *m, const double *z, long long pos, int j)
{
    return pos == m->k ? z[j] : m->zring[(pos % RING) * N_TERMS_1 + j];
}

/* w(k) from the ring (delayed terms) and z(k), v(k) (what sample k itself reads) */
static void model_inputs(const ModelData *m, const double *z, double v, double *w)
{
    int j;
    for (j = 0; j < N_TERMS; j++) {
        long long s = m->k - DELAY[j];
        if (s < 0) {
            w[j] = 0.0;
        } else if (SCHED[j]) {
            /* (1 - f) z(s - i) + f z(s - i - 1), i = floor(v(s)), f = v(s) - i; 0 before 0 */
            double vs = s == m->k ? v : m->vring[s % RING];
            double fl, f, w0, w1, z0, z1;
            long long p0, p1;
            if (!(vs == vs)) { /* a feature not finite: do_step reports it */
                w[j] = NAN;
                continue;
            }
            fl = floor(vs);
            f = vs - fl;
            p0 = s - (long long)fl;
            p1 = p0 - 1;
            w0 = p0 >= 0 ? 1.0 - f : 0.0;
            w1 = p1 >= 0 ? f : 0.0;
            z0 = p0 >= 0 ? z_at(m, z, p0, j) : 0.0;
            z1 = p1 >= 0 ? z_at(m, z, p1, j) : 0.0;
            w[j] = w0 * z0 + w1 * z1;
        } else {
            w[j] = z_at(m, z, s, j);
        }
    }
}

static void draw_noise(ModelData *m)
{
    double e[N_OUT];
    int i, l;
    if (!m->b[B_NOISE]) {
        for (i = 0; i < N_OUT; i++) m->nu[i] = 0.0;
        return;
    }
    for (i = 0; i < N_OUT; i++) e[i] = prng_normal(&m->rng);
    for (i = 0; i < N_OUT; i++) {
        double v = 0.0;
        for (l = 0; l <= i; l++) v += LCHOL[i * N_OUT + l] * e[l];
        m->nu[i] = v;
    }
}

void model_refresh(Instance *comp)
{
    ModelData *m = M(comp);
    double z[N_TERMS_1], w[N_TERMS_1], v;
    int i, l, j;
    current_terms(m, z, &v);
    model_inputs(m, z, v, w);
    for (i = 0; i < N_OUT; i++) {
        double v = 0.0;
        for (l = 0; l < N_STATES; l++) v += H[i * N_STATES_1 + l] * m->x[l];
        for (j = 0; j < N_TERMS; j++) v += A[i * N_TERMS_1 + j] * w[j];
        m->r[R_Y + i] = v + m->nu[i] + YOFF[i] + m->r[R_YBIAS + i];
    }
}

fmi2Status model_exit_initialization(Instance *comp)
{
    ModelData *m = M(comp);
    memset(m->x, 0, sizeof m->x);
    memset(m->zring, 0, sizeof m->zring);
    memset(m->vring, 0, sizeof m->vring);
    m->k = 0;
    prng_seed(&m->rng, (uint64_t)(int64_t)m->i[I_SEED]);
    draw_noise(m);
    model_refresh(comp);
    return fmi2OK;
}

fmi2Status model_do_step(Instance *comp, double h)
{
    ModelData *m = M(comp);
    double z[N_TERMS_1], w[N_TERMS_1], xn[N_STATES_1], vk;
    int i, l, j;
    if (fabs(h - SAMPLE_TIME) > 1e-6 * SAMPLE_TIME) {
        glue_log(comp, fmi2Error, "logStatusError",
                 "fmi2DoStep: communication step %.17g s is not the model's sample time %.17g s", h,
                 SAMPLE_TIME);
        return fmi2Error;
    }
    current_terms(m, z, &vk);
    if (!(vk == vk)) {
        glue_log(comp, fmi2Error, "logStatusError",
                 "fmi2DoStep: the delay schedule's v is not finite at sample %lld (a feature of "
                 "the faulted input channels is NaN or inf)", m->k);
        comp->state = ST_Error;
        return fmi2Error;
    }
    for (j = 0; j < N_TERMS; j++) m->zring[(m->k % RING) * N_TERMS_1 + j] = z[j];
    m->vring[m->k % RING] = vk;
    model_inputs(m, z, vk, w);
    for (i = 0; i < N_STATES; i++) {
        double v = 0.0;
        for (l = 0; l < N_STATES; l++) v += PHI[i * N_STATES_1 + l] * m->x[l];
        for (j = 0; j < N_TERMS; j++) v += G[i * N_TERMS_1 + j] * w[j];
        for (l = 0; l < N_OUT; l++) v += K[i * N_OUT + l] * m->nu[l];
        xn[i] = v;
    }
    for (i = 0; i < N_STATES; i++) {
        if (!isfinite(xn[i])) {
            glue_log(comp, fmi2Error, "logStatusError", "fmi2DoStep: non-finite state at sample %lld", m->k + 1);
            comp->state = ST_Error;
            return fmi2Error;
        }
        m->x[i] = xn[i];
    }
    m->k++;
    draw_noise(m);
    comp->time = comp->startTime + (double)m->k * SAMPLE_TIME;
    model_refresh(comp);
    return fmi2OK;
}
