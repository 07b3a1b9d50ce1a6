/*
 * config.h - engine FMU (mean-value model of a 5.3 L V8, GM LM7): identity, value
 * references and model constants. Section numbers refer to fmus/MODEL.md.
 */
#ifndef ENGINE_CONFIG_H
#define ENGINE_CONFIG_H

#define MODEL_IDENTIFIER engine

/* value references come from variables.h */
#define VAR(type, name, vr, caus, vari, init, start, unit, desc) enum { VR_##name = vr };
#include "variables.h"
#undef VAR

/* --- 0. engine facts ------------------------------------------------------------------ */
#define N_CYL 8.0
#define V_D 5.327e-3            /* displacement [m^3] (S14) */
#define R_AIR 287.0             /* [J/(kg K)] */
#define KAPPA 1.4
#define R_C 9.5                 /* compression ratio (S14) */
#define KAPPA_E 1.35            /* exhaust polytropic exponent in eta_p (S7) */
#define AFR_STOICH 14.7
#define Q_LHV 43.0e6            /* [J/kg] (S8) */
#define K_INJ 3.15              /* injector static flow [g/s] (0., derived) */

/* --- 1.2 throttle --------------------------------------------------------------------- */
#define TH_D 0.083              /* bore [m] (S5) */
#define TH_SHAFT 0.0073         /* shaft diameter [m] (S5) */
#define TH_ALPHA0_DEG 7.0       /* closed angle (S5) */
#define TH_ALPHAMAX_DEG 80.93   /* WOT angle (S5) */
#define TH_CD 0.60              /* discharge coefficient: Cd*A = 2.7e3 mm^2 at WOT (1.2 target 2.6e3) */
#define PI_CRIT 0.528281787717174  /* (2/(k+1))^(k/(k-1)) */
#define PSI_CRIT 0.684731525377051 /* sqrt(k) (2/(k+1))^((k+1)/(2(k-1))) */
#define PI_LIN 0.97             /* linear segment to zero above this pressure ratio (S1 Compressible.mo) */
#define PSI_LIN 0.2409801916034173 /* Psi(0.97) */

/* --- 1.3 manifold and air charge ------------------------------------------------------ */
#define V_M 7.0e-3              /* intake manifold volume [m^3] (S5, S6) */
#define DT_INTAKE 15.0          /* manifold air is T_amb + 15 K (idle IAT 43 degC at 25-28 degC ambient, S13) */
#define K_EXH 208.3e3           /* exhaust back-pressure p_em = p_amb + K_EXH mdot^2: 12 kPa at 0.24 kg/s (A) */

/* --- 1.6 torque and crank ------------------------------------------------------------- */
#define C_SA 2.2e-4             /* spark-efficiency curvature [deg^-2] (1.6, D from S3) */
#define T_ACC 8.0               /* accessory torque [Nm] (1.6) */
#define J_CRANK 0.75            /* engine 0.25 + dyno 0.5 [kg m^2] (1.6) */
#define DYNO_WN 15.0            /* dyno speed loop natural frequency [rad/s], critically damped */
#define IP_DELAY_DEG 450.0      /* induction-to-power delay [deg CA] (1.6: 360-540) */

/* --- 1.7 exhaust transport and UEGO --------------------------------------------------- */
#define K_CYC 1.25              /* engine cycles of port-to-sensor delay (A) */
#define V_RUNNER 0.8e-3         /* exhaust runner volume per bank [m^3] (A) */
#define T_EXH_DELAY_K 800.0     /* exhaust gas temperature for the density in t_d [K] */
#define TAU_UEGO 0.08           /* UEGO first-order lag [s] (S16) */
#define DELAY_BUFFER_S 1.6      /* ring buffer span (>= 1.5 s) */
#define LAMBDA_MAX 4.0          /* sensor/model saturation for fuel cut */

/* --- 1.8 temperatures ----------------------------------------------------------------- */
#define TAU_TEXH 3.0            /* thermocouple lag [s] */
#define TAU_COOL 150.0          /* coolant lag [s] */

#endif
