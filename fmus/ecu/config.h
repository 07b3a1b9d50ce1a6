/*
 * config.h - ecu FMU (production-style closed-loop fuel and spark controller): identity,
 * value references and calibration constants. Sections refer to fmus/MODEL.md.
 */
#ifndef ECU_CONFIG_H
#define ECU_CONFIG_H

#define MODEL_IDENTIFIER ecu

#define VAR(type, name, vr, caus, vari, init, start, unit, desc) enum { VR_##name = vr };
#include "variables.h"
#undef VAR

#define N_CYL 8.0
#define TAU_S_ECU 0.08          /* ECU's UEGO lag estimate [s] (2.2 theta = t_d + tau_s) */
#define K_CYC_ECU 1.25          /* ECU's transport-delay model, same form as 1.7 */
#define V_RUNNER_ECU 0.8e-3
#define RHO_EXH_ECU 0.4413      /* 101.325 kPa / (287 J/(kg K) x 800 K) [kg/m^3] */
/* air observer (1.3): the ECU's own manifold model, nominal calibration of the plant's */
#define V_M_ECU 7.0e-3          /* manifold volume [m^3] */
#define V_D_ECU 5.327e-3        /* displacement [m^3] */
#define RT_M_ECU (287.0 * 313.15) /* R T_m with a nominal manifold temperature of 40 degC [J/kg] */
#define P_EM_ECU 101325.0       /* exhaust pressure assumed by the VE model [Pa] */
#define OBS_SUBSTEPS 5          /* observer sub-steps per task */
#define N_MIN_RUN 100.0         /* below this the engine is stopped: no fuel */
#define N_MIN_CL 300.0          /* lambda feedback enable: rpm above this (S13 window starts at 400) */

/* LTFT block-learn cells (2.3): rpm x MAP edges, GM-style rpm x load blocks */
#define LTFT_NR 6
#define LTFT_NL 4
static const double LTFT_RPM_EDGES[LTFT_NR - 1] = {1000, 1600, 2200, 2800, 3600};
static const double LTFT_MAP_EDGES[LTFT_NL - 1] = {45, 65, 85};

#endif
