/*
 * tables.h - clamping, table interpolation and the published calibration tables that the
 * engine (plant) and the ecu (controller) both start from. Where the two deliberately differ,
 * a parameter says so, not a second copy of a table: the plant's dead time is deadtime_scale x
 * the Bosch table (1.4), its wall wetting wallwet_X / wallwet_tau x the tables, the ECU's
 * compensation wallwet_X_factor x the tables (1.5). Section numbers: fmus/MODEL.md.
 * Static inline: each FMU compiles its own copy, and a helper one model does not use costs nothing.
 */
#ifndef ENGINEBENCH_TABLES_H
#define ENGINEBENCH_TABLES_H

static inline double clamp(double x, double lo, double hi) { return x < lo ? lo : (x > hi ? hi : x); }

/* linear interpolation in (xs, ys), n points, xs increasing, clamped at both ends */
static inline double interp(const double *xs, const double *ys, int n, double x)
{
    int i;
    if (x <= xs[0]) return ys[0];
    if (x >= xs[n - 1]) return ys[n - 1];
    for (i = 1; x > xs[i]; i++) {}
    return ys[i - 1] + (x - xs[i - 1]) * (ys[i] - ys[i - 1]) / (xs[i] - xs[i - 1]);
}

/* linear interpolation in a table with uniform breakpoints x0, x0+dx, ..., clamped */
static inline double interp_uniform(const double *y, int n, double x0, double dx, double x)
{
    double s = (x - x0) / dx;
    int i;
    if (s <= 0.0) return y[0];
    if (s >= n - 1) return y[n - 1];
    i = (int)s;
    return y[i] + (s - i) * (y[i + 1] - y[i]);
}

/* 1.4 Bosch 0 280 155 868 dead time [ms] vs battery voltage [V] (S2 default_fuel.cpp) */
static const double BOSCH_V[8] = {6, 8, 10, 11, 12, 13, 14, 15};
static const double BOSCH_T[8] = {3.371, 1.974, 1.383, 1.194, 1.040, 0.914, 0.797, 0.726};

/* 1.5 wall wetting, GM Gen III factory values via rusEFI (S2): CLT -40..100 step 20 [degC],
 * MAP 10..80 step 10 [kPa] */
static const double WW_CLT[8] = {-40, -20, 0, 20, 40, 60, 80, 100};
static const double WW_MAPX[8] = {10, 20, 30, 40, 50, 60, 70, 80};
static const double WW_TAU_CLT[8] = {1.45, 1.30, 1.17, 1.05, 0.90, 0.82, 0.75, 0.70};
static const double WW_BETA_CLT[8] = {0.73, 0.66, 0.57, 0.46, 0.38, 0.31, 0.24, 0.19};
static const double WW_TAU_MAP[8] = {0.38, 0.55, 0.69, 0.86, 0.90, 0.95, 0.97, 1.00};
static const double WW_BETA_MAP[8] = {0.21, 0.40, 0.60, 0.79, 0.85, 0.90, 0.95, 1.00};

/* 1.3 speed factor eta_N(N) of the volumetric efficiency [rpm] (A, shape from S5's VE table);
 * the ECU's VE calibration uses the same nominal table */
static const double ETAN_RPM[7] = {600, 1000, 2000, 3000, 4000, 5200, 6500};
static const double ETAN_VAL[7] = {0.69, 0.75, 0.85, 0.895, 0.92, 0.90, 0.85};

#endif
