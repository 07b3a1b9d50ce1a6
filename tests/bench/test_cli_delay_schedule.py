"""Scheduled delay blocks from the command line and scenario files (``identify --delay-schedule
120/rpm [--schedule-inputs u1] [--schedule-max-delay N]``, ``identify: {delay_schedule: {inputs,
features, max_delay}}``): the model carries the estimated schedule (file version 2), the summary
and ``--json`` report it, and every mistake is one line naming the option or the field, exit 2,
no model file.

The data: ``y`` driven by ``u1`` through the variable delay ``v(t) = 100 * 120 / rpm(t)`` samples
(4 to 17 over an rpm level between 700 and 3000) and by ``u2`` one sample late::

    y = 1 / (1 - 0.7 q^-1) [u1(t - 1 - v(t - 1)) + 0.8 u2(t - 1) + e(t)],   sd(e) = 0.3
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import pytest
from scipy.signal import lfilter

from bench import cmd_identify
from bench.cli import main
from bench.dataset import Dataset
from bench.suite import spec as suite_spec
from bench.suite.load import load_runs

from cli_checks import assert_user_error
from short_scenario import CLOG, SHORT

from .test_suite_load import line_of, run_error

#: The true schedule: v(t) = TRUE_COEFFICIENT * 120 / rpm samples.
TRUE_COEFFICIENT = 100.0
IDENTIFY = ["--output", "y", "--inputs", "u1,u2,rpm", "--basis", "linear", "--max-order", "4"]
SCHEDULE = ["--delay-schedule", "120/rpm", "--schedule-inputs", "u1"]


def _channels(n: int = 20_000, seed: int = 7) -> dict[str, np.ndarray]:
    from identification import fractional_delay

    rng = np.random.default_rng(seed)
    # a smooth random level: a new level every 4 s, through a first-order lag of 0.5 s
    level = np.repeat(rng.uniform(700.0, 3000.0, n // 400 + 1), 400)[:n]
    rpm = np.clip(lfilter([0.02], [1.0, -0.98], level - level[0]) + level[0], 700.0, 3000.0)
    u1 = rng.standard_normal(n)
    u2 = rng.standard_normal(n)
    x1 = fractional_delay(u1, 1, TRUE_COEFFICIENT * 120.0 / rpm)
    e = 0.3 * rng.standard_normal(n)
    y = lfilter([1.0], [1.0, -0.7], x1 + 0.8 * np.r_[0.0, u2[:-1]] + e)
    return {"y": y, "u1": u1, "u2": u2, "rpm": rpm}


@pytest.fixture(scope="module")
def channels() -> dict[str, np.ndarray]:
    return _channels()


@pytest.fixture(scope="module")
def recording(channels: dict[str, np.ndarray], tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The data as a plain CSV at 10 ms."""
    n = channels["y"].size
    path = tmp_path_factory.mktemp("schedule") / "rec.csv"
    np.savetxt(path, np.column_stack([np.arange(n) * 0.01] + list(channels.values())),
               delimiter=",", header="time," + ",".join(channels), comments="")
    return path


# ------------------------------------------------------------------ the command line
def test_the_cli_writes_a_scheduled_model(recording: Path, tmp_path: Path,
                                          capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "m.json"
    rc = main(["identify", str(recording), "-o", str(out), *IDENTIFY, *SCHEDULE])
    captured = capsys.readouterr()
    assert rc == 0, captured.err
    model = json.loads(out.read_text())
    assert model["version"] == 2
    sch = model["delay_schedule"]
    assert (sch["inputs"], sch["features"]) == (["u1"], ["120/rpm"])
    assert sch["coefficients"][0] == pytest.approx(TRUE_COEFFICIENT, rel=0.01)
    # the summary's line: coefficient (s.e.), the range of v(t), the test against a constant delay
    line = next(s for s in captured.out.splitlines() if s.startswith("delay schedule of u1:"))
    assert "* 120/rpm samples (s.e.)" in line and "over the data" in line, line
    assert "against a constant delay LR" in line and "p 0" in line, line
    assert f"wrote {out}" in captured.out
    # rpm acts only through the schedule: the delay tests find no effect of its own, and the note
    # must not advise leaving out a channel the schedule reads
    assert "['rpm'] stay: the delay schedule reads them" in captured.err, captured.err
    assert "leave ['rpm'] out" not in captured.err, captured.err


def test_json_has_the_schedule_with_standard_errors(recording: Path, tmp_path: Path,
                                                    capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "m.json"
    rc = main(["identify", str(recording), "-o", str(out), *IDENTIFY, *SCHEDULE,
               "--schedule-max-delay", "20", "--json"])
    captured = capsys.readouterr()
    assert rc == 0, captured.err
    figures = json.loads(captured.out)
    sch = figures["delay_schedule"]
    assert sch["inputs"] == ["u1"] and sch["features"] == ["120/rpm"]
    assert sch["coefficients"][0] == pytest.approx(TRUE_COEFFICIENT, rel=0.01)
    (se,) = sch["standard_errors"]
    assert 0 < se < 0.01 * TRUE_COEFFICIENT
    assert abs(sch["coefficients"][0] - TRUE_COEFFICIENT) < 5 * se + 0.5
    assert sch["lr_pvalue"] < 1e-6 and sch["lr_df"] == 1
    lo, hi = sch["delay_range"]
    assert 3.5 < lo < hi < 17.5
    assert sch["max_delay"] == 20.0  # --schedule-max-delay (v(t) reaches 17 < 20)
    assert json.loads(out.read_text())["delay_schedule"]["max_delay"] == 20.0


def test_the_options_defaults() -> None:
    """--schedule-inputs all (every input) and the package's clip, which the CLI and the scenario
    schema repeat to start without importing it."""
    from identification._schedule_fit import DEFAULT_SCHEDULE_MAX

    assert cmd_identify.SCHEDULE_MAX_DELAY == DEFAULT_SCHEDULE_MAX
    assert suite_spec.SCHEDULE_MAX_DELAY == DEFAULT_SCHEDULE_MAX
    parser = argparse.ArgumentParser()
    cmd_identify.add_parser(parser.add_subparsers())
    args = parser.parse_args(["identify", "d.csv", "-o", "m.json",
                              "--delay-schedule", "120/rpm, 1/maf"])
    assert cmd_identify._schedule_options(args, ["rpm", "maf", "fpw"]) == {
        "inputs": "all", "features": ["120/rpm", "1/maf"], "max_delay": DEFAULT_SCHEDULE_MAX}
    args = parser.parse_args(["identify", "d.csv", "-o", "m.json", "--delay-schedule", "1/rpm",
                              "--schedule-inputs", "fpw,maf", "--schedule-max-delay", "12.5"])
    assert cmd_identify._schedule_options(args, ["rpm", "maf", "fpw"]) == {
        "inputs": ["fpw", "maf"], "features": ["1/rpm"], "max_delay": 12.5}
    args = parser.parse_args(["identify", "d.csv", "-o", "m.json"])
    assert cmd_identify._schedule_options(args, ["rpm"]) is None


@pytest.mark.parametrize("options, parts", [
    (["--schedule-inputs", "u1"], ["--schedule-inputs needs --delay-schedule"]),
    (["--schedule-max-delay", "20"], ["--schedule-max-delay needs --delay-schedule"]),
    (["--schedule-inputs", "u1", "--schedule-max-delay", "20"],
     ["--schedule-inputs and --schedule-max-delay need --delay-schedule"]),
    (["--delay-schedule", "120/"], ["--delay-schedule: feature '120/'", "ends too early",
                                    "rec.csv"]),
    (["--delay-schedule", "120/rpmx"], ["--delay-schedule: feature '120/rpmx'",
                                        "unknown channel 'rpmx'"]),
    (["--delay-schedule", "120/rpm,"], ["--delay-schedule", "comma-separated", "'120/rpm,'"]),
    (["--delay-schedule", "1/rpm,1/rpm"], ["--delay-schedule", "repeated feature"]),
    (["--delay-schedule", "120/rpm", "--schedule-inputs", "u1,u9"],
     ["--schedule-inputs", "['u9']", "not among the --inputs"]),
    (["--delay-schedule", "120/rpm", "--schedule-inputs", "u1,,u2"],
     ["--schedule-inputs", "comma-separated"]),
    (["--delay-schedule", "120/rpm", "--schedule-max-delay", "0"],
     ["--schedule-max-delay", "positive"]),
], ids=["inputs-alone", "max-alone", "both-alone", "malformed", "unknown-channel",
        "empty-feature", "repeated-feature", "unknown-input", "empty-input", "max-zero"])
def test_user_errors_are_one_line(recording: Path, tmp_path: Path,
                                  capsys: pytest.CaptureFixture[str], options: list[str],
                                  parts: list[str]) -> None:
    out = tmp_path / "m.json"
    rc = main(["identify", str(recording), "-o", str(out), *IDENTIFY, *options])
    assert_user_error(capsys, rc, *parts)
    assert not out.exists()


def test_a_feature_on_a_held_input_says_it_was_left_out(tmp_path: Path,
                                                        capsys: pytest.CaptureFixture[str]
                                                        ) -> None:
    """A constant input is left out before identifying; a feature reading it says so."""
    rng = np.random.default_rng(1)
    n = 400
    a = rng.standard_normal(n)
    y = lfilter([0.0, 1.0], [1.0, -0.5], a) + 0.1 * rng.standard_normal(n)
    data = tmp_path / "held.csv"
    np.savetxt(data, np.column_stack([np.arange(n) * 0.01, a, np.full(n, 1500.0), y]),
               delimiter=",", header="time,a,rpm,y", comments="")
    out = tmp_path / "m.json"
    rc = main(["identify", str(data), "-o", str(out), "--output", "y", "--inputs", "a,rpm",
               "--basis", "linear", "--delay-schedule", "120/rpm"])
    captured = capsys.readouterr()
    assert rc == 2
    err = [s for s in captured.err.splitlines() if s.startswith("enginebench: error: ")]
    assert len(err) == 1, captured.err
    assert "--delay-schedule: feature '120/rpm'" in err[0], err[0]
    assert "input(s) ['rpm'] are constant over the data and left out" in err[0], err[0]
    assert not out.exists()


# ------------------------------------------------------------------ scenario files
def test_a_scenario_loads_the_schedule(tmp_path: Path) -> None:
    p = tmp_path / "s.yaml"
    p.write_text("name: s\nduration: 3\nprofile: {kind: constant, operating_point: {rpm: 1500, "
                 "TPS: 8}}\nidentify:\n  delay_schedule:\n    inputs: 'fpw, maf'\n"
                 "    features: [120/rpm, 1/maf]\n    max_delay: 40\n", encoding="utf-8")
    (run,) = load_runs(p)
    sch = run.identify.delay_schedule
    assert (sch.inputs, sch.features, sch.max_delay) == ("fpw, maf", ("120/rpm", "1/maf"), 40.0)
    assert sch.mapping() == {"inputs": ["fpw", "maf"], "features": ["120/rpm", "1/maf"],
                             "max_delay": 40.0}
    # the defaults: every input, the package's clip; absent: no schedule
    p.write_text("name: s\nduration: 3\nprofile: {kind: constant, operating_point: {rpm: 1500, "
                 "TPS: 8}}\nidentify: {delay_schedule: {features: [120/rpm]}}\n", encoding="utf-8")
    (run,) = load_runs(p)
    assert run.identify.delay_schedule.mapping() == {
        "inputs": "all", "features": ["120/rpm"], "max_delay": suite_spec.SCHEDULE_MAX_DELAY}
    p.write_text("name: s\nduration: 3\nprofile: {kind: constant, operating_point: {rpm: 1500, "
                 "TPS: 8}}\nidentify: {basis: linear}\n", encoding="utf-8")
    (run,) = load_runs(p)
    assert run.identify.delay_schedule is None


@pytest.mark.parametrize("schedule, needle, field, fragment", [
    ("    features: ['120/']\n", "delay_schedule:", "identify.delay_schedule",
     "feature '120/': the expression ends too early"),
    ("    features: [120/rpmx]\n", "delay_schedule:", "identify.delay_schedule",
     "unknown channel 'rpmx'"),
    ("    inputs: lambda\n    features: [120/rpm]\n", "delay_schedule:",
     "identify.delay_schedule", "['lambda'] are not among the identify inputs"),
    ("    inputs: [fpw, [maf]]\n    features: [120/rpm]\n", "inputs: [fpw",
     "identify.delay_schedule.inputs[1]", "expected str"),
    ("    inputs: 'fpw,fpw'\n    features: [120/rpm]\n", "inputs: 'fpw",
     "identify.delay_schedule.inputs", "distinct input names"),
    ("    features: []\n", "features:", "identify.delay_schedule.features", "at least 1"),
    ("    features: [1/rpm, 1/rpm]\n", "features:", "identify.delay_schedule.features",
     "repeated feature"),
    ("    features: [1/rpm]\n    max_delay: 0\n", "max_delay", "identify.delay_schedule.max_delay",
     "out of range"),
    ("    features: [1/rpm]\n    lag: 3\n", "lag:", "identify.delay_schedule.lag",
     "unknown key 'lag'"),
    ("    inputs: fpw\n", "inputs: fpw", "identify.delay_schedule.features",
     "missing required key 'features'"),
], ids=["malformed", "unknown-channel", "unknown-input", "inputs-list-item", "repeated-input",
        "no-feature", "repeated-feature", "max-zero", "unknown-key", "no-features-key"])
def test_a_bad_schedule_names_its_field(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                        schedule: str, needle: str, field: str,
                                        fragment: str) -> None:
    """Found at load, before anything runs: FILE:LINE: field 'identify.delay_schedule...'."""
    text = f"name: sch\n{SHORT}{CLOG}identify:\n  basis: linear\n  delay_schedule:\n{schedule}"
    p = tmp_path / "sch.yaml"
    p.write_text(text, encoding="utf-8")
    m = run_error(capsys, tmp_path / "out", str(p))
    assert Path(m["file"]).resolve() == p.resolve(), m.string
    assert (int(m["line"]), m["field"]) == (line_of(text, needle), field), m.string
    assert fragment in m["message"], m.string


def test_the_runner_identifies_with_the_schedule(channels: dict[str, np.ndarray],
                                                 tmp_path: Path) -> None:
    """The suite's identification (:func:`bench.suite.runner._identify`) passes the section's
    inputs, features and clip to the package."""
    from bench.suite.runner import _identify

    p = tmp_path / "s.yaml"
    p.write_text("name: s\nduration: 3\nprofile: {kind: constant, operating_point: {rpm: 1500, "
                 "TPS: 8}}\nidentify:\n  output: y\n  inputs: 'u1,u2,rpm'\n  basis: linear\n"
                 "  max_order: 4\n  delay_schedule: {inputs: u1, features: [120/rpm], "
                 "max_delay: 20}\n", encoding="utf-8")
    (run,) = load_runs(p)
    names = tuple(channels)
    ds = Dataset(channels=names, data=np.column_stack([channels[c] for c in names]),
                 metadata={"sample_time": 0.01})
    model = _identify(run, ds)
    sch = model.delay_schedule
    assert sch is not None and sch.inputs == ("u1",)
    assert [f.name for f in sch.features] == ["120/rpm"]
    assert sch.coefficients[0] == pytest.approx(TRUE_COEFFICIENT, rel=0.01)
    assert sch.max_delay == 20.0


def test_a_suite_run_identifies_the_baseline_with_the_schedule(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """The whole virtual test on the short engine run; a schedule the data cannot carry (a
    constant feature, known only once simulated) names identify.delay_schedule at its line."""
    good = tmp_path / "good.yaml"
    good.write_text(f"name: good\n{SHORT}{CLOG}identify:\n  basis: linear\n"
                    "  delay_schedule: {inputs: fpw, features: [120/rpm]}\n", encoding="utf-8")
    rc = main(["run", str(good), "--out", str(tmp_path / "out"), "--jobs", "1"])
    assert rc == 0, capsys.readouterr().err
    model = json.loads((tmp_path / "out" / "good" / "model.json").read_text())
    assert model["version"] == 2
    assert (model["delay_schedule"]["inputs"], model["delay_schedule"]["features"]) == \
        (["fpw"], ["120/rpm"])
    capsys.readouterr()
    text = (f"name: flat\n{SHORT}{CLOG}identify:\n  basis: linear\n"
            "  delay_schedule: {inputs: fpw, features: [rpm - rpm]}\n")
    flat = tmp_path / "flat.yaml"
    flat.write_text(text, encoding="utf-8")
    rc = main(["run", str(flat), "--out", str(tmp_path / "out"), "--jobs", "1"])
    line = assert_user_error(capsys, rc, "field 'identify.delay_schedule'",
                             "constant over the data",
                             f"flat.yaml:{line_of(text, 'delay_schedule')}:")
    assert "rpm-rpm" in line, line
