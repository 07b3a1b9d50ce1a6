"""Recordings from elsewhere: plain CSV / text and Parquet read by ``bench.dataset.read_recording``.

Oracle: the same numbers in enginebench's own format.  A plain file must identify (from the CLI)
to the very model the own-format file gives, bit for bit in the model JSON; every defective
input must stop with one line ``enginebench: error: ...`` naming the file, the line (or time)
and the channel, exit status 2, and no output file.  Data: the hand-written two-state model of
test_cli_predict_defects (one input ``u``, one output ``y``, 10 ms), so each identification
takes milliseconds.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from bench.cli import main
from bench.dataset import Dataset, RecordingError, read_dataset, read_recording

from .test_cli_predict_defects import _data, _model
from cli_checks import assert_user_error as _assert_user_error

DAISY = Path(__file__).resolve().parents[2].parent / "shared" / "data" / "daisy"
IDENTIFY = ["--output", "y", "--inputs", "u", "--basis", "linear", "--max-order", "4"]


@pytest.fixture()
def own(tmp_path) -> Dataset:
    """600 samples (time, y, u) in enginebench's own CSV, sample time 0.01 s in the metadata."""
    return read_dataset(_data(tmp_path / "own.csv", n=600))


def _write_text(path: Path, names, data: np.ndarray, *, sep: str = ",", comma: bool = False
                ) -> Path:
    rows = (sep.join(repr(v).replace(".", ",") if comma else repr(v) for v in r)
            for r in data.tolist())
    path.write_text(sep.join(names) + "\n" + "\n".join(rows) + "\n")
    return path


def _model_json(path: Path) -> dict:
    return json.loads(path.read_text())


def _identify(capsys, data: Path, model: Path, *extra: str) -> dict:
    rc = main(["identify", str(data), "-o", str(model), *IDENTIFY, *extra])
    err = capsys.readouterr().err
    assert rc == 0, err
    return _model_json(model)



def test_own_format_reads_bit_identical(own, tmp_path):
    ds = read_recording(tmp_path / "own.csv")
    assert ds.identical(own) and dict(ds.metadata) == dict(own.metadata)
    own.write(tmp_path / "own.parquet")
    assert read_recording(tmp_path / "own.parquet").identical(own)


@pytest.mark.parametrize("kind", ["comma", "semicolon-decimal-comma", "tab", "parquet"])
def test_plain_recording_identifies_like_own_format(kind, own, tmp_path, capsys):
    names = list(own.channels)
    if kind == "comma":
        plain = _write_text(tmp_path / "plain.csv", names, own.data)
    elif kind == "semicolon-decimal-comma":
        plain = _write_text(tmp_path / "plain.csv", names, own.data, sep=";", comma=True)
    elif kind == "tab":
        plain = _write_text(tmp_path / "plain.tsv", names, own.data, sep="\t")
    else:
        import pyarrow as pa
        import pyarrow.parquet as pq

        plain = tmp_path / "plain.parquet"
        pq.write_table(pa.table({c: own.column(c) for c in names}), plain)
    ds = read_recording(plain)
    assert ds.identical(own), kind  # the numbers come back bit for bit
    assert ds.metadata["sample_time"] == 0.01 and ds.metadata["source"] == str(plain)
    expected = _identify(capsys, tmp_path / "own.csv", tmp_path / "own.json")
    assert _identify(capsys, plain, tmp_path / "plain.json") == expected


def test_time_column_by_name_option_and_sample_time(own, tmp_path, capsys):
    # "Zeit" is not a known time name: found with --time-column
    plain = _write_text(tmp_path / "zeit.csv", ["Zeit", "y", "u"], own.data)
    expected = _identify(capsys, tmp_path / "own.csv", tmp_path / "own.json")
    assert _identify(capsys, plain, tmp_path / "a.json", "--time-column", "Zeit") == expected
    # no time column at all: --sample-time
    plain = _write_text(tmp_path / "notime.csv", ["y", "u"], own.data[:, 1:])
    assert _identify(capsys, plain, tmp_path / "b.json", "--sample-time", "0.01") == expected
    rc = main(["identify", str(plain), "-o", str(tmp_path / "c.json"), *IDENTIFY])
    _assert_user_error(capsys, rc, "notime.csv", "no time column", "--sample-time")
    assert not (tmp_path / "c.json").exists()


def test_headerless_file_with_columns(own, tmp_path, capsys):
    body = "\n".join("  ".join(f"{v:.17e}" for v in r) for r in own.data.tolist())
    plain = tmp_path / "plain.dat"
    plain.write_text(body + "\n")
    ds = read_recording(plain, columns=["time", "y", "u"], delimiter="whitespace")
    assert ds.identical(own)
    with pytest.raises(RecordingError, match="line 1: the first row is numbers.*--columns"):
        read_recording(plain)


def test_rename_maps_channels_for_identify_and_predict(own, tmp_path, capsys):
    plain = _write_text(tmp_path / "rec.csv", ["time", "Lambda1", "Pedal"], own.data)
    expected = _identify(capsys, tmp_path / "own.csv", tmp_path / "own.json")
    got = _identify(capsys, plain, tmp_path / "m.json", "--rename", "Lambda1:y",
                    "--rename", "Pedal:u")
    assert got == expected
    ds = read_recording(plain, rename=["Lambda1:y", "Pedal:u"])
    assert ds.channels == ("time", "y", "u") and ds.metadata["rename"] == {"Lambda1": "y",
                                                                            "Pedal": "u"}
    out = tmp_path / "pred.csv"
    rc = main(["predict", str(tmp_path / "m.json"), str(plain), "-o", str(out), "--rename",
               "Lambda1:y", "--rename", "Pedal:u"])
    assert rc == 0, capsys.readouterr().err
    assert read_dataset(out).n_samples == own.n_samples
    out.unlink()
    # without the same renaming, the error says how to map the names
    rc = main(["predict", str(tmp_path / "m.json"), str(plain), "-o", str(out)])
    _assert_user_error(capsys, rc, "rec.csv", "'y'", "--rename")
    assert not out.exists()


def test_monitor_reads_recordings_for_data_and_calibration(own, tmp_path, capsys):
    model = _model().save(tmp_path / "m.json")
    plain = _write_text(tmp_path / "rec.csv", ["time", "afr", "u"], own.data)
    out = tmp_path / "scores.csv"
    rc = main(["monitor", str(model), str(plain), "--fault", "bias:output_bias:y", "--calibrate",
               str(plain), "--rename", "afr:y", "-o", str(out), "--json"])
    assert rc == 0, capsys.readouterr().err
    assert out.exists()


def test_drop_nan_goes_on(own, tmp_path, capsys):
    data = own.data.copy()
    data[100, 2] = np.nan
    plain = _write_text(tmp_path / "nan.csv", own.channels, data)
    rc = main(["identify", str(plain), "-o", str(tmp_path / "a.json"), *IDENTIFY])
    _assert_user_error(capsys, rc, "nan.csv", "line 102", "'u'", "--drop-nan")
    assert not (tmp_path / "a.json").exists()
    ds = read_recording(plain, drop_nan=True)
    assert ds.n_samples == own.n_samples - 1 and ds.metadata["dropped_rows"] == 1
    _identify(capsys, plain, tmp_path / "b.json", "--drop-nan")


def _lines(own) -> list[str]:
    return ["time,y,u"] + [",".join(map(repr, r)) for r in own.data[:20].tolist()]


# each defect: how to make it from the good lines, and the words its message must hold
DEFECTS = {
    "non-numeric cell": (lambda ls: ls[:5] + ["0.05,abc,1.0"] + ls[6:], ["line 6", "'y'", "abc"]),
    "empty cell": (lambda ls: ls[:5] + ["0.04,,1.0"] + ls[6:], ["line 6", "'y'", "empty"]),
    "NaN row": (lambda ls: ls[:5] + ["0.04,nan,nan"] + ls[6:], ["line 6", "'y'", "NaN"]),
    "missing cell": (lambda ls: ls[:5] + ["0.04,1.0"] + ls[6:], ["line 6", "expected 3 cells"]),
    "duplicated time": (lambda ls: ls[:5] + [ls[4]] + ls[6:], ["line 6", "'time'", "repeats"]),
    "time backwards": (lambda ls: ls[:4] + [ls[5], ls[4]] + ls[6:],
                       ["line 6", "'time'", "backwards"]),
    "non-uniform time": (lambda ls: ls[:5] + ls[6:], ["line 6", "'time'", "non-uniform"]),
    "missing channel": (lambda ls: [ls[0].replace(",u", ",v")] + ls[1:], ["no channel", "'u'"]),
    "repeated names": (lambda ls: [ls[0].replace(",u", ",y")] + ls[1:], ["line 1", "unique"]),
    "empty file": (lambda ls: [], ["empty file"]),
    "header only": (lambda ls: ls[:1], ["no data rows"]),
}


@pytest.mark.parametrize("defect", list(DEFECTS))
@pytest.mark.parametrize("command", ["identify", "predict"])
def test_bad_recording_one_line_error(defect, command, own, tmp_path, capsys):
    make, words = DEFECTS[defect]
    bad = tmp_path / "bad.csv"
    bad.write_text("\n".join(make(_lines(own))) + "\n")
    out = tmp_path / ("m.json" if command == "identify" else "p.csv")
    if command == "identify":
        args = ["identify", str(bad), "-o", str(out), *IDENTIFY]
    else:
        args = ["predict", str(_model().save(tmp_path / "model.json")), str(bad), "-o", str(out)]
    rc = main(args)
    _assert_user_error(capsys, rc, "bad.csv", *words)
    assert not out.exists()


def test_bad_parquet_and_options(own, tmp_path, capsys):
    import pyarrow as pa
    import pyarrow.parquet as pq

    bad = tmp_path / "bad.parquet"
    pq.write_table(pa.table({"time": own.column("time"), "y": ["1.0"] * 599 + ["x"],
                             "u": own.column("u")}), bad)
    rc = main(["identify", str(bad), "-o", str(tmp_path / "m.json"), *IDENTIFY])
    _assert_user_error(capsys, rc, "bad.parquet", "row 599", "'y'", "'x'")
    plain = _write_text(tmp_path / "p.csv", own.channels, own.data)
    for extra, words in [(["--rename", "y"], ["--rename", "OLD:NEW"]),
                         (["--rename", "nope:y"], ["--rename", "nope"]),
                         (["--sample-time", "0.01"], ["time column", "--sample-time"]),
                         (["--time-column", "T"], ["--time-column", "'T'"]),
                         (["--delimiter", "xx"], ["--delimiter"])]:
        rc = main(["identify", str(plain), "-o", str(tmp_path / "m.json"), *IDENTIFY, *extra])
        _assert_user_error(capsys, rc, *words)
        assert not (tmp_path / "m.json").exists()


@pytest.mark.skipif(not DAISY.is_dir(), reason=f"real plant data not present ({DAISY})")
def test_daisy_dryer_identifies_from_the_cli(tmp_path, capsys):
    model = tmp_path / "dryer.json"
    rc = main(["identify", str(DAISY / "dryer2.dat"), "-o", str(model), "--delimiter",
               "whitespace", "--columns", "k,u1,u2,u3,y1,y2,y3", "--sample-time", "10",
               "--output", "y1", "--inputs", "u1,u2,u3", "--basis", "linear", "--max-order", "10",
               "--json"])
    captured = capsys.readouterr()
    assert rc == 0, captured.err
    fig = json.loads(captured.out)
    assert fig["fit_percent"]["y1"] > 50  # a real dryer, one-step ahead
    assert _model_json(model)["sample_time"] == 10.0


@pytest.mark.parametrize("suffix", [".csv", ".mf4"])
def test_sample_time_given_for_an_own_dataset_must_be_its_own(tmp_path: Path, suffix: str) -> None:
    """enginebench's own files are read as they are: a --sample-time that differs from the
    recorded one is an error (it was ignored silently), the same one is accepted."""

    if suffix == ".mf4":
        pytest.importorskip("asammdf")
    t = np.arange(50) * 0.01
    ds = Dataset(channels=("time", "u", "y"), data=np.column_stack([t, np.sin(t), np.cos(t)]),
                 metadata={"sample_time": 0.01})
    path = ds.write(tmp_path / f"own{suffix}")
    with pytest.raises(RecordingError, match=r"sampled at 0\.01 s, is read as it is; "
                       r"--sample-time 0\.02"):
        read_recording(path, sample_time=0.02)
    assert read_recording(path, sample_time=0.01).identical(ds)
