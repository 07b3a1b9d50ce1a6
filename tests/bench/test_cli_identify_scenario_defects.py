"""Defects of a new-user trial of ``simulate`` / ``identify`` and the scenario schema.

One test (or a few) per defect: a scenario name used as a path, a fault after the end of the
run, no warning before a huge CSV, ``identify`` failing on a held operating point, no fit figure,
silently kept inputs without effect, options without help, and a traceback when stdout's reader
goes away (``| head -1``).
"""

from __future__ import annotations

import json
import os
import shlex
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from bench.cli import main
from bench.dataset import Dataset, read_dataset
from bench.errors import ScenarioError
from bench.readme import extract_section
from bench.scenario import NAME_PATTERN, SCENARIO_SCHEMA, parse_scenario, schema_markdown
from identification import InnovationsModel

ROOT = Path(__file__).resolve().parents[2]
POINT = "profile: {kind: constant, operating_point: {rpm: 1500, TPS: 8}}\n"
from short_scenario import CONSTANT as SHORT  # the same point as POINT


def _one_error_line(err: str) -> str:
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("enginebench: error: "), err
    assert "Traceback" not in err
    return lines[0]


def _files(root: Path) -> list[str]:
    return sorted(str(p.relative_to(root)) for p in root.rglob("*"))


# ---------------------------------------------------------------- 1. name is a file stem
@pytest.mark.parametrize("name", ["../../escape", "a/b", "'/etc/x'", ".hidden", "..", "''",
                                  "-x", "a b", "x" * 65, "'naïve'"])
def test_scenario_name_that_is_not_a_file_stem_is_rejected(name: str) -> None:
    with pytest.raises(ScenarioError) as info:
        parse_scenario(f"name: {name}\nduration: 3\n{POINT}", "s.yaml")
    assert (info.value.path, info.value.line, info.value.field) == ("s.yaml", 1, "name")
    assert "must be 1 to 64 ASCII letters, digits" in str(info.value)


@pytest.mark.parametrize("name", ["a", "nominal_afr_noise01", "clog-0.7.v2", "_x", "2024-01_run", "x" * 64])
def test_scenario_name_file_stems_are_accepted(name: str) -> None:
    assert parse_scenario(f"name: {name}\nduration: 3\n{POINT}").name == name


def test_simulate_with_a_path_as_name_writes_nothing(tmp_path: Path,
                                                    monkeypatch: pytest.MonkeyPatch,
                                                    capsys: pytest.CaptureFixture[str]) -> None:
    """The issue's case: ``name: ../../escape`` and the default output enginebench-out/."""
    cwd = tmp_path / "a" / "b"
    cwd.mkdir(parents=True)
    (cwd / "s.yaml").write_text(SHORT.replace("name: short", "name: ../../escape"))
    monkeypatch.chdir(cwd)
    assert main(["simulate", "s.yaml"]) == 2
    line = _one_error_line(capsys.readouterr().err)
    assert "s.yaml:1: field 'name': invalid value '../../escape'" in line
    assert _files(tmp_path) == ["a", "a/b", "a/b/s.yaml"]


def test_readme_table_says_what_a_name_may_be() -> None:
    row = next(r for r in schema_markdown().splitlines() if r.startswith("| `name` |"))
    assert SCENARIO_SCHEMA.field_named("name").pattern == NAME_PATTERN
    assert "1 to 64 ASCII letters, digits, `_`, `-` or `.`, not starting with `.` or `-`" in row
    assert row in extract_section((ROOT / "README.md").read_text(encoding="utf-8"))


# ----------------------------------------------------- 2. fault onset after the run's end
FAULTY = ("name: f\nduration: 5\n" + POINT + "faults:\n"
          "  - {kind: injector_clog, gamma: 0.8, onset: 1}\n"
          "  - kind: afr_sensor_bias\n    size: 0.5\n    onset: {onset}\n")


def test_fault_onset_after_the_end_of_the_run_is_an_error() -> None:
    with pytest.raises(ScenarioError) as info:
        parse_scenario(FAULTY.replace("{onset}", "100"), "f.yaml")
    assert (info.value.path, info.value.line, info.value.field) == ("f.yaml", 8, "faults[1].onset")
    msg = str(info.value)
    assert "onset must be <= 4.99 s, the last sample of the 5 s run" in msg and "got 100" in msg
    # the last sample itself still sees the fault
    assert parse_scenario(FAULTY.replace("{onset}", "4.99")).faults[1].onset == 4.99
    with pytest.raises(ScenarioError, match="faults.1..onset"):
        parse_scenario(FAULTY.replace("{onset}", "4.995"))


def test_fault_onset_after_the_end_through_the_cli(tmp_path: Path,
                                                  capsys: pytest.CaptureFixture[str]) -> None:
    scen = tmp_path / "f.yaml"
    scen.write_text(FAULTY.replace("{onset}", "100"))
    assert main(["simulate", str(scen), "-o", str(tmp_path / "out.csv")]) == 2
    line = _one_error_line(capsys.readouterr().err)
    assert f"{scen}:8: field 'faults[1].onset': the fault starts after the end of the run" in line
    assert _files(tmp_path) == ["f.yaml"]


# --------------------------------------------------------------- 3. a huge CSV is announced
def test_huge_csv_is_announced_before_simulating(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                capsys: pytest.CaptureFixture[str]) -> None:
    """The 5,000,000-sample maximum: one warning line before the (minutes long) simulation."""
    import bench.cosim

    seen_before: list[str] = []

    def fake_simulate(scenario, **kwargs):
        seen_before.append(capsys.readouterr().err)
        return Dataset(channels=bench.cosim.CHANNELS, data=np.zeros((3, len(bench.cosim.CHANNELS))),
                       metadata={})

    monkeypatch.setattr(bench.cosim, "simulate", fake_simulate)
    n = len(bench.cosim.CHANNELS)  # 17: 16 bytes x 17 values x 5e6 samples = 1.36 GB
    scen = tmp_path / "big.yaml"
    scen.write_text(f"name: big\nsamples: 5000000\n{POINT}")
    assert main(["simulate", str(scen), "-o", str(tmp_path / "big.csv")]) == 0
    assert seen_before == [
        f"enginebench: warning: {tmp_path / 'big.csv'} will be about {16 * n * 5e6 / 1e9:.1f} GB "
        f"of CSV (5000000 samples x {n} channels); a .parquet output "
        f"(-o {tmp_path / 'big.parquet'}) is binary, smaller and faster to read\n"]
    # parquet, or a CSV of at most 200 MB: no warning
    assert main(["simulate", str(scen), "-o", str(tmp_path / "big.parquet")]) == 0
    scen.write_text(f"name: big\nsamples: {200_000_000 // (16 * n)}\n{POINT}")
    assert main(["simulate", str(scen), "-o", str(tmp_path / "big.csv")]) == 0
    assert seen_before[1:] == ["", ""]


def test_csv_size_estimate_matches_a_written_file(tmp_path: Path,
                                                  capsys: pytest.CaptureFixture[str]) -> None:
    from bench.cmd_simulate import estimated_csv_bytes

    scen = tmp_path / "s.yaml"
    scen.write_text(SHORT)
    out = tmp_path / "s.csv"
    assert main(["simulate", str(scen), "-o", str(out)]) == 0
    assert capsys.readouterr().err == ""
    ds = read_dataset(out)
    ratio = out.stat().st_size / estimated_csv_bytes(ds.n_samples, len(ds.channels))
    assert 0.8 < ratio < 1.25, ratio


# ------------------------------------------------------ 4. identify at a constant point
@pytest.fixture(scope="module")
def constant_point(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """10 s at one operating point: TPS and VIgnition held, the rest moved by noise and loop."""
    d = tmp_path_factory.mktemp("constant")
    (d / "c.yaml").write_text(SHORT.replace("duration: 3", "duration: 10"))
    assert main(["simulate", str(d / "c.yaml"), "-o", str(d / "c.csv")]) == 0
    return d / "c.csv"


def test_identify_leaves_constant_inputs_out(constant_point: Path, tmp_path: Path,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    capsys.readouterr()
    model = tmp_path / "m.json"
    assert main(["identify", str(constant_point), "-o", str(model), "--max-order", "4",
                 "--json"]) == 0
    cap = capsys.readouterr()
    assert ("enginebench: warning: input channel(s) ['TPS', 'VIgnition'] are constant over the "
            "data (TPS = 8, VIgnition = 13.6) and are left out of the model") in cap.err.splitlines()
    assert "Traceback" not in cap.err
    fig = json.loads(cap.out)
    assert fig["constant_inputs"] == ["TPS", "VIgnition"]
    assert InnovationsModel.load(model).input_channels == ("fpw", "maf", "map", "rpm", "SA")


@pytest.mark.parametrize(("argv", "message"), [
    (["--inputs", "TPS,VIgnition"], "every input channel ['TPS', 'VIgnition'] is constant over "
     "the data (TPS = 8, VIgnition = 13.6); nothing to identify from"),
    (["--output", "TPS", "--inputs", "fpw,maf"],
     "output channel(s) ['TPS'] are constant over the data (TPS = 8); nothing to identify"),
])
def test_identify_without_a_varying_input_or_output_is_an_error(
        constant_point: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str],
        argv: list[str], message: str) -> None:
    capsys.readouterr()
    assert main(["identify", str(constant_point), "-o", str(tmp_path / "m.json"), *argv]) == 2
    line = _one_error_line(capsys.readouterr().err)
    assert line == f"enginebench: error: {constant_point}: {message}"
    assert _files(tmp_path) == []


# -------------------------------------------- 5, 6. fit figure; inputs without an effect
def _two_inputs_and_junk(path: Path, n: int = 4000) -> Path:
    """y(t) = 0.6 y(t-1) + 0.8 a(t-1) + 0.5 b(t-3) + e(t): ``junk`` does not act on y."""
    rng = np.random.default_rng(3)
    a, b, junk = rng.standard_normal((3, n))
    e = 0.1 * rng.standard_normal(n)
    y = np.zeros(n)
    for t in range(3, n):
        y[t] = 0.6 * y[t - 1] + 0.8 * a[t - 1] + 0.5 * b[t - 3] + e[t]
    Dataset(channels=("time", "y", "a", "b", "junk"),
            data=np.column_stack([np.arange(n) * 0.01, y, a, b, junk]),
            metadata={"sample_time": 0.01}).write(path)
    return path


@pytest.fixture(scope="module")
def junk_data(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _two_inputs_and_junk(tmp_path_factory.mktemp("junk") / "d.csv")


def _identify(data: Path, model: Path, *extra: str) -> list[str]:
    return ["identify", str(data), "-o", str(model), "--output", "y", "--inputs", "a,b,junk",
            "--max-order", "4", *extra]


def test_identify_reports_the_one_step_fit(junk_data: Path, tmp_path: Path,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    from identification import fit_percent

    model_path = tmp_path / "m.json"
    assert main(_identify(junk_data, model_path, "--basis", "linear", "--json")) == 0
    fig = json.loads(capsys.readouterr().out)
    # the fit by hand: the saved model's one-step predictions on the identification data
    model, ds = InnovationsModel.load(model_path), read_dataset(junk_data)
    y = ds.data[:, [1]]
    u = np.column_stack([ds.column(c) for c in model.input_channels])
    y_hat = model.predict(y, u, horizon=1)
    want = 100 * (1 - np.linalg.norm(y - y_hat) / np.linalg.norm(y - y.mean()))
    assert fig["fit_percent"] == {"y": pytest.approx(want, abs=1e-9)}
    assert fit_percent(y, y_hat)[0] == pytest.approx(want, abs=1e-9)
    # noise s.d. 0.1 on an output of s.d. about 1.2: fit near 100 (1 - 0.1 / 1.2)
    assert 88 < want < 94
    # text mode prints it, as `enginebench predict --horizon 1` does
    assert main(_identify(junk_data, model_path, "--basis", "linear")) == 0
    text = capsys.readouterr().out
    assert f"one-step-ahead fit on the identification data: y {want:.2f} %\n" in text
    assert main(["predict", str(model_path), str(junk_data), "-o", str(tmp_path / "p.csv")]) == 0
    assert f"y: fit {want:.2f} %" in capsys.readouterr().out


def test_identify_notes_inputs_without_a_detected_effect(junk_data: Path, tmp_path: Path,
                                                         capsys: pytest.CaptureFixture[str]
                                                         ) -> None:
    """``junk`` is capped at the largest delay (20) and stays in the model (block 19)."""
    model_path = tmp_path / "m.json"
    assert main(_identify(junk_data, model_path, "--basis", "linear", "--json")) == 0
    cap = capsys.readouterr()
    assert cap.err == ("enginebench: note: the delay tests found no significant effect of "
                       "input(s) ['junk'] at lags 1..19; kept in the model with delay 20 (delay "
                       "block 19 on their own terms): leave ['junk'] out of --inputs if they do "
                       "not act on y\n")
    fig = json.loads(cap.out)
    assert fig["delays"] == {"a": 1, "b": 3, "junk": 20}
    assert fig["delay_test"]["capped"] == [False, False, True]
    model = InnovationsModel.load(model_path)
    assert dict(zip(model.basis.names, model.input_delays)) == {"a": 0, "b": 2, "junk": 19}


def test_identify_notes_inputs_without_effect_that_selection_dropped(
        junk_data: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(_identify(junk_data, tmp_path / "m.json", "--basis", "auto")) == 0
    err = capsys.readouterr().err
    assert err == ("enginebench: note: the delay tests found no significant effect of input(s) "
                   "['junk'] at lags 1..19; the term selection left ['junk'] out of the model\n")
    model = InnovationsModel.load(tmp_path / "m.json")
    assert not any("junk" in t.channels for t in model.basis.terms)


# ------------------------------------------------------------------------- 7. help texts
def test_identify_help_documents_every_option(capsys: pytest.CaptureFixture[str]) -> None:
    import identification
    from bench import cmd_identify
    from bench.cli import build_parser

    assert cmd_identify.SELECTION_BUDGET == identification.SELECTION_BUDGET
    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command").choices["identify"]
    undocumented = [a.dest for a in sub._actions if not a.help]
    assert undocumented == []
    with pytest.raises(SystemExit) as info:
        main(["identify", "--help"])
    assert info.value.code == 0
    text = " ".join(capsys.readouterr().out.split())
    assert f"(default {identification.SELECTION_BUDGET:,}; exact when not reached)" in text
    assert "SELECTION_BUDGET" not in text
    assert "largest state order scored (default 30" in text
    assert "information criterion for the state order" in text


# ----------------------------------------------------------- 8. stdout's reader goes away
def _pipe(argv: list[str], reader: str, cwd: Path, unbuffered: bool
          ) -> subprocess.CompletedProcess[str]:
    """``python -m bench ARGV | READER`` in bash; the status is enginebench's."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONUNBUFFERED"}
    env.update(PYTHONPATH=str(ROOT), OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
    if unbuffered:
        env["PYTHONUNBUFFERED"] = "1"
    cmd = shlex.join([sys.executable, "-m", "bench", *argv])
    return subprocess.run(["bash", "-c", f"{cmd} | {reader}; exit ${{PIPESTATUS[0]}}"],
                          capture_output=True, text=True, env=env, cwd=cwd, timeout=120)


@pytest.mark.parametrize("unbuffered", [True, False], ids=["unbuffered", "buffered"])
@pytest.mark.parametrize("mode", ["text", "json"])
def test_identify_into_a_closed_pipe_exits_quietly(junk_data: Path, tmp_path: Path,
                                                   unbuffered: bool, mode: str) -> None:
    """``head -n 0`` exits before the first write: the worst case of ``| head -1``."""
    model_path = tmp_path / "m.json"
    argv = _identify(junk_data, model_path, "--basis", "linear", "--delays", "none")
    r = _pipe(argv + (["--json"] if mode == "json" else []), "head -n 0", tmp_path, unbuffered)
    assert r.returncode == 141, r.stderr
    assert r.stderr == "" and r.stdout == ""
    assert InnovationsModel.load(model_path).input_channels == ("a", "b", "junk")


@pytest.mark.parametrize("unbuffered", [True, False], ids=["unbuffered", "buffered"])
def test_simulate_into_a_closed_pipe_exits_quietly(tmp_path: Path, unbuffered: bool) -> None:
    (tmp_path / "s.yaml").write_text(SHORT)
    r = _pipe(["simulate", "s.yaml", "-o", "s.csv"], "head -n 0", tmp_path, unbuffered)
    assert r.returncode == 141, r.stderr
    assert r.stderr == ""
    assert read_dataset(tmp_path / "s.csv").n_samples == 300


def test_identify_into_head_1(junk_data: Path, tmp_path: Path) -> None:
    """The issue's command line; whether head goes before the second line is a race."""
    r = _pipe(_identify(junk_data, tmp_path / "m.json", "--basis", "linear", "--delays", "none"),
              "head -1", tmp_path, True)
    assert r.returncode in (0, 141), r.stderr
    assert "Traceback" not in r.stderr and "Exception" not in r.stderr
    assert r.stdout.startswith("Innovations model: y <- 3 terms of a, b, junk\n")
    assert r.stdout.count("\n") == 1
