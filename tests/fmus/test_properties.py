"""Property tests (Hypothesis) of invariants of the two FMUs.

- ECU feed-forward (fmus/MODEL.md §2.1): with trims frozen, fuel_cmd = maf 120/(N 8)/afr_target
  exactly and fpw = fuel/k_inj + t_dead(V) >= t_dead, for any operating point.
- Fault schedule (INTERFACE.md): the active bias follows the onset/ramp/duration rule.
- Robustness (5.20): arbitrary bounded input sequences never produce non-finite outputs, and
  fpw_eff >= 0.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

H = 0.01
SETTINGS = dict(max_examples=25, deadline=None, derandomize=True,
                suppress_health_check=[HealthCheck.function_scoped_fixture])
BOSCH_V = [6, 8, 10, 11, 12, 13, 14, 15]
BOSCH_T = [3.371, 1.974, 1.383, 1.194, 1.040, 0.914, 0.797, 0.726]


@settings(**SETTINGS)
@given(maf=st.floats(3.0, 250.0), rpm=st.floats(500.0, 6000.0), volts=st.floats(6.0, 15.0),
       tcool=st.floats(80.0, 110.0), target=st.floats(12.0, 15.5))
def test_ecu_feed_forward_identity(ecu_sim, maf, rpm, volts, tcool, target):
    ecu_sim.start(closed_loop=False, maf=maf, rpm=rpm, map=60.0, VIgnition=volts, Tcool=tcool, afr_target=target)
    ecu_sim.step(H, 5)
    fuel_mg = maf * 120.0 / (rpm * 8.0) / target * 1e3
    t_dead = float(np.interp(volts, BOSCH_V, BOSCH_T))
    assert ecu_sim.get("fuel_cmd") == pytest.approx(fuel_mg, rel=1e-9)
    assert ecu_sim.get("fpw") == pytest.approx(fuel_mg / 3.15 + t_dead, rel=1e-9)
    assert ecu_sim.get("fpw") >= ecu_sim.get("t_dead_ecu")


def _weight(t, onset, ramp, duration):
    if t < onset:
        return 0.0
    if ramp > 0 and t < onset + ramp:
        return (t - onset) / ramp
    if duration > 0 and t >= onset + ramp + duration:
        return 0.0
    return 1.0


@settings(**SETTINGS)
@given(onset=st.floats(0.0, 1.5), ramp=st.floats(0.0, 1.0), duration=st.floats(0.0, 1.0),
       bias=st.floats(-1.0, 1.0))
def test_fault_schedule_property(engine_sim, onset, ramp, duration, bias):
    engine_sim.start(noise_enable=False, afr_sensor_bias=bias, bias_onset=onset, bias_ramp=ramp,
                     bias_duration=duration)
    r = engine_sim.run(2.5, H, ["afr_sensor_bias_active"])
    expected = np.array([bias * _weight(t, onset, ramp, duration) for t in r["t"]])
    np.testing.assert_allclose(r["afr_sensor_bias_active"], expected, rtol=1e-9, atol=1e-12)


inputs = st.fixed_dictionaries({
    "TPS": st.floats(-5.0, 105.0), "fpw": st.floats(-1.0, 25.0), "SA": st.floats(-10.0, 50.0),
    "VIgnition": st.floats(5.0, 16.0), "rpm_setpoint": st.floats(0.0, 6500.0), "p_amb": st.floats(70.0, 105.0),
})


@settings(**SETTINGS)
@given(seq=st.lists(inputs, min_size=3, max_size=8), gain=st.floats(0.0, 1.5))
def test_engine_never_produces_non_finite_outputs(engine_sim, seq, gain):
    engine_sim.start(injector_gain=gain, seed=2)
    names = ["afr", "afr_true", "torque", "maf", "map", "rpm", "Tcool", "Texh", "fpw_eff", "transport_delay",
             "m_film", "lambda_cyl"]
    for u in seq:
        engine_sim.set(**u)
        rec = engine_sim.run(0.2, H, names)
        for k in names:
            assert np.all(np.isfinite(rec[k])), (k, u)
        assert np.all(rec["fpw_eff"] >= 0.0) and np.all(rec["m_film"] >= 0.0)
