"""A slow, obviously correct oracle for the engine FMU's steady state (every fast path has a slow, obviously correct oracle).

The equations of fmus/MODEL.md §1.2 (throttle area, compressible flow with the linear segment),
1.3 (speed-density with eta_p(p_m) eta_N(N), exhaust back-pressure), 1.6 (Hendricks efficiencies,
spark efficiency, Barnes-Moss friction, pumping) and 1.7 (transport delay) are re-written here in
plain Python and solved with scipy's brentq; the FMU's steady outputs must agree. The scalar
constants are read from ``fmus/engine/config.h`` so the oracle cannot silently drift from it.
"""

from __future__ import annotations

import math
import pathlib
import re

import pytest
from scipy.optimize import brentq

CONFIG = pathlib.Path(__file__).resolve().parents[2] / "fmus" / "engine" / "config.h"
C = {m.group(1): float(m.group(2)) for m in
     re.finditer(r"^#define\s+(\w+)\s+([-+0-9.eE]+)\b", CONFIG.read_text(), re.M)}
ETAN_RPM = [600, 1000, 2000, 3000, 4000, 5200, 6500]     # fmus/MODEL.md §1.3 (A)
ETAN_VAL = [0.69, 0.75, 0.85, 0.895, 0.92, 0.90, 0.85]


def interp(x, xs, ys):
    if x <= xs[0]:
        return ys[0]
    if x >= xs[-1]:
        return ys[-1]
    for i in range(1, len(xs)):
        if x <= xs[i]:
            return ys[i - 1] + (x - xs[i - 1]) * (ys[i] - ys[i - 1]) / (xs[i] - xs[i - 1])
    raise AssertionError


def throttle_area(tps):
    D, a = C["TH_D"], C["TH_SHAFT"] / C["TH_D"]
    al = math.radians(C["TH_ALPHA0_DEG"] + (C["TH_ALPHAMAX_DEG"] - C["TH_ALPHA0_DEG"]) * tps / 100)
    c, c0 = math.cos(al), math.cos(math.radians(C["TH_ALPHA0_DEG"]))
    A = (1 - c / c0) + 2 / math.pi * (a / c * math.sqrt(c * c - a * a * c0 * c0)
                                      - c / c0 * math.asin(a * c0 / c) - a * math.sqrt(1 - a * a) + math.asin(a))
    return math.pi * D * D / 4 * max(A, 0.0)


def psi(pr, k=1.4):
    crit = (2 / (k + 1)) ** (k / (k - 1))
    full = lambda x: x ** (1 / k) * math.sqrt(2 * k / (k - 1) * (1 - x ** ((k - 1) / k)))
    if pr <= crit:
        return math.sqrt(k) * (2 / (k + 1)) ** ((k + 1) / (2 * (k - 1)))
    if pr >= 0.97:
        return full(0.97) * (1 - pr) / 0.03
    return full(pr)


def steady(tps, rpm, p_amb=101.325e3, t_amb=298.15, a_iac=26e-6):
    """Steady p_m [Pa], mdot [kg/s], eta_v and p_em by solving mdot_th(p) = mdot_cyl(p)."""
    t_m = t_amb + C["DT_INTAKE"]
    cda = C["TH_CD"] * throttle_area(tps) + a_iac
    etan = interp(rpm, ETAN_RPM, ETAN_VAL)

    def cyl(p, p_em):
        ep = (C["R_C"] - (p_em / p) ** (1 / C["KAPPA_E"])) / (C["R_C"] - 1)
        return max(ep, 0.0) * etan, max(ep, 0.0) * etan * p * C["V_D"] * rpm / (120 * C["R_AIR"] * t_m)

    def p_em_of(p):  # fixed point p_em = p_amb + K (mdot_cyl (1 + 1/14.7))^2
        p_em = p_amb
        for _ in range(100):
            p_em = p_amb + C["K_EXH"] * (cyl(p, p_em)[1] * (1 + 1 / C["AFR_STOICH"])) ** 2
        return p_em

    f = lambda p: cda * p_amb / math.sqrt(C["R_AIR"] * t_amb) * psi(p / p_amb) - cyl(p, p_em_of(p))[1]
    p = brentq(f, 5e3, p_amb * (1 - 1e-9), xtol=1e-10, rtol=1e-14)
    p_em = p_em_of(p)
    ev, m = cyl(p, p_em)
    return p, m, ev, p_em


def brake_torque(p, m_air, m_fuel, rpm, sa, eta_scale=1.112):
    """Brake torque before pumping and accessories [Nm], and SA_MBT [deg] (1.6)."""
    lam = m_air / (C["AFR_STOICH"] * m_fuel)
    n, pb = rpm / 1000, p / 1e5
    eta_i = eta_scale * 0.558 * (1 - 0.392 * n ** -0.36) * (0.9301 + 0.2154 * pb - 0.1657 * pb ** 2)
    if lam <= 1:
        eta_l = -1.299 + 3.599 * lam - 1.332 * lam ** 2
    else:  # lean branch scaled to be continuous at lambda = 1 (see engine/model.c)
        eta_l = 0.968 / 0.9755 * (-0.0205 + 1.741 * lam - 0.745 * lam ** 2)
    ma = m_air * 1e3 * 120 / (rpm * 8)  # g per cylinder per cycle
    w = rpm * 2 * math.pi / 60
    mbt = (0.26 + 0.00048 * w + 2.55 * ma) / (2 * (0.0028 + 0.05 * ma))  # S3
    eta_sa = 1 - C["C_SA"] * (sa - mbt) ** 2
    t_i = 43.0e6 * m_fuel * eta_i * eta_l * eta_sa / w
    fmep = (0.97 + 0.15 * n + 0.05 * n * n) * 1e5
    return t_i - fmep * C["V_D"] / (4 * math.pi), mbt


@pytest.mark.parametrize("tps,rpm", [(0.0, 650.0), (3.0, 1200.0), (15.0, 2000.0), (25.0, 2500.0),
                                     (40.0, 3000.0), (100.0, 4000.0), (100.0, 5200.0)])
def test_steady_air_path_matches_oracle(engine_sim, tps, rpm):
    engine_sim.start(TPS=tps, rpm_setpoint=rpm, rpm_start=rpm, noise_enable=False)
    engine_sim.step(0.01, 200)
    p, m, ev, _ = steady(tps, rpm)
    assert engine_sim.get("map_true") == pytest.approx(p / 1e3, rel=1e-6)
    assert engine_sim.get("maf_true") == pytest.approx(m * 1e3, rel=1e-6)
    assert engine_sim.get("eta_v") == pytest.approx(ev, rel=1e-6)
    # 1.7: t_d = k_cyc 120/N + rho_exh V_runner / (mdot_exh / 2)
    m_fuel = engine_sim.get("mdot_fuel_cyl") * 1e-3
    rho = 101.325e3 / (C["R_AIR"] * C["T_EXH_DELAY_K"])
    td = C["K_CYC"] * 120 / rpm + rho * C["V_RUNNER"] / (0.5 * (m + m_fuel))
    assert engine_sim.get("transport_delay") == pytest.approx(td, rel=1e-5)


@pytest.mark.parametrize("tps,rpm,sa", [(15.0, 2000.0, 28.0), (100.0, 4000.0, 25.0)])
def test_steady_brake_torque_matches_oracle(engine_sim, tps, rpm, sa):
    """Brake torque near lambda = 1 (fuel matched to the oracle's air) against 1.6 written out."""
    p, m, _, p_em = steady(tps, rpm)
    m_fuel = m / C["AFR_STOICH"]
    t_dead = 1.1 * 0.797  # deadtime_scale x Bosch(14 V)
    fpw = m_fuel * 1e3 / (8 * rpm / 120) / C["K_INJ"] * 1e3 + t_dead
    engine_sim.start(TPS=tps, rpm_setpoint=rpm, rpm_start=rpm, noise_enable=False, fpw=fpw, SA=sa,
                     VIgnition=14.0)
    engine_sim.step(0.01, 800)
    # the film still follows the slow coolant drift, so take the cylinder fuel flow from the FMU
    m_fc = engine_sim.get("mdot_fuel_cyl") * 1e-3
    assert m_fc == pytest.approx(m_fuel, rel=1e-3)
    tb, mbt = brake_torque(p, m, m_fc, rpm, sa)
    tb -= (p_em - p) * C["V_D"] / (4 * math.pi) + C["T_ACC"]
    assert engine_sim.get("lambda_cyl") == pytest.approx(m / (C["AFR_STOICH"] * m_fc), rel=1e-6)
    assert engine_sim.get("SA_MBT") == pytest.approx(mbt, rel=1e-6)
    assert engine_sim.get("torque") == pytest.approx(tb, rel=1e-5)
