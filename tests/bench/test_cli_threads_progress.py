"""The CLI's BLAS thread limit, plain progress lines off a terminal, and ``theory`` errors that
name their option."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import types
from pathlib import Path

import pytest

import bench.cli as cli
from bench.cli import main

ROOT = Path(__file__).resolve().parents[2]
from short_scenario import CONSTANT as SHORT
_THREAD_VARS = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS", "BLIS_NUM_THREADS")


def _one_line_error(capsys: pytest.CaptureFixture[str]) -> str:
    cap = capsys.readouterr()
    lines = cap.err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("enginebench: error: "), cap.err
    assert cap.out == "" and "Traceback" not in cap.err
    return lines[0].removeprefix("enginebench: error: ")


def _blas_threads() -> list[int]:
    from threadpoolctl import threadpool_info

    return sorted({p["num_threads"] for p in threadpool_info() if p["user_api"] == "blas"})


@pytest.fixture
def fake_command(monkeypatch: pytest.MonkeyPatch) -> list[dict[str, object]]:
    """A ``fake`` command that records the BLAS pool sizes and thread variables it runs with."""
    seen: list[dict[str, object]] = []

    def run(args: object) -> int:
        seen.append({"pools": _blas_threads(),
                     "env": {name: os.environ.get(name) for name in _THREAD_VARS}})
        return 0

    def add_parser(sub: object) -> object:
        p = sub.add_parser("fake")  # type: ignore[attr-defined]
        p.set_defaults(run=run)
        return p

    fake = types.ModuleType("cmd_fake")
    fake.NAME, fake.add_parser, fake.run = "fake", add_parser, run
    monkeypatch.setattr(cli, "COMMANDS", (*cli.COMMANDS, fake))
    for name in ("ENGINEBENCH_THREADS", *_THREAD_VARS):
        monkeypatch.delenv(name, raising=False)
    return seen


# ---------------------------------------------------------------------------------------------
# BLAS threads


@pytest.mark.parametrize("argv,env", [
    (["--threads", "3", "fake"], None),
    (["fake", "--threads", "3"], None),
    (["fake"], "3"),
    (["--threads", "3", "fake"], "5"),  # the option wins over the environment
])
def test_thread_limit_is_in_force_during_the_command(
        argv: list[str], env: str | None, fake_command: list[dict[str, object]],
        monkeypatch: pytest.MonkeyPatch) -> None:
    """3 threads: neither the suite's pin (1, tests/conftest.py) nor this machine's default."""
    if env is not None:
        monkeypatch.setenv("ENGINEBENCH_THREADS", env)
    before = _blas_threads()
    assert main(argv) == 0
    assert fake_command == [{"pools": [3], "env": dict.fromkeys(_THREAD_VARS, "3")}]
    # restored afterwards: the pools and the variables (the fixture removed them)
    assert _blas_threads() == before
    assert all(name not in os.environ for name in _THREAD_VARS)


def test_default_thread_count_reaches_libraries_loaded_inside_the_command(tmp_path: Path) -> None:
    """A fresh interpreter, no thread variables: numpy's BLAS (loaded with bench.cli) and scipy's
    (loaded only inside the command, where threadpoolctl cannot reach it) both run with
    ``DEFAULT_THREADS`` (without a limit OpenBLAS takes every CPU)."""
    script = """\
import json, sys, types
import bench.cli as cli
assert "scipy.linalg" not in sys.modules, "scipy loads with bench.cli: test needs another late lib"
def run(args):
    import scipy.linalg  # noqa: F401  (its own OpenBLAS)
    from threadpoolctl import threadpool_info
    print(json.dumps([(p["filepath"], p["num_threads"]) for p in threadpool_info()
                      if p["user_api"] == "blas"]))
    return 0
fake = types.ModuleType("cmd_fake")
fake.NAME = "fake"
def add_parser(sub):
    p = sub.add_parser("fake")
    p.set_defaults(run=run)
    return p
fake.add_parser = add_parser
cli.COMMANDS = (*cli.COMMANDS, fake)
raise SystemExit(cli.main(["fake"]))
"""
    env = {k: v for k, v in os.environ.items()
           if k not in (*_THREAD_VARS, "ENGINEBENCH_THREADS")}
    env["PYTHONPATH"] = str(ROOT)
    r = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, env=env,
                       cwd=tmp_path, timeout=60)
    assert r.returncode == 0, r.stderr
    pools = json.loads(r.stdout)
    assert len(pools) >= 2, pools  # numpy's and scipy's
    assert {n for _, n in pools} == {cli.DEFAULT_THREADS}, pools


@pytest.mark.parametrize("argv,env,words", [
    (["--threads", "0", "fake"], None, "argument --threads: expected a positive integer; got 0"),
    (["fake", "--threads", "x"], None, "argument --threads: expected a positive integer; got 'x'"),
    (["fake"], "two", "ENGINEBENCH_THREADS: expected a positive integer; got 'two'"),
    (["fake"], "-1", "ENGINEBENCH_THREADS: expected a positive integer; got -1"),
])
def test_bad_thread_count_one_line_exit_2(argv: list[str], env: str | None, words: str,
                                          fake_command: list[dict[str, object]],
                                          monkeypatch: pytest.MonkeyPatch,
                                          capsys: pytest.CaptureFixture[str]) -> None:
    if env is not None:
        monkeypatch.setenv("ENGINEBENCH_THREADS", env)
    assert main(argv) == 2
    assert _one_line_error(capsys) == words
    assert fake_command == []


# ---------------------------------------------------------------------------------------------
# --progress off a terminal

_LINE = re.compile(r"simulate: (\d+) % \(([\d,]+) / ([\d,]+) samples, (\d+\.\d) s\)")


def test_progress_off_a_terminal_prints_plain_lines(tmp_path: Path,
                                                    monkeypatch: pytest.MonkeyPatch,
                                                    capsys: pytest.CaptureFixture[str]) -> None:
    """No interval (0 s): a line after every chunk of 2,000 steps, the last one at 100 %."""
    import bench.cosim

    monkeypatch.setattr(bench.cosim, "_PLAIN_PROGRESS_EVERY", 0.0, raising=False)
    scen = tmp_path / "s.yaml"
    scen.write_text(SHORT.replace("duration: 3", "duration: 50"), encoding="utf-8")
    assert main(["simulate", str(scen), "-o", str(tmp_path / "p.csv"), "--progress"]) == 0
    lines = capsys.readouterr().err.splitlines()
    matches = [_LINE.fullmatch(line) for line in lines]
    assert lines and all(matches), lines
    done = [int(m[2].replace(",", "")) for m in matches]
    # steps 0 .. 4998 of 5,000 samples in chunks of 2,000: samples 2,001, 4,001, 5,000
    assert done == [2001, 4001, 5000], lines
    assert [m[3] for m in matches] == ["5,000"] * 3
    assert [int(m[1]) for m in matches] == [40, 80, 100]


def test_plain_progress_every_interval_and_a_last_line(monkeypatch: pytest.MonkeyPatch,
                                                       capsys: pytest.CaptureFixture[str]) -> None:
    """A clock that ticks 1 s per chunk of 10,000 steps of the 117,230-sample default: one line
    at 10 s, then the finishing line (no line at 11 s: the next is due at 20 s)."""
    import bench.cosim

    ticks = iter(range(100))
    monkeypatch.setattr(bench.cosim, "time", types.SimpleNamespace(monotonic=lambda: next(ticks)))
    bar = bench.cosim._PlainProgress(117_230, sys.stderr)
    for _ in range(11):
        bar.update(10_000)
    bar.update(7_229)
    bar.close()
    assert capsys.readouterr().err.splitlines() == [
        "simulate: 85 % (100,001 / 117,230 samples, 10.0 s)",
        "simulate: 100 % (117,230 / 117,230 samples, 12.0 s)",
    ]


def test_plain_progress_is_quiet_for_a_run_shorter_than_the_interval(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    scen = tmp_path / "s.yaml"
    scen.write_text(SHORT, encoding="utf-8")
    assert main(["simulate", str(scen), "-o", str(tmp_path / "p.csv"), "--progress"]) == 0
    assert capsys.readouterr().err == ""


# ---------------------------------------------------------------------------------------------
# theory: every error names its option, with expected and found


@pytest.mark.parametrize("argv,words", [
    (["--info", "1,2", "--delta", "0.1"],
     "--info: expected shape (1, 1) for the 1 parameter(s) of --delta; got shape (1, 2) "
     "from '1,2'"),
    (["--info", "100,3;3,1.3", "--delta", "0.2"],
     "--info: expected shape (1, 1) for the 1 parameter(s) of --delta; got shape (2, 2)"),
    (["--info", "-100", "--delta", "0.2"],
     "--info: expected a positive semi-definite matrix (a Fisher information); got '-100' "
     "with eigenvalue -100"),
    (["--info", "nan", "--delta", "0.2"], "--info: expected finite numbers; got 'nan'"),
    (["--info", "1,2;3", "--delta", "0.2,1"], "--info: expected rows of equal length; got '1,2;3'"),
    (["--info", "abc", "--delta", "0.2"], "--info: expected numbers like"),
    (["--info", "1", "--delta", "1;2"], "--delta: expected a number or 'd1,d2'; got '1;2'"),
    (["--info", "1", "--delta", "inf"], "--delta: expected finite numbers; got 'inf'"),
    (["--info", "1", "--delta", "0"], "--delta, --info: expected a positive noncentrality"),
    (["--info", "1,0;0,0", "--delta", "0,1"],
     "--delta, --info: expected a positive noncentrality"),
    (["--info", "1e-30", "--delta", "1e-10"],
     "--delta, --info: expected a fault detectable within 1e+12 samples; got delta_s = 1e-50"),
    (["--info", "1", "--delta", "1", "--df", "0"], "--df: expected a positive integer; got 0"),
    (["--info", "1", "--delta", "1", "--alpha", "1.5"],
     "--alpha: expected a level in (0, 1); got 1.5"),
    (["--info", "1", "--delta", "1", "--alpha", "nan"],
     "--alpha: expected a level in (0, 1); got nan"),
    (["--info", "1", "--delta", "1", "--threshold", "-2"],
     "--threshold: expected a positive finite number; got -2.0"),
    (["--info", "1", "--delta", "1", "--threshold", "inf"],
     "--threshold: expected a positive finite number; got inf"),
    (["--info", "1", "--delta", "1", "--power", "1.5"],
     "--power: expected a probability in (0, 1); got 1.5"),
    (["--info", "1", "--delta", "1", "--power", "0"],
     "--power: expected a probability in (0, 1); got 0.0"),
])
def test_theory_errors_name_the_option(argv: list[str], words: str,
                                       capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["theory", *argv]) == 2
    assert _one_line_error(capsys).startswith(words)


def test_simulate_json_says_what_was_written(tmp_path: Path,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    scen = tmp_path / "short.yaml"
    scen.write_text(SHORT, encoding="utf-8")
    out = tmp_path / "x.csv"
    assert main(["simulate", str(scen), "-o", str(out), "--json"]) == 0
    js = json.loads(capsys.readouterr().out)
    from bench.dataset import read_dataset

    ds = read_dataset(out)
    assert js["output"] == str(out) and js["samples"] == ds.n_samples == 300
    assert js["channels"] == list(ds.channels) and js["scenario"] == "short" and js["seed"] == 4
    assert js["noise_seed"] == ds.metadata["noise_seed"]
    assert js["fmu_sha256"] == dict(ds.metadata["fmu_sha256"])
