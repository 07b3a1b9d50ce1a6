"""ASAM MDF recordings in and out (:mod:`bench.mdf` behind ``bench.dataset.read_recording``).

Oracles: the same numbers in enginebench's own CSV, and the resampled data built here with numpy
(zero-order hold: the sample at or before each grid time; linear: ``numpy.interp``).  An MDF4
with two channel groups at different rates, written by asammdf in the test, must identify from
the CLI to the model its oracle CSV gives; every defective input must stop with one line
``enginebench: error: ...`` naming the file, exit status 2 and no output file.  Data: the
two-state model of test_cli_predict_defects (input ``u``, output ``y``, 10 ms), so each
identification takes milliseconds; ``simulate -o run.mf4`` runs the 3 s constant point.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

asammdf = pytest.importorskip("asammdf")

from asammdf import MDF, Signal  # noqa: E402

from bench.cli import main  # noqa: E402
from bench.dataset import (Dataset, RecordingError, check_output_path, read_dataset,  # noqa: E402
                           read_recording)
from bench.errors import OutputError  # noqa: E402
from short_scenario import CONSTANT  # noqa: E402

from .test_cli_predict_defects import _data, _model  # noqa: E402
from cli_checks import assert_user_error as _assert_user_error

IDENTIFY = ["--output", "y", "--inputs", "u", "--basis", "linear", "--max-order", "4"]


@pytest.fixture()
def own(tmp_path) -> Dataset:
    """600 samples (time, y, u) in enginebench's own CSV, sample time 0.01 s in the metadata."""
    return read_dataset(_data(tmp_path / "own.csv", n=600))


def _write_mdf(path: Path, groups: list[tuple[str, np.ndarray, dict[str, np.ndarray]]], *,
               version: str = "4.10", units: dict[str, str] | None = None) -> Path:
    """An MDF file as a logger would write it: one channel group per ``(name, time, channels)``."""
    mdf = MDF(version=version)
    for label, t, channels in groups:
        mdf.append([Signal(x, t, name=c, unit=(units or {}).get(c, ""))
                    for c, x in channels.items()], acq_name=label, comment=label)
    mdf.save(path, overwrite=True)
    mdf.close()
    return path


def _identify(capsys, data: Path, model: Path, *extra: str) -> dict:
    rc = main(["identify", str(data), "-o", str(model), *IDENTIFY, *extra])
    err = capsys.readouterr().err
    assert rc == 0, err
    return json.loads(model.read_text())



def _assert_models_equal(a: dict, b: dict, *, tol: float = 1e-12) -> None:
    """Same keys and strings; numbers equal to ``tol`` (relative to max(1, |value|))."""
    assert type(a) is type(b)
    if isinstance(a, dict):
        assert a.keys() == b.keys()
        for k in a:
            _assert_models_equal(a[k], b[k], tol=tol)
    elif isinstance(a, list):
        assert len(a) == len(b)
        for x, y in zip(a, b):
            _assert_models_equal(x, y, tol=tol)
    elif isinstance(a, float):
        assert abs(a - b) <= tol * max(1.0, abs(a)), (a, b)
    else:
        assert a == b


def _hold(ts: np.ndarray, x: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """The oracle of zero-order hold: for each grid time, one at a time, the last sample at or
    before it (1e-9 s of slack for time stamps computed as k * dt in two ways)."""
    return np.array([x[np.flatnonzero(ts <= t + 1e-9)[-1]] for t in grid])


# --- enginebench's own MDF4 ---------------------------------------------------------------------

def test_own_mf4_round_trip_is_bit_identical(own, tmp_path):
    path = own.write(tmp_path / "own.mf4", units={"y": "kPa", "u": "V"})
    back = read_dataset(path)
    assert back.identical(own) and dict(back.metadata) == dict(own.metadata)
    assert read_recording(path).identical(own)
    with MDF(path) as mdf:  # a plain MDF4 for other tools: time master, units on the channels
        assert [(c.name, c.unit) for c in mdf.groups[0].channels] == [
            ("time", "s"), ("y", "kPa"), ("u", "V")]
    # NaN payloads, a time column that is not first, no time column, no rows
    odd = [Dataset(channels=("y", "time"), data=[[np.nan, 0.0], [1.0, 0.5]], metadata={}),
           Dataset(channels=("y", "u"), data=[[1.0, 2.0], [np.inf, -0.0]], metadata={"a": [1]}),
           Dataset(channels=("time", "y"), data=[[1.0, 2.0], [0.0, 3.0]], metadata={}),
           Dataset(channels=("y", "u"), data=np.empty((0, 2)), metadata={})]
    for i, ds in enumerate(odd):
        back = read_dataset(ds.write(tmp_path / f"odd{i}.mf4"))
        assert back.identical(ds) and dict(back.metadata) == dict(ds.metadata), i


def test_write_mf4_is_atomic_and_checked_first(own, tmp_path, monkeypatch):
    import bench.mdf

    def broken(ds, tmp, units):
        Path(tmp).write_bytes(b"MDF     half")
        raise RuntimeError("disk full")

    monkeypatch.setattr(bench.mdf, "write_mdf", broken)
    with pytest.raises(RuntimeError, match="disk full"):
        own.write(tmp_path / "x.mf4")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["own.csv"]


def test_missing_asammdf_is_one_clear_line(own, tmp_path, monkeypatch):
    path = own.write(tmp_path / "own.mf4")
    monkeypatch.setitem(sys.modules, "asammdf", None)  # import asammdf raises ImportError
    with pytest.raises(RecordingError, match="reading MDF needs asammdf: pip install asammdf"):
        read_recording(path)
    with pytest.raises(OutputError, match="writing MDF needs asammdf: pip install asammdf"):
        check_output_path(tmp_path / "new.mf4")
    assert read_recording(tmp_path / "own.csv").identical(own)  # the rest works without


def test_simulate_writes_mf4_with_units_and_metadata(tmp_path, capsys):
    scen = tmp_path / "short.yaml"
    scen.write_text(CONSTANT)
    assert main(["simulate", str(scen), "-o", str(tmp_path / "run.csv")]) == 0
    assert main(["simulate", str(scen), "-o", str(tmp_path / "run.mf4")]) == 0
    capsys.readouterr()
    csv, mf4 = read_dataset(tmp_path / "run.csv"), read_dataset(tmp_path / "run.mf4")
    assert mf4.identical(csv)
    assert dict(mf4.metadata) == dict(csv.metadata)
    with MDF(tmp_path / "run.mf4") as mdf:
        units = {c.name: c.unit for c in mdf.groups[0].channels}
    # fmus/engine/variables.h and fmus/ecu/variables.h
    assert units["time"] == "s" and units["rpm"] == "rpm" and units["map"] == "kPa"
    assert units["fpw"] == "ms" and units["torque"] == "N.m" and units["TPS"] == "%"
    assert units["Tcool"] == "degC" and units["afr"] == "1"
    assert set(units) == set(csv.channels)


# --- the round trip: simulate / build, write CSV and MF4, identify each ------------------------

def test_csv_and_mf4_identify_to_the_same_model(own, tmp_path, capsys):
    own.write(tmp_path / "own.mf4")
    from_csv = _identify(capsys, tmp_path / "own.csv", tmp_path / "a.json")
    from_mf4 = _identify(capsys, tmp_path / "own.mf4", tmp_path / "b.json")
    _assert_models_equal(from_csv, from_mf4)
    # and a plain MDF4 of the same numbers, as a logger writes it (one group, no metadata)
    plain = _write_mdf(tmp_path / "plain.mf4", [("log", own.column("time"),
                                                  {"y": own.column("y"), "u": own.column("u")})])
    _assert_models_equal(from_csv, _identify(capsys, plain, tmp_path / "c.json"))


# --- recordings from elsewhere ----------------------------------------------------------------

def _two_rates(own: Dataset, tmp_path: Path) -> tuple[Path, Dataset]:
    """An MDF4 of ``own``'s data in two groups: u (and a spare channel) at 5 ms from 0 s, y at
    10 ms from 30 ms; and the oracle: hold on the 10 ms grid from 30 ms, the slowest rate."""
    rng = np.random.default_rng(7)
    n = own.n_samples
    t_fast = np.arange(2 * n) * 0.005
    u_fast = np.empty(2 * n)
    u_fast[0::2] = own.column("u")
    u_fast[1::2] = own.column("u") + rng.standard_normal(n)  # between grid times: never held
    t_slow = np.arange(3, n) * 0.01
    path = _write_mdf(tmp_path / "rec.mf4", [
        ("fast", t_fast, {"u": u_fast, "spare": rng.standard_normal(2 * n)}),
        ("slow", t_slow, {"y": own.column("y")[3:]})], units={"u": "V", "y": "1"})
    grid = t_slow[0] + np.arange(n - 3) * 0.01
    oracle = Dataset(channels=("time", "y", "u"),
                     data=np.column_stack([grid, _hold(t_slow, own.column("y")[3:], grid),
                                           _hold(t_fast, u_fast, grid)]),
                     metadata={"sample_time": 0.01})
    return path, oracle


def test_two_groups_at_two_rates_identify_like_the_oracle(own, tmp_path, capsys):
    path, oracle = _two_rates(own, tmp_path)
    np.testing.assert_array_equal(oracle.column("u"), own.column("u")[3:])  # the oracle's own check
    ds = read_recording(path, channels=["y", "u"])
    assert ds.channels == ("time", "y", "u")
    np.testing.assert_array_equal(ds.data, oracle.data)
    m = ds.metadata
    assert m["sample_time"] == 0.01 and m["resample"] == "hold"
    assert m["start_time"] == oracle.column("time")[0] == 3 * 0.01
    assert m["units"] == {"time": "s", "y": "1", "u": "V"} and m["groups"] == {"y": 1, "u": 0}
    oracle.write(tmp_path / "oracle.csv")
    expected = _identify(capsys, tmp_path / "oracle.csv", tmp_path / "oracle.json")
    _assert_models_equal(_identify(capsys, path, tmp_path / "rec.json"), expected)
    # predict reads the channels the model needs from the same file
    out = tmp_path / "pred.csv"
    assert main(["predict", str(tmp_path / "rec.json"), str(path), "-o", str(out)]) == 0, \
        capsys.readouterr().err
    assert read_dataset(out).n_samples == oracle.n_samples
    # monitor: the data and its --calibrate data from MDF
    scores = tmp_path / "scores.csv"
    rc = main(["monitor", str(tmp_path / "rec.json"), str(path), "--fault", "b:output_bias:y",
               "--calibrate", str(path), "-o", str(scores)])
    assert rc == 0, capsys.readouterr().err
    assert read_dataset(scores).n_samples == oracle.n_samples


def test_resample_options_against_numpy(own, tmp_path):
    path, _ = _two_rates(own, tmp_path)
    t_slow = np.arange(3, own.n_samples) * 0.01
    y = own.column("y")[3:]
    grid = t_slow[0] + np.arange(2 * (own.n_samples - 3) - 1) * 0.005
    held = read_recording(path, channels=["y"], sample_time=0.005)
    np.testing.assert_array_equal(held.column("time"), grid)
    np.testing.assert_array_equal(held.column("y"), _hold(t_slow, y, grid))
    lin = read_recording(path, channels=["y"], sample_time=0.005, resample="linear")
    assert lin.metadata["resample"] == "linear"
    np.testing.assert_allclose(lin.column("y"), np.interp(grid, t_slow, y), rtol=0, atol=1e-12)
    np.testing.assert_array_equal(lin.column("y")[0::2], y)  # on the samples: their values
    # every numeric channel by default, in file order; renamed
    every = read_recording(path, rename={"spare": "w"})
    assert every.channels == ("time", "u", "w", "y")
    with pytest.raises(RecordingError, match="--resample is for MDF"):
        read_recording(tmp_path / "own.csv", resample="linear")


def test_mdf3_reads_like_mdf4(own, tmp_path, capsys):
    path = _write_mdf(tmp_path / "rec.mdf", [("log", own.column("time"), {
        "y": own.column("y"), "u": own.column("u")})], version="3.30")
    ds = read_recording(path)
    assert ds.metadata["mdf_version"].startswith("3")
    np.testing.assert_array_equal(ds.data, own.data)
    expected = _identify(capsys, tmp_path / "own.csv", tmp_path / "own.json")
    _assert_models_equal(_identify(capsys, path, tmp_path / "m.json"), expected)


def test_duplicate_names_name_the_groups_and_a_group_spec_picks(own, tmp_path, capsys):
    t = own.column("time")
    path = _write_mdf(tmp_path / "dup.mf4", [
        ("ecu", t, {"y": own.column("y"), "u": own.column("u")}),
        ("dyno", t, {"y": own.column("y") + 1.0})])
    out = tmp_path / "m.json"
    rc = main(["identify", str(path), "-o", str(out), *IDENTIFY])
    _assert_user_error(capsys, rc, "dup.mf4", "'y'", "group 0 ('ecu')", "group 1 ('dyno')",
                       "--rename y@0:y")
    assert not out.exists()
    expected = _identify(capsys, tmp_path / "own.csv", tmp_path / "own.json")
    _assert_models_equal(_identify(capsys, path, out, "--rename", "y@0:y"), expected)
    ds = read_recording(path, rename=["y@1:y_dyno", "y@0:y"])
    np.testing.assert_array_equal(ds.column("y_dyno"), own.column("y") + 1.0)


def _bad_files(own: Dataset, tmp_path: Path) -> dict[str, tuple[Path, list[str]]]:
    """Each defect: its file and the words its message must hold."""
    t, y, u = own.column("time"), own.column("y"), own.column("u")
    back = t.copy()
    back[[100, 101]] = back[[101, 100]]
    gap = np.delete(np.arange(own.n_samples), [300, 301])
    nan = y.copy()
    nan[200] = np.nan
    (tmp_path / "text.mf4").write_text("time,y,u\n0,1,2\n")
    return {
        "missing channel": (_write_mdf(tmp_path / "nou.mf4", [("g", t, {"y": y, "v": u})]),
                            ["nou.mf4", "no channel", "'u'"]),
        "time backwards": (_write_mdf(tmp_path / "back.mf4", [("g", t, {"y": y}),
                                                              ("h", back, {"u": u})]),
                           ["back.mf4", "group 1 ('h')", "'u'", "backwards", "1.01 s"]),
        "not MDF": (tmp_path / "text.mf4", ["text.mf4", "not an MDF file"]),
        "gap": (_write_mdf(tmp_path / "gap.mf4", [("g", t, {"u": u}),
                                                  ("h", t[gap], {"y": y[gap]})]),
                ["gap.mf4", "'y'", "2.99 s", "3.02 s", "--interpolate-gaps"]),
        "NaN": (_write_mdf(tmp_path / "nan.mf4", [("g", t, {"y": nan, "u": u})]),
                ["nan.mf4", "'y'", "NaN", "2 s", "--interpolate-gaps"]),
    }


DEFECTS = ["missing channel", "time backwards", "not MDF", "gap", "NaN"]


@pytest.mark.parametrize("defect", DEFECTS)
@pytest.mark.parametrize("command", ["identify", "predict", "monitor"])
def test_bad_mdf_one_line_error(defect, command, own, tmp_path, capsys):
    path, words = _bad_files(own, tmp_path)[defect]
    model = _model().save(tmp_path / "model.json")
    out = tmp_path / ("m.json" if command == "identify" else "out.csv")
    args = {"identify": ["identify", str(path), "-o", str(out), *IDENTIFY],
            "predict": ["predict", str(model), str(path), "-o", str(out)],
            "monitor": ["monitor", str(model), str(path), "--fault", "b:output_bias:y", "-o",
                        str(out)]}[command]
    _assert_user_error(capsys, main(args), *words)
    assert not out.exists()


def test_interpolate_gaps_mdf_against_numpy(own, tmp_path, capsys):
    t, y, u = own.column("time"), own.column("y"), own.column("u")
    kept = np.delete(np.arange(own.n_samples), [300, 301, 302])  # 3 samples missing
    y_rec = y.copy()
    y_rec[[0, 1, 200, 201, 450]] = np.nan  # a leading run (dropped), interior runs
    path = _write_mdf(tmp_path / "gaps.mf4", [("g", t, {"u": u}),
                                              ("h", t[kept], {"y": y_rec[kept]})])
    ds = read_recording(path, interpolate_gaps=True)
    # oracle: y interpolated in time from its finite samples, on u's grid from y's first value
    ok = np.isfinite(y_rec) & np.isin(np.arange(own.n_samples), kept)
    np.testing.assert_array_equal(ds.column("time"), 0.02 + np.arange(own.n_samples - 2) * 0.01)
    np.testing.assert_allclose(ds.column("y"), np.interp(t[2:], t[ok], y[ok]), rtol=0,
                               atol=1e-13)
    np.testing.assert_array_equal(ds.column("u"), u[2:])
    assert ds.metadata["interpolated_samples"] == {"y": 3}  # 2 leading ones dropped
    assert ds.metadata["filled_samples"] == {"y": 3}
    _identify(capsys, path, tmp_path / "m.json", "--interpolate-gaps")
    rc = main(["identify", str(path), "-o", str(tmp_path / "n.json"), *IDENTIFY,
               "--interpolate-gaps", "--drop-nan"])
    assert rc == 2 and "not allowed with" in capsys.readouterr().err


def test_interpolate_gaps_csv_against_numpy(own, tmp_path, capsys):
    t = own.column("time")
    data = own.data.copy()
    data[[0, 598, 599], 1] = np.nan  # edges: those rows go
    data[[50, 51, 52], 1] = np.nan  # interior runs in both channels
    data[[120], 2] = np.nan
    keep = np.delete(np.arange(own.n_samples), [300, 301, 400])  # missing time stamps
    plain = tmp_path / "gaps.csv"
    plain.write_text("time,y,u\n" + "".join(
        ",".join("" if np.isnan(v) else repr(v) for v in row) + "\n"
        for row in data[keep].tolist()))
    rc = main(["identify", str(plain), "-o", str(tmp_path / "a.json"), *IDENTIFY])
    _assert_user_error(capsys, rc, "gaps.csv", "line 2", "'y'", "--interpolate-gaps")
    dropped = tmp_path / "dropped.csv"
    dropped.write_text("time,y,u\n" + "".join(",".join(map(repr, r)) + "\n"
                                              for r in own.data[keep].tolist()))
    rc = main(["identify", str(dropped), "-o", str(tmp_path / "a.json"), *IDENTIFY])
    _assert_user_error(capsys, rc, "dropped.csv", "line 302", "non-uniform", "3 sample times",
                       "--interpolate-gaps")
    assert not (tmp_path / "a.json").exists()
    ds = read_recording(plain, interpolate_gaps=True)
    rows = np.arange(1, 598)  # rows 1..597 of the full grid
    np.testing.assert_allclose(ds.column("time"), t[rows], rtol=0, atol=1e-15)
    for j in (1, 2):
        ok = np.isin(np.arange(own.n_samples), keep) & ~np.isnan(data[:, j])
        np.testing.assert_allclose(ds.data[:, j], np.interp(t[rows], t[ok], data[ok, j]),
                                   rtol=0, atol=1e-13)
    m = ds.metadata
    assert (m["interpolated_cells"], m["filled_rows"], m["trimmed_rows"]) == (4, 3, 3)
    _identify(capsys, plain, tmp_path / "b.json", "--interpolate-gaps")


@pytest.mark.slow  # three paper-sized files and asammdf imported in fresh interpreters: ~4 s
def test_benchmark_script_runs_and_reads_bit_identically(capsys):
    """benchmarks/bench_read_mdf.py keeps running (its timings are its own to print)."""
    from benchmark_scripts import benchmark_module

    with benchmark_module("bench_read_mdf") as module:
        assert module.main(["--repeat", "1"]) == 0
    out = capsys.readouterr().out
    assert out.count("bit-identical: True") == 3 and "sample time 0.01 s" in out, out
