/*
 * model.c - engine FMU: mean-value model of the 5.3 L V8 on a speed-controlled dyno.
 *
 * Equations follow fmus/MODEL.md (the numbers below are its sections):
 *   1.2 compressible throttle (choked / subsonic / linear segment above Pi = 0.97 / reverse flow)
 *       plus an idle-air bypass;
 *   1.3 isothermal manifold filling and speed-density air charge eta_v = eta_p(p_m) eta_N(N);
 *   1.4 injector with battery-voltage dead time (plant = deadtime_scale x Bosch table);
 *   1.5 Aquino X-tau wall wetting with the GM Gen III CLT x MAP tables;
 *   1.6 Hendricks indicated efficiency, spark efficiency about MBT, Barnes-Moss friction,
 *       pumping, induction-to-power delay, crank + dyno PI speed loop;
 *   1.7 variable exhaust transport delay t_d(N, mdot) (ring buffer, fractional read) and UEGO lag;
 *   1.8 exhaust and coolant temperature lags, sensor noise drawn once per communication step;
 *   2.4 fault injection (injector gain, afr sensor bias) with onset / ramp / duration.
 * Continuous states p_m, m_film, omega and the dyno integrator use classical RK4 at
 * internal_step; the first-order sensor lags use their exact discrete form.
 */
#include <math.h>
#include <stddef.h>
#include <string.h>
#include "fmi2_glue.h"
#include "config.h"
#include "model_vars.h"
#include "prng.h"
#include "tables.h"

const char *const MODEL_IDENTIFIER_STRING = "engine";

typedef struct {
    Vars v;
    /* continuous states */
    double p_m;      /* [Pa] */
    double m_film;   /* [kg] */
    double omega;    /* [rad/s] */
    double I_dyno;   /* dyno PI integrator [Nm] */
    /* lag states */
    double lambda_s; /* UEGO */
    double texh_s;   /* [K] */
    double tcool;    /* [degC] */
    /* ring buffers at the internal step */
    double *buf_lambda;
    double *buf_torque;
    size_t cap;       /* allocated length */
    size_t head;      /* index of the newest sample */
    long long k;      /* internal steps taken since initialisation */
    double h;         /* internal step [s] */
    double a_uego, a_texh, a_cool; /* exact lag coefficients 1 - exp(-h/tau) */
    /* algebraic values at the newest internal step */
    double mdot_th, mdot_cyl, mdot_fi, mdot_fc, eta_v, p_em, lambda_cyl, Ti, Tb, Tload, sa_mbt, t_d;
    double lambda_del;
    Prng rng;
} ModelData;

MODEL_VARS_FIRST(ModelData);

size_t model_data_size(void) { return sizeof(ModelData); }

#define M(comp) ((ModelData *)(comp)->model)

void model_reset(Instance *comp)
{
    ModelData *m = M(comp);
    double *bl = m->buf_lambda, *bt = m->buf_torque;
    size_t cap = m->cap;
    memset(m, 0, sizeof *m);
    /* keep the buffers allocated across resets (no reallocation between runs) */
    m->buf_lambda = bl;
    m->buf_torque = bt;
    m->cap = cap;
    vars_set_start(&m->v);
}

void model_free(Instance *comp)
{
    ModelData *m = M(comp);
    glue_free(comp, m->buf_lambda);
    glue_free(comp, m->buf_torque);
    m->buf_lambda = m->buf_torque = NULL;
    m->cap = 0;
}

/* ------------------------------------------------------------------ model helpers
 * (clamp, interp, interp_uniform and the Bosch, wall-wetting and eta_N tables: common/tables.h) */

/* 1.2 geometric throttle area [m^2] at plate angle alpha (S5 Engine Modelling.md) */
static double throttle_area(double tps)
{
    const double a = TH_SHAFT / TH_D;
    const double deg = 0.017453292519943295;
    double al = (TH_ALPHA0_DEG + (TH_ALPHAMAX_DEG - TH_ALPHA0_DEG) * clamp(tps, 0.0, 100.0) / 100.0) * deg;
    double c = cos(al), c0 = cos(TH_ALPHA0_DEG * deg);
    double A = (1.0 - c / c0) + (2.0 / 3.141592653589793) *
        (a / c * sqrt(c * c - a * a * c0 * c0) - (c / c0) * asin(a * c0 / c) - a * sqrt(1.0 - a * a) + asin(a));
    return 0.7853981633974483 * TH_D * TH_D * (A > 0.0 ? A : 0.0);
}

/* 1.2 flow function Psi(Pi) for 0 <= Pi <= 1: choked, isentropic, linear to zero above 0.97 */
static double psi_forward(double pr)
{
    if (pr <= PI_CRIT) return PSI_CRIT;
    if (pr >= PI_LIN) return PSI_LIN * (1.0 - pr) / (1.0 - PI_LIN);
    {
        /* Pi^(1/k) and Pi^((k-1)/k) = Pi / Pi^(1/k) from one exp(log) */
        double x = exp(log(pr) * (1.0 / KAPPA));
        return x * sqrt(7.0 * (1.0 - pr / x)); /* 2k/(k-1) = 7 for k = 1.4 */
    }
}

/* signed orifice flow [kg/s] from ambient (p_u, T_u) into the manifold (p_d, T_d) for Cd*A */
static double orifice(double cda, double p_u, double sqrt_RTu, double p_d, double sqrt_RTd)
{
    if (p_d <= p_u) return cda * p_u / sqrt_RTu * psi_forward(p_d / p_u);
    return -cda * p_d / sqrt_RTd * psi_forward(p_u / p_d); /* reverse flow, p_m > p_amb */
}

/* 1.3 volumetric efficiency: eta_p = (r_c - (p_em/p_m)^(1/k_e))/(r_c - 1), times eta_N(N) */
static double eta_vol(double p_m, double p_em, double etaN)
{
    double r = exp(log(p_em / p_m) * (1.0 / KAPPA_E));
    double ep = (R_C - r) / (R_C - 1.0);
    return ep > 0.0 ? ep * etaN : 0.0;
}

/* fault activity in [0, 1] at time t (INTERFACE.md: onset, ramp, duration) */
static double fault_weight(double t, double onset, double ramp, double duration)
{
    if (t < onset) return 0.0;
    if (ramp > 0.0 && t < onset + ramp) return (t - onset) / ramp;
    if (duration > 0.0 && t >= onset + ramp + duration) return 0.0;
    return 1.0;
}

/* ------------------------------------------------------------------ per-step context */

typedef struct {
    /* constant over a communication step (inputs) */
    double p_amb, T_amb, T_m, sqrt_RTa, sqrt_RTm, cda_th, cda_iac, w_sp, dead_plant;
    double cyl_const; /* V_D/(120 R T_m) */
    /* frozen over one internal step */
    double p_em, etaN, X, tau_f, mdot_fi, Ti_del;
    double p0, r0; /* manifold pressure at the step start and (p_em/p0)^(1/k_e) */
    double Kp, Ki;
} Ctx;

static double friction_torque(double omega)
{
    double n = omega * (60.0 / 6.283185307179586) / 1000.0; /* krpm */
    double fmep = (0.97 + 0.15 * n + 0.05 * n * n) * 1e5;   /* Barnes-Moss [Pa] (S22) */
    return fmep * V_D / (4.0 * 3.141592653589793);
}

/* eta_vol inside the RK4 stages: (p_em/p)^(1/k_e) = r0 (p/p0)^(-1/k_e) about the step's start p0,
 * by a 4-term binomial series when |p/p0 - 1| <= 0.02 (relative error < 2e-7 in r, i.e. far below
 * the integration error), exactly otherwise. Saves an exp/log pair per stage (see Performance). */
static double eta_vol_stage(const Ctx *c, double p_m)
{
    const double a = 1.0 / KAPPA_E;
    double d = p_m / c->p0 - 1.0, r, ep;
    if (d > 0.02 || d < -0.02) return eta_vol(p_m, c->p_em, c->etaN);
    r = c->r0 * (1.0 + d * (-a + d * (0.5 * a * (a + 1.0) + d * (-a * (a + 1.0) * (a + 2.0) / 6.0))));
    ep = (R_C - r) / (R_C - 1.0);
    return ep > 0.0 ? ep * c->etaN : 0.0;
}

static double cyl_flow(const Ctx *c, double p_m, double omega, double *eta_out)
{
    double N = omega * (60.0 / 6.283185307179586);
    double ev = eta_out ? eta_vol(p_m, c->p_em, c->etaN) : eta_vol_stage(c, p_m);
    if (eta_out) *eta_out = ev;
    return ev * p_m * c->cyl_const * (N > 0.0 ? N : 0.0);
}

/* derivatives of y = {p_m, m_film, omega, I_dyno} */
static void deriv(const Ctx *c, const double *y, double *dy)
{
    double p_m = y[0] > 100.0 ? y[0] : 100.0;
    double omega = y[2];
    double mth = orifice(c->cda_th + c->cda_iac, c->p_amb, c->sqrt_RTa, p_m, c->sqrt_RTm);
    double mcyl = cyl_flow(c, p_m, omega, NULL);
    double Tf = friction_torque(omega);
    double Tp = (c->p_em - p_m) * V_D / (4.0 * 3.141592653589793);
    double e = omega - c->w_sp;
    double Tload = c->Kp * e + y[3];
    dy[0] = R_AIR * c->T_m / V_M * (mth - mcyl);              /* 1.3 isothermal filling */
    dy[1] = c->X * c->mdot_fi - y[1] / c->tau_f;              /* 1.5 film */
    dy[2] = (c->Ti_del - Tf - Tp - T_ACC - Tload) / J_CRANK;   /* 1.6 crank + dyno */
    dy[3] = c->Ki * e;
}

static double ring_read(const ModelData *m, const double *buf, double delay)
{
    double s = delay / m->h;
    double smax = (double)(m->cap - 2);
    size_t i0, a, b;
    double f;
    if (s < 0.0) s = 0.0;
    if (s > smax) s = smax;
    i0 = (size_t)s;
    f = s - (double)i0;
    a = m->head >= i0 ? m->head - i0 : m->head + m->cap - i0; /* no integer division per read */
    b = a > 0 ? a - 1 : m->cap - 1;
    return (1.0 - f) * buf[a] + f * buf[b];
}

static void setup_ctx(ModelData *m, Ctx *c)
{
    Vars *v = &m->v;
    double V = v->VIgnition;
    c->p_amb = v->p_amb * 1000.0;
    c->T_amb = v->T_amb + 273.15;
    c->T_m = c->T_amb + DT_INTAKE;
    c->sqrt_RTa = sqrt(R_AIR * c->T_amb);
    c->sqrt_RTm = sqrt(R_AIR * c->T_m);
    c->cda_th = TH_CD * throttle_area(v->TPS);
    c->cda_iac = v->A_iac * 1e-6;
    c->w_sp = v->rpm_setpoint * (6.283185307179586 / 60.0);
    c->dead_plant = v->deadtime_scale * interp(BOSCH_V, BOSCH_T, 8, V);
    c->cyl_const = V_D / (120.0 * R_AIR * c->T_m);
    c->Kp = 2.0 * DYNO_WN * J_CRANK;
    c->Ki = DYNO_WN * DYNO_WN * J_CRANK;
}

/* quantities frozen over the internal step that starts now (state-dependent ones included,
 * evaluated per internal step so the result does not depend on the communication step) */
static void freeze_step(ModelData *m, Ctx *c, double t)
{
    Vars *v = &m->v;
    double N = m->omega * (60.0 / 6.283185307179586);
    double pk = m->p_m / 1000.0;
    double gamma = 1.0 + (v->injector_gain - 1.0) * fault_weight(t, v->clog_onset, v->clog_ramp, v->clog_duration);
    double fpw_eff = v->fpw - c->dead_plant;
    double mexh = m->mdot_cyl * (1.0 + 1.0 / AFR_STOICH);
    if (fpw_eff < 0.0) fpw_eff = 0.0;
    c->p_em = c->p_amb + K_EXH * mexh * mexh;
    c->etaN = interp(ETAN_RPM, ETAN_VAL, 7, N);
    c->p0 = m->p_m > 100.0 ? m->p_m : 100.0;
    c->r0 = exp(log(c->p_em / c->p0) * (1.0 / KAPPA_E));
    c->X = v->wallwet_X * interp_uniform(WW_BETA_CLT, 8, -40.0, 20.0, m->tcool) *
           interp_uniform(WW_BETA_MAP, 8, 10.0, 10.0, pk);
    c->tau_f = v->wallwet_tau * interp_uniform(WW_TAU_CLT, 8, -40.0, 20.0, m->tcool) *
               interp_uniform(WW_TAU_MAP, 8, 10.0, 10.0, pk);
    if (c->X > 0.95) c->X = 0.95;
    if (c->tau_f < 0.01) c->tau_f = 0.01;
    /* 1.4: m_inj,event = gamma k_inj fpw_eff; total = n_cyl N/120 m_inj,event (vacuum-referenced
     * regulator, so the sqrt(dp/dp_ref) flow ratio is 1) */
    c->mdot_fi = gamma * K_INJ * 1e-3 * fpw_eff * 1e-3 * N_CYL * (N > 0.0 ? N : 0.0) / 120.0;
    c->Ti_del = ring_read(m, m->buf_torque, IP_DELAY_DEG / (6.0 * (N > 30.0 ? N : 30.0)));
    v->injector_gain_active = gamma;
    v->fpw_eff = fpw_eff;
    v->t_dead = c->dead_plant;
}

/* algebraic outputs at the current state: flows, lambda, indicated torque, MBT */
static void algebraics(ModelData *m, const Ctx *c)
{
    Vars *v = &m->v;
    double p_m = m->p_m > 100.0 ? m->p_m : 100.0;
    double N = m->omega * (60.0 / 6.283185307179586);
    double omega_g = m->omega > 10.0 ? m->omega : 10.0;
    double ev, lam, eta_i, eta_lam, eta_sa, n, pb, ma, dsa;
    m->p_em = c->p_em;
    m->mdot_th = orifice(c->cda_th + c->cda_iac, c->p_amb, c->sqrt_RTa, p_m, c->sqrt_RTm);
    m->mdot_cyl = cyl_flow(c, p_m, m->omega, &ev);
    m->eta_v = ev;
    m->mdot_fi = c->mdot_fi;
    m->mdot_fc = (1.0 - c->X) * c->mdot_fi + m->m_film / c->tau_f; /* 1.5 */
    /* 1.6 lambda from air and fuel of the same intake event */
    if (m->mdot_fc > 1e-9 && m->mdot_cyl > 0.0) lam = m->mdot_cyl / (AFR_STOICH * m->mdot_fc);
    else lam = LAMBDA_MAX;
    if (lam > LAMBDA_MAX) lam = LAMBDA_MAX;
    m->lambda_cyl = lam;
    /* 1.6 Hendricks efficiencies (n krpm, p bar) x eta_scale, spark efficiency about MBT */
    n = N / 1000.0;
    if (n < 0.2) n = 0.2;
    pb = p_m * 1e-5;
    eta_i = v->eta_scale * 0.558 * (1.0 - 0.392 * exp(-0.36 * log(n))) * (0.9301 + 0.2154 * pb - 0.1657 * pb * pb);
    /* The two published branches give 0.968 (rich) and 0.9755 (lean) at lambda = 1; the lean one is
     * scaled by 0.968/0.9755 so that eta_lambda is continuous: a 0.8 % torque step at stoichiometry
     * makes the dyno speed loop limit-cycle whenever the mixture sits at lambda = 1. */
    if (lam <= 1.0) eta_lam = -1.299 + 3.599 * lam - 1.332 * lam * lam;
    else eta_lam = (0.968 / 0.9755) * (-0.0205 + 1.741 * lam - 0.745 * lam * lam);
    if (eta_lam < 0.0) eta_lam = 0.0;
    /* S3 (Crossley & Cook) MBT: N in rad/s, m_a in g per cylinder per cycle */
    ma = (N > 1.0) ? m->mdot_cyl * 1000.0 * 120.0 / (N * N_CYL) : 0.0;
    m->sa_mbt = (0.26 + 0.00048 * m->omega + 2.55 * ma) / (2.0 * (0.0028 + 0.05 * ma));
    dsa = v->SA - m->sa_mbt;
    eta_sa = 1.0 - C_SA * dsa * dsa;
    if (eta_sa < 0.0) eta_sa = 0.0;
    m->Ti = Q_LHV * m->mdot_fc * eta_i * eta_lam * eta_sa / omega_g;
    if (m->Ti < 0.0) m->Ti = 0.0;
}

/* 1.7 t_d = k_cyc 120/N + rho_exh V_runner / mdot_exh,bank */
static double transport_delay(const ModelData *m, const Ctx *c)
{
    double N = m->omega * (60.0 / 6.283185307179586);
    double mexh_bank = 0.5 * (m->mdot_cyl + m->mdot_fc);
    double rho = c->p_amb / (R_AIR * T_EXH_DELAY_K);
    double td;
    if (N < 100.0) N = 100.0;
    if (mexh_bank < 1e-4) mexh_bank = 1e-4;
    td = K_CYC * 120.0 / N + rho * V_RUNNER / mexh_bank;
    return td > DELAY_BUFFER_S - 0.05 ? DELAY_BUFFER_S - 0.05 : td;
}

static double texh_target(const ModelData *m)
{
    /* 1.8: 600 K + 2500 K/(kg/s) mdot_air + 6 K per degree of retard from MBT */
    double retard = m->sa_mbt - m->v.SA;
    return 600.0 + 2500.0 * m->mdot_cyl + 6.0 * (retard > 0.0 ? retard : 0.0);
}

static double tcool_target(const ModelData *m)
{
    double x = m->mdot_cyl / 0.2;
    return 90.0 + 4.0 * (x < 1.2 ? x : 1.2); /* thermostat 90 degC, slight rise with load (1.8) */
}

static void push(ModelData *m)
{
    m->head = m->head + 1 < m->cap ? m->head + 1 : 0;
    m->buf_lambda[m->head] = m->lambda_cyl;
    m->buf_torque[m->head] = m->Ti;
}

static void publish(ModelData *m, const Ctx *c, double t, int draw_noise)
{
    Vars *v = &m->v;
    double N = m->omega * (60.0 / 6.283185307179586);
    double Tf = friction_torque(m->omega);
    double Tp = (m->p_em - m->p_m) * V_D / (4.0 * 3.141592653589793);
    double Ti_del = ring_read(m, m->buf_torque, IP_DELAY_DEG / (6.0 * (N > 30.0 ? N : 30.0)));
    double bias = v->afr_sensor_bias * fault_weight(t, v->bias_onset, v->bias_ramp, v->bias_duration);
    double n1 = 0, n2 = 0, n3 = 0, n4 = 0;
    if (draw_noise && v->noise_enable) {
        n1 = prng_normal(&m->rng);
        n2 = prng_normal(&m->rng);
        n3 = prng_normal(&m->rng);
        n4 = prng_normal(&m->rng);
    }
    v->afr_sensor_bias_active = bias;
    v->afr_true = AFR_STOICH * m->lambda_del;
    v->afr = AFR_STOICH * m->lambda_s + bias + v->afr_noise_std * n1;
    v->map_true = m->p_m / 1000.0;
    v->map = v->map_true + v->map_noise_std * n2;
    v->maf_true = m->mdot_th * 1000.0;
    v->maf = v->maf_true * (1.0 + v->maf_noise_rel * n3);
    v->rpm = N;
    v->Tcool = m->tcool;
    v->Texh_true = m->texh_s - 273.15;
    v->Texh = v->Texh_true + v->texh_noise_std * n4;
    v->torque = Ti_del - Tf - Tp - T_ACC;
    v->torque_load = c->Kp * (m->omega - c->w_sp) + m->I_dyno;
    v->transport_delay = m->t_d;
    v->m_film = m->m_film * 1000.0;
    v->lambda_cyl = m->lambda_cyl;
    v->mdot_cyl = m->mdot_cyl * 1000.0;
    v->eta_v = m->eta_v;
    v->T_man = c->T_m - 273.15;
    v->mdot_fuel_inj = m->mdot_fi * 1000.0;
    v->mdot_fuel_cyl = m->mdot_fc * 1000.0;
    v->SA_MBT = m->sa_mbt;
}

/* ------------------------------------------------------------------ initialisation */

static fmi2Status check_parameters(Instance *comp)
{
    Vars *v = &M(comp)->v;
    const char *bad = NULL;
    double val = 0.0;
#define REQUIRE(cond, name) if (!bad && !(cond)) { bad = #name; val = v->name; }
    REQUIRE(v->internal_step >= 1e-5 && v->internal_step <= 0.01, internal_step)
    REQUIRE(v->rpm_start >= 0.0 && v->rpm_start <= 8000.0, rpm_start)
    REQUIRE(v->deadtime_scale > 0.0, deadtime_scale)
    REQUIRE(v->wallwet_X >= 0.0 && v->wallwet_X < 4.0, wallwet_X)
    REQUIRE(v->wallwet_tau > 0.0, wallwet_tau)
    REQUIRE(v->injector_gain >= 0.0, injector_gain)
    REQUIRE(v->bias_ramp >= 0.0, bias_ramp)
    REQUIRE(v->bias_duration >= 0.0, bias_duration)
    REQUIRE(v->clog_ramp >= 0.0, clog_ramp)
    REQUIRE(v->clog_duration >= 0.0, clog_duration)
    REQUIRE(v->afr_noise_std >= 0.0, afr_noise_std)
    REQUIRE(v->map_noise_std >= 0.0, map_noise_std)
    REQUIRE(v->maf_noise_rel >= 0.0, maf_noise_rel)
    REQUIRE(v->texh_noise_std >= 0.0, texh_noise_std)
    REQUIRE(v->A_iac >= 0.0, A_iac)
    REQUIRE(v->eta_scale > 0.0, eta_scale)
    REQUIRE(v->p_amb > 10.0, p_amb)
    REQUIRE(v->T_amb > -60.0, T_amb)
#undef REQUIRE
    if (bad) {
        glue_log(comp, fmi2Error, "logStatusError", "fmi2ExitInitializationMode: invalid %s = %g", bad, val);
        return fmi2Error;
    }
    return fmi2OK;
}

fmi2Status model_exit_initialization(Instance *comp)
{
    ModelData *m = M(comp);
    Vars *v = &m->v;
    Ctx c;
    size_t need, i;
    double lo, hi, omega0, ev0; /* ev0: exact eta_v path of cyl_flow */
    int it, outer;

    if (check_parameters(comp) != fmi2OK) return fmi2Error;
    m->h = v->internal_step;
    need = (size_t)ceil(DELAY_BUFFER_S / m->h) + 4;
    if (m->cap < need) {
        model_free(comp);
        m->buf_lambda = (double *)glue_calloc(comp, need, sizeof(double));
        m->buf_torque = (double *)glue_calloc(comp, need, sizeof(double));
        if (!m->buf_lambda || !m->buf_torque) {
            glue_log(comp, fmi2Error, "logStatusError", "fmi2ExitInitializationMode: out of memory");
            return fmi2Error;
        }
        m->cap = need;
    }
    m->a_uego = -expm1(-m->h / TAU_UEGO);
    m->a_texh = -expm1(-m->h / TAU_TEXH);
    m->a_cool = -expm1(-m->h / TAU_COOL);
    prng_seed(&m->rng, (uint64_t)(int64_t)v->seed);
    m->k = 0;
    m->head = 0;

    setup_ctx(m, &c);
    omega0 = v->rpm_start * (6.283185307179586 / 60.0);
    m->omega = omega0;
    m->tcool = v->Tcool_start;
    /* steady manifold pressure at the initial throttle and speed: mdot_th(p) = mdot_cyl(p), by bisection */
    m->mdot_cyl = 0.0;
    for (outer = 0; outer < 4; outer++) {
        double mexh = m->mdot_cyl * (1.0 + 1.0 / AFR_STOICH);
        c.p_em = c.p_amb + K_EXH * mexh * mexh;
        c.etaN = interp(ETAN_RPM, ETAN_VAL, 7, v->rpm_start);
        lo = 100.0;
        hi = c.p_amb;
        for (it = 0; it < 80; it++) {
            double mid = 0.5 * (lo + hi);
            double f = orifice(c.cda_th + c.cda_iac, c.p_amb, c.sqrt_RTa, mid, c.sqrt_RTm) - cyl_flow(&c, mid, omega0, &ev0);
            if (f > 0.0) lo = mid; else hi = mid;
        }
        m->p_m = 0.5 * (lo + hi);
        m->mdot_cyl = cyl_flow(&c, m->p_m, omega0, &ev0);
    }
    /* film at its steady state X tau mdot_fi, buffers filled with the initial values */
    m->m_film = 0.0;
    freeze_step(m, &c, comp->time);
    m->m_film = c.X * c.tau_f * c.mdot_fi;
    algebraics(m, &c);
    for (i = 0; i < m->cap; i++) {
        m->buf_lambda[i] = m->lambda_cyl;
        m->buf_torque[i] = m->Ti;
    }
    /* bumpless dyno: absorber torque equals brake torque at the start */
    {
        double Tb = m->Ti - friction_torque(omega0) - (m->p_em - m->p_m) * V_D / (4.0 * 3.141592653589793) - T_ACC;
        m->I_dyno = Tb - c.Kp * (omega0 - c.w_sp);
    }
    m->t_d = transport_delay(m, &c);
    m->lambda_del = m->lambda_cyl;
    m->lambda_s = m->lambda_cyl;
    m->texh_s = texh_target(m);
    publish(m, &c, comp->time, 1);
    return fmi2OK;
}

/* ------------------------------------------------------------------ stepping */

fmi2Status model_do_step(Instance *comp, double H)
{
    ModelData *m = M(comp);
    Ctx c;
    double ratio = H / m->h;
    long long n = llround(ratio), j;
    double y[4], k1[4], k2[4], k3[4], k4[4], yt[4];
    const double h = m->h;
    int i;

    if (n < 1 || fabs(ratio - (double)n) > 1e-6) {
        glue_log(comp, fmi2Error, "logStatusError",
                 "fmi2DoStep: communication step %.9g s is not an integer multiple of internal_step %.9g s", H, h);
        return fmi2Error;
    }
    setup_ctx(m, &c);
    for (j = 0; j < n; j++) {
        double t = comp->startTime + (double)m->k * h;
        freeze_step(m, &c, t);
        y[0] = m->p_m; y[1] = m->m_film; y[2] = m->omega; y[3] = m->I_dyno;
        deriv(&c, y, k1);
        for (i = 0; i < 4; i++) yt[i] = y[i] + 0.5 * h * k1[i];
        deriv(&c, yt, k2);
        for (i = 0; i < 4; i++) yt[i] = y[i] + 0.5 * h * k2[i];
        deriv(&c, yt, k3);
        for (i = 0; i < 4; i++) yt[i] = y[i] + h * k3[i];
        deriv(&c, yt, k4);
        for (i = 0; i < 4; i++) y[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        m->p_m = y[0] > 100.0 ? y[0] : 100.0;
        m->m_film = y[1] > 0.0 ? y[1] : 0.0;
        m->omega = y[2] > 0.0 ? y[2] : 0.0;
        m->I_dyno = y[3];
        m->k++;
        algebraics(m, &c);
        push(m);
        /* 1.7 delayed lambda at the sensor, then the UEGO lag; 1.8 temperature lags */
        m->t_d = transport_delay(m, &c);
        m->lambda_del = ring_read(m, m->buf_lambda, m->t_d);
        m->lambda_s += m->a_uego * (m->lambda_del - m->lambda_s);
        m->texh_s += m->a_texh * (texh_target(m) - m->texh_s);
        m->tcool += m->a_cool * (tcool_target(m) - m->tcool);
    }
    if (!isfinite(m->p_m) || !isfinite(m->omega) || !isfinite(m->m_film) || !isfinite(m->lambda_s) ||
        !isfinite(m->Ti)) {
        glue_log(comp, fmi2Error, "logStatusError", "fmi2DoStep: non-finite state at t = %g", comp->time + H);
        comp->state = ST_Error;
        return fmi2Error;
    }
    comp->time = comp->startTime + (double)m->k * h;
    publish(m, &c, comp->time, 1);
    return fmi2OK;
}
