/*
 * monitor.c - the streaming score-statistic monitor of an identified model as an FMI 2.0 CS FMU
 * (bench/export; model, faults and kernel layout in the generated config.h).
 *
 * Per sample (eqs. 4-12 of the paper) the kernel of monitoring/_stream_kernel.c, packed with
 * these sources as stream_kernel.c, runs the steady-state Kalman predictor with the model's K,
 *   nu = y - y_off - H x - A w,   x+ = (Phi - K H) x + (G - K A) w + K (y - y_off),
 * the sensitivity recursions of every fault, dnu_a = dy_a - H dx_a - A dw_a,
 *   dx_a+ = (Phi - K H) dx_a + (G - K A) dw_a + K dy_a,
 * whitened by R = L L': s_a = -de_a' e, I_ab = de_a' de_b, summed from sample burn_in on into
 * U and I, and W_U = U' I^-1 U (joint, eq. 11), W_U[a] = U_a^2 / I_aa (marginal).
 * With a delay schedule (HAS_SCHEDULE, identification/_schedule.py) each input row passed to
 * the kernel carries N_CH + 1 values, the last the schedule's v(t) = clip(sum_k c_k f_k(u(t)),
 * 0, v_max) of the raw input channels (eval_delay of config.h, as StreamingMonitor._with_delay),
 * and the scheduled terms (the kernel's sched flags in IP) are read at s - v(s), s = t - d_j,
 * between samples; the kernel keeps the v ring at the end of its state.
 *
 * fmi2DoStep(t_k, Ts) consumes the inputs set for sample k (measured outputs and input
 * channels); the outputs read afterwards are the statistics through sample k.  While I is
 * singular (the burn-in) W_U is 0 and `valid` false; alarm = valid and W_U > threshold.
 */
#include <math.h>
#include <stddef.h>
#include <string.h>
#include "fmi2_glue.h"
#include "config.h"

const char *const MODEL_IDENTIFIER_STRING = MODEL_ID_STRING;

int eb_stream_run(const int *ip, const double *dp, double *st, long nsamp, const double *Y,
                  const double *Uin, double *out);

typedef struct {
    double r[N_REAL];
    fmi2Integer i[N_INTEGER];
    fmi2Boolean b[N_BOOLEAN];
    int ip[N_IP];
    double st[N_ST];
    double out[N_KOUT];
} ModelData;

/* the variable table, model_data_size, model_variables, model_reset, model_free */
#include "model_data.h"

/* outputs are computed in doStep only (no direct feedthrough) */
void model_refresh(Instance *comp) { (void)comp; }

static void publish(ModelData *m)
{
    const double *U = m->st + ST_U, *I = m->st + ST_U + N_FAULTS;
    double w = m->out[0];
    int a;
    m->b[B_VALID] = w == w;
    m->r[R_W] = w == w ? w : 0.0;
    for (a = 0; a < N_FAULTS; a++) {
        double iaa = I[a * N_FAULTS + a];
        m->r[R_W + 1 + a] = iaa > 0 ? U[a] * U[a] / iaa : 0.0;
    }
    m->b[B_ALARM] = m->b[B_VALID] && m->r[R_W] > m->r[R_THRESHOLD];
}

fmi2Status model_exit_initialization(Instance *comp)
{
    ModelData *m = M(comp);
    if (m->i[I_BURN_IN] < 0) {
        glue_log(comp, fmi2Error, "logStatusError", "fmi2ExitInitializationMode: burn_in must be >= 0; got %d",
                 (int)m->i[I_BURN_IN]);
        return fmi2Error;
    }
    memcpy(m->ip, IP, sizeof m->ip);
    m->ip[6] = (int)m->i[I_BURN_IN];
    memset(m->st, 0, sizeof m->st);
    m->out[0] = NAN;
    publish(m);
    return fmi2OK;
}

fmi2Status model_do_step(Instance *comp, double h)
{
    ModelData *m = M(comp);
    double uin[N_CH + 1];
    if (fabs(h - SAMPLE_TIME) > 1e-6 * SAMPLE_TIME) {
        glue_log(comp, fmi2Error, "logStatusError",
                 "fmi2DoStep: communication step %.17g s is not the model's sample time %.17g s", h,
                 SAMPLE_TIME);
        return fmi2Error;
    }
    /* the kernel's input row: the channels, then v(t) of them with a delay schedule */
    memcpy(uin, m->r + R_UIN, sizeof(double) * N_CH);
#if HAS_SCHEDULE
    uin[N_CH] = eval_delay(uin);
#endif
    if (eb_stream_run(m->ip, DP, m->st, 1, m->r + R_YIN, uin, m->out) != 0) {
        const char *why = "";
#if HAS_SCHEDULE
        if (!(uin[N_CH] == uin[N_CH])) why = " (or a feature of the delay schedule is not finite)";
#endif
        glue_log(comp, fmi2Error, "logStatusError", "fmi2DoStep: NaN or inf among the inputs at t = %g%s",
                 comp->time, why);
        return fmi2Error;
    }
    comp->time = comp->startTime + m->st[0] * SAMPLE_TIME;
    publish(m);
    return fmi2OK;
}
