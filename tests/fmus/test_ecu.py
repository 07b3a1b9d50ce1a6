"""The ecu FMU alone (fmus/MODEL.md §2): feed-forward, dead time, trims, spark.

Fixed inputs are set directly; reference numbers are worked out from the equations of
section 2.1 (MAF feed-forward, Bosch dead-time table of section 1.4).
"""

from __future__ import annotations

import numpy as np
import pytest

H = 0.01
K_INJ = 3.15
OUT = ["fpw", "SA", "stft", "ltft", "trim_total", "fuel_cmd", "m_air_cyl", "t_dead_ecu", "SA_base"]
BOSCH = {6: 3.371, 8: 1.974, 10: 1.383, 11: 1.194, 12: 1.040, 13: 0.914, 14: 0.797, 15: 0.726}


def steady_ecu(sim, **inputs):
    """Run 1 s open loop (trims frozen) at fixed inputs and return the outputs."""
    sim.start(closed_loop=False, **inputs)
    sim.step(H, 100)
    return {o: sim.get(o) for o in OUT}


def test_dead_time_difference_12_vs_14_volts(ecu_sim):
    """Check 13: at fixed fuel demand fpw(12 V) - fpw(14 V) = 1.040 - 0.797 = 0.243 ms."""
    inp = dict(maf=38.8, rpm=2000.0, map=50.0, afr=14.7)
    a = steady_ecu(ecu_sim, VIgnition=12.0, **inp)
    b = steady_ecu(ecu_sim, VIgnition=14.0, **inp)
    assert a["fpw"] - b["fpw"] == pytest.approx(0.243, abs=1e-9)
    assert a["fuel_cmd"] == pytest.approx(b["fuel_cmd"], rel=1e-12)


@pytest.mark.parametrize("volts", sorted(BOSCH))
def test_dead_time_table(ecu_sim, volts):
    r = steady_ecu(ecu_sim, VIgnition=float(volts))
    assert r["t_dead_ecu"] == pytest.approx(BOSCH[volts], abs=1e-12)


def test_feed_forward_fuel(ecu_sim):
    """2.1: m_air = maf 120/(N 8); m_f = m_air/14.7 (warm); fpw = m_f/k_inj + t_dead."""
    r = steady_ecu(ecu_sim, maf=38.8, rpm=2000.0, map=50.0, VIgnition=14.0, Tcool=90.0)
    m_air = 38.8 * 120 / (2000 * 8)  # g
    assert r["m_air_cyl"] == pytest.approx(m_air * 1e3, rel=1e-12)
    assert r["fuel_cmd"] == pytest.approx(m_air / 14.7 * 1e3, rel=1e-9)  # steady film: comp. is neutral
    assert r["fpw"] == pytest.approx(m_air / 14.7 / K_INJ * 1e3 + 0.797, rel=1e-9)
    # design table of section 1.4: cruise fpw ~ 7.1 ms
    assert r["fpw"] == pytest.approx(7.1, abs=0.1)
    cold = steady_ecu(ecu_sim, maf=38.8, rpm=2000.0, map=50.0, VIgnition=14.0, Tcool=0.0)
    assert cold["fuel_cmd"] == pytest.approx(1.28 * r["fuel_cmd"], rel=1e-6)  # f_CLT(0 degC)


def test_fuel_multiplier_and_fuel_cut(ecu_sim):
    base = steady_ecu(ecu_sim, maf=20.0, rpm=1500.0, map=45.0)
    more = steady_ecu(ecu_sim, maf=20.0, rpm=1500.0, map=45.0, fuel_multiplier=1.05)
    assert more["fuel_cmd"] == pytest.approx(1.05 * base["fuel_cmd"], rel=1e-9)
    cut = steady_ecu(ecu_sim, maf=20.0, rpm=1500.0, map=45.0, fuel_multiplier=0.0)
    assert cut["fpw"] == 0.0
    assert base["fpw"] >= base["t_dead_ecu"]


def test_open_loop_freezes_trims(ecu_sim):
    ecu_sim.start(closed_loop=False, afr=17.0, maf=20.0, rpm=1500.0, map=45.0)
    r = ecu_sim.run(3.0, H, ["stft", "ltft", "trim_total"])
    assert np.all(r["stft"] == 0) and np.all(r["ltft"] == 0) and np.all(r["trim_total"] == 0)


def test_stft_sign_and_rate(ecu_sim):
    """2.2: lean -> STFT > 0; integral rate Ki(N) = ki_scale/(2 theta(N)) at constant error."""
    ecu_sim.start(afr=14.7 * 1.02, maf=38.8, rpm=2000.0, map=50.0, ltft_enable=False, kp=0.0)
    r = ecu_sim.run(1.0, H, ["stft", "theta"])
    ki = 1.0 / (2.0 * r["theta"][-1])
    assert r["stft"][-1] == pytest.approx(ki * 1.0 * 0.02, rel=1e-9)
    assert 0.12 < r["theta"][-1] < 0.2  # 2000 rpm: t_d ~ 0.09 s + tau_s 0.08 s
    ecu_sim.start(afr=14.7 * 0.98, maf=38.8, rpm=2000.0, map=50.0)
    ecu_sim.step(H, 50)
    assert ecu_sim.get("stft") < 0


@pytest.mark.parametrize("afr,sign", [(20.0, 1), (10.0, -1)])
def test_total_trim_clamped(ecu_sim, afr, sign):
    ecu_sim.start(afr=afr, maf=38.8, rpm=2000.0, map=50.0, trim_limit=0.25, ltft_tau=2.0)
    r = ecu_sim.run(20.0, H, ["trim_total", "stft", "ltft"])
    assert np.all(np.abs(r["trim_total"]) <= 0.25 + 1e-12)
    assert r["trim_total"][-1] == pytest.approx(sign * 0.25, abs=1e-6)
    assert sign * r["ltft"][-1] > 0.1  # the block learnt in the saturated direction


def test_ltft_learns_from_stft_in_its_cell(ecu_sim):
    """2.3: LTFT absorbs the mean STFT with time constant ltft_tau; cells are rpm x load blocks."""
    ecu_sim.start(afr=14.7 * 1.01, maf=38.8, rpm=2000.0, map=50.0, ltft_tau=5.0, kp=0.0)
    r = ecu_sim.run(10.0, H, ["stft", "ltft", "trim_total"])
    assert r["ltft"][-1] > 0.02 and r["ltft"][-1] > r["stft"][-1]
    cell = ecu_sim.get("ltft_cell")
    ecu_sim.set(rpm=4000.0, map=95.0)  # another block, not learnt yet
    ecu_sim.step(H)
    assert ecu_sim.get("ltft_cell") != cell and abs(ecu_sim.get("ltft")) < 1e-3


def test_wall_wetting_compensation(ecu_sim):
    """1.5: after a load step the compensation adds the film-filling fuel, none without it."""
    def step_run(comp):
        ecu_sim.start(closed_loop=False, wallwet_comp=comp, maf=10.0, rpm=1500.0, map=35.0)
        ecu_sim.step(H, 100)
        return ecu_sim.run(3.0, H, ["fuel_cmd", "m_film_est", "maf_cyl_est"],
                           lambda t: {"maf": 30.0, "map": 70.0})
    on, off = step_run(True), step_run(False)
    final = off["fuel_cmd"][-1]
    assert np.array_equal(on["maf_cyl_est"], off["maf_cyl_est"])  # same air estimate
    assert np.max(on["fuel_cmd"] - off["fuel_cmd"]) > 0.05 * final
    assert on["fuel_cmd"][-1] == pytest.approx(final, rel=0.01)
    assert on["m_film_est"][-1] > 2.0 * on["m_film_est"][0]


@pytest.mark.parametrize("rpm,maf", [(650.0, 6.2), (2000.0, 38.8), (4000.0, 179.0), (5200.0, 227.0)])
def test_air_observer_steady_state_is_maf(ecu_sim, rpm, maf):
    """The observer's cylinder air equals maf at steady state whatever its VE calibration."""
    r = steady_ecu(ecu_sim, maf=maf, rpm=rpm, map=50.0)
    assert ecu_sim.get("maf_cyl_est") == pytest.approx(maf, rel=1e-9)
    assert r["m_air_cyl"] == pytest.approx(maf * 120 / (rpm * 8) * 1e3, rel=1e-9)
    assert 20.0 < ecu_sim.get("map_est") < 101.0


def test_air_observer_filters_the_tip_in_surge(ecu_sim):
    """A throttle-flow surge fills the manifold first: fuelled air rises with the manifold lag."""
    def surge(observer):
        ecu_sim.start(closed_loop=False, air_observer=observer, maf=6.2, rpm=650.0, map=33.0)
        return ecu_sim.run(2.0, H, ["maf_cyl_est"], lambda t: {"maf": 98.0 if t < 0.03 else 22.7})
    obs, raw = surge(True), surge(False)
    assert raw["maf_cyl_est"][0] == 98.0
    assert 6.2 < obs["maf_cyl_est"][0] < 20.0
    assert obs["maf_cyl_est"][-1] == pytest.approx(22.7, rel=0.01)


def test_base_spark_reserve_at_idle(ecu_sim):
    """1.6: base spark ~10 deg below MBT at idle, close to MBT at cruise; SA = base + SA_offset."""
    idle = steady_ecu(ecu_sim, maf=6.2, rpm=650.0, map=33.0)
    cruise = steady_ecu(ecu_sim, maf=38.8, rpm=2000.0, map=50.0)
    assert 15.0 < idle["SA"] < 28.0 and 25.0 < cruise["SA"] < 40.0
    off = steady_ecu(ecu_sim, maf=38.8, rpm=2000.0, map=50.0, SA_offset=-4.0)
    assert off["SA"] == pytest.approx(cruise["SA"] - 4.0, abs=1e-12)
    assert off["SA_base"] == cruise["SA_base"]
