"""``baseline: {data: FILE}``: the baseline model identified on a recording, which is also the
NoFault data the thresholds calibrate on (:func:`bench.suite.runner._recording`).

Oracles: the model ``enginebench identify`` writes from the same recording with the same options
(to 1e-12), and, on the real short scenario (slow), the NoFault twin: a recording of the twin's
very data, renamed and written as plain text, must give the twin's measurement exactly.  The fast
tests monitor a 3 s constant point with a model identified on the hand-written two-state system
of test_cli_predict_defects renamed to ``afr`` / ``fpw`` (the numbers mean nothing; the wiring,
the keys and the errors are what is tested).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import bench.suite.runner as runner_module
from bench.cli import main
from bench.dataset import read_dataset
from bench.errors import ScenarioError
from bench.suite.load import load_runs
from bench.suite.runner import run_suite
from short_scenario import CLOG, CLOG_CHECKS, CONSTANT, SHORT

from .test_cli_predict_defects import _data

IDENTIFY = ("identify: {output: afr, inputs: fpw, basis: linear, max_order: 4}\n"
            "monitor: {faults: [{name: bias, kind: output_bias, channel: afr}]}\n")
IDENTIFY_CLI = ["--output", "afr", "--inputs", "fpw", "--basis", "linear", "--max-order", "4"]


def _recording(path: Path, *, dt: float = 0.01, sep: str = ",") -> Path:
    """The two-state system's 600 samples as a plain recording with a logger's names."""
    ds = read_dataset(_data(path.with_suffix(".own.csv"), n=600, dt=dt, meta_dt=dt))
    path.write_text(sep.join(["time", "Lambda", "Pulse"]) + "\n" + "".join(
        sep.join(map(repr, row)) + "\n" for row in ds.data.tolist()))
    return path


def _scenario(tmp_path: Path, baseline: str, name: str = "rec") -> Path:
    p = tmp_path / f"{name}.yaml"
    p.write_text(CONSTANT.replace("name: short", f"name: {name}") + IDENTIFY
                 + f"baseline: {baseline}\n")
    return p


def _models_equal(a: dict, b: dict, tol: float = 1e-12) -> bool:
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_models_equal(a[k], b[k], tol) for k in a)
    if isinstance(a, list):
        return len(a) == len(b) and all(_models_equal(x, y, tol) for x, y in zip(a, b))
    if isinstance(a, float):
        return abs(a - b) <= tol * max(1.0, abs(a))
    return a == b


def test_model_is_identify_on_the_recording_and_the_key_is_its_content(tmp_path, capsys):
    rec = _recording(tmp_path / "rec.csv")
    scen = _scenario(tmp_path, "{data: rec.csv, rename: {Lambda: afr, Pulse: fpw}}")
    [run] = load_runs(scen)
    res = run_suite([run], out_dir=tmp_path / "out")
    [r] = res.runs
    assert r.cached["model"] is False and r.cached["baseline"] is False
    assert main(["identify", str(rec), "-o", str(tmp_path / "cli.json"), *IDENTIFY_CLI,
                 "--rename", "Lambda:afr", "--rename", "Pulse:fpw"]) == 0, capsys.readouterr()
    assert _models_equal(json.loads(Path(r.outputs["model"]).read_text()),
                         json.loads((tmp_path / "cli.json").read_text()))
    # the recording is the NoFault data: its maximum is what the measurement reports
    assert r.measurement["nofault_max"]["cumulative"] > 0
    warm = run_suite([run], out_dir=tmp_path / "out").runs[0]
    assert warm.cached["model"] and warm.cached["measurement"]
    assert warm.measurement == r.measurement
    # the key: the file's bytes (not its name or time stamp) and how it is read
    key = runner_module._recording(run).key
    rec.write_text(rec.read_text())
    assert runner_module._recording(run).key == key
    rec.write_text(rec.read_text().replace("\n0.0,", "\n0.0,1", 1))
    assert runner_module._recording(run).key != key
    _scenario(tmp_path, "{data: rec.csv, rename: {Lambda: afr, Pulse: fpw}, "
                        "time_column: time}")
    assert runner_module._recording(load_runs(scen)[0]).key != key


def test_recording_errors_name_baseline_data(tmp_path, capsys):
    _recording(tmp_path / "slow.csv", dt=0.02)
    _recording(tmp_path / "rec.csv")
    cases = {
        "{data: slow.csv, rename: {Lambda: afr, Pulse: fpw}}":
            ["baseline.data", "slow.csv", "sample time 0.02 s", "sample_time is 0.01 s"],
        "{data: rec.csv}": ["baseline.data", "no channel(s) ['afr', 'fpw']", "baseline.rename"],
        "{data: nothere.csv}": ["baseline.data", "no such recording", "nothere.csv"],
        "{data: rec.csv, rename: {Lambda: afr, Pulse: fpw}, sample_time: 0.01}":
            ["baseline.data", "rec.csv", "--sample-time is for a recording without one"],
    }
    for i, (baseline, words) in enumerate(cases.items()):
        scen = _scenario(tmp_path, baseline, name=f"s{i}")
        rc = main(["run", str(scen), "--out", str(tmp_path / "out")])
        err = capsys.readouterr().err
        assert rc == 2 and err.startswith("enginebench: error: ") and err.count("\n") == 1, err
        for w in words:
            assert w in err, (baseline, err)


@pytest.mark.parametrize("baseline, words", [
    ("{data: rec.csv, model: m.json}", ["give one of scenario, model, data", "baseline"]),
    ("{model: m.json, rename: {a: b}}", ["baseline.rename", "needs data: FILE"]),
    ("{data: rec.csv, rename: [a, b]}", ["baseline.rename", "expected a mapping"]),
])
def test_schema_of_baseline_data(tmp_path, baseline, words):
    scen = _scenario(tmp_path, baseline)
    with pytest.raises(ScenarioError) as info:
        load_runs(scen)
    for w in words:
        assert w in str(info.value), str(info.value)


# two simulations and two identifications of the 300 s profile: 2.5 s each here; the MDF
# variant (asammdf's import on top) runs with the slow tests
@pytest.mark.parametrize("kind", ["csv", pytest.param("mf4", marks=pytest.mark.slow)])
def test_recording_of_the_twin_measures_like_the_twin(tmp_path, kind):
    nominal = tmp_path / "nominal.yaml"
    nominal.write_text(f"name: nominal\n{SHORT}faults: []\n")
    assert main(["simulate", str(nominal), "-o", str(tmp_path / "nominal.csv")]) == 0
    ds = read_dataset(tmp_path / "nominal.csv")
    names = ["Lambda" if c == "afr" else c for c in ds.channels]
    if kind == "csv":
        rec = tmp_path / "rec.csv"
        rec.write_text(";".join(names) + "\n" + "".join(";".join(map(repr, r)) + "\n"
                                                        for r in ds.data.tolist()))
    else:
        asammdf = pytest.importorskip("asammdf")
        rec = tmp_path / "rec.mf4"
        mdf = asammdf.MDF(version="4.10")
        mdf.append([asammdf.Signal(ds.data[:, j], ds.column("time"), name=c)
                    for j, c in enumerate(names) if c != "time"], acq_name="logger")
        mdf.save(rec, overwrite=True)
        mdf.close()
    head = f"{SHORT}{CLOG}{CLOG_CHECKS}"
    (tmp_path / "clog.yaml").write_text(f"name: clog\n{head}")
    (tmp_path / "clog_rec.yaml").write_text(
        f"name: clog_rec\n{head}baseline: {{data: {rec.name}, rename: {{Lambda: afr}}}}\n")
    runs = load_runs(tmp_path / "clog.yaml") + load_runs(tmp_path / "clog_rec.yaml")
    twin, recorded = run_suite(runs, out_dir=tmp_path / "out").runs
    assert twin.passed and recorded.passed
    assert recorded.measurement == twin.measurement
    assert json.loads(Path(recorded.outputs["model"]).read_text()) == \
        json.loads(Path(twin.outputs["model"]).read_text())
    assert recorded.cached == {"data": True, "baseline": False, "model": False,
                               "measurement": False}
    np.testing.assert_array_equal(read_dataset(recorded.outputs["scores"]).data,
                                  read_dataset(twin.outputs["scores"]).data)
