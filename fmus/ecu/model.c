/*
 * model.c - ecu FMU: a production-style 10 ms fuel and spark task (fmus/MODEL.md section 2).
 *
 *   2.1 MAF feed-forward  m_air,cyl = mdot_cyl,est 120/(N n_cyl). mdot_cyl,est comes from the
 *       ECU's manifold observer dp/dt = (R T_m/V_m)(maf - k(N, p) p), mdot_cyl,est = k(N, p) p with
 *       the speed-density pumping coefficient k = eta_v(N, p) V_d N/(120 R T_m) (1.3). At steady
 *       state mdot_cyl,est = maf exactly, whatever the VE calibration; in a tip-in the throttle-flow
 *       surge that fills the manifold is not fuelled as cylinder air (air_observer = false: raw maf).
 *       m_f,des = m_air/afr_target x f_CLT
 *       x (1+trim_total), X-tau wall-wetting compensation (1.5, ECU X = wallwet_X_factor x plant X),
 *       then fuel_multiplier, then fpw = m/k_inj + t_dead,ECU(V) (Bosch table, 1.4).
 *   2.2 STFT: PI on e = (afr - afr_target)/afr_target, Ki(N) = ki_scale/(2 theta(N)),
 *       theta = t_d,ECU(N, maf) + tau_s; anti-windup stops the integrator where the TOTAL trim
 *       reaches +-trim_limit.
 *   2.3 LTFT: rpm x MAP block-learn table absorbing the STFT with time constant ltft_tau,
 *       bumpless transfer so the product (1+stft)(1+ltft) is unchanged by learning.
 *   Total trim (1+stft)(1+ltft)-1 clamped to +-trim_limit; closed_loop = false holds both trims at 0.
 *   2.5 Spark: MBT estimate (S3 Crossley & Cook) minus an idle torque reserve (~10 deg) and a
 *   knock retard near WOT, plus SA_offset.
 */
#include <math.h>
#include <stddef.h>
#include <string.h>
#include "fmi2_glue.h"
#include "config.h"
#include "model_vars.h"
#include "tables.h"

const char *const MODEL_IDENTIFIER_STRING = "ecu";

typedef struct {
    Vars v;
    double I;                          /* STFT integrator */
    double ltft_tab[LTFT_NR * LTFT_NL];
    double film;                       /* film estimate [g] */
    double p_obs;                      /* air-observer manifold pressure [Pa] */
    long long k;                       /* tasks run */
} ModelData;

MODEL_VARS_FIRST(ModelData);

size_t model_data_size(void) { return sizeof(ModelData); }

#define M(comp) ((ModelData *)(comp)->model)

void model_reset(Instance *comp)
{
    ModelData *m = M(comp);
    memset(m, 0, sizeof *m);
    vars_set_start(&m->v);
}

void model_free(Instance *comp) { (void)comp; }

/* clamp, interp and the Bosch dead-time, wall-wetting (ECU nominal = plant tables, scaled by
 * wallwet_X_factor) and eta_N tables: common/tables.h */

/* 2.1 warm-up enrichment f_CLT (S2 setDefaultWarmupFuelEnrichment) */
static const double CLT_X[12] = {-40, -30, -20, -10, 0, 10, 20, 30, 40, 50, 60, 70};
static const double CLT_F[12] = {1.50, 1.50, 1.42, 1.36, 1.28, 1.19, 1.12, 1.10, 1.06, 1.06, 1.03, 1.01};

static double f_clt(double clt)
{
    return clt >= 80.0 ? 1.0 : (clt >= 70.0 ? 1.01 + (1.0 - 1.01) * (clt - 70.0) / 10.0 : interp(CLT_X, CLT_F, 12, clt));
}

/* 2.2 ECU's own transport-delay estimate, same form as 1.7 */
static double td_ecu(double N, double maf)
{
    double mb = 0.5 * maf * 1e-3 * (1.0 + 1.0 / 14.7);
    if (mb < 1e-4) mb = 1e-4;
    return K_CYC_ECU * 120.0 / N + RHO_EXH_ECU * V_RUNNER_ECU / mb;
}

/* base spark [deg BTDC]: MBT (S3) minus idle reserve and knock retard (1.6 (A)) */
static double spark_base(double N, double ma_g, double map)
{
    double w = N * 0.10471975511965977; /* rad/s */
    double mbt = (0.26 + 0.00048 * w + 2.55 * ma_g) / (2.0 * (0.0028 + 0.05 * ma_g));
    double r_idle = N <= 800.0 ? 10.0 : (N >= 1300.0 ? 1.5 : 10.0 + (1.5 - 10.0) * (N - 800.0) / 500.0);
    double kn_rpm = N <= 3000.0 ? 1.0 : (N >= 5200.0 ? 0.6 : 1.0 - 0.4 * (N - 3000.0) / 2200.0);
    double r_knock = 5.0 * clamp((map - 70.0) / 30.0, 0.0, 1.0) * kn_rpm;
    return mbt - r_idle - r_knock;
}

/* 1.3 the ECU's VE calibration: eta_N(N) table (common/tables.h) x eta_p(p) with p_em = 101.3 kPa */

/* speed-density pumping coefficient k = eta_v V_d N/(120 R T_m) [kg/(s Pa)] */
static double pump_coeff(double N, double p)
{
    double pp = p > 500.0 ? p : 500.0;
    double ep = (9.5 - exp(log(P_EM_ECU / pp) * (1.0 / 1.35))) / 8.5;
    if (ep < 0.05) ep = 0.05;
    return ep * interp(ETAN_RPM, ETAN_VAL, 7, N) * V_D_ECU * N / (120.0 * RT_M_ECU);
}

/* manifold pressure at which the cylinders draw maf [g/s] (k(p) p is increasing in p): bisection */
static double p_for_flow(double N, double maf)
{
    double lo = 500.0, hi = 2.0e6; /* wide enough for any maf, even an implausible one */
    int i;
    for (i = 0; i < 60; i++) {
        double mid = 0.5 * (lo + hi);
        if (pump_coeff(N, mid) * mid * 1e3 < maf) lo = mid; else hi = mid;
    }
    return 0.5 * (lo + hi);
}

static int ltft_cell_of(double N, double map)
{
    int r = 0, l = 0;
    while (r < LTFT_NR - 1 && N >= LTFT_RPM_EDGES[r]) r++;
    while (l < LTFT_NL - 1 && map >= LTFT_MAP_EDGES[l]) l++;
    return r * LTFT_NL + l;
}

/* One ECU task. update = 0 computes the outputs only (initialisation). */
static void task(ModelData *m, int update)
{
    Vars *v = &m->v;
    const double Ts = v->task_period;
    double N = v->rpm;
    double maf = v->maf > 0.0 ? v->maf : 0.0;
    double map = v->map;
    int cell = ltft_cell_of(N, map);
    double ltft = v->closed_loop ? m->ltft_tab[cell] : 0.0;
    double lim = v->trim_limit;
    double stft = 0.0, total, m_air, mcyl, m_des, mdot_des, mdot_cmd, X, tau, m_cmd, tdead;

    tdead = interp(BOSCH_V, BOSCH_T, 8, v->VIgnition);
    v->t_dead_ecu = tdead;
    v->ltft_cell = cell;
    v->SA_base = 0.0;
    if (N < N_MIN_RUN) {
        /* stopped engine: no fuel, no spark scheduling, trims held */
        v->fpw = 0.0;
        v->fuel_cmd = 0.0;
        v->m_air_cyl = 0.0;
        v->SA = v->SA_offset;
        v->stft = v->closed_loop ? m->I : 0.0;
        v->ltft = ltft;
        v->trim_total = 0.0;
        return;
    }
    {
        double k_obs;
        if (m->k == 0 && !update) m->p_obs = p_for_flow(N, maf);   /* start in steady state */
        if (update && v->air_observer) {
            /* sub-steps with k frozen, each exact for the then linear manifold equation */
            const double hs = Ts / OBS_SUBSTEPS;
            int i;
            for (i = 0; i < OBS_SUBSTEPS; i++) {
                double kk = pump_coeff(N, m->p_obs);
                double pss = maf * 1e-3 / kk;
                m->p_obs = pss + (m->p_obs - pss) * exp(-hs * RT_M_ECU * kk / V_M_ECU);
            }
        }
        k_obs = pump_coeff(N, m->p_obs);
        mcyl = v->air_observer ? k_obs * m->p_obs * 1e3 : maf;
        v->map_est = v->air_observer ? m->p_obs * 1e-3 : map; /* no observer: report the measurement */
    }
    v->maf_cyl_est = mcyl;
    m_air = mcyl * 120.0 / (N * N_CYL);                  /* [g] per cylinder per cycle */
    v->theta = td_ecu(N, mcyl) + TAU_S_ECU;

    if (v->closed_loop) {
        double e = (v->afr - v->afr_target) / v->afr_target; /* lean -> e > 0 -> more fuel (2.2) */
        if (update && N >= N_MIN_CL) {
            double Ki = v->ki_scale / (2.0 * v->theta);
            double I_new = m->I + Ki * Ts * e;
            /* anti-windup: integrate only up to the value that puts the TOTAL trim on its limit */
            double I_hi = (1.0 + lim) / (1.0 + ltft) - 1.0 - v->kp * e;
            double I_lo = (1.0 - lim) / (1.0 + ltft) - 1.0 - v->kp * e;
            if (e > 0.0 && I_new > I_hi) I_new = m->I > I_hi ? m->I : I_hi;
            if (e < 0.0 && I_new < I_lo) I_new = m->I < I_lo ? m->I : I_lo;
            m->I = clamp(I_new, -lim, lim);
            /* 2.3 block learn with bumpless transfer of the integrator */
            if (v->ltft_enable && v->ltft_tau > 0.0) {
                double l_new = clamp(ltft + (Ts / v->ltft_tau) * m->I, -lim, lim);
                m->I = (1.0 + m->I) * (1.0 + ltft) / (1.0 + l_new) - 1.0;
                m->ltft_tab[cell] = l_new;
                ltft = l_new;
            }
        }
        stft = (N >= N_MIN_CL ? v->kp * e : 0.0) + m->I;
    } else {
        m->I = 0.0;
    }
    total = clamp((1.0 + stft) * (1.0 + ltft) - 1.0, -lim, lim);
    v->stft = stft;
    v->ltft = ltft;
    v->trim_total = total;

    m_des = m_air / v->afr_target * f_clt(v->Tcool) * (1.0 + total);
    mdot_des = m_des * N * N_CYL / 120.0;                /* [g/s] */
    {
        double pk = map;
        double bx = interp(WW_CLT, WW_BETA_CLT, 8, v->Tcool) * interp(WW_MAPX, WW_BETA_MAP, 8, pk);
        X = clamp(v->wallwet_X_factor * bx, 0.0, 0.95);
        tau = interp(WW_CLT, WW_TAU_CLT, 8, v->Tcool) * interp(WW_MAPX, WW_TAU_MAP, 8, pk);
    }
    if (m->k == 0 && !update) m->film = X * tau * mdot_des; /* start in steady state */
    if (v->wallwet_comp) mdot_cmd = (mdot_des - m->film / tau) / (1.0 - X); /* inverse X-tau (1.5) */
    else mdot_cmd = mdot_des;
    if (mdot_cmd < 0.0) mdot_cmd = 0.0;
    if (update) {
        /* film model driven by the compensator's own command (the excitation below is a
         * disturbance it does not know of); exact over one task for a held injection rate */
        double mss = X * tau * mdot_cmd;
        m->film = mss + (m->film - mss) * exp(-Ts / tau);
    }
    mdot_cmd *= v->fuel_multiplier;                      /* excitation after the trims (2.1) */
    if (mdot_cmd < 0.0) mdot_cmd = 0.0;
    m_cmd = mdot_cmd * 120.0 / (N * N_CYL);             /* [g] per cylinder per cycle */
    v->m_film_est = m->film;
    v->fuel_cmd = m_cmd * 1000.0;
    v->m_air_cyl = m_air * 1000.0;
    v->fpw = m_cmd > 1e-9 ? m_cmd / v->k_inj * 1000.0 + tdead : 0.0; /* fpw = 0 in fuel cut (5.20) */
    v->SA_base = spark_base(N, m_air, map);
    v->SA = v->SA_base + v->SA_offset;
}

fmi2Status model_exit_initialization(Instance *comp)
{
    ModelData *m = M(comp);
    Vars *v = &m->v;
    const char *bad = NULL;
    double val = 0.0;
#define REQUIRE(cond, name) if (!bad && !(cond)) { bad = #name; val = v->name; }
    REQUIRE(v->task_period > 0.0 && v->task_period <= 1.0, task_period)
    REQUIRE(v->trim_limit >= 0.0 && v->trim_limit < 1.0, trim_limit)
    REQUIRE(v->kp >= 0.0, kp)
    REQUIRE(v->ki_scale >= 0.0, ki_scale)
    REQUIRE(v->ltft_tau > 0.0, ltft_tau)
    REQUIRE(v->wallwet_X_factor >= 0.0, wallwet_X_factor)
    REQUIRE(v->afr_target > 5.0 && v->afr_target < 30.0, afr_target)
    REQUIRE(v->k_inj > 0.0, k_inj)
#undef REQUIRE
    if (bad) {
        glue_log(comp, fmi2Error, "logStatusError", "fmi2ExitInitializationMode: invalid %s = %g", bad, val);
        return fmi2Error;
    }
    m->k = 0;
    task(m, 0);
    return fmi2OK;
}

fmi2Status model_do_step(Instance *comp, double H)
{
    ModelData *m = M(comp);
    Vars *v = &m->v;
    double ratio = H / v->task_period;
    long long n = llround(ratio), j;
    if (n < 1 || fabs(ratio - (double)n) > 1e-6) {
        glue_log(comp, fmi2Error, "logStatusError",
                 "fmi2DoStep: communication step %.9g s is not an integer multiple of task_period %.9g s", H,
                 v->task_period);
        return fmi2Error;
    }
    if (v->trim_limit < 0.0 || v->trim_limit >= 1.0 || v->ltft_tau <= 0.0 || v->afr_target <= 5.0) {
        glue_log(comp, fmi2Error, "logStatusError", "fmi2DoStep: tunable parameter out of range "
                 "(trim_limit %g, ltft_tau %g, afr_target %g)", v->trim_limit, v->ltft_tau, v->afr_target);
        return fmi2Error;
    }
    for (j = 0; j < n; j++) {
        task(m, 1);
        m->k++;
    }
    comp->time = comp->startTime + (double)m->k * v->task_period;
    if (!isfinite(v->fpw) || !isfinite(v->SA)) {
        glue_log(comp, fmi2Error, "logStatusError", "fmi2DoStep: non-finite output at t = %g", comp->time);
        comp->state = ST_Error;
        return fmi2Error;
    }
    return fmi2OK;
}
