"""The one table that relates the bench's faults to the monitor's parameters (bench.faults)."""

from __future__ import annotations

import numpy as np
import pytest

from bench.faults import MONITORED_AS, AfrSensorBias, InjectorClog, apply_recorded, monitor_fault
from bench.scenario import SCENARIO_SCHEMA

CHANNELS = ("time", "afr", "fpw", "afr_sensor_bias", "injector_gain")


def test_every_bench_fault_kind_has_a_monitor_parameter():
    kinds = set(SCENARIO_SCHEMA.field_named("faults").schema.options)
    assert kinds == set(MONITORED_AS)


@pytest.mark.parametrize("fault", [AfrSensorBias(size=0.2, onset=1.0),
                                   InjectorClog(gamma=0.7, onset=1.0, ramp=0.5)])
def test_the_monitor_parameter_at_its_true_value_maps_recorded_data_back_to_nominal(fault):
    """The paper's recorded injection and the monitor's map are inverses at theta*."""
    rng = np.random.default_rng(0)
    n = 400
    t = 0.01 * np.arange(n)
    nominal = np.column_stack([t, 14.7 + 0.1 * rng.standard_normal(n), 2.0 + rng.random(n),
                               np.zeros(n), np.ones(n)])
    recorded = apply_recorded((fault,), CHANNELS, nominal)
    param, theta_star = monitor_fault(fault, name="f")
    how = MONITORED_AS[fault.kind]
    assert param.kind == how.kind and param.channel == how.channel and param.name == "f"
    assert param.null_value == how.null_value
    col = CHANNELS.index(how.channel)
    active = t >= fault.onset + fault.ramp
    mapped, _, _ = param.apply(recorded[active, col], theta_star)
    np.testing.assert_allclose(mapped, nominal[active, col], rtol=1e-14, atol=1e-14)
    # before the onset the data are nominal: the null value maps them to themselves
    before = t < fault.onset
    same, _, _ = param.apply(recorded[before, col], param.null_value)
    np.testing.assert_array_equal(same, nominal[before, col])


def test_the_fault_record_of_a_virtual_tests_data_is_its_scenario():
    """Data written by `enginebench run` carry a scenario text with test sections: monitor reads
    the onset from it (exact), not from the truth columns."""
    import numpy as np

    from bench.cmd_monitor import _recorded
    from bench.dataset import Dataset

    text = ("name: x\nseed: 1\nduration: 10\n"
            "profile: {kind: constant, operating_point: {rpm: 1500, TPS: 8}}\n"
            "faults: [{kind: injector_clog, gamma: 0.7, onset: 4.0}]\n"
            "monitor: {threshold: {h0_max_factor: 2}}\nexpect: {alarm: true}\ntags: [ci]\n")
    t = 0.01 * np.arange(1000)
    gain = np.where(t >= 4.01, 0.7, 1.0)  # the truth column lags one sample (fmus/INTERFACE.md)
    ds = Dataset(channels=("time", "injector_gain", "afr_sensor_bias"),
                 data=np.column_stack([t, gain, np.zeros_like(t)]),
                 metadata={"scenario_text": text})
    rec = _recorded(ds)
    assert rec.known and rec.onset == 4.0 and "injector_clog" in rec.description
