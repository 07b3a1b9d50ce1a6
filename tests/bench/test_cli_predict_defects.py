"""Defects of ``enginebench predict`` (and the data checks it shares with ``monitor``) from a user trial.

1. a horizon between the record's length and twice it crashed (broadcast error);
2. a model applied to data at another sample time, or to non-uniformly sampled data, gave no
   error (now one, unless ``--ignore-sample-time``);
3. empty data (no rows, no channels) gave "fit nan %" and leaked numpy warnings;
4. ``predict --json``, and a note explaining a negative fit by the output's variance;
5. model files were written with mode 0600, datasets with the usual mode;
6. ``fit_percent`` is public in ``identification``.

Data: a hand-written two-state model with one input ``u`` and one output ``y`` (sample time
0.01 s), and data it simulates with its own innovations, so every test runs in milliseconds.
"""

from __future__ import annotations

import json
import math
import os
import stat
import warnings
from pathlib import Path

import numpy as np
import pytest

import identification
from bench._cmdutil import read_model_data
from bench.cli import main
from bench.cmd_identify import ModelCommandError
from bench.dataset import Dataset, read_dataset
from bench.errors import OutputError
from identification import Basis, DataError, InnovationsModel, fit_percent
from cli_checks import assert_user_error as _assert_user_error

R_Y = 0.04  # innovation variance of the test model


def _model(*, sample_time: float = 0.01, gain: float = 0.3) -> InnovationsModel:
    return InnovationsModel(
        Phi=np.array([[0.8, 0.1], [-0.1, 0.6]]), G=np.array([[1.0], [0.5]]),
        H=np.array([[1.0, 0.4]]), A=np.zeros((1, 1)), K=np.array([[gain], [0.1 * gain]]),
        R=np.array([[R_Y]]), output_names=("y",), basis=Basis.linear(["u"]), input_delays=(0,),
        term_offset=np.zeros(1), term_scale=np.ones(1), output_offset=np.array([2.0]),
        sample_time=sample_time)


def _data(path: Path, n: int = 200, *, dt: float | None = 0.01, meta_dt: float | None = 0.01,
          u: np.ndarray | None = None, bias: float = 0.0, model: InnovationsModel | None = None,
          seed: int = 3) -> Path:
    """Write ``n`` samples simulated by the model (with innovations) as a dataset."""
    model = model or _model()
    rng = np.random.default_rng(seed)
    u = rng.standard_normal((n, 1)) if u is None else u
    y = model.simulate(u, noise=True, rng=rng) + bias
    cols, data = ["y", "u"], [y, u]
    if dt is not None:
        cols, data = ["time", *cols], [np.arange(n)[:, None] * dt, *data]
    meta = {} if meta_dt is None else {"sample_time": meta_dt}
    Dataset(channels=tuple(cols), data=np.column_stack(data), metadata=meta).write(path)
    return path


@pytest.fixture()
def files(tmp_path):
    model_path = _model().save(tmp_path / "m.json")
    return model_path, _data(tmp_path / "d.csv")



def _main_no_warnings(argv):
    """``main(argv)`` with every warning an error (numpy's included)."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        return main([str(a) for a in argv])


# ---------------------------------------------------------- 1. horizons beyond the record
@pytest.mark.parametrize("k", [199, 200, 201, 202, 225, 300, 398, 399, 400, 401, 1000])
def test_horizon_longer_than_the_record_is_the_simulation(capsys, files, tmp_path, k):
    model_path, data_path = files
    out = tmp_path / "p.csv"
    rc = main(["predict", str(model_path), str(data_path), "--horizon", str(k), "-o", str(out)])
    assert rc == 0, capsys.readouterr().err
    src = read_dataset(data_path)
    model = InnovationsModel.load(model_path)
    y, u = src.data[:, [1]], src.data[:, [2]]
    expected = model.predict(y, u, horizon=math.inf) if k >= src.n_samples else \
        model.predict(y, u, horizon=k)
    np.testing.assert_array_equal(read_dataset(out).column("y_pred"), expected[:, 0])


# ------------------------------------------------------------------ 2. sample time
def test_sample_time_mismatch_is_an_error_naming_file_times_and_option(capsys, tmp_path):
    model_path = _model(sample_time=0.01).save(tmp_path / "m.json")
    data = _data(tmp_path / "d.csv", dt=0.02, meta_dt=0.02)
    rc = main(["predict", str(model_path), str(data), "-o", str(tmp_path / "p.csv")])
    _assert_user_error(capsys, rc, str(data), "0.02 s", "0.01 s", "--ignore-sample-time")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d.csv", "m.json"]


@pytest.mark.parametrize(("dt", "meta_dt"), [(0.02, None), (None, 0.02), (0.02, 0.02)],
                         ids=["time-column", "metadata", "both"])
def test_ignore_sample_time_warns_on_one_line(capsys, tmp_path, dt, meta_dt):
    model_path = _model().save(tmp_path / "m.json")
    data = _data(tmp_path / "d.csv", dt=dt, meta_dt=meta_dt)
    rc = main(["predict", str(model_path), str(data), "-o", str(tmp_path / "p.csv"),
               "--ignore-sample-time"])
    err = capsys.readouterr().err
    assert rc == 0, err
    assert err.startswith("enginebench: warning: ") and err.count("\n") == 1, err
    assert "0.02 s" in err and "0.01 s" in err and str(data) in err
    assert (tmp_path / "p.csv").is_file()


def test_sample_time_tolerance_and_data_without_a_sample_time(capsys, tmp_path):
    model = _model(sample_time=0.01)
    close = _data(tmp_path / "close.csv", dt=None, meta_dt=0.01 * (1 + 5e-7))
    far = _data(tmp_path / "far.csv", dt=None, meta_dt=0.01 * (1 + 2e-6))
    unknown = _data(tmp_path / "unknown.csv", dt=None, meta_dt=None)
    assert read_model_data(model, str(close), ModelCommandError)[0].n_samples == 200
    assert read_model_data(model, str(unknown), ModelCommandError)[0].n_samples == 200
    with pytest.raises(ModelCommandError, match="--ignore-sample-time"):
        read_model_data(model, str(far), ModelCommandError)
    # keyword-compatible: the old three-argument call and the new keyword
    read_model_data(model, str(far), ModelCommandError, ignore_sample_time=True)
    assert capsys.readouterr().err.startswith("enginebench: warning: ")


def test_non_uniform_time_steps_name_the_row(capsys, tmp_path):
    model_path = _model().save(tmp_path / "m.json")
    src = read_dataset(_data(tmp_path / "d.csv", meta_dt=None))
    data = src.data.copy()
    data[120:, 0] += 0.005  # a half-sample jump between rows 119 and 120
    bad = tmp_path / "jump.csv"
    Dataset(channels=src.channels, data=data, metadata={}).write(bad)
    rc = main(["predict", str(model_path), str(bad), "-o", str(tmp_path / "p.csv"),
               "--ignore-sample-time"])  # the option excuses another rate, not an irregular one
    _assert_user_error(capsys, rc, str(bad), "non-uniform time steps", "row 119 to row 120",
                       "0.015 s", "0.01 s")
    assert not (tmp_path / "p.csv").exists()


def test_monitor_checks_the_sample_time_too(capsys, tmp_path):
    model_path = _model().save(tmp_path / "m.json")
    data = _data(tmp_path / "d.csv", dt=0.02, meta_dt=0.02)
    rc = main(["monitor", str(model_path), str(data), "--fault", "b:output_bias:y", "-o",
               str(tmp_path / "s.csv")])
    _assert_user_error(capsys, rc, str(data), "0.02 s", "0.01 s")
    assert not (tmp_path / "s.csv").exists()


# ------------------------------------------------------------------ 3. empty data
def _header_only(path: Path) -> Path:
    path.write_text('# enginebench-metadata: {"sample_time": 0.01}\ntime,y,u\n')
    return path


def _metadata_only(path: Path) -> Path:
    path.write_text('# enginebench-metadata: {"sample_time": 0.01}\n')
    return path


@pytest.mark.parametrize("command", ["predict", "monitor"])
def test_header_only_csv_is_an_error_without_warnings(capsys, tmp_path, command):
    model_path = _model().save(tmp_path / "m.json")
    data = _header_only(tmp_path / "empty.csv")
    extra = ["--fault", "b:output_bias:y"] if command == "monitor" else []
    rc = _main_no_warnings([command, model_path, data, *extra, "-o", tmp_path / "out.csv"])
    _assert_user_error(capsys, rc, str(data), "got 0", "no data rows")
    assert not (tmp_path / "out.csv").exists()


@pytest.mark.parametrize("command", ["predict", "monitor", "identify"])
def test_metadata_only_csv_is_an_error_naming_the_file(capsys, tmp_path, command):
    model_path = _model().save(tmp_path / "m.json")
    data = _metadata_only(tmp_path / "empty.csv")
    argv = {"predict": ["predict", model_path, data, "-o", tmp_path / "out.csv"],
            "monitor": ["monitor", model_path, data, "--fault", "b:output_bias:y", "-o",
                        tmp_path / "out.csv"],
            "identify": ["identify", data, "-o", tmp_path / "out.json", "--output", "y",
                         "--inputs", "u"]}[command]
    rc = _main_no_warnings(argv)
    _assert_user_error(capsys, rc, str(data), "no channel row")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["empty.csv", "m.json"]


def test_read_dataset_empty_files(tmp_path):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        ds = read_dataset(_header_only(tmp_path / "h.csv"))
    assert ds.channels == ("time", "y", "u") and ds.data.shape == (0, 3)
    with pytest.raises(OutputError, match="no channel row"):
        read_dataset(_metadata_only(tmp_path / "m.csv"))


def test_parquet_without_rows_or_columns(capsys, tmp_path):
    pa = pytest.importorskip("pyarrow")
    import pyarrow.parquet as pq

    model_path = _model().save(tmp_path / "m.json")
    rows = tmp_path / "rows.parquet"
    Dataset(channels=("time", "y", "u"), data=np.empty((0, 3)), metadata={}).write(rows)
    rc = _main_no_warnings(["predict", model_path, rows, "-o", tmp_path / "p.csv"])
    _assert_user_error(capsys, rc, str(rows), "no data rows")
    cols = tmp_path / "cols.parquet"
    pq.write_table(pa.table({}).replace_schema_metadata({"enginebench-metadata": "{}"}), cols)
    with pytest.raises(OutputError, match="no channels"):
        read_dataset(cols)


def test_single_sample_has_an_undefined_fit_and_no_warnings(capsys, tmp_path):
    model_path = _model().save(tmp_path / "m.json")
    data = _data(tmp_path / "one.csv", n=1)
    rc = _main_no_warnings(["predict", model_path, data, "-o", tmp_path / "p.csv"])
    out = capsys.readouterr()
    assert rc == 0 and out.err == "", out.err
    assert "y: fit undefined (constant output) (1-step prediction, 1 samples)" in out.out
    assert "nan" not in out.out


# -------------------------------------------------------------- 4. --json, poor-fit note
@pytest.mark.parametrize("horizon", ["1", "7", "inf"])
def test_predict_json(capsys, files, tmp_path, horizon):
    model_path, data_path = files
    out = tmp_path / "p.csv"
    rc = main(["predict", str(model_path), str(data_path), "--horizon", horizon, "-o", str(out),
               "--json"])
    printed = capsys.readouterr()
    assert rc == 0, printed.err
    d = json.loads(printed.out)
    ds = read_dataset(out)
    assert d["outputs"] == ["y"]
    assert d["horizon"] == ("inf" if horizon == "inf" else int(horizon))
    assert d["n_samples"] == 200
    assert d["output_file"] == str(out)
    assert d["fit_percent"]["y"] == pytest.approx(
        fit_percent(ds.column("y"), ds.column("y_pred")), rel=1e-12)
    assert d["fit_percent"] == ds.metadata["fit_percent"]
    assert d["variance_ratio"]["y"] == pytest.approx(np.var(ds.column("y"), ddof=1) / R_Y)
    assert d["notes"] == []  # a varying input: a good fit, nothing to explain


def test_negative_fit_is_explained_by_the_variance_ratio(capsys, tmp_path):
    # a constant operating point: y is the model's steady state, 0.3 off, plus noise of
    # variance ~R (K = 0), so the simulation is a constant worse than the mean
    model = _model(gain=0.0)
    model_path = model.save(tmp_path / "m.json")
    data = _data(tmp_path / "flat.csv", n=400, u=np.full((400, 1), 0.5), bias=0.3, model=model)
    out = tmp_path / "p.csv"
    rc = main(["predict", str(model_path), str(data), "--horizon", "inf", "-o", str(out)])
    printed = capsys.readouterr()
    assert rc == 0 and printed.err == "", printed.err
    y = read_dataset(out).column("y")
    fit = fit_percent(y, read_dataset(out).column("y_pred"))
    ratio = np.var(y, ddof=1) / R_Y
    assert fit < 0 and 0.5 < ratio < 4  # the start-up transient adds to the noise
    notes = [line for line in printed.out.splitlines() if line.startswith("note: ")]
    assert len(notes) == 1
    assert notes[0].startswith(f"note: y: fit {fit:.2f} % is negative")
    assert "worse than the output's mean" in notes[0]
    assert f"sample variance is {ratio:.3g} times the model's innovation variance" in notes[0]
    assert "constant operating point" in notes[0]
    rc = main(["predict", str(model_path), str(data), "--horizon", "inf", "-o", str(out),
               "--json"])
    d = json.loads(capsys.readouterr().out)
    assert d["notes"] == notes
    assert d["variance_ratio"]["y"] == pytest.approx(ratio)


# ------------------------------------------------------------------ 5. file modes
def _mode(path: Path) -> int:
    return stat.S_IMODE(path.stat().st_mode)


@pytest.mark.parametrize("umask", [0o022, 0o077, 0o002], ids=["022", "077", "002"])
def test_model_file_mode_is_the_dataset_mode(tmp_path, umask):
    old = os.umask(umask)
    try:
        model_path = _model().save(tmp_path / "m.json")
        data_path = _data(tmp_path / "d.csv")
    finally:
        os.umask(old)
    assert _mode(model_path) == _mode(data_path) == 0o666 & ~umask


def test_model_file_keeps_the_mode_of_the_file_it_replaces(tmp_path):
    path = tmp_path / "m.json"
    path.write_text("{}")
    os.chmod(path, 0o640)
    _model().save(path)
    assert _mode(path) == 0o640
    assert InnovationsModel.load(path).sample_time == 0.01


# ------------------------------------------------------------- 6. public fit_percent
def test_fit_percent_is_public_and_the_cli_uses_it():
    import inspect

    import bench.cmd_predict

    assert "fit_percent" in identification.__all__
    # the command computes nothing itself: no copy of the formula left in it
    src = inspect.getsource(bench.cmd_predict)
    assert "from identification import" in src and "fit_percent" in src
    assert "np.linalg.norm" not in src
    y = np.array([[1.0, 0.0], [2.0, 1.0], [3.0, 0.0]])
    y_hat = np.array([[1.0, 1.0], [2.0, 1.0], [4.0, 1.0]])
    # column 0: ||y - y_hat|| = 1, ||y - mean|| = sqrt(2); column 1: sqrt(2) / sqrt(2/3)
    np.testing.assert_allclose(fit_percent(y, y_hat),
                               [100 * (1 - 1 / math.sqrt(2)), 100 * (1 - math.sqrt(3))],
                               rtol=1e-14)
    assert fit_percent(y[:, 0], y_hat[:, 0]) == pytest.approx(100 * (1 - 1 / math.sqrt(2)))
    assert math.isnan(fit_percent([1.0, 1.0], [1.0, 2.0]))  # constant output: undefined


@pytest.mark.parametrize(("y", "y_hat", "message"), [
    (np.zeros((3, 1)), np.zeros((3, 2)), r"y_hat must have the shape of y, \(3, 1\); got \(3, 2\)"),
    (np.zeros((0, 1)), np.zeros((0, 1)), "at least one sample"),
    (np.array([1.0, np.nan]), np.array([1.0, 2.0]), "finite"),
    (np.zeros((2, 2, 2)), np.zeros((2, 2, 2)), "shape"),
])
def test_fit_percent_rejects_bad_arguments(y, y_hat, message):
    with pytest.raises(DataError, match=message):
        fit_percent(y, y_hat)
