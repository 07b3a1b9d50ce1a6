"""The monitor FMU co-simulated with the engine and the ECU (issue #10, part 2).

Oracle: ``monitoring.monitor`` (the batch monitor) on the dataset the same run records.  The
monitor FMU is the one ``enginebench export MODEL --monitor`` writes, stepped by
:class:`bench.monitor_tap.MonitorTap` inside :class:`bench.cosim.Bench`'s master loop (in-loop
faults) or over the recorded rows (recorded faults); its ``W_U`` must equal the batch one to
1e-10 and its ``alarm`` flag must rise at the batch monitor's first alarm.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from bench.cli import main
from bench.dataset import read_dataset
from bench.export import build_monitor_fmu
from bench.monitor_tap import MonitorTap
from bench.scenario import parse_scenario
from identification import identify
from monitoring import StreamingMonitor, input_gain, monitor, output_bias

from cli_checks import assert_user_error
from short_scenario import SHORT

OUTPUTS = ("afr",)
INPUTS = ("TPS", "VIgnition", "fpw", "SA", "rpm")
FAULTS = [output_bias("afr", name="bias"), input_gain("fpw", name="clog")]
TOL = 1e-10
#: 241 s of SHORT's excitation (its least), faults from 150 s.
RUN = SHORT.replace("samples: 30000", "samples: 24100")


def _scenario(injection: str, fault: str) -> object:
    return parse_scenario(f"name: tap\n{RUN}injection: {injection}\nfaults:\n  - {fault}\n",
                          "<test>")


@pytest.fixture(scope="module")
def model(bench):
    nofault = bench.run(parse_scenario(f"name: nofault\n{SHORT}", "<test>"))
    res = identify({c: nofault.column(c) for c in OUTPUTS + INPUTS}, output_names=OUTPUTS,
                   input_names=INPUTS, basis="linear", sample_time=0.01, max_order=12)
    return res.model


@pytest.fixture(scope="module")
def monitor_fmu(model, tmp_path_factory) -> Path:
    return build_monitor_fmu(model, FAULTS, tmp_path_factory.mktemp("tap") / "monitor.fmu",
                             threshold=30.0)


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b) / np.maximum(1.0, np.abs(b))))


def _batch(model, data):
    y = np.column_stack([data.column(c) for c in model.output_names])
    u = np.column_stack([data.column(c) for c in model.input_channels])
    return monitor(model, FAULTS, y, u)


# measured W_U maxima before / after the onset: 21.6 / 13.7 (the ECU's loop hides the in-loop
# bias from this linear model), 21.6 / 42.8, 21.6 / 161.6; the FMU's threshold is 30
@pytest.mark.parametrize("injection, fault, alarms", [
    ("in_loop", "{kind: afr_sensor_bias, size: 0.3, onset: 150}", False),
    ("in_loop", "{kind: injector_clog, gamma: 0.9, onset: 150}", True),
    ("recorded", "{kind: afr_sensor_bias, size: 0.3, onset: 150}", True),
])
def test_tap_w_u_equals_the_batch_monitor(bench, model, monitor_fmu, injection, fault, alarms):
    scen = _scenario(injection, fault)
    with MonitorTap(monitor_fmu) as tap:
        data = bench.run(scen, monitor=tap)
        again = bench.run(scen, monitor=tap)  # the tap resets between runs
    assert data.channels[-4:] == ("W_U", "W_U[bias]", "W_U[clog]", "alarm", "valid")[-4:]
    np.testing.assert_array_equal(data.data, again.data)
    plain = bench.run(scen)  # the tap changes nothing of the engine's channels
    np.testing.assert_array_equal(data.data[:, :len(plain.channels)], plain.data)
    res = _batch(model, data)
    ok = np.isfinite(res.W_U)
    assert ok.sum() > 23000
    assert _rel(data.column("W_U")[ok], res.W_U[ok]) < TOL
    # the FMU is the streaming monitor's C kernel: the same numbers, bit for bit
    y = np.column_stack([data.column(c) for c in model.output_names])
    u = np.column_stack([data.column(c) for c in model.input_channels])
    stream = StreamingMonitor(model, FAULTS, engine="c").update_many(y, u)["W_U"]
    np.testing.assert_array_equal(np.nan_to_num(stream), data.column("W_U"))
    assert np.all(data.column("W_U")[~ok] == 0.0)
    assert np.array_equal(data.column("valid") == 1.0, ok)
    for a, f in enumerate(FAULTS):
        okm = np.isfinite(res.W_marginal[:, a])
        assert _rel(data.column(f"W_U[{f.name}]")[okm], res.W_marginal[okm, a]) < TOL
    alarm = data.column("alarm") == 1.0
    np.testing.assert_array_equal(alarm, ok & (np.nan_to_num(res.W_U) > 30.0))
    assert alarm.any() == alarms and not alarm[:15000].any()  # none before the onset
    stepped = data.metadata["monitor_fmu"]["stepped"]
    assert stepped == ("in the master loop" if injection == "in_loop"
                       else "after the loop, on the recorded rows")


def test_tap_parameters(bench, monitor_fmu):
    scen = _scenario("in_loop", "{kind: afr_sensor_bias, size: 0.3, onset: 150}")
    with MonitorTap(monitor_fmu, {"threshold": 1e9, "burn_in": 400}) as tap:
        data = bench.run(scen, monitor=tap)
    assert not data.column("alarm").any()
    assert np.all(data.column("W_U")[:400] == 0.0) and data.column("W_U")[400:].any()
    assert data.metadata["monitor_fmu"]["parameters"] == {"threshold": 1e9, "burn_in": 400}
    with pytest.raises(Exception, match="no parameter"):
        with MonitorTap(monitor_fmu, {"thresh": 1.0}):
            pass


def test_simulate_with_a_monitor_fmu(model, monitor_fmu, tmp_path):
    (tmp_path / "s.yaml").write_text(
        f"name: s\n{RUN}faults:\n  - {{kind: injector_clog, gamma: 0.9, onset: 150}}\n",
        encoding="utf-8")
    out = tmp_path / "s.parquet"
    assert main(["simulate", str(tmp_path / "s.yaml"), "-o", str(out), "--monitor-fmu",
                 str(monitor_fmu), "--monitor-set", "threshold=80"]) == 0
    data = read_dataset(out)
    res = _batch(model, data)
    ok = np.isfinite(res.W_U)
    assert _rel(data.column("W_U")[ok], res.W_U[ok]) < TOL
    np.testing.assert_array_equal(data.column("alarm") == 1.0, ok & (np.nan_to_num(res.W_U) > 80))


def test_simulate_monitor_fmu_errors(model, monitor_fmu, tmp_path, capsys):
    (tmp_path / "s.yaml").write_text(f"name: s\n{RUN}", encoding="utf-8")
    scen = str(tmp_path / "s.yaml")
    out = tmp_path / "x.csv"
    cases = [
        (["--monitor-fmu", str(tmp_path / "absent.fmu")], "absent.fmu: no such file"),
        (["--monitor-set", "threshold=3"], "no --monitor-fmu"),
        (["--monitor-fmu", str(monitor_fmu), "--monitor-set", "threshold=abc"],
         "expected a number"),
        (["--monitor-fmu", str(monitor_fmu), "--monitor-set", "level=3"], "no parameter"),
    ]
    for extra, needle in cases:
        assert_user_error(capsys, main(["simulate", scen, "-o", str(out), *extra]), needle)
        assert not out.exists()
    # a monitor of a model on a channel the bench does not record
    other = dataclasses.replace(model, output_names=("lambda",))
    bad = build_monitor_fmu(other, [output_bias("lambda", name="bias")], tmp_path / "bad.fmu")
    assert_user_error(capsys, main(["simulate", scen, "-o", str(out), "--monitor-fmu",
                                    str(bad)]), "['lambda'] are not recorded channels")
    assert not out.exists()
