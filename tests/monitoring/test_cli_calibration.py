"""``enginebench monitor`` thresholds on the engine: --calibrate / --threshold, the fault onset from
the dataset, detection delays, false alarms, alarm episodes, the out-of-calibration warning and
the start-up (issue: the command line as a new user meets it).

The engine data are a shortened default scenario (30,000 samples, clog 0.7 in the loop from
200 s) and its NoFault twin (same seed, ``faults: []``): before the onset the two records are
identical, so with thresholds from the twin there can be no false alarm; the slow test runs the
paper-sized default scenario itself.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import scipy.stats

from bench.cli import main
from bench.dataset import Dataset, read_dataset
from monitoring import alarm_episodes, input_gain, monitor, output_bias, startup_samples
from identification import InnovationsModel
from systems import inputs, linear_model

FAULTS = ["--fault", "bias:output_bias:afr", "--fault", "clog:input_gain:fpw"]
SCENARIO = """\
name: {name}
seed: 2026
sample_time: 0.01
samples: {samples}
profile: {profile}
ecu: {{closed_loop: true, trim_limit: 0.25}}
faults: {faults}
injection: in_loop
noise: true
"""
CLOG = "[{kind: injector_clog, gamma: 0.7, onset: %s, ramp: 0}]"
#: Four operating points instead of fifteen, so that 300 s hold the whole profile.
SHORT_PROFILE = ("{kind: identification, idle_time: 30, rpm_grid: [1200, 2500], "
                 "map_grid: [40, 70], block_time: 50, tipins: 2}")


def _simulate(tmp: Path, name: str, samples: int, faults: str,
              profile: str = SHORT_PROFILE) -> Path:
    scen = tmp / f"{name}.yaml"
    scen.write_text(SCENARIO.format(name=name, samples=samples, faults=faults, profile=profile),
                    encoding="utf-8")
    out = tmp / f"{name}.csv"
    assert main(["simulate", str(scen), "-o", str(out)]) == 0
    return out


@pytest.fixture(scope="module")
def engine(tmp_path_factory):
    """(model, nofault, fault) paths: 30k-sample twin records, model identified on the NoFault."""
    tmp = tmp_path_factory.mktemp("engine")
    nofault = _simulate(tmp, "nofault", 30000, "[]")
    fault = _simulate(tmp, "clog", 30000, CLOG % 200.0)
    model = tmp / "model.json"
    assert main(["identify", str(nofault), "-o", str(model)]) == 0
    return model, nofault, fault


def _run_json(capsys, *argv):
    capsys.readouterr()
    rc = main(["monitor", *map(str, argv), "--json"])
    cap = capsys.readouterr()
    assert rc == 0, cap.err
    return json.loads(cap.out), cap.err


def test_calibrated_on_the_twin_detects_the_clog_after_its_onset_without_false_alarm(
        engine, tmp_path, capsys):
    model, nofault, fault = engine
    ref, _ = _run_json(capsys, model, nofault, *FAULTS, "-o", tmp_path / "s0.csv")
    js, err = _run_json(capsys, model, fault, *FAULTS, "--calibrate", nofault,
                        "-o", tmp_path / "s1.csv")
    assert "warning" not in err
    nofault_max = np.nanmax(read_dataset(tmp_path / "s0.csv").column("W_U"))
    assert js["calibration"]["factor"] == 2.0
    assert js["calibration"]["maxima"]["cumulative"] == nofault_max
    assert js["threshold"] == js["thresholds"]["cumulative"] == max(2 * nofault_max,
                                                                    js["chi2_threshold"])
    assert js["chi2_threshold"] == pytest.approx(scipy.stats.chi2.isf(0.01, 2))
    assert js["threshold_source"] == "given" and ref["threshold_source"] == "chi2"
    assert js["onset_time"] == 200.0 and js["onset_index"] == 20000
    det = js["detection"]["cumulative"]
    assert det["false_alarms"] == [] and js["false_alarms"] == 0
    assert det["detection_index"] > 20000
    assert js["detection_delay_samples"] == det["detection_index"] - 20000
    assert js["detection_delay_seconds"] == pytest.approx(0.01 * js["detection_delay_samples"])
    w = read_dataset(tmp_path / "s1.csv").column("W_U")
    assert w[det["detection_index"]] > js["threshold"] >= np.nanmax(w[:20000])
    # the episodes in the JSON are those of the written statistic
    t = read_dataset(tmp_path / "s1.csv").column("time")
    assert js["episodes"]["cumulative"] == [e.to_json_dict() for e in
                                            alarm_episodes("cumulative", w, js["threshold"], t)]


def test_chi2_thresholds_on_fault_free_engine_data_warn_out_of_calibration(engine, tmp_path,
                                                                            capsys):
    model, nofault, _ = engine
    js, err = _run_json(capsys, model, nofault, *FAULTS, "-o", tmp_path / "s.csv")
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("enginebench: warning: ")
    assert "out of calibration" in lines[0] and "--calibrate" in lines[0]
    assert js["faults_in_data"]["known"] and js["onset_time"] is None
    assert js["calibration_test"]["pvalue"] < 1e-3
    # every alarm on fault-free data is a false one, and reported as such
    assert js["false_alarms"] == len(js["episodes"]["cumulative"])
    # the default start discards the predictor's start-up: no alarm inside it
    m = InnovationsModel.load(model)
    assert js["burn_in"] == startup_samples(m) > 29
    assert js["alarm_index"] is None or js["alarm_index"] > js["burn_in"]


def test_threshold_option_sets_every_statistic(engine, tmp_path, capsys):
    model, _, fault = engine
    js, _ = _run_json(capsys, model, fault, *FAULTS, "--threshold", "500", "--window", "2000",
                      "-o", tmp_path / "s.csv")
    assert js["thresholds"] == {"cumulative": 500.0, "window": 500.0}
    scores = read_dataset(tmp_path / "s.csv")
    w = scores.column("W_U")
    assert js["alarm_index"] == int(np.flatnonzero(w > 500)[0])
    ww = scores.column("W_window")
    assert js["window_alarm"]["index"] == int(np.flatnonzero(ww > 500)[0])
    assert js["detection"]["window"]["detection_index"] >= 20000


def test_text_output_reports_onset_delay_and_episodes(engine, tmp_path, capsys):
    model, nofault, fault = engine
    capsys.readouterr()
    assert main(["monitor", str(model), str(fault), *FAULTS, "--calibrate", str(nofault),
                 "--factor", "3", "-o", str(tmp_path / "s.csv")]) == 0
    out = capsys.readouterr().out
    assert "3 x NoFault maximum" in out
    assert "fault at 200 s detected at" in out and "0 false alarm(s)" in out
    assert "alarm episode(s)" in out


def test_onset_option_overrides_the_metadata(engine, tmp_path, capsys):
    model, nofault, fault = engine
    js, _ = _run_json(capsys, model, fault, *FAULTS, "--calibrate", nofault, "--onset", "150",
                      "-o", tmp_path / "s.csv")
    assert js["onset_time"] == 150.0 and js["onset_index"] == 15000
    js, err = _run_json(capsys, model, nofault, *FAULTS, "--onset", "none",
                        "-o", tmp_path / "s.csv")
    assert js["onset_time"] is None and "out of calibration" in err


@pytest.mark.parametrize("extra,words", [
    (["--factor", "2"], "--factor needs --calibrate"),
    (["--threshold", "5", "--calibrate", "{nofault}"], "not allowed with argument"),
    (["--threshold", "-5"], "expected a positive number"),
    (["--onset", "soon"], "expected a time in seconds or 'none'"),
    (["--onset", "1e6"], "after the record's last sample"),
    (["--calibrate", "{fault}"], "expected fault-free data"),
    (["--calibrate", "{absent}"], "absent.csv"),
    (["--burn-in", "-1"], "expected an integer >= 0"),
])
def test_threshold_and_onset_errors_one_line_no_output(engine, tmp_path, capsys, extra, words):
    model, nofault, fault = engine
    names = {"nofault": nofault, "fault": fault, "absent": tmp_path / "absent.csv"}
    out = tmp_path / "s.csv"
    argv = ["monitor", str(model), str(fault), *FAULTS, "-o", str(out),
            *[a.format(**names) for a in extra]]
    capsys.readouterr()
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("enginebench: error: ") and words in err, err
    assert not out.exists()


def test_kalman_start_matches_the_api_and_discards_nothing(tmp_path, capsys):
    model = linear_model(quadratic=True)
    mpath = model.save(tmp_path / "model.json")
    rng = np.random.default_rng(7)
    u = inputs(3000, rng)
    y = model.simulate(u, rng=rng, noise=True)
    t = 0.1 * np.arange(3000)
    dpath = Dataset(channels=("time", "a", "b", "y"), data=np.column_stack([t, u, y]),
                    metadata={"sample_time": 0.1}).write(tmp_path / "data.csv")
    js, err = _run_json(capsys, mpath, dpath, "--fault", "bias:output_bias:y", "--fault",
                        "g:input_gain:b", "--start", "kalman", "--onset", "none",
                        "-o", tmp_path / "s.csv")
    assert js["burn_in"] == 0 and js["start"] == "kalman"
    x = model.predictor_states(y, model.model_inputs(u))
    ref = monitor(model, [output_bias("y", name="bias"), input_gain("b", name="g")], y, u,
                  initial_covariance=np.cov(x, rowvar=False))
    np.testing.assert_allclose(read_dataset(tmp_path / "s.csv").column("W_U"), ref.W_U,
                               rtol=1e-10, equal_nan=True)
    # the true model on its own data is calibrated: no warning
    assert err == "" and js["calibration_test"]["pvalue"] > 1e-3
    assert math.isfinite(js["statistic"])


@pytest.mark.slow
def test_default_scenario_calibrated_on_its_nofault_twin(tmp_path, capsys):
    """The issue's acceptance, on the paper-sized default scenario (117,230 samples)."""
    nofault = _simulate(tmp_path, "nofault", 117230, "[]", "identification")
    fault = _simulate(tmp_path, "default", 117230, CLOG % 585.0, "identification")
    model = tmp_path / "model.json"
    assert main(["identify", str(nofault), "-o", str(model)]) == 0
    m = InnovationsModel.load(model)
    assert m.n_states >= 15  # the 21-state engine model of the trial
    plain, err = _run_json(capsys, model, nofault, *FAULTS, "-o", tmp_path / "s0.csv")
    assert plain["alarm_index"] is None or plain["alarm_index"] > 1000  # not at sample 30
    assert "out of calibration" in err
    js, err = _run_json(capsys, model, fault, *FAULTS, "--calibrate", nofault,
                        "-o", tmp_path / "s1.csv")
    assert "warning" not in err
    det = js["detection"]["cumulative"]
    assert js["onset_time"] == 585.0 and det["false_alarms"] == []
    assert det["detection_time"] > 585.0
    assert js["detection_delay_samples"] > 0
    assert js["detection_delay_seconds"] == pytest.approx(0.01 * js["detection_delay_samples"])
