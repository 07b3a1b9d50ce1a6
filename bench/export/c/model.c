/*
 * model.c - the innovations model of an identified engine model as an FMI 2.0 CS FMU
 * (bench/export; the numbers of the model are in the generated config.h).
 *
 *   w_j(t) = z_j(t - d_j),   z_j = (prod_c ue_c^p_jc - term_offset_j) / term_scale_j
 *   ue_c   = gain_<c> * (u_c - bias_<c>)              (input-gain / input-bias faults)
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
    double nu[N_OUT];              /* nu(k) */
    long long k;                   /* current sample */
    Prng rng;
} ModelData;

/* the variable table, model_data_size, model_variables, model_reset, model_free */
#include "model_data.h"

/* z(k) of the current inputs: the faulted channels, the terms (eval_terms of config.h),
 * standardised as identification's model_inputs does it */
static void current_terms(const ModelData *m, double *z)
{
    double ue[N_CH];
    int c, j;
    for (c = 0; c < N_CH; c++)
        ue[c] = m->r[R_GAIN + c] * (m->r[R_U + c] - m->r[R_UBIAS + c]);
    eval_terms(ue, z);
    for (j = 0; j < N_TERMS; j++) z[j] = (z[j] - TOFF[j]) * (1.0 / TSCALE[j]);
}

/* w(k) from the ring (delayed terms) and z(k) (undelayed terms) */
static void model_inputs(const ModelData *m, const double *z, double *w)
{
    int j;
    for (j = 0; j < N_TERMS; j++) {
        long long d = DELAY[j];
        if (d == 0) w[j] = z[j];
        else if (m->k >= d) w[j] = m->zring[((m->k - d) % RING) * N_TERMS_1 + j];
        else w[j] = 0.0;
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
    double z[N_TERMS_1], w[N_TERMS_1];
    int i, l, j;
    current_terms(m, z);
    model_inputs(m, z, w);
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
    m->k = 0;
    prng_seed(&m->rng, (uint64_t)(int64_t)m->i[I_SEED]);
    draw_noise(m);
    model_refresh(comp);
    return fmi2OK;
}

fmi2Status model_do_step(Instance *comp, double h)
{
    ModelData *m = M(comp);
    double z[N_TERMS_1], w[N_TERMS_1], xn[N_STATES_1];
    int i, l, j;
    if (fabs(h - SAMPLE_TIME) > 1e-6 * SAMPLE_TIME) {
        glue_log(comp, fmi2Error, "logStatusError",
                 "fmi2DoStep: communication step %.17g s is not the model's sample time %.17g s", h,
                 SAMPLE_TIME);
        return fmi2Error;
    }
    current_terms(m, z);
    for (j = 0; j < N_TERMS; j++) m->zring[(m->k % RING) * N_TERMS_1 + j] = z[j];
    model_inputs(m, z, w);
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
