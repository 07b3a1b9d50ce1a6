"""The coupled bench (engine + ECU FMUs): fmus/MODEL.md §5 physics checks in closed loop,
recorded vs in-loop faults, determinism, instance reuse, FMI error reporting.

Steady values are means over the last 10 s of 40-60 s noise-free runs at 2000 rpm / 12 % TPS.
The §2.4 table assumes the ECU's injector dead-time table matches the plant; the FMU's default
plant/ECU mismatch ``deadtime_scale = 1.1`` adds a constant +1.74 % trim at this point, so the
§2.4 numbers are checked with ``engine: {deadtime_scale: 1.0}`` and the mismatch case against
its own derived oracle (``test_clog_trim_with_deadtime_mismatch``).
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Callable

import numpy as np
import pytest

from bench.cosim import CHANNELS, Bench
from bench.dataset import Dataset
from bench.errors import FmiStatusError
from bench.excitation import StepPoint, StepsProfile
from bench.faults import activity
from bench.fmi import sha256
from bench.scenario import Scenario, default_scenario

POINT = "profile: {kind: constant, operating_point: {rpm: 2000, TPS: 12}}\n"
MATCHED = "engine: {deadtime_scale: 1.0}\n"
EXTRA = ("fpw_eff", "trim_total", "map_true", "maf_true")


def _tail(d: Dataset, name: str, seconds: float = 10.0) -> float:
    t = d.column("time")
    return float(d.column(name)[t >= t[-1] - seconds].mean())


def _before(d: Dataset, name: str, t0: float) -> float:
    t = d.column("time")
    return float(d.column(name)[(t >= t0 - 5.0) & (t < t0)].mean())


def _trim(d: Dataset) -> float:
    """The ECU's applied total trim (clamped (1 + stft)(1 + ltft) - 1), tail mean."""
    return _tail(d, "trim_total")


def test_channels_time_and_metadata(bench: Bench, scenario: Callable[..., Scenario],
                                    fmu_paths) -> None:
    d = bench.run(scenario(POINT, duration=5.0), command="pytest")
    assert d.channels == CHANNELS == (
        "time", "afr", "torque", "TPS", "VIgnition", "fpw", "maf", "map", "rpm", "SA", "Tcool",
        "Texh", "afr_true", "stft", "ltft", "injector_gain", "afr_sensor_bias")
    assert d.data.shape == (500, 17) and np.isfinite(d.data).all()
    np.testing.assert_array_equal(d.column("time"), np.arange(500) * 0.01)
    m = d.metadata
    assert m["fmu_sha256"] == {"engine": sha256(fmu_paths[0]), "ecu": sha256(fmu_paths[1])}
    assert m["scenario_name"] == "t" and m["scenario_text"].startswith("name: t")
    assert m["seed"] == 1 and isinstance(m["noise_seed"], int) and m["command"] == "pytest"
    assert m["package_version"] == "0.1.0"


@pytest.mark.parametrize("rpm,tps", [(2000, 12), (1200, 5.7), (3200, 24.3)])
def test_check1_stoichiometry_under_feedback(bench: Bench, scenario, rpm: float,
                                             tps: float) -> None:
    """§5.1: closed loop, default calibration: afr 14.7 +- 0.05, |trim| < 5 %."""
    d = bench.run(scenario(f"profile: {{kind: constant, operating_point: {{rpm: {rpm}, "
                           f"TPS: {tps}}}}}\n", duration=30.0), extra_channels=EXTRA)
    total = (1 + d.column("stft")) * (1 + d.column("ltft")) - 1
    np.testing.assert_allclose(total[-1000:], d.column("trim_total")[-1000:], atol=1e-12)
    assert _tail(d, "afr") == pytest.approx(14.7, abs=0.05)
    assert abs(_trim(d)) < 0.05


def test_check9_fuel_step_closed_loop(bench: Bench, scenario) -> None:
    """§5.9: +20 % fuel step in closed loop: afr back to 14.7 +- 0.05, trim -16.7 % +- 0.5 %."""
    d = bench.run(scenario(MATCHED + "profile: {kind: steps, steps: [{time: 0, rpm: 2000, "
                           "TPS: 12}, {time: 10, fuel_multiplier: 1.2}]}\n", duration=60.0),
                  extra_channels=EXTRA)
    t = d.column("time")
    assert d.column("afr")[(t > 10.0) & (t < 11.0)].min() < 14.0  # the step did act
    assert _tail(d, "afr") == pytest.approx(14.7, abs=0.05)
    assert _trim(d) == pytest.approx(1 / 1.2 - 1, abs=0.005)


def _clog(limit: float, extra: str = MATCHED) -> str:
    return (extra + POINT + f"ecu: {{trim_limit: {limit}}}\n"
            "faults: [{kind: injector_clog, gamma: 0.7, onset: 10.0}]\n")


def test_check10_clog_hidden_by_50pct_authority(bench: Bench, scenario) -> None:
    """§5.10: clog 0.7, limit 0.5: afr 14.7, trim +42.9 % +- 1 %, fpw_eff x 1/0.7,
    maf and map unchanged (< 0.5 %)."""
    d = bench.run(scenario(_clog(0.5), duration=50.0), extra_channels=EXTRA)
    assert _tail(d, "afr") == pytest.approx(14.7, abs=0.05)
    assert _tail(d, "afr_true") == pytest.approx(14.7, abs=0.05)
    assert _trim(d) == pytest.approx(1 / 0.7 - 1, abs=0.01)
    assert _tail(d, "fpw_eff") / _before(d, "fpw_eff", 10.0) == pytest.approx(1 / 0.7, rel=0.005)
    for name in ("maf", "map"):
        assert abs(_tail(d, name) / _before(d, name, 10.0) - 1) < 0.005
    assert _tail(d, "injector_gain") == pytest.approx(0.7, abs=1e-12)
    assert _before(d, "injector_gain", 10.0) == 1.0


def test_check10_clog_visible_with_25pct_cap(bench: Bench, scenario) -> None:
    """§5.10: with a +-25 % cap the clog shows: afr -> 16.8 +- 0.1, trim saturated."""
    d = bench.run(scenario(_clog(0.25), duration=50.0), extra_channels=EXTRA)
    assert _tail(d, "afr") == pytest.approx(14.7 / (0.7 * 1.25), abs=0.1)
    assert _tail(d, "afr") == pytest.approx(16.8, abs=0.1)
    assert _trim(d) == pytest.approx(0.25, abs=1e-6)


def test_clog_trim_with_deadtime_mismatch(bench: Bench, scenario) -> None:
    """Default plant/ECU dead-time mismatch: delivered fuel = gamma (m_cmd - (s-1) k t_d), so the
    converged trims satisfy 1 + T_clog = 1/gamma + T_nominal (derivation: module docstring)."""
    d = bench.run(scenario(_clog(0.5, extra=""), duration=50.0), extra_channels=EXTRA)
    t_nominal = _before(d, "trim_total", 10.0)
    assert 0.005 < t_nominal < 0.05
    assert 1 + _trim(d) == pytest.approx(1 / 0.7 + t_nominal, abs=0.005)


def test_check11_bias_closed_loop(bench: Bench, scenario) -> None:
    """§5.11: bias +0.2: afr_meas 14.7 +- 0.05, afr_true 14.5 +- 0.05, trim ~ +1.4 %."""
    d = bench.run(scenario(MATCHED + POINT + "faults: [{kind: afr_sensor_bias, size: 0.2, "
                           "onset: 10.0}]\n", duration=40.0), extra_channels=EXTRA)
    assert _tail(d, "afr") == pytest.approx(14.7, abs=0.05)
    assert _tail(d, "afr_true") == pytest.approx(14.5, abs=0.05)
    assert _trim(d) == pytest.approx(14.7 / 14.5 - 1, abs=0.002)  # +1.38 %
    assert _tail(d, "afr_sensor_bias") == pytest.approx(0.2, abs=1e-12)


def test_check12_both_faults_closed_loop(bench: Bench, scenario) -> None:
    """§5.12: both faults, 50 % authority: afr_meas 14.7, afr_true 14.5, trim ~ +44.8 %."""
    d = bench.run(scenario(MATCHED + POINT + "ecu: {trim_limit: 0.5}\nfaults: [{kind: "
                           "afr_sensor_bias, size: 0.2, onset: 10.0}, {kind: injector_clog, "
                           "gamma: 0.7, onset: 10.0}]\n", duration=50.0), extra_channels=EXTRA)
    assert _tail(d, "afr") == pytest.approx(14.7, abs=0.05)
    assert _tail(d, "afr_true") == pytest.approx(14.5, abs=0.05)
    assert _trim(d) == pytest.approx(14.7 / 14.5 / 0.7 - 1, abs=0.01)  # +44.8 %


def test_in_loop_ground_truth_follows_the_schedule(bench: Bench, scenario) -> None:
    """The FMU's active-fault outputs follow the INTERFACE.md rule at the sample time, up to one
    internal step (the FMU may report the value used during its last internal step [t - 1 ms, t):
    it does so for injector_gain_active but not for afr_sensor_bias_active)."""
    d = bench.run(scenario(POINT + "faults: [{kind: afr_sensor_bias, size: 0.2, onset: 2.0, "
                           "ramp: 3.0, duration: 4.0}, {kind: injector_clog, gamma: 0.8, "
                           "onset: 1.0, ramp: 0.5}]\n", duration=12.0))
    t = d.column("time")
    for col, size, timing in [("afr_sensor_bias", 0.2, (2.0, 3.0, 4.0)),
                              ("injector_gain", -0.2, (1.0, 0.5, 0.0))]:
        offset = 1.0 if col == "injector_gain" else 0.0
        now = offset + size * activity(t, *timing)
        before = offset + size * activity(t - 0.001, *timing)
        got = d.column(col)
        lo, hi = np.minimum(now, before), np.maximum(now, before)
        assert np.all((got >= lo - 1e-12) & (got <= hi + 1e-12)), col
        assert np.any(got != offset)


STEPS = ("profile: {kind: steps, steps: [{time: 0, rpm: 1800, TPS: 10}, {time: 8, TPS: 14}, "
         "{time: 16, rpm: 2500, fuel_multiplier: 1.04}]}\n")
FAULTS = ("faults: [{kind: afr_sensor_bias, size: 0.2, onset: 5.0}, {kind: injector_clog, "
          "gamma: 0.7, onset: 12.0, ramp: 2.0}]\n")


def test_recorded_faults_change_only_afr_fpw_and_truth(bench: Bench, scenario) -> None:
    nominal = bench.run(scenario(STEPS, duration=24.0, noise=True))
    rec = bench.run(scenario(STEPS + FAULTS + "injection: recorded\n", duration=24.0,
                             noise=True))
    changed = [c for c in CHANNELS
               if not np.array_equal(nominal.column(c), rec.column(c))]
    assert changed == ["afr", "fpw", "injector_gain", "afr_sensor_bias"]
    t = nominal.column("time")
    np.testing.assert_array_equal(rec.column("afr"),
                                  nominal.column("afr") + 0.2 * activity(t, 5.0, 0.0, 0.0))
    np.testing.assert_array_equal(rec.column("fpw"),
                                  nominal.column("fpw") / (1 + (0.7 - 1) * activity(t, 12.0, 2.0,
                                                                                    0.0)))
    # in the loop the ECU reacts, so more than these columns move
    loop = bench.run(scenario(STEPS + FAULTS, duration=24.0, noise=True))
    assert not np.array_equal(loop.column("stft"), nominal.column("stft"))
    assert not np.array_equal(loop.column("afr_true"), nominal.column("afr_true"))


def test_determinism_and_instance_reuse(bench: Bench, scenario) -> None:
    """Same scenario and seed -> bit-identical arrays, also after other runs on the same
    instances; another seed changes the noise."""
    a = scenario(STEPS + FAULTS, duration=20.0, noise=True)
    first = bench.run(a)
    bench.run(scenario(POINT + "ecu: {trim_limit: 0.5}\n", duration=7.0, seed=9))
    again = bench.run(a)
    assert first.identical(again)
    other = bench.run(dataclasses.replace(a, seed=2))
    assert not np.array_equal(first.column("afr"), other.column("afr"))
    quiet = bench.run(scenario(STEPS, duration=20.0, noise=False))
    quiet2 = bench.run(scenario(STEPS, duration=20.0, noise=False, seed=77))
    assert quiet.identical(quiet2)  # no noise: the seed has no effect on constant/steps inputs


def test_fmi_failure_names_call_time_status(bench: Bench, scenario) -> None:
    good = scenario(POINT, duration=3.0)
    ref = bench.run(good)
    bad_step = dataclasses.replace(good, sample_time=0.0105)  # bypasses validation on purpose
    with pytest.raises(FmiStatusError) as info:
        bench.run(bad_step)
    e = info.value
    assert (e.function, e.status, e.time, e.instance) == ("fmi2DoStep", 3, 0.0, "engine")
    assert "engine: fmi2DoStep returned fmi2Error at t = 0 s" in str(e)
    assert "integer multiple" in e.detail
    nan_tps = dataclasses.replace(good, profile=StepsProfile(steps=(
        StepPoint(time=0.0, rpm=2000, TPS=12), StepPoint(time=1.5, TPS=float("nan")))))
    with pytest.raises(FmiStatusError) as info:
        bench.run(nan_tps)
    e = info.value
    assert (e.function, e.time, e.instance) == ("fmi2SetReal", 1.5, "engine")
    assert "at t = 1.5 s" in str(e)
    # the instances recover (reset from the error state) and reproduce the reference exactly
    assert bench.run(good).identical(ref)


def test_context_manager_always_frees(fmu_paths, scenario) -> None:
    with pytest.raises(KeyError):
        with Bench(*fmu_paths) as b:
            dirs = [b._engine._dir, b._ecu._dir]
            assert all(os.path.isdir(x) for x in dirs)
            b.run(scenario(POINT, duration=1.0))
            raise KeyError("boom")
    assert not any(os.path.exists(x) for x in dirs)
    with pytest.raises(RuntimeError, match="open bench"):
        b.run(scenario(POINT, duration=1.0))


def test_base_tps_table_still_calibrated(bench: Bench) -> None:
    """The committed base-TPS table gives its MAP targets (+- 1 kPa) on the current FMU."""
    from bench.base_tps import base_tps
    from bench.calibrate import steady_map

    for rpm, target in [(1200, 55.0), (2500, 35.0)]:
        assert steady_map(bench, rpm, base_tps(rpm, target)) == pytest.approx(target, abs=1.0)


def test_default_dataset_full_size(bench: Bench) -> None:
    """The paper-sized default: shape, finite, the 15 operating points reach their MAP targets
    (mean of the last settle second, +- 1 kPa: the base-TPS table at work), the clog from 585 s."""
    from bench.base_tps import base_tps

    sc = default_scenario()
    d = bench.run(sc)
    assert d.data.shape == (117_230, 17) and np.isfinite(d.data).all()
    p = sc.profile
    reached = set()
    for j in range(p.n_blocks):
        end = round((p.idle_time + j * p.block_time + p.settle_time) / sc.sample_time)
        rpm, tps = d.column("rpm")[end - 1], d.column("TPS")[end - 1]
        target = min(p.map_grid, key=lambda m: abs(base_tps(round(rpm, -2), m) - tps))
        assert d.column("map")[end - 100:end].mean() == pytest.approx(target, abs=1.0)
        reached.add((round(rpm, -2), target))
    assert len(reached) == 15
    t = d.column("time")
    assert _before(d, "injector_gain", 585.0) == 1.0
    assert np.all(d.column("injector_gain")[t > 585.0] == pytest.approx(0.7, abs=1e-12))


def test_extra_channels_validated(bench: Bench, scenario) -> None:
    sc = scenario(POINT, duration=1.0)
    d = bench.run(sc, extra_channels=("fpw_eff", "trim_total", "SA_offset", "rpm_setpoint"))
    assert d.channels[-4:] == ("fpw_eff", "trim_total", "SA_offset", "rpm_setpoint")
    np.testing.assert_array_equal(d.column("rpm_setpoint"), 2000.0)
    from bench.errors import BenchError

    for bad in [("afr",), ("fpw_eff", "fpw_eff"), ("no_such_output",), ("injector_gain",)]:
        with pytest.raises(BenchError):
            bench.run(sc, extra_channels=bad)


def test_slave_reports_unusable_fmu_files(tmp_path, monkeypatch: pytest.MonkeyPatch) -> None:
    import tempfile

    from bench.errors import BenchError
    from bench.fmi import Slave

    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))  # where Slave extracts

    with pytest.raises(BenchError, match="FMU not found"):
        Slave(tmp_path / "absent.fmu", "engine").open()
    junk = tmp_path / "junk.fmu"
    junk.write_bytes(b"not a zip")
    with pytest.raises(BenchError, match="cannot read FMU"):
        Slave(junk, "engine").open()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["junk.fmu"]  # extraction removed


def test_extreme_throttle_stays_finite(bench: Bench, scenario) -> None:
    """§5.20 on the coupled bench: closed throttle, WOT, then a tip-out to idle (brief fuel cut),
    with noise: every channel finite, fpw = 0 only in the tip-out, MAP low at closed throttle."""
    d = bench.run(scenario("profile: {kind: steps, steps: [{time: 0, rpm: 2000, TPS: 12}, "
                           "{time: 5, TPS: 0}, {time: 10, TPS: 100}, {time: 15, TPS: 0, "
                           "rpm: 700}]}\n", duration=20.0, noise=True))
    assert np.isfinite(d.data).all()
    t = d.column("time")
    overrun = (t > 6.0) & (t < 10.0)
    assert d.column("map")[overrun].max() < 40.0
    assert d.column("map")[(t > 12.0) & (t < 15.0)].mean() > 90.0  # WOT: near ambient
    cut = t[d.column("fpw") == 0.0]
    assert cut.size > 0 and cut.min() >= 15.0 and cut.max() < 16.0


def test_error_detail_survives_another_logger(bench: Bench, scenario) -> None:
    """FMPy's native logger proxy keeps the Python logger of the last ``addLoggerProxy`` call in
    the process: code that instantiates an FMU with its own logger through FMPy after the bench
    opened its FMUs (as tests/bench/test_export.py does) must not take the bench's FMU messages
    away (bench.fmi._reclaim_logger)."""
    import ctypes

    from fmpy import fmi2
    from fmpy.logging import addLoggerProxy

    good = scenario(POINT, duration=3.0)
    bench.run(good)
    elsewhere: list[bytes] = []
    cb = fmi2.fmi2CallbackFunctions()
    cb.logger = fmi2.fmi2CallbackLoggerTYPE(lambda c, i, s, cat, msg: elsewhere.append(msg))
    addLoggerProxy(ctypes.byref(cb))  # someone else's logger is now the proxy's
    with pytest.raises(FmiStatusError) as info:
        bench.run(dataclasses.replace(good, sample_time=0.0105))
    assert "integer multiple" in info.value.detail and not elsewhere
