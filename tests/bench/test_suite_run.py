"""Running the scenario suite (:mod:`bench.suite.runner`, ``enginebench run``): verdict lines and
exit status, the summary JSON and JUnit XML, the cache (shared steps, warm reruns, damaged
entries, two processes at once), ``--jobs``, ``-k``/``--tags`` and run-time input errors.

Every scenario is short (300 s at 10 ms, ~1 s to simulate and ~1 s to identify) and the module
simulates each dataset once: the fixture :func:`suite` runs the suite cold into a cache that the
command-line tests reuse through ``OUT/cache`` (a link to it).  The numbers the expectations
bound were measured on these seeds (``enginebench run`` on the files below): the clog is
detected 35 samples after its onset, theta_hat(clog) 0.89, slope / delta_s 0.42, the NoFault
maximum of the one-parameter W_U 6.0 (29.9 with two parameters), the bias is detected after
13.6 s.
"""

from __future__ import annotations

import json
import os
import pickle
import shutil
import stat
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

import bench.suite.runner as runner_module
from bench.cli import main
from bench.dataset import read_dataset
from bench.errors import BenchError, FmiStatusError, ScenarioError
from bench.suite.load import discover, load_runs
from bench.suite.runner import SuiteResult, run_suite

from short_scenario import CLOG as CLOG_FAULT
from short_scenario import CLOG_CHECKS, SHORT
CLOG = f"name: clog\n{SHORT}{CLOG_FAULT}{CLOG_CHECKS}tags: [ci, clog]\n"
FILES = {
    "clog.yaml": CLOG,
    # fails on purpose: 35 samples measured; the rest of expect is inherited and holds
    "clog_strict.yaml": "extends: clog.yaml\nname: clog_strict\n"
                        "expect:\n  detect_within: {samples: 5}\ntags: [strict]\n",
    "bias.yaml": f"""\
name: bias
{SHORT}faults:
  - {{kind: afr_sensor_bias, size: 0.5, onset: 200}}
monitor:
  threshold: {{h0_max_factor: 2.0}}
expect:
  alarm: true
  detect_within: {{seconds: 30}}
  isolated: [bias]
tags: [ci, bias]
""",
    # the clog's NoFault twin: the same data and model, monitored for both faults
    "nofault.yaml": f"""\
name: nofault
{SHORT}faults: []
monitor:
  threshold: {{value: 60}}
expect:
  alarm: false
  h0_max_below: 45
  isolated: []
  channel_mean:
    - {{channel: afr, between: [0, 30], range: [13.5, 15.5]}}
tags: [ci, nofault]
""",
}
ORDER = ["bias", "clog", "clog_strict", "nofault"]  # discover() sorts by path


@dataclass(frozen=True)
class Suite:
    dir: Path
    cache: Path
    cold: SuiteResult

    def result(self, name: str):
        return next(r for r in self.cold.runs if r.name == name)


def write(root: Path, files: dict[str, str]) -> None:
    for name, text in files.items():
        p = root / name
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(text, encoding="utf-8")


@pytest.fixture(scope="module")
def suite(tmp_path_factory: pytest.TempPathFactory) -> Suite:
    root = tmp_path_factory.mktemp("suite")
    write(root / "suite", FILES)
    runs = [r for f in discover([root / "suite"]) for r in load_runs(f)]
    cold = run_suite(runs, out_dir=root / "cold", cache_dir=root / "cache", jobs=1)
    return Suite(dir=root / "suite", cache=root / "cache", cold=cold)


def cli(capsys: pytest.CaptureFixture[str], out: Path, *args: str,
        cache: Path | None = None) -> tuple[int, list[str], list[str]]:
    """``enginebench run ARGS --out OUT`` in-process; ``cache`` linked in as ``OUT/cache``."""
    if cache is not None:
        out.mkdir(parents=True, exist_ok=True)
        (out / "cache").symlink_to(cache, target_is_directory=True)
    status = main(["run", *args, "--out", str(out)])
    captured = capsys.readouterr()
    return status, captured.out.splitlines(), captured.err.splitlines()


def without(value: object, keys: set[str]) -> object:
    """``value`` with every mapping key in ``keys`` removed, at any depth."""
    if isinstance(value, dict):
        return {k: without(v, keys) for k, v in value.items() if k not in keys}
    if isinstance(value, list):
        return [without(v, keys) for v in value]
    return value


def leftovers(root: Path) -> list[Path]:
    """Temporary files of the atomic writers (``.NAME.XXXX.tmp...``) under ``root``."""
    return [p for p in root.rglob(".*") if p.is_file()]


def check_cache_entries(cache: Path) -> int:
    """Every cache entry loads; returns their number."""
    from identification import InnovationsModel

    n = 0
    for p in (cache / "datasets").glob("*.npz"):
        with np.load(p, allow_pickle=False) as z:
            assert z["data"].shape[1] == len(z["channels"])
        n += 1
    for p in (cache / "models").glob("*.json"):
        InnovationsModel.load(p)
        n += 1
    for p in (cache / "results").glob("*.json"):
        assert "alarm" in json.loads(p.read_text())
        n += 1
    return n


# ------------------------------------------------------------ the cold run
def test_cold_run_shares_steps_through_the_cache(suite: Suite) -> None:
    assert [r.name for r in suite.cold.runs] == ORDER
    assert [r.passed for r in suite.cold.runs] == [True, True, False, True]
    cached = {r.name: r.cached for r in suite.cold.runs}
    no = dict.fromkeys(("data", "baseline", "model", "measurement"), False)
    assert cached["bias"] == no
    # the same seed: one NoFault twin and one model for all four
    assert cached["clog"] == {**no, "baseline": True, "model": True}
    # the same simulation and monitor as clog: only the checks differ, and are re-evaluated
    assert cached["clog_strict"] == dict.fromkeys(no, True)
    assert suite.result("clog_strict").measurement == suite.result("clog").measurement
    # fault-free: its data are the twin's
    assert cached["nofault"] == {**no, "data": True, "baseline": True, "model": True}
    assert check_cache_entries(suite.cache) == 3 + 1 + 3  # datasets, model, measurements
    assert leftovers(suite.cache) == []


def test_measurements_are_what_the_expectations_bound(suite: Suite) -> None:
    m = suite.result("clog").measurement
    assert m["faults"] == ["clog"] and m["onset_index"] == 20000
    assert m["alarm"]["delay_seconds"] == pytest.approx(m["alarm"]["delay_samples"] * 0.01)
    assert m["thresholds"]["cumulative"] == pytest.approx(2 * m["nofault_max"]["cumulative"])
    assert m["theory"]["dtheta"] == {"clog": pytest.approx(-0.3)}
    assert m["slope_ratio"] == pytest.approx(m["slope"] / m["theory"]["delta_s"])
    # one parameter: nothing to project out, and the estimate is below one (a clog)
    assert m["projected_final"]["clog"] == pytest.approx(m["statistic"], rel=1e-12)
    assert m["theta_hat"]["clog"] < 1
    n = suite.result("nofault").measurement
    assert n["faults"] == ["bias", "clog"] and n["onset_time"] is None
    assert n["alarm"]["episodes"] == 0


# ------------------------------------------------------- the command line
def test_pass_and_fail_lines_exit_1(suite: Suite, tmp_path: Path,
                                    capsys: pytest.CaptureFixture[str]) -> None:
    status, out, err = cli(capsys, tmp_path / "out", str(suite.dir / "clog.yaml"),
                           str(suite.dir / "clog_strict.yaml"), "--jobs", "1",
                           cache=suite.cache)
    assert status == 1 and err == []
    delay = suite.result("clog").measurement["alarm"]["delay_samples"]
    assert out[0].startswith(f"PASS  clog  alarm +{delay * 0.01:.3g} s (theory +")
    assert out[1].startswith("FAIL  clog_strict  alarm +")
    assert out[2] == (f"      expect.detect_within FAILED: measured detection delay {delay} "
                      f"samples ({delay * 0.01:.4g} s); expected at most 5 samples")
    assert out[3].startswith("1 passed, 1 failed (2 scenario(s), ")
    assert len(out) == 5 and out[4].startswith("outputs in ")


def test_all_pass_exit_0(suite: Suite, tmp_path: Path,
                         capsys: pytest.CaptureFixture[str]) -> None:
    status, out, err = cli(capsys, tmp_path / "out", str(suite.dir / "bias.yaml"),
                           str(suite.dir / "clog.yaml"), str(suite.dir / "nofault.yaml"),
                           "--jobs", "1", cache=suite.cache)
    assert status == 0 and err == []
    assert [line.split()[:2] for line in out[:3]] == [["PASS", "bias"], ["PASS", "clog"],
                                                      ["PASS", "nofault"]]
    assert "no fault, no alarm" in out[2]
    assert out[3].startswith("3 passed, 0 failed (3 scenario(s)")


def test_summary_json_and_junit(suite: Suite, tmp_path: Path,
                                capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "out"
    status, lines, _ = cli(capsys, out, str(suite.dir), "--jobs", "1", "--json",
                           str(tmp_path / "s.json"), "--junit", str(tmp_path / "j.xml"),
                           cache=suite.cache)
    assert status == 1
    assert f"wrote {tmp_path / 'j.xml'}" in lines and f"wrote {tmp_path / 's.json'}" in lines
    summary = json.loads((tmp_path / "s.json").read_text())
    assert summary == json.loads((out / "summary.json").read_text())
    assert (summary["passed"], summary["n_runs"], summary["n_failed"]) == (False, 4, 1)
    assert [r["name"] for r in summary["runs"]] == ORDER
    strict = summary["runs"][ORDER.index("clog_strict")]
    assert [c["name"] for c in strict["checks"]] == [
        "expect.alarm", "expect.no_alarm_before", "expect.detect_within",
        "expect.slope_ratio", "expect.isolated", "expect.h0_max_below",
        "expect.theta_hat.clog"]
    assert [c["name"] for c in strict["checks"] if not c["passed"]] == ["expect.detect_within"]
    nofault = summary["runs"][ORDER.index("nofault")]
    assert [c["name"] for c in nofault["checks"]] == [
        "expect.alarm", "expect.isolated", "expect.h0_max_below", "expect.channel_mean[0]"]
    for run in summary["runs"]:
        assert run["cached"] == dict.fromkeys(("data", "baseline", "model", "measurement"),
                                              True)
        assert set(run["outputs"]) == {"summary", "model", "data", "scores"}
        assert all(Path(p).is_file() for p in run["outputs"].values())
    # outputs: each run's data, scores and model are readable; scores carry W_U
    ds = read_dataset(out / "clog" / "scores.parquet")
    assert "W_U" in ds.channels and ds.n_samples == 30000
    assert read_dataset(out / "clog" / "data.parquet").n_samples == 30000

    root = ET.parse(tmp_path / "j.xml").getroot()
    assert root.tag == "testsuites"
    assert (root.get("tests"), root.get("failures")) == ("4", "1")
    (ts,) = list(root)
    assert ts.tag == "testsuite" and ts.get("tests") == "4"
    cases = ts.findall("testcase")
    assert [c.get("name") for c in cases] == ORDER
    assert [c.get("classname") for c in cases] == ORDER  # the file stems
    failed = {c.get("name"): c.find("failure") for c in cases}
    assert [n for n, f in failed.items() if f is not None] == ["clog_strict"]
    message = failed["clog_strict"].get("message")
    delay = strict["measurement"]["alarm"]["delay_samples"]
    assert message == (f"expect.detect_within FAILED: measured detection delay {delay} samples "
                       f"({delay * 0.01:.4g} s); expected at most 5 samples")
    assert failed["clog_strict"].text == message


def test_warm_rerun_reports_cached_steps(suite: Suite, tmp_path: Path,
                                         capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "out"
    args = (str(suite.dir / "clog.yaml"), "--jobs", "1", "--json", str(tmp_path / "s.json"))
    # the fixture ran it cold (test_cold_run_shares_steps_through_the_cache)
    assert cli(capsys, out, *args, cache=suite.cache)[0] == 0
    first = json.loads((tmp_path / "s.json").read_text())["runs"][0]
    assert first["cached"] == dict.fromkeys(("data", "baseline", "model", "measurement"), True)
    stamps = {k: os.stat(first["outputs"][k]).st_mtime_ns for k in ("data", "scores")}
    assert main(["run", *args, "--out", str(out)]) == 0
    capsys.readouterr()
    second = json.loads((tmp_path / "s.json").read_text())["runs"][0]
    assert second["cached"] == first["cached"]
    assert without(second, {"elapsed"}) == without(first, {"elapsed"})
    # the data and scores of an unchanged run are not written again
    assert {k: os.stat(second["outputs"][k]).st_mtime_ns for k in stamps} == stamps
    # and the measurement is the cold run's, through the JSON round trip
    assert second["measurement"] == json.loads(json.dumps(suite.result("clog").measurement))


@pytest.mark.parametrize("args, names, status", [
    (["-k", "strict"], ["clog_strict"], 1),
    (["-k", "clog"], ["clog", "clog_strict"], 1),
    (["-k", "*o*t"], ["clog_strict", "nofault"], 1),
    (["--tags", "ci"], ["bias", "clog", "nofault"], 0),
    (["--tags", "ci,clog"], ["clog"], 0),
    (["-k", "clog", "--tags", "strict"], ["clog_strict"], 1),
], ids=["substring", "two", "glob", "tag", "two-tags", "both"])
def test_selection(suite: Suite, tmp_path: Path, capsys: pytest.CaptureFixture[str],
                   args: list[str], names: list[str], status: int) -> None:
    got, _, _ = cli(capsys, tmp_path / "out", str(suite.dir), *args, "--jobs", "1", "--json",
                    str(tmp_path / "s.json"), cache=suite.cache)
    assert got == status
    summary = json.loads((tmp_path / "s.json").read_text())
    assert [r["name"] for r in summary["runs"]] == names
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == \
        sorted([*names, "cache", "summary.json"])


def test_file_modes_are_the_usual_ones(suite: Suite, tmp_path: Path,
                                       capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "out"
    cli(capsys, out, str(suite.dir / "clog.yaml"), "--jobs", "1", "--json",
        str(tmp_path / "s.json"), "--junit", str(tmp_path / "j.xml"), cache=suite.cache)
    mask = os.umask(0)
    os.umask(mask)
    files = [out / "summary.json", out / "clog" / "summary.json", out / "clog" / "model.json",
             out / "clog" / "data.parquet", tmp_path / "s.json", tmp_path / "j.xml",
             *suite.cache.rglob("*.*")]
    assert {p.name: stat.S_IMODE(p.stat().st_mode) for p in files} == \
        {p.name: 0o666 & ~mask for p in files}


# ------------------------------------------------------------------- jobs
def test_jobs_1_and_2_give_the_same_summary(suite: Suite, tmp_path: Path,
                                            monkeypatch: pytest.MonkeyPatch,
                                            capsys: pytest.CaptureFixture[str]) -> None:
    # both start from the same datasets and model, so every run computes its measurement
    # (in this process, then in two pool processes) and the cached flags are the same; not
    # clog_strict, whose measurement is clog's: in parallel both may compute it
    names = ["bias", "clog", "nofault"]
    temp = tmp_path / "temp"  # where the workers extract their FMUs
    temp.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(temp))
    summaries = []
    for jobs in ("1", "2"):
        out = tmp_path / f"out{jobs}"
        for kind in ("datasets", "models"):
            shutil.copytree(suite.cache / kind, out / "cache" / kind)
        status, lines, err = cli(capsys, out, str(suite.dir), "--tags", "ci", "--jobs", jobs,
                                 "--json", str(tmp_path / f"s{jobs}.json"))
        assert status == 0 and err == []
        assert [line.split()[1] for line in lines[:3]] == names  # in the input order
        assert list(temp.iterdir()) == []  # every worker closed its FMUs
        text = (tmp_path / f"s{jobs}.json").read_text().replace(str(out), "OUT")
        summaries.append(without(json.loads(text), {"elapsed"}))
    one, two = summaries
    assert [r["name"] for r in one["runs"]] == names
    assert [r["cached"] for r in one["runs"]] == \
        [{"data": True, "baseline": True, "model": True, "measurement": False}] * 3
    assert one == two


@pytest.mark.slow
def test_jobs_1_and_2_from_nothing(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                   capsys: pytest.CaptureFixture[str]) -> None:
    # distinct seeds share no step, so even the cached flags cannot depend on the schedule;
    # --no-cache computes everything in a temporary cache that is removed afterwards
    write(tmp_path / "s", {"sweep.yaml": CLOG.replace("name: clog", "name: sw")
                           + "sweep:\n  seed: [21, 22]\n"})
    temp = tmp_path / "temp"
    temp.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(temp))
    summaries = []
    for jobs in ("1", "2"):
        status, _, err = cli(capsys, tmp_path / "out", str(tmp_path / "s"), "--jobs", jobs,
                             "--no-cache", "--json", str(tmp_path / f"s{jobs}.json"))
        assert status in (0, 1) and err == []
        assert list(temp.iterdir()) == [] and not (tmp_path / "out" / "cache").exists()
        summaries.append(without(json.loads((tmp_path / f"s{jobs}.json").read_text()),
                                 {"elapsed"}))
    one, two = summaries
    assert [r["name"] for r in one["runs"]] == ["sw[seed=21]", "sw[seed=22]"]
    assert all(not any(r["cached"].values()) for r in one["runs"])
    assert one == two


def test_worker_errors_survive_the_way_back(monkeypatch: pytest.MonkeyPatch) -> None:
    class Failing:
        def __init__(self, exc: Exception) -> None:
            self.exc = exc

        def execute(self, run: object) -> None:
            raise self.exc

    monkeypatch.setattr(runner_module, "load_runs", lambda source: [None])
    fmi = FmiStatusError("fmi2DoStep", 3, 1.5, "engine")
    scen = ScenarioError("bad", path="a.yaml", line=3, field="monitor.faults")
    class Unpicklable(BenchError):  # a local class: pickle cannot find it on the way back
        def __init__(self, a: str, b: str) -> None:
            super().__init__(f"{a} {b}")

    odd = Unpicklable("no", "way")
    for exc, kind in ((fmi, FmiStatusError), (scen, ScenarioError), (KeyError("x"), KeyError),
                      (odd, BenchError)):
        monkeypatch.setattr(runner_module, "_WORKER", Failing(exc))
        with pytest.raises(Exception) as info:
            runner_module._execute_in_worker("a.yaml", 0)
        assert info.value.__context__ is None  # nothing chained for a pickler to choke on
        back = pickle.loads(pickle.dumps(info.value))
        assert type(back) is kind and str(back) == str(exc)


# ------------------------------------------------------------------ cache
def test_two_processes_share_one_cache(suite: Suite, tmp_path: Path) -> None:
    import bench
    import identification
    import monitoring

    # both start at once from the simulated data (the test's budget): each identifies,
    # monitors and writes the same model, measurement and outputs as the other
    write(tmp_path / "s", {"clog.yaml": CLOG})
    shutil.copytree(suite.cache / "datasets", tmp_path / "out" / "cache" / "datasets")
    # the child processes import the packages this process tests
    roots = dict.fromkeys(str(Path(m.__file__).resolve().parents[1]) for m in
                          (bench, identification, monitoring))
    path = os.pathsep.join([*roots, os.environ.get("PYTHONPATH", "")])
    env = {**os.environ, "PYTHONPATH": path, "OMP_NUM_THREADS": "1"}
    out = tmp_path / "out"
    code = ("import sys; from bench.cli import main; "
            f"sys.exit(main(['run', {str(tmp_path / 's')!r}, '--out', {str(out)!r}, "
            "'--jobs', '1', '--json', sys.argv[1]]))")
    procs = [subprocess.Popen([sys.executable, "-c", code, str(tmp_path / f"s{i}.json")],
                              env=env, cwd=tmp_path, stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True) for i in (1, 2)]
    results = [p.communicate(timeout=300) for p in procs]
    for p, (stdout, stderr) in zip(procs, results):
        assert p.returncode == 0, stderr
        assert stdout.startswith("PASS  clog")
    runs = [json.loads((tmp_path / f"s{i}.json").read_text())["runs"][0] for i in (1, 2)]
    assert check_cache_entries(out / "cache") == 3 + 1 + 1  # datasets, model, measurement
    assert [r["cached"]["model"] for r in runs] != [True, True]  # one of them identified it
    assert leftovers(out) == []
    assert runs[0]["measurement"] == runs[1]["measurement"]
    assert json.loads((out / "clog" / "summary.json").read_text())["measurement"] == \
        runs[0]["measurement"]
    assert read_dataset(out / "clog" / "data.parquet").n_samples == 30000


def test_damaged_entries_are_made_again(suite: Suite, tmp_path: Path) -> None:
    cache = tmp_path / "cache"
    shutil.copytree(suite.cache, cache)
    damaged = {}
    for p in cache.rglob("*.*"):
        text = p.read_bytes()
        damaged[p] = text[:len(text) // 3]  # what a crash without atomic writes would leave
        p.write_bytes(damaged[p])
    (clog,) = load_runs(suite.dir / "clog.yaml")
    res = run_suite([clog], out_dir=tmp_path / "out", cache_dir=cache, jobs=1)
    (run,) = res.runs
    assert run.cached == dict.fromkeys(("data", "baseline", "model", "measurement"), False)
    assert run.passed
    assert run.measurement == suite.result("clog").measurement
    # the clog's data, twin, model and measurement made again; the other three left alone
    untouched = [p for p, text in damaged.items() if p.read_bytes() == text]
    assert len(untouched) == 3
    for p in untouched:
        p.unlink()
    assert check_cache_entries(cache) == 4


# ------------------------------------------------------------- baselines
@pytest.fixture(scope="module")
def narrow_model(suite: Suite, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A model identified without TPS, VIgnition and SA (a model file for ``baseline``)."""
    root = tmp_path_factory.mktemp("narrow")
    write(root, {"narrow.yaml": CLOG.replace("name: clog", "name: narrow")
                 + "identify: {inputs: 'fpw,maf,map,rpm'}\n"})
    (run,) = load_runs(root / "narrow.yaml")
    (res,) = run_suite([run], out_dir=root / "out", cache_dir=suite.cache, jobs=1).runs
    return Path(res.outputs["model"])


def test_baseline_model_file(suite: Suite, narrow_model: Path, tmp_path: Path) -> None:
    shutil.copy(narrow_model, tmp_path / "narrow.json")
    write(tmp_path, {"m.yaml": CLOG.replace("name: clog", "name: from_file")
                     + "baseline: {model: narrow.json}\n"})
    (run,) = load_runs(tmp_path / "m.yaml")
    (res,) = run_suite([run], out_dir=tmp_path / "out", cache_dir=suite.cache, jobs=1).runs
    assert res.cached == {"data": True, "baseline": True, "model": True, "measurement": False}
    assert res.measurement != suite.result("clog").measurement  # another model
    assert res.measurement["alarm"]["detected"]


def test_baseline_scenario_is_the_twin(suite: Suite, tmp_path: Path) -> None:
    # a fault-free scenario with the clog's seed and simulation: the same data, model and
    # measurement as the NoFault twin, all from the cache
    write(tmp_path, {"nominal.yaml": f"name: nominal\n{SHORT}faults: []\n",
                     "b.yaml": CLOG.replace("name: clog", "name: vs_nominal")
                     + "baseline: {scenario: nominal.yaml}\n"})
    (run,) = load_runs(tmp_path / "b.yaml")
    (res,) = run_suite([run], out_dir=tmp_path / "out", cache_dir=suite.cache, jobs=1).runs
    assert res.cached == dict.fromkeys(("data", "baseline", "model", "measurement"), True)
    assert res.measurement == suite.result("clog").measurement


@pytest.mark.parametrize("jobs", ["1", "2"])
def test_monitor_fault_on_a_channel_the_model_lacks(suite: Suite, narrow_model: Path,
                                                    tmp_path: Path, jobs: str,
                                                    capsys: pytest.CaptureFixture[str]) -> None:
    # found when the model file is read: exit 2, one line naming the file, line and field,
    # nothing under --out but complete cache entries, no temporary file; from a pool process
    # too (two such files, the first in the input order reported)
    shutil.copy(narrow_model, tmp_path / "narrow.json")
    text = (CLOG.replace("name: clog", "name: uses_model") + "baseline: {model: narrow.json}\n"
            ).replace("monitor:\n", "monitor:\n  faults:\n"
                      "    - {name: clog, kind: input_gain, channel: fpw}\n"
                      "    - {name: throttle, kind: input_gain, channel: TPS}\n")
    text = text.replace("  isolated: [clog]\n", "")
    write(tmp_path, {"uses_model.yaml": text})
    files = [str(tmp_path / "uses_model.yaml")]
    if jobs == "2":
        write(tmp_path, {"uses_model_too.yaml": text.replace("name: uses_model",
                                                             "name: uses_model_too")})
        files.append(str(tmp_path / "uses_model_too.yaml"))
    out = tmp_path / "out"
    status, lines, err = cli(capsys, out, *files, "--jobs", jobs, "--junit",
                             str(tmp_path / "j.xml"))
    assert status == 2 and lines == []
    line = next(i + 1 for i, t in enumerate(text.splitlines()) if "channel: TPS" in t)
    assert err == [f"enginebench: error: {tmp_path / 'uses_model.yaml'}:{line}: field "
                   "'monitor.faults[1].channel': fault 'throttle' (input_gain) acts on input "
                   "'TPS', which the baseline model lacks; its inputs are "
                   "['fpw', 'maf', 'map', 'rpm']"]
    # the model is checked before any data is read or simulated: no run directory, no summary,
    # nothing in the cache
    assert sorted(p.name for p in out.iterdir()) in ([], ["cache"])
    assert not (tmp_path / "j.xml").exists()
    if (out / "cache").exists():
        assert check_cache_entries(out / "cache") == 0
    assert leftovers(out) == []


def test_progress_reaches_every_simulation(tmp_path, monkeypatch):
    """--progress asks the bench for its progress display (bar or plain lines) on each run."""
    from bench.cosim import Bench

    seen: list = []
    original = Bench.run

    def spy(self, scenario, **kw):
        seen.append(kw.get("progress"))
        return original(self, scenario, **kw)

    monkeypatch.setattr(Bench, "run", spy)
    scen = tmp_path / "clog.yaml"
    scen.write_text(CLOG, encoding="utf-8")
    assert main(["run", str(scen), "--jobs", "1", "--no-cache", "--progress",
                 "--out", str(tmp_path / "out")]) == 0
    assert seen == [True, True]  # the scenario and its NoFault twin


def test_junit_and_json_inside_an_out_directory_not_made_yet(suite: Suite, tmp_path: Path,
                                                           capsys: pytest.CaptureFixture[str]
                                                           ) -> None:
    """`.ci/run`'s form: --junit and --json under an --out that the run itself creates."""
    out = tmp_path / "new" / "out"
    status = main(["run", str(suite.dir / "nofault.yaml"), "--jobs", "1", "--out", str(out),
                   "--junit", str(out / "reports" / "j.xml"), "--json", str(out / "s.json")])
    capsys.readouterr()
    assert status == 0
    ET.parse(out / "reports" / "j.xml")
    assert json.loads((out / "s.json").read_text())["passed"]


def test_other_statistics_order_and_delays_are_judged(suite: Suite, tmp_path: Path,
                                                      capsys: pytest.CaptureFixture[str]) -> None:
    """`expect.statistic` moves the alarm checks to the GLR; `order` and `delays` judge the
    baseline's identification (the paper's Fig. 1), with the measured numbers in the message."""
    clog = suite.result("clog").measurement
    order = clog["identification"]["order"]
    fpw = clog["identification"]["delays"]["fpw"]
    base = (suite.dir / "clog.yaml").read_text()
    glr = base.replace("name: clog", "name: glr").replace(
        "  threshold: {h0_max_factor: 2.0}", "  glr_window: 500\n  threshold: {h0_max_factor: 2.0}")
    glr = glr.split("expect:")[0] + (
        "expect:\n  statistic: glr\n  alarm: true\n  no_alarm_before: onset\n"
        "  detect_within: {seconds: 2}\n"
        f"  order: [{order}, {order}]\n  delays: {{fpw: [{fpw}, {fpw}]}}\n")
    wrong = glr.replace("name: glr", "name: glr_wrong").replace(
        f"  order: [{order}, {order}]", f"  order: [{order + 1}, {order + 5}]")
    write(tmp_path, {"glr.yaml": glr, "glr_wrong.yaml": wrong})
    status, out, _ = cli(capsys, tmp_path / "out", str(tmp_path / "glr.yaml"),
                         str(tmp_path / "glr_wrong.yaml"), "--jobs", "1", cache=suite.cache)
    assert status == 1
    assert out[0].startswith("PASS  glr ") and out[1].startswith("FAIL  glr_wrong ")
    assert out[2] == (f"      expect.order FAILED: measured state order {order} (aic); expected "
                      f"in [{order + 1}, {order + 5}]")
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    m = summary["runs"][0]["measurement"]
    assert m["alarms"]["glr"]["detected"] and m["alarms"]["glr"]["delay_samples"] is not None
    assert m["alarms"]["cumulative"] == m["alarm"]


@pytest.mark.parametrize("expect, words", [
    ("statistic: window\n  alarm: true", "the window statistic is not computed: give monitor.window"),
    ("statistic: glr\n  detect_within: {theory_factor: 2}", "theory_factor is the cumulative"),
    ("delays: {tps: [1, 2]}", "unknown input(s) ['tps']"),
])
def test_inapplicable_statistic_and_delays_are_input_errors(tmp_path: Path, expect: str,
                                                            words: str,
                                                            capsys: pytest.CaptureFixture[str]
                                                            ) -> None:
    text = (f"name: x\n{SHORT}faults:\n  - {{kind: injector_clog, gamma: 0.7, onset: 200}}\n"
            f"monitor:\n  glr_window: 50\nexpect:\n  {expect}\n")
    write(tmp_path, {"x.yaml": text})
    assert main(["run", str(tmp_path / "x.yaml"), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and words in err and "x.yaml:" in err, err
    assert not (tmp_path / "out").exists()
