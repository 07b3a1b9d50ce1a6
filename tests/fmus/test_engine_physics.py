"""Physics checks of the engine FMU alone (fmus/MODEL.md §5), open loop, noise off.

FMPy drives the engine with a fixed fpw. "Matched" fuelling means the fpw that an ECU with the
plant's own dead time and k_inj = 3.15 g/s would command for afr 14.7 from the steady maf:
fpw = maf 120/(N n_cyl)/14.7/k_inj + t_dead (section 1.4, 2.1).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

K_INJ = 3.15      # g/s, fmus/MODEL.md §0
N_CYL = 8
V_D = 5.327e-3    # m^3
R_AIR = 287.0
P_AMB = 101.325   # kPa
H = 0.01          # communication step [s]

OUT = ["afr", "afr_true", "map_true", "maf_true", "rpm", "torque", "transport_delay", "m_film",
       "lambda_cyl", "fpw_eff", "t_dead", "mdot_cyl", "eta_v", "T_man", "mdot_fuel_inj", "Texh_true",
       "SA_MBT", "injector_gain_active", "afr_sensor_bias_active"]


def matched_fpw(sim, afr=14.7):
    """fpw giving ``afr`` at the current steady air flow (uses the plant dead time output)."""
    maf = sim.get("maf_true")
    n = sim.get("rpm")
    return maf * 120.0 / (n * N_CYL) / afr / K_INJ * 1000.0 + sim.get("t_dead")


def settle(sim, tps, rpm, t_air=2.0, t_fuel=6.0, **params):
    """Start at (tps, rpm), match the fuel, and run until film, delay and lags have settled."""
    sim.start(TPS=tps, rpm_setpoint=rpm, rpm_start=rpm, noise_enable=False, **params)
    sim.step(H, int(round(t_air / H)))
    sim.set(fpw=matched_fpw(sim))
    sim.step(H, int(round(t_fuel / H)))
    return {o: sim.get(o) for o in OUT}


# (TPS %, rpm): idle, cruise, WOT
POINTS = [(0.0, 650.0), (15.0, 2000.0), (100.0, 4000.0)]


@pytest.mark.parametrize("tps,rpm", POINTS)
def test_lambda_identity_and_matched_afr(engine_sim, tps, rpm):
    """Check 2: afr = 14.7 lambda, and matched open-loop fuelling gives 14.7 +- 1 %."""
    r = settle(engine_sim, tps, rpm)
    assert r["afr_true"] == pytest.approx(14.7 * r["lambda_cyl"], rel=1e-4)  # steady: delay is immaterial
    assert r["afr"] == pytest.approx(r["afr_true"], rel=1e-4)  # UEGO settled, no bias, no noise
    assert abs(r["afr"] / 14.7 - 1.0) < 0.01


def test_map_increases_with_tps(engine_sim):
    """Check 3: steady map strictly increasing in TPS, < p_amb - 0.5 at WOT, 25-45 kPa at idle."""
    maps = []
    for tps in [0, 1, 2, 4, 7, 10, 15, 25, 40, 60, 80, 100]:
        engine_sim.start(TPS=tps, rpm_setpoint=2000, rpm_start=2000, noise_enable=False)
        engine_sim.step(H, 150)
        maps.append(engine_sim.get("map_true"))
    maps = np.array(maps)
    assert np.all(np.diff(maps) > 0), maps
    assert maps[-1] < P_AMB - 0.5
    engine_sim.start(TPS=0, rpm_setpoint=650, rpm_start=650, noise_enable=False)
    engine_sim.step(H, 300)
    assert 25.0 <= engine_sim.get("map_true") <= 45.0


@pytest.mark.parametrize("tps,rpm", [(0.0, 650.0), (8.0, 1500.0), (15.0, 2000.0), (30.0, 3000.0),
                                     (100.0, 4000.0), (100.0, 5200.0)])
def test_speed_density_and_mass_conservation(engine_sim, tps, rpm):
    """Check 4: maf = eta_v p_m V_d N/(120 R T_m) within 0.5 %, and maf = mdot_th (steady)."""
    engine_sim.start(TPS=tps, rpm_setpoint=rpm, rpm_start=rpm, noise_enable=False)
    engine_sim.step(H, 300)
    r = {o: engine_sim.get(o) for o in OUT}
    sd = r["eta_v"] * r["map_true"] * 1e3 * V_D * r["rpm"] / (120.0 * R_AIR * (r["T_man"] + 273.15)) * 1e3
    assert r["maf_true"] == pytest.approx(sd, rel=0.005)
    assert r["maf_true"] == pytest.approx(r["mdot_cyl"], rel=0.005)


def test_choked_flow_independent_of_map(engine_sim):
    """Check 5: for map/p_amb < 0.528, d mdot_th / d p_m = 0 at fixed TPS (vary p_m through rpm)."""
    flows, maps = [], []
    for rpm in (1000.0, 1500.0, 2500.0):
        engine_sim.start(TPS=3.0, rpm_setpoint=rpm, rpm_start=rpm, noise_enable=False)
        engine_sim.step(H, 100)
        flows.append(engine_sim.get("maf_true"))
        maps.append(engine_sim.get("map_true"))
    assert max(maps) / P_AMB < 0.528
    assert maps[0] > maps[1] > maps[2]           # p_m really differs ...
    assert np.ptp(flows) <= 1e-12 * flows[0]     # ... but the flow does not
    # the same experiment unchoked must show the dependence (the check can fail)
    unchoked = []
    for rpm in (1500.0, 2500.0):
        engine_sim.start(TPS=20.0, rpm_setpoint=rpm, rpm_start=rpm, noise_enable=False)
        engine_sim.step(H, 100)
        assert engine_sim.get("map_true") / P_AMB > 0.528
        unchoked.append(engine_sim.get("maf_true"))
    assert unchoked[1] > unchoked[0] * 1.01


def step_response(sim, tps, rpm, outputs, duration, gain=1.2, **params):
    """Settle, then run twice from the identical state: without and with a fuel step of ``gain``.

    Returns (reference run, step run, settled values). The difference of the two runs isolates
    the step response from any residual slow drift.
    """
    r0 = settle(sim, tps, rpm, **params)
    ref = sim.run(duration, H, outputs)
    settle(sim, tps, rpm, **params)
    sim.set(fpw=r0["fpw_eff"] * gain + r0["t_dead"])
    stp = sim.run(duration, H, outputs)
    return ref, stp, r0


def test_transport_delay_matches_td_and_shrinks_with_rpm(engine_sim):
    """Check 7: open-loop fuel step -> first afr movement after t_d(N) +- 1 sample; t_d falls with rpm."""
    delays, expected = [], {600.0: 0.35, 2000.0: 0.09, 5200.0: 0.03}
    for (tps, rpm) in [(0.0, 600.0), (15.0, 2000.0), (100.0, 5200.0)]:
        ref, stp, r0 = step_response(engine_sim, tps, rpm, ["afr_true", "transport_delay"], 0.6)
        moved = np.flatnonzero(np.abs(stp["afr_true"] - ref["afr_true"]) > 1e-4)  # step: ~2.4 AFR
        t_first = stp["t"][moved[0]] - (stp["t"][0] - H)
        td = r0["transport_delay"]
        # the step acts from its communication point; the first sample after t0 + t_d shows it
        assert td <= t_first <= td + H + 1e-3, (rpm, t_first, td)
        assert td == pytest.approx(expected[rpm], rel=0.2)
        delays.append(td)
    assert delays[0] > delays[1] > delays[2]


def test_plus_20_percent_fuel_open_loop(engine_sim):
    """Check 8: +20 % fuel -> afr 12.25 +- 0.1 after t_d + 5 tau_s + 3 tau_f, with a film tail."""
    r0 = settle(engine_sim, 15.0, 2000.0)
    engine_sim.set(fpw=r0["fpw_eff"] * 1.2 + r0["t_dead"])
    rec = engine_sim.run(6.0, H, ["afr", "afr_true", "m_film"])
    assert rec["afr"][-1] == pytest.approx(12.25, abs=0.1)
    assert rec["m_film"][-1] == pytest.approx(1.2 * r0["m_film"], rel=1e-3)  # m_film,ss = X tau mdot_fi
    # film tail: at t_d + 5 tau_s the mixture is still leaner than its final value
    k = int(round((r0["transport_delay"] + 5 * 0.08) / H))
    assert rec["afr_true"][k] > rec["afr_true"][-1] + 0.05


def test_injector_clog_open_loop(engine_sim):
    """Check 10 (open loop): gamma = 0.7 -> afr 21.0 +- 0.2; maf and map unchanged."""
    ref = settle(engine_sim, 15.0, 2000.0)
    r = settle(engine_sim, 15.0, 2000.0, injector_gain=0.7)
    assert r["afr"] == pytest.approx(21.0, abs=0.2)
    assert r["injector_gain_active"] == 0.7
    assert r["maf_true"] == pytest.approx(ref["maf_true"], rel=1e-5)
    assert r["map_true"] == pytest.approx(ref["map_true"], rel=1e-5)


def test_sensor_bias_open_loop(engine_sim):
    """Check 11 (open loop): afr - afr_true = 0.20 at steady state."""
    r = settle(engine_sim, 15.0, 2000.0, afr_sensor_bias=0.2)
    assert r["afr"] - r["afr_true"] == pytest.approx(0.20, abs=1e-3)
    assert r["afr_true"] == pytest.approx(14.7, rel=0.01)


def test_fault_schedule_onset_ramp_duration(engine_sim):
    """INTERFACE.md: 0 before onset, linear over the ramp, full for the duration, nominal afterwards."""
    engine_sim.start(TPS=10, rpm_setpoint=1500, rpm_start=1500, noise_enable=False, afr_sensor_bias=0.2,
                     bias_onset=1.0, bias_ramp=1.0, bias_duration=1.0, injector_gain=0.6, clog_onset=0.5,
                     clog_ramp=0.0, clog_duration=0.0)
    rec = engine_sim.run(4.0, H, ["afr_sensor_bias_active", "injector_gain_active"])
    b, g = rec["afr_sensor_bias_active"], rec["injector_gain_active"]
    at = lambda x: int(round(x / H)) - 1  # index of the sample at time x
    assert b[at(0.9)] == 0.0
    assert b[at(1.5)] == pytest.approx(0.1, abs=1e-9)
    assert b[at(2.5)] == pytest.approx(0.2, abs=1e-12)
    assert b[at(3.5)] == 0.0
    assert g[at(0.4)] == 1.0 and g[at(0.6)] == pytest.approx(0.6) and g[at(3.9)] == pytest.approx(0.6)
    assert np.all(np.diff(b[at(1.0):at(2.0)]) > 0)


def test_fuel_balance(engine_sim):
    """Check 17: maf/14.7 = n_cyl (N/120) k_inj (fpw - t_dead(V)) within 1 % at matched steady state."""
    for tps, rpm in POINTS:
        r = settle(engine_sim, tps, rpm, VIgnition=13.2)
        fpw = r["fpw_eff"] + r["t_dead"]
        fuel = N_CYL * r["rpm"] / 120.0 * K_INJ * (fpw - r["t_dead"]) * 1e-3
        assert r["maf_true"] / 14.7 == pytest.approx(fuel, rel=0.01)
        assert r["mdot_fuel_inj"] == pytest.approx(fuel, rel=1e-5)


def test_dead_time_follows_voltage_and_scale(engine_sim):
    """1.4: plant dead time = deadtime_scale x Bosch table, so a VIgnition step changes afr."""
    engine_sim.start(VIgnition=12.0, deadtime_scale=1.1, noise_enable=False)
    assert engine_sim.get("t_dead") == pytest.approx(1.1 * 1.040, abs=1e-12)
    engine_sim.set(VIgnition=14.0)
    engine_sim.step(H)
    assert engine_sim.get("t_dead") == pytest.approx(1.1 * 0.797, abs=1e-12)
    r12 = settle(engine_sim, 0.0, 650.0, VIgnition=12.0)
    engine_sim.set(VIgnition=14.0)  # same fpw, less dead time -> richer
    engine_sim.step(H, 500)
    assert engine_sim.get("afr") < r12["afr"] - 0.2


def test_manifold_time_constant(engine_sim):
    """Check 6: small TPS step -> first-order map with tau within 20 % of 2 V_m/(eta_v V_d N/60)."""
    for tps, rpm in [(0.0, 650.0), (15.0, 2000.0)]:
        engine_sim.start(TPS=tps, rpm_setpoint=rpm, rpm_start=rpm, noise_enable=False)
        engine_sim.step(0.001, 500)
        p0, ev = engine_sim.get("map_true"), engine_sim.get("eta_v")
        engine_sim.set(TPS=tps + 0.5)
        rec = engine_sim.run(3.0, 0.001, ["map_true"])
        p = rec["map_true"]
        frac = (p - p0) / (p[-1] - p0)
        tau = rec["t"][np.argmax(frac >= 1 - math.exp(-1))] - 0.5
        tau_ref = 2 * 7.0e-3 / (ev * V_D * rpm / 60.0)
        assert tau == pytest.approx(tau_ref, rel=0.2), (rpm, tau, tau_ref)


def test_uego_lag(engine_sim):
    """Check 18: with no film (X = 0) a fuel step reaches 63 % in afr at t_d + tau_s +- 1 sample."""
    ref, stp, r0 = step_response(engine_sim, 15.0, 2000.0, ["afr"], 2.0, wallwet_X=0.0)
    d = stp["afr"] - ref["afr"]
    t63 = stp["t"][np.argmax(d / d[-1] >= 1 - math.exp(-1))] - (stp["t"][0] - H)
    assert abs(t63 - (r0["transport_delay"] + 0.08)) <= H + 1e-3


def test_wall_wetting_film_mass_hot(engine_sim):
    """Check 14 (steady part): m_film,ss = X tau_f mdot_fi with hot X ~ 0.15, tau ~ 0.56 s at idle."""
    r = settle(engine_sim, 0.0, 650.0)
    x_tau = r["m_film"] / r["mdot_fuel_inj"]
    assert x_tau == pytest.approx(0.15 * 0.56, rel=0.15)


def test_spark_sweep_and_torque_sanity(engine_sim):
    """Checks 15, 16: torque max at SA_MBT, 10 deg retard costs 1.5-3 %, raises Texh; WOT 441 Nm +- 10 %."""
    r = settle(engine_sim, 100.0, 4000.0)
    mbt = r["SA_MBT"]
    res = {}
    for d in (-10.0, -5.0, 0.0, 5.0):
        engine_sim.set(SA=mbt + d)
        engine_sim.step(H, 1500)
        res[d] = (engine_sim.get("torque"), engine_sim.get("Texh_true"))
    assert res[0.0][0] > res[-5.0][0] and res[0.0][0] > res[5.0][0]
    # indicated torque = brake + friction + pumping + accessories; the loss is a share of it
    ti = res[0.0][0] + 113.0  # approx. friction+pumping+accessories at WOT 4000 rpm (1.6)
    loss = (res[0.0][0] - res[-10.0][0]) / ti
    assert 0.015 <= loss <= 0.03
    assert res[-10.0][1] > res[0.0][1]
    settle(engine_sim, 100.0, 4000.0, SA=mbt - 5.0)  # knock-limited base spark
    assert engine_sim.get("torque") == pytest.approx(441.0, rel=0.10)


def test_texh_rises_with_air_flow(engine_sim):
    """Check 19: Texh,ss increases with maf."""
    temps = []
    for tps, rpm in POINTS:
        settle(engine_sim, tps, rpm, t_fuel=25.0)
        temps.append(engine_sim.get("Texh_true"))
    assert temps[0] < temps[1] < temps[2]


def test_torque_continuous_through_stoichiometry(engine_sim):
    """eta_lambda must be continuous at lambda = 1: a step there makes the dyno loop limit-cycle."""
    r0 = settle(engine_sim, 15.0, 2000.0, SA=28.0)
    torques, lams = [], []
    for k in range(-4, 5):
        engine_sim.set(fpw=r0["fpw_eff"] * (1.0 + 2e-4 * k) + r0["t_dead"])
        engine_sim.step(H, 300)
        torques.append(engine_sim.get("torque"))
        lams.append(engine_sim.get("lambda_cyl"))
    assert min(lams) < 1.0 < max(lams)
    steps = np.abs(np.diff(torques))
    assert steps.max() < 3 * np.median(steps) + 1e-3, steps  # no jump at the crossing
    rpm = engine_sim.run(3.0, H, ["rpm"])["rpm"]
    assert np.ptp(rpm) < 1e-3
