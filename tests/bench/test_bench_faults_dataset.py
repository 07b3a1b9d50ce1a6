"""Fault schedules against a scalar oracle; datasets: exact round trip, metadata, atomic writes."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bench.dataset import Dataset, check_output_path, read_dataset
from bench.errors import OutputError
from bench.faults import (AfrSensorBias, InjectorClog, activity, apply_recorded,
                          engine_fault_parameters)


def _activity_oracle(t: float, onset: float, ramp: float, duration: float) -> float:
    """fmus/INTERFACE.md, word for word: 0 before onset; linear over ramp; full until
    onset + ramp + duration (if duration > 0), nominal afterwards."""
    if t < onset:
        return 0.0
    if duration > 0 and t >= onset + ramp + duration:
        return 0.0
    if ramp > 0 and t < onset + ramp:
        return (t - onset) / ramp
    return 1.0


@settings(max_examples=80, deadline=None)
@given(onset=st.floats(0, 50), ramp=st.sampled_from([0.0, 0.5, 3.0, 10.0]),
       duration=st.sampled_from([0.0, 1.0, 7.5]))
def test_activity_matches_oracle(onset: float, ramp: float, duration: float) -> None:
    t = np.arange(0, 8000) * 0.01
    got = activity(t, onset, ramp, duration)
    want = np.array([_activity_oracle(x, onset, ramp, duration) for x in t])
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)


def test_engine_fault_parameters_nominal_and_set() -> None:
    nominal = engine_fault_parameters(())
    assert nominal["afr_sensor_bias"] == 0.0 and nominal["injector_gain"] == 1.0
    both = engine_fault_parameters((AfrSensorBias(size=0.2, onset=3.0, ramp=1.0, duration=5.0),
                                    InjectorClog(gamma=0.7, onset=4.0)))
    assert both == {"afr_sensor_bias": 0.2, "bias_onset": 3.0, "bias_ramp": 1.0,
                    "bias_duration": 5.0, "injector_gain": 0.7, "clog_onset": 4.0,
                    "clog_ramp": 0.0, "clog_duration": 0.0}


CH = ("time", "afr", "fpw", "maf", "afr_true", "injector_gain", "afr_sensor_bias")


def _record(n: int = 1000) -> np.ndarray:
    rng = np.random.default_rng(0)
    data = rng.uniform(1, 20, size=(n, len(CH)))
    data[:, 0] = np.arange(n) * 0.01
    data[:, 5], data[:, 6] = 1.0, 0.0
    return data


def test_apply_recorded_changes_only_the_fault_columns() -> None:
    data = _record()
    bias = AfrSensorBias(size=0.2, onset=3.0, ramp=2.0)
    clog = InjectorClog(gamma=0.7, onset=4.0, duration=3.0)
    out = apply_recorded((bias, clog), CH, data)
    changed = [c for i, c in enumerate(CH) if not np.array_equal(out[:, i], data[:, i])]
    assert changed == ["afr", "fpw", "injector_gain", "afr_sensor_bias"]
    t = data[:, 0]
    b = 0.2 * activity(t, 3.0, 2.0, 0.0)
    g = 1 - 0.3 * activity(t, 4.0, 0.0, 3.0)
    np.testing.assert_array_equal(out[:, 1], data[:, 1] + b)
    np.testing.assert_array_equal(out[:, 2], data[:, 2] / g)
    assert np.array_equal(out[t < 3.0], data[t < 3.0])
    assert out[(t >= 4.0) & (t < 7.0), 2] == pytest.approx(data[(t >= 4.0) & (t < 7.0), 2] / 0.7)
    only_bias = apply_recorded((bias,), CH, data)
    assert [c for i, c in enumerate(CH) if not np.array_equal(only_bias[:, i], data[:, i])] == \
        ["afr", "afr_sensor_bias"]


def _dataset() -> Dataset:
    rng = np.random.default_rng(1)
    data = rng.standard_normal((500, 4)) * np.array([1e-300, 1.0, 1e5, 1 / 3])
    data[0] = [np.nan, np.inf, -np.inf, -0.0]
    data[1] = [5e-324, 1.7976931348623157e308, 0.1, 2.0 / 3.0]
    return Dataset(channels=("time", "afr", "fpw", "x y"), data=data,
                   metadata={"scenario_name": "s", "scenario_text": "a: 1\nb: 'ü'\n",
                             "seed": 5, "fmu_sha256": {"engine": "ab", "ecu": "cd"}})


@pytest.mark.parametrize("ext", [".csv", ".parquet"])
def test_round_trip_is_exact(tmp_path: Path, ext: str) -> None:
    ds = _dataset()
    path = ds.write(tmp_path / f"d{ext}")
    back = read_dataset(path)
    assert back.identical(ds)
    assert dict(back.metadata) == dict(ds.metadata)
    assert back.channels == ds.channels
    assert sorted(os.listdir(tmp_path)) == [f"d{ext}"]  # no temporary left
    mask = os.umask(0)
    os.umask(mask)
    assert path.stat().st_mode & 0o777 == 0o666 & ~mask  # not mkstemp's 0600


def test_csv_layout(tmp_path: Path) -> None:
    path = _dataset().write(tmp_path / "d.csv")
    first, header, row = path.read_text(encoding="utf-8").splitlines()[:3]
    assert first.startswith("# enginebench-metadata: {")
    assert json.loads(first.split(": ", 1)[1])["seed"] == 5
    assert header == "time,afr,fpw,x y"
    assert row == "nan,inf,-inf,-0.0"


def test_dataset_is_immutable_and_validated() -> None:
    ds = _dataset()
    with pytest.raises(ValueError):
        ds.data[0, 0] = 1.0
    with pytest.raises(ValueError, match="shape"):
        Dataset(channels=("a",), data=np.zeros((3, 2)), metadata={})
    with pytest.raises(ValueError, match="unique"):
        Dataset(channels=("a", "a"), data=np.zeros((3, 2)), metadata={})
    with pytest.raises(ValueError, match="JSON"):
        Dataset(channels=("a",), data=np.zeros((3, 1)), metadata={"x": object()})
    assert ds.column("afr").shape == (500,)
    text = ds.summary().splitlines()
    assert text[0] == "Dataset 's': 500 samples x 4 channels, seed 5, injection ?"
    assert len(text) == 5 and text[2].split()[0] == "afr"
    with pytest.raises(KeyError, match="no channel"):
        ds.column("nope")


def test_bad_paths_raise_output_error(tmp_path: Path) -> None:
    ds = _dataset()
    blocker = tmp_path / "file.txt"
    blocker.write_text("x")
    for bad, words in [(tmp_path / "d.xlsx", "unknown dataset extension"),
                       (tmp_path / "d", "unknown dataset extension"),
                       (blocker / "d.csv", "does not exist"),
                       (tmp_path / "missing" / "d.csv", "does not exist"),
                       (tmp_path, "unknown dataset extension")]:
        with pytest.raises(OutputError, match=words):
            ds.write(bad)
    (tmp_path / "dir.csv").mkdir()
    with pytest.raises(OutputError, match="is a directory"):
        check_output_path(tmp_path / "dir.csv")
    assert sorted(os.listdir(tmp_path)) == ["dir.csv", "file.txt"]


@pytest.mark.parametrize("ext", [".csv", ".parquet"])
def test_failed_write_leaves_nothing_and_keeps_old_file(tmp_path: Path, ext: str,
                                                        monkeypatch: pytest.MonkeyPatch) -> None:
    import bench.dataset as mod

    target = tmp_path / f"d{ext}"
    target.write_bytes(b"old")

    def boom(ds: Dataset, tmp: str) -> None:
        Path(tmp).write_bytes(b"partial")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(mod, "_write_csv" if ext == ".csv" else "_write_parquet", boom)
    with pytest.raises(OutputError, match="No space left"):
        _dataset().write(target)
    assert sorted(os.listdir(tmp_path)) == [f"d{ext}"]
    assert target.read_bytes() == b"old"


def test_read_errors(tmp_path: Path) -> None:
    with pytest.raises(OutputError, match="no such dataset"):
        read_dataset(tmp_path / "x.csv")
    (tmp_path / "plain.csv").write_text("a,b\n1,2\n")
    with pytest.raises(OutputError, match="not an enginebench dataset"):
        read_dataset(tmp_path / "plain.csv")


def test_permission_denied_dir_leaves_nothing(tmp_path: Path,
                                              monkeypatch: pytest.MonkeyPatch) -> None:
    """An unwritable directory (simulated: the tests may run as root, which ignores modes)."""
    import tempfile

    import bench.dataset as mod

    def denied(*args: object, **kwargs: object) -> tuple[int, str]:
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(mod.os, "access", lambda path, mode: False)
    with pytest.raises(OutputError, match="not writable"):
        _dataset().write(tmp_path / "d.csv")
    monkeypatch.undo()
    monkeypatch.setattr(tempfile, "mkstemp", denied)
    with pytest.raises(OutputError, match="Permission denied"):
        _dataset().write(tmp_path / "d.parquet")
    assert list(tmp_path.iterdir()) == []


@settings(max_examples=30, deadline=None)
@given(values=st.lists(st.floats(allow_nan=True, allow_infinity=True, width=64), min_size=3,
                       max_size=60))
def test_csv_round_trip_is_bit_exact_for_any_float(values: list[float],
                                                   tmp_path_factory: pytest.TempPathFactory
                                                   ) -> None:
    n = len(values) // 3
    data = np.array(values[: 3 * n]).reshape(n, 3)
    ds = Dataset(channels=("a", "b", "c"), data=data, metadata={"k": 1})
    back = read_dataset(ds.write(tmp_path_factory.mktemp("rt") / "d.csv"))
    # text keeps every bit of every non-NaN value (sign of zero included); a NaN stays a NaN
    # (its payload bits are not representable in CSV)
    nan = np.isnan(ds.data)
    assert np.array_equal(np.isnan(back.data), nan)
    assert np.array_equal(back.data[~nan].view(np.uint64), ds.data[~nan].view(np.uint64))
