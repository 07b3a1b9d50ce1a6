"""Engine + ECU in closed loop (fmus/MODEL.md §5.1, 5.2, 5.9-5.12; §2.4).

A minimal Python master (conftest ``couple``, the step order of INTERFACE.md) connects the
two FMUs. The fault cases use a matched injector dead time (deadtime_scale = 1), the "nominal
ECU calibration" that the section 2.4 table assumes; check 1 uses the default mismatch 1.1.
"""

from __future__ import annotations

import numpy as np
import pytest

OUT = ["afr", "afr_true", "maf_true", "map_true", "fpw_eff", "rpm", "fpw", "stft", "ltft", "trim_total"]
CRUISE = dict(TPS=15.0, rpm_setpoint=2000.0, rpm_start=2000.0)
IDLE = dict(TPS=0.0, rpm_setpoint=650.0, rpm_start=650.0)


def run_cl(engine_sim, ecu_sim, coupled, point, duration=30.0, engine=None, ecu=None):
    engine_sim.start(**point, **(engine or {}))
    ecu_sim.start(maf=engine_sim.get("maf"), rpm=engine_sim.get("rpm"), map=engine_sim.get("map"),
                  afr=engine_sim.get("afr"), Tcool=engine_sim.get("Tcool"), **(ecu or {}))
    return coupled(engine_sim, ecu_sim, duration, OUT)


def tail(r, key, seconds=5.0):
    return float(np.mean(r[key][-int(seconds / 0.01):]))


@pytest.mark.parametrize("point", [IDLE, CRUISE], ids=["idle", "cruise"])
def test_stoichiometry_under_feedback(engine_sim, ecu_sim, coupled, point):
    """Check 1: nominal closed loop, noise on: mean afr over 10 s = 14.7 +- 0.05, |STFT + LTFT| < 5 %."""
    r = run_cl(engine_sim, ecu_sim, coupled, point, duration=25.0, engine={"seed": 5})
    assert tail(r, "afr", 10.0) == pytest.approx(14.7, abs=0.05)
    assert abs(tail(r, "stft", 10.0) + tail(r, "ltft", 10.0)) < 0.05


def test_matched_calibration_open_loop(engine_sim, ecu_sim, coupled):
    """Check 2: ECU open loop with the plant's dead time matched gives afr 14.7 +- 1 %."""
    for point in (IDLE, CRUISE):
        r = run_cl(engine_sim, ecu_sim, coupled, point, duration=8.0,
                   engine={"deadtime_scale": 1.0, "noise_enable": False}, ecu={"closed_loop": False})
        assert tail(r, "afr", 1.0) == pytest.approx(14.7, rel=0.01)
        assert np.all(r["trim_total"] == 0.0)


def test_fuel_step_closed_loop(engine_sim, ecu_sim, coupled):
    """Check 9: +20 % fuel multiplier in closed loop -> afr 14.7 +- 0.05, total trim -16.7 % +- 0.5 %."""
    r = run_cl(engine_sim, ecu_sim, coupled, CRUISE, duration=20.0,
               engine={"deadtime_scale": 1.0, "noise_enable": False}, ecu={"fuel_multiplier": 1.2})
    assert tail(r, "afr") == pytest.approx(14.7, abs=0.05)
    assert tail(r, "trim_total") == pytest.approx(1 / 1.2 - 1, abs=0.005)


@pytest.fixture(scope="module")
def nominal_cruise(engine_sim, ecu_sim, coupled):
    return run_cl(engine_sim, ecu_sim, coupled, CRUISE, engine={"deadtime_scale": 1.0, "noise_enable": False})


def test_clog_hidden_by_wide_trim_authority(engine_sim, ecu_sim, coupled, nominal_cruise):
    """Check 10: gamma = 0.7, limit 45 % -> afr 14.7, trim +42.9 % +- 1 %, fpw_eff x 1/0.7, air unchanged."""
    r = run_cl(engine_sim, ecu_sim, coupled, CRUISE,
               engine={"deadtime_scale": 1.0, "noise_enable": False, "injector_gain": 0.7},
               ecu={"trim_limit": 0.45})
    assert tail(r, "afr") == pytest.approx(14.7, abs=0.05)
    assert tail(r, "trim_total") == pytest.approx(1 / 0.7 - 1, abs=0.01)
    assert tail(r, "fpw_eff") / tail(nominal_cruise, "fpw_eff") == pytest.approx(1 / 0.7, rel=0.01)
    for k in ("maf_true", "map_true"):
        assert tail(r, k) == pytest.approx(tail(nominal_cruise, k), rel=0.005)


def test_clog_visible_with_25_percent_cap(engine_sim, ecu_sim, coupled):
    """Check 10: gamma = 0.7 with a +-25 % cap -> afr 16.8 +- 0.1 (trim saturated)."""
    r = run_cl(engine_sim, ecu_sim, coupled, CRUISE,
               engine={"deadtime_scale": 1.0, "noise_enable": False, "injector_gain": 0.7})
    assert tail(r, "afr") == pytest.approx(16.8, abs=0.1)
    assert tail(r, "trim_total") == pytest.approx(0.25, abs=1e-6)


def test_sensor_bias_closed_loop(engine_sim, ecu_sim, coupled, nominal_cruise):
    """Check 11: bias +0.2 -> afr_meas 14.7 +- 0.05, afr_true 14.5 +- 0.05, trim ~ +1.4 %."""
    r = run_cl(engine_sim, ecu_sim, coupled, CRUISE,
               engine={"deadtime_scale": 1.0, "noise_enable": False, "afr_sensor_bias": 0.2})
    assert tail(r, "afr") == pytest.approx(14.7, abs=0.05)
    assert tail(r, "afr_true") == pytest.approx(14.5, abs=0.05)
    d_trim = (1 + tail(r, "trim_total")) / (1 + tail(nominal_cruise, "trim_total")) - 1
    assert d_trim == pytest.approx(14.7 / 14.5 - 1, abs=0.003)


def test_both_faults_closed_loop(engine_sim, ecu_sim, coupled):
    """Check 12: bias + clog, limit 50 % -> afr_meas 14.7, afr_true 14.5, trim ~ +44.8 %."""
    r = run_cl(engine_sim, ecu_sim, coupled, CRUISE,
               engine={"deadtime_scale": 1.0, "noise_enable": False, "afr_sensor_bias": 0.2,
                       "injector_gain": 0.7}, ecu={"trim_limit": 0.5})
    assert tail(r, "afr") == pytest.approx(14.7, abs=0.05)
    assert tail(r, "afr_true") == pytest.approx(14.5, abs=0.05)
    assert tail(r, "trim_total") == pytest.approx(14.7 / 14.5 / 0.7 - 1, abs=0.01)


def test_tip_in_wall_wetting_signature(engine_sim, ecu_sim, coupled):
    """Check 14: ECU compensation off -> a tip-in runs lean by ~X (15-30 %), decaying with tau_f;
    with the (deliberately imperfect, 75 % of X) compensation the excursion is smaller."""
    def tip_in(comp):
        engine_sim.start(**IDLE, noise_enable=False, deadtime_scale=1.0)
        ecu_sim.start(maf=engine_sim.get("maf"), rpm=engine_sim.get("rpm"), map=engine_sim.get("map"),
                      closed_loop=False, wallwet_comp=comp)
        return coupled(engine_sim, ecu_sim, 4.0, ["lambda_cyl", "afr_true"],
                       engine_inputs=lambda t: {"TPS": 30.0 if t >= 1.0 - 1e-9 else 0.0})
    off, on = tip_in(False), tip_in(True)
    win = (off["t"] > 1.05) & (off["t"] < 2.0)  # after the one-task fuelling latency
    peak_off, peak_on = off["lambda_cyl"][win].max(), on["lambda_cyl"][win].max()
    assert 1.15 < peak_off < 1.4
    assert 1.0 < peak_on < peak_off - 0.05
    assert off["lambda_cyl"][-1] == pytest.approx(1.0, abs=0.03)  # the film tail has decayed
    # the lean excursion reaches the sensor one transport delay later
    assert np.argmax(off["afr_true"] > 15.5) > np.argmax(off["lambda_cyl"] > 1.05) + 10


@pytest.mark.parametrize("scale", [1.0, 1.1])
def test_voltage_step_open_loop(engine_sim, ecu_sim, coupled, scale):
    """Check 13: matched dead time -> a 14 -> 12 V step moves afr by < 0.02; with the plant/ECU
    mismatch factor m the lean shift is the dead-time error (m - 1) dt_dead over fpw_eff."""
    engine_sim.start(**CRUISE, noise_enable=False, deadtime_scale=scale, VIgnition=14.0)
    ecu_sim.start(maf=engine_sim.get("maf"), rpm=engine_sim.get("rpm"), map=engine_sim.get("map"),
                  closed_loop=False, VIgnition=14.0)
    volts = lambda t: {"VIgnition": 14.0 if t < 5.0 - 1e-9 else 12.0}
    r = coupled(engine_sim, ecu_sim, 10.0, ["afr", "fpw_eff"], engine_inputs=volts, ecu_inputs=volts)
    before, after = r["afr"][499], r["afr"][-1]
    shift_expected = 14.7 * (scale - 1.0) * (1.040 - 0.797) / r["fpw_eff"][-1]
    if scale == 1.0:
        assert abs(after - before) < 0.02
    else:
        assert after - before == pytest.approx(shift_expected, abs=0.01)
        assert after - before > 0.03
