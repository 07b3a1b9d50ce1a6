"""``enginebench``: one-line errors with exit status 2 and no output file; simulate writes."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from bench.cli import COMMANDS, main
from bench.dataset import read_dataset

ROOT = Path(__file__).resolve().parents[2]
from short_scenario import CONSTANT as SHORT


def _write(tmp_path: Path, text: str, name: str = "s.yaml") -> Path:
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


BAD_SCENARIOS = {
    "malformed": ("name: a\nprofile: [constant\n", "malformed YAML"),
    "unknown key": (SHORT + "colour: red\n", "field 'colour': unknown key"),
    "unknown fault": (SHORT + "faults: [{kind: spark_plug, size: 1}]\n",
                      "field 'faults[0].kind': unknown fault kind 'spark_plug'"),
    "negative duration": (SHORT.replace("duration: 3", "duration: -3"),
                          ":3: field 'duration': out of range"),
    "wrong type": (SHORT.replace("seed: 4", "seed: [4]"), ":2: field 'seed': expected int"),
    "out of range": (SHORT + "ecu: {trim_limit: 7}\n",
                     ":6: field 'ecu.trim_limit': out of range: must be >= 0.0 and <= 1.0; got 7"),
}


@pytest.mark.parametrize("case", list(BAD_SCENARIOS))
def test_bad_scenario_one_line_exit_2_no_output(case: str, tmp_path: Path,
                                                capsys: pytest.CaptureFixture[str]) -> None:
    text, words = BAD_SCENARIOS[case]
    scen = _write(tmp_path, text)
    out = tmp_path / "out.csv"
    assert main(["simulate", str(scen), "-o", str(out)]) == 2
    cap = capsys.readouterr()
    lines = cap.err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("enginebench: error: ")
    assert str(scen) in lines[0] and words in lines[0]
    assert "Traceback" not in cap.err and cap.out == ""
    assert sorted(os.listdir(tmp_path)) == ["s.yaml"]


@pytest.mark.parametrize("args,words", [
    (["simulate", "{dir}/absent.yaml"], "no such scenario file"),
    (["simulate", "{scen}", "-o", "{dir}/file.txt/out.csv"], "does not exist"),
    (["simulate", "{scen}", "-o", "{dir}/nodir/out.csv"], "does not exist"),
    (["simulate", "{scen}", "-o", "{dir}/out.xlsx"], "unknown dataset extension"),
    (["simulate", "{scen}", "--seed", "x"], "invalid int value"),
    (["simulate", "{scen}", "--seed", "-3"], "seed must be a non-negative int"),
    (["simulate"], "required"),
    (["frobnicate"], "invalid choice"),
    (["simulate", "{scen}", "--bogus"], "unrecognized arguments"),
])
def test_usage_errors_one_line_exit_2(args: list[str], words: str, tmp_path: Path,
                                      capsys: pytest.CaptureFixture[str]) -> None:
    scen = _write(tmp_path, SHORT)
    (tmp_path / "file.txt").write_text("x")
    argv = [a.format(dir=tmp_path, scen=scen) for a in args]
    assert main(argv) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith("enginebench: error: ") and words in err[0]
    assert sorted(os.listdir(tmp_path)) == ["file.txt", "s.yaml"]


@pytest.mark.parametrize("case", [*BAD_SCENARIOS, "missing scenario", "unknown extension",
                                  "unwritable output"])
def test_bad_input_through_the_real_cli(case: str, tmp_path: Path) -> None:
    """Each bad input in a fresh interpreter (``python -m bench``, the console script's main):
    one line on stderr, status 2, no traceback, nothing on stdout, no output or temp file.
    ``/proc`` refuses new files even to root, for whom directory modes mean nothing."""
    text, words = BAD_SCENARIOS.get(case, (SHORT, ""))
    scen = _write(tmp_path, text)
    out = {"unknown extension": "out.xlsx", "unwritable output": "/proc/out.csv"}.get(case, "out.csv")
    if case == "missing scenario":
        scen, words = tmp_path / "absent.yaml", "absent.yaml: no such scenario file"
    words = words or out
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    r = subprocess.run([sys.executable, "-m", "bench", "simulate", str(scen), "-o", out],
                       capture_output=True, text=True, env=env, cwd=tmp_path, timeout=120)
    assert r.returncode == 2, r.stderr
    assert r.stdout == "" and "Traceback" not in r.stderr
    lines = r.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("enginebench: error: ") and words in lines[0]
    assert sorted(os.listdir(tmp_path)) == ["s.yaml"]
    assert not Path("/proc/out.csv").exists()


def test_unwritable_output_is_found_before_simulating(tmp_path: Path,
                                                     monkeypatch: pytest.MonkeyPatch,
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    """``/proc`` passes root's permission check but refuses files: the error comes before the
    (up to minutes long) simulation, not after it."""
    import bench.cosim

    def no_simulation(*args: object, **kwargs: object) -> None:
        raise AssertionError("simulated although the output path cannot be written")

    monkeypatch.setattr(bench.cosim, "simulate", no_simulation)
    scen = _write(tmp_path, SHORT)
    assert main(["simulate", str(scen), "-o", "/proc/out.csv"]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith("enginebench: error: /proc/out.csv")


def test_same_scenario_and_seed_give_byte_identical_files(tmp_path: Path,
                                                          monkeypatch: pytest.MonkeyPatch) -> None:
    """The same command in two directories: identical bytes, metadata included (no timestamp)."""
    for d in ("a", "b"):
        (tmp_path / d).mkdir()
        _write(tmp_path / d, SHORT)
        monkeypatch.chdir(tmp_path / d)
        for ext in ("csv", "parquet"):
            assert main(["simulate", "s.yaml", "-o", f"o.{ext}"]) == 0
    for ext in ("csv", "parquet"):
        assert (tmp_path / "a" / f"o.{ext}").read_bytes() == (tmp_path / "b" / f"o.{ext}").read_bytes()


def test_simulate_writes_dataset_and_seed_override(tmp_path: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    scen = _write(tmp_path, SHORT)
    a, b, c = tmp_path / "a.csv", tmp_path / "b.parquet", tmp_path / "c.csv"
    assert main(["simulate", str(scen), "-o", str(a)]) == 0
    assert main(["simulate", str(scen), "-o", str(b)]) == 0
    assert main(["simulate", str(scen), "-o", str(c), "--seed", "5"]) == 0
    out = capsys.readouterr().out
    assert f"wrote {a}" in out
    da, db, dc = read_dataset(a), read_dataset(b), read_dataset(c)
    assert da.n_samples == 300 and da.identical(db)
    assert da.metadata["seed"] == 4 and dc.metadata["seed"] == 5
    assert not dc.identical(da)  # another seed, another sensor noise
    assert da.metadata["scenario_text"] == SHORT
    assert "enginebench" in da.metadata["command"]
    assert sorted(os.listdir(tmp_path)) == ["a.csv", "b.parquet", "c.csv", "s.yaml"]


def test_command_modules_share_one_interface() -> None:
    for module in COMMANDS:
        assert callable(module.add_parser) and callable(module.run) and module.NAME


def test_python_m_bench_subprocess(tmp_path: Path) -> None:
    scen = _write(tmp_path, SHORT + "colour: red\n")
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    r = subprocess.run([sys.executable, "-m", "bench", "simulate", str(scen), "-o",
                        str(tmp_path / "o.csv")], capture_output=True, text=True, env=env,
                       cwd=tmp_path, timeout=120)
    assert r.returncode == 2 and r.stdout == ""
    assert r.stderr.count("\n") == 1 and r.stderr.startswith("enginebench: error: ")
    assert not (tmp_path / "o.csv").exists()


def test_progress_flag_is_silent_off_a_terminal(tmp_path: Path,
                                                capsys: pytest.CaptureFixture[str]) -> None:
    scen = _write(tmp_path, SHORT)
    assert main(["simulate", str(scen), "-o", str(tmp_path / "p.csv"), "--progress"]) == 0
    assert capsys.readouterr().err == ""  # tqdm only draws when stderr is a terminal
    assert read_dataset(tmp_path / "p.csv").n_samples == 300


def _run_on_a_terminal(argv: list[str], cwd: Path, rows: int, columns: int) -> tuple[int, str]:
    """Run ``python -m bench ARGV`` with stdin/stdout/stderr on a pseudo-terminal of the given
    size (0 x 0: what a bare pty reports, e.g. under ``script -c`` or ``docker exec -t``)."""
    import fcntl
    import pty
    import select
    import struct
    import termios

    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", rows, columns, 0, 0))
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    env.pop("COLUMNS", None)
    proc = subprocess.Popen([sys.executable, "-m", "bench", *argv], stdin=slave, stdout=slave,
                            stderr=slave, cwd=cwd, env=env, close_fds=True)
    os.close(slave)
    chunks = []
    try:
        while True:
            ready, _, _ = select.select([master], [], [], 120)
            if not ready:
                break
            try:
                data = os.read(master, 4096)
            except OSError:  # EIO: the child closed the terminal
                break
            if not data:
                break
            chunks.append(data)
    finally:
        os.close(master)
        rc = proc.wait(timeout=120)
    return rc, b"".join(chunks).decode("utf-8", "replace")


@pytest.mark.parametrize("rows,columns", [(24, 100), (0, 0)])
def test_progress_bar_is_drawn_on_a_terminal(tmp_path: Path, rows: int, columns: int) -> None:
    scen = _write(tmp_path, SHORT)
    rc, screen = _run_on_a_terminal(["simulate", str(scen), "-o", "p.csv", "--progress"],
                                    tmp_path, rows, columns)
    assert rc == 0, screen
    assert "100%" in screen and "299/299" in screen, screen  # steps 0 .. n-2 of 300 samples
    assert "wrote p.csv" in screen


@pytest.mark.slow
def test_no_arguments_runs_the_embedded_default_suite(tmp_path: Path,
                                                      monkeypatch: pytest.MonkeyPatch,
                                                      capsys: pytest.CaptureFixture[str]) -> None:
    """The main job: the embedded default suite (the default scenario as a virtual test) passes
    and says where everything went."""
    import json

    monkeypatch.chdir(tmp_path)
    assert main([]) == 0
    out = capsys.readouterr().out
    assert out.splitlines()[0].startswith("PASS  default  alarm +")
    assert "1 passed, 0 failed" in out and "enginebench-out/summary.json" in out
    summary = json.loads((tmp_path / "enginebench-out" / "summary.json").read_text())
    assert summary["passed"] and summary["runs"][0]["name"] == "default"
    run_dir = tmp_path / "enginebench-out" / "default"
    data = next(run_dir.glob("data.*"))
    d = read_dataset(data)
    assert d.n_samples == 117_230 and (run_dir / "model.json").is_file()
    # and its report: the index and the scenario's page with the paper's figures
    report = tmp_path / "enginebench-out" / "report"
    assert "report enginebench-out/report/index.html" in out
    index = (report / "index.html").read_text(encoding="utf-8")
    assert 'href="default.html"' in index and "PASS" in index
    page = (report / "default.html").read_text(encoding="utf-8")
    for figure in ("criterion", "statistic-nofault", "statistic-fault", "gradient-outliers",
                   "isolation", "channels"):
        assert f'data-figure="{figure}"' in page, figure
    assert json.loads((report / "report.json").read_text())["summary"]["passed"]


def test_no_arguments_in_a_directory_that_refuses_files(monkeypatch: pytest.MonkeyPatch,
                                                       capsys: pytest.CaptureFixture[str]) -> None:
    """The main job in a cwd where enginebench-out/ cannot be made (``/proc``: refused even to
    root, whom the up-front permission check lets through): one line, status 2, no traceback."""
    monkeypatch.chdir("/proc")
    assert main([]) == 2
    cap = capsys.readouterr()
    lines = cap.err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("enginebench: error: enginebench-out")
    assert cap.out == "" and not Path("/proc/enginebench-out").exists()
