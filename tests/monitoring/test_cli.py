"""``enginebench monitor`` and ``enginebench theory`` end to end (model file, dataset, JSON)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from bench.cli import main
from bench.dataset import Dataset, read_dataset
from monitoring import input_gain, monitor, output_bias
from systems import inputs, linear_model


@pytest.fixture()
def files(tmp_path):
    model = linear_model(quadratic=True)
    mpath = model.save(tmp_path / "model.json")
    rng = np.random.default_rng(0)
    u = inputs(600, rng)
    y = model.simulate(u, rng=rng, noise=True) + 0.3
    t = np.arange(600) * 0.1
    ds = Dataset(channels=("time", "a", "b", "y"), data=np.column_stack([t, u, y]),
                 metadata={"sample_time": 0.1})
    dpath = ds.write(tmp_path / "data.csv")
    return model, mpath, dpath, y, u


def test_monitor_writes_scores_and_json(files, tmp_path, capsys):
    model, mpath, dpath, y, u = files
    out = tmp_path / "scores.csv"
    rc = main(["monitor", str(mpath), str(dpath), "--fault", "bias:output_bias:y",
               "--fault", "clog:input_gain:b", "--window", "100", "--glr-window", "50",
               "--robust", "-o", str(out), "--json"])
    assert rc == 0
    js = json.loads(capsys.readouterr().out)
    ref = monitor(model, [output_bias("y", name="bias"), input_gain("b", name="clog")], y, u,
                  window=100, glr_window=50, robust=True)
    np.testing.assert_allclose(js["information_per_sample"], ref.information_per_sample,
                               rtol=1e-12)
    assert js["df"] == 2
    assert js["threshold"] == pytest.approx(ref.threshold)
    assert js["alarm_time"] == pytest.approx(0.1 * ref.alarm.index)
    assert js["flagged_samples"] == ref.outliers.flagged.tolist()
    assert js["glr_alarm"]["onset_index"] is not None
    scores = read_dataset(out)
    for col in ("time", "W_U", "W_U[bias]", "W_U[clog]", "W_proj[bias]", "W_proj[clog]",
                "W_window", "W_glr", "W_robust"):
        assert col in scores.channels
    np.testing.assert_allclose(scores.column("W_U"), ref.W_U, rtol=1e-12, equal_nan=True)


def test_monitor_user_errors_exit_2(files, tmp_path, capsys):
    model, mpath, dpath, y, u = files
    out = str(tmp_path / "s.csv")
    assert main(["monitor", str(mpath), str(dpath), "--fault", "x:input_gain:fpw",
                 "-o", out]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "input 'fpw'" in err
    assert main(["monitor", str(mpath), str(dpath), "--fault", "bad", "-o", out]) == 2
    assert "NAME:KIND:CHANNEL" in capsys.readouterr().err
    ds = read_dataset(dpath)
    data = ds.data.copy()
    data[10, 2] = np.nan
    bad = Dataset(channels=ds.channels, data=data, metadata={}).write(tmp_path / "nan.csv")
    assert main(["monitor", str(mpath), str(bad), "--fault", "b:output_bias:y", "-o", out]) == 2
    assert "NaN" in capsys.readouterr().err
    other = Dataset(channels=("a", "y"), data=data[:, [1, 3]], metadata={}).write(
        tmp_path / "other.csv")
    assert main(["monitor", str(mpath), str(other), "--fault", "b:output_bias:y",
                 "-o", out]) == 2
    assert "no channel(s) ['b']" in capsys.readouterr().err


def _one_line_error(capsys, *needles):
    cap = capsys.readouterr()
    assert cap.err.startswith("enginebench: error: ") and cap.err.count("\n") == 1, cap.err
    assert "Traceback" not in cap.err and cap.out == ""
    for needle in needles:
        assert needle in cap.err, (needle, cap.err)


def test_monitor_bad_input_one_line_no_partial_output(files, tmp_path, capsys):
    model, mpath, dpath, y, u = files
    out = tmp_path / "s.csv"
    ok = ["--fault", "b:output_bias:y", "-o", str(out)]
    cases = [
        ([str(mpath), str(dpath), "--fault", "x:scale:y", "-o", str(out)], ["kind", "'scale'"]),
        ([str(mpath), str(dpath), "--fault", "x:output_bias:afr", "-o", str(out)],
         ["output 'afr'", "lacks"]),
        ([str(mpath), str(dpath), "--fault", "x:output_bias", "-o", str(out)],
         ["NAME:KIND:CHANNEL"]),
        ([str(tmp_path / "none.json"), str(dpath)] + ok, ["none.json"]),
        ([str(mpath), str(tmp_path / "none.csv")] + ok, ["none.csv"]),
    ]
    ds = read_dataset(dpath)
    data = ds.data.copy()
    data[40, 0] = np.nan  # the time column
    tnan = Dataset(channels=ds.channels, data=data, metadata={}).write(tmp_path / "tnan.csv")
    cases.append(([str(mpath), str(tnan)] + ok, ["column 'time' contains NaN", "row 40"]))
    for argv, needles in cases:
        assert main(["monitor"] + argv) == 2, argv
        _one_line_error(capsys, *needles)
        assert not out.exists(), argv
        assert list(tmp_path.glob(".*")) == [], argv  # no temporary left behind


def test_monitor_without_time_uses_the_model_sample_time(files, tmp_path, capsys):
    model, mpath, dpath, y, u = files
    notime = Dataset(channels=("a", "b", "y"), data=np.column_stack([u, y]),
                     metadata={}).write(tmp_path / "notime.csv")
    out = tmp_path / "s.csv"
    assert main(["monitor", str(mpath), str(notime), "--fault", "bias:output_bias:y",
                 "-o", str(out), "--json"]) == 0
    js = json.loads(capsys.readouterr().out)
    assert model.sample_time == 0.1
    assert js["alarm_index"] is not None
    assert js["alarm_time"] == pytest.approx(model.sample_time * js["alarm_index"])
    np.testing.assert_allclose(read_dataset(out).column("time"), np.arange(600) * 0.1)


def test_theory_bad_input_one_line(capsys):
    for argv, needles in [
            (["--info", "-100", "--delta", "0.2"], ["positive semi-definite"]),
            (["--info", "abc", "--delta", "0.2"], ["--info"]),
            (["--info", "100", "--delta", "0.2", "--power", "1.5"], ["power"]),
            (["--info", "100", "--delta", "0.2", "--alpha", "0.01", "--threshold", "3"],
             ["--threshold", "--alpha"]),
            (["--delta", "0.2"], ["--info"])]:
        assert main(["theory"] + argv) == 2, argv
        _one_line_error(capsys, *needles)


def test_theory_command(capsys):
    assert main(["theory", "--info", "1.3", "--delta", "-0.3", "--alpha", "0.01",
                 "--power", "0.9", "--json"]) == 0
    js = json.loads(capsys.readouterr().out)
    assert js["delta_s"] == pytest.approx(0.117)
    assert js["n_samples"] == 128
    assert js["mean_path"] == pytest.approx((js["threshold"] - 1) / 0.117)
    assert main(["theory", "--info", "100,3;3,1.3", "--delta", "0.2,-0.3", "--threshold",
                 "20"]) == 0
    assert "least N" in capsys.readouterr().out
    assert main(["theory", "--info", "1,2", "--delta", "0.1"]) == 2
    assert "shape (1, 1)" in capsys.readouterr().err
