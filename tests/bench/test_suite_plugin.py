"""The pytest plugin (bench/suite/pytest_plugin.py): scenario files as pytest items.

Each test runs an inner pytest on scenario files written to a ``pytester`` directory.  The
scenarios are short (250 s of the identification profile at 10 ms, about 1 s to simulate) and
share one simulation (seed 3, clog gamma = 0.7 at 150 s), and every inner run uses one output
directory for the module (``--scenario-out``), so the cache computes each dataset and model
once: the module takes a few seconds after the first scenario.
"""

from __future__ import annotations

import json
import os
import tomllib
from importlib.metadata import entry_points
from pathlib import Path

import pytest

# Imported here because pytester's in-process runs drop the modules that they import: the
# scenario machinery is then imported once for the module, not once per inner run.
import bench.cli  # noqa: F401
import bench.suite.checks  # noqa: F401
import bench.suite.runner  # noqa: F401

pytest_plugins = ["pytester"]

ROOT = Path(__file__).resolve().parents[2]
# The entry point is active once the package is installed (`pip install -e .`); otherwise the
# inner runs load the plugin by name, so these tests do not depend on the install.
_INSTALLED = any(ep.value == "bench.suite.pytest_plugin"
                 for ep in entry_points(group="pytest11", name="enginebench"))
PLUGIN = () if _INSTALLED else ("-p", "bench.suite.pytest_plugin")
# Hypothesis's plugin imports hypothesis at each inner session's end (1.5 s): not needed here.
PLUGIN += ("-p", "no:hypothesispytest")
# pytester points HOME at its own directory: keep the compiled C kernels' cache where it was.
_KERNEL_CACHE = os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache")

_PROFILE = ("{kind: identification, idle_time: 30, rpm_grid: [1200, 2500], map_grid: [40, 70], "
            "block_time: 50, tipins: 2}")


def scenario(name: str, expect: str = "{alarm: true, no_alarm_before: onset}", *,
             tags: str = "[]", extra: str = "") -> str:
    """A short scenario: an injector clog gamma = 0.7 at 150 s of 250 s, threshold 2 x H0 max."""
    return (f"name: {name}\n"
            "seed: 3\n"
            "sample_time: 0.01\n"
            "samples: 25000\n"
            f"profile: {_PROFILE}\n"
            "faults:\n"
            "  - {kind: injector_clog, gamma: 0.7, onset: 150, ramp: 0}\n"
            "monitor: {threshold: {h0_max_factor: 2}}\n"
            f"expect: {expect}\n"
            f"tags: {tags}\n" + extra)


@pytest.fixture(scope="module")
def out_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One ``--scenario-out`` for the module: the cache is shared by every inner run."""
    return tmp_path_factory.mktemp("scenario-out")


@pytest.fixture
def pt(pytester: pytest.Pytester, monkeypatch: pytest.MonkeyPatch) -> pytest.Pytester:
    """A pytester directory laid out as this project: ``tests/`` as testpaths, strict markers."""
    monkeypatch.setenv("XDG_CACHE_HOME", _KERNEL_CACHE)
    pytester.makeini("[pytest]\ntestpaths = tests\naddopts = --strict-markers --strict-config\n")
    pytester.mkdir("tests")
    pytester.mkdir("scenarios")
    return pytester


def run(pt: pytest.Pytester, out_dir: Path, *args: str) -> pytest.RunResult:
    return pt.runpytest(*PLUGIN, "-ra", "--scenario-out", str(out_dir), *args)


def test_entry_point_is_declared() -> None:
    meta = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    assert meta["project"]["entry-points"]["pytest11"] == {
        "enginebench": "bench.suite.pytest_plugin"}


def test_default_run_and_unit_test_dirs_collect_no_yaml(pt: pytest.Pytester,
                                                         out_dir: Path) -> None:
    # a YAML fixture among the unit tests and a broken scenario beside them: neither is touched
    (pt.path / "tests" / "test_unit.py").write_text("def test_unit():\n    assert True\n")
    (pt.path / "tests" / "fixture.yaml").write_text("not: a scenario\n")
    (pt.path / "scenarios" / "broken.yaml").write_text("name: broken\nbogus: 1\n")
    own_out = pt.path / "never-written"
    for args in ((), ("tests",)):
        res = pt.runpytest(*PLUGIN, "--scenario-out", str(own_out), *args)
        res.assert_outcomes(passed=1)
    assert not own_out.exists()
    # a YAML file named on the command line is a scenario wherever it lies
    res = pt.runpytest(*PLUGIN, "--scenario-out", str(own_out), "tests/fixture.yaml")
    assert res.ret == pytest.ExitCode.INTERRUPTED
    res.stdout.fnmatch_lines(["tests/fixture.yaml:1: field 'not': unknown key 'not'*"])


def test_directory_gives_one_item_per_sweep_point(pt: pytest.Pytester, out_dir: Path) -> None:
    (pt.path / "scenarios" / "clog.yaml").write_text(scenario("clog", tags="[ci]"))
    (pt.path / "scenarios" / "clog_sweep.yaml").write_text(scenario(
        "clog_sweep", "{alarm: true}", extra='sweep: {"faults[0].gamma": [0.7, 0.5]}\n'))
    res = pt.runpytest_subprocess(*PLUGIN, "-v", "--scenario-out", str(out_dir), "scenarios")
    res.assert_outcomes(passed=3)
    res.stdout.fnmatch_lines(["*scenarios/clog.yaml::clog PASSED*",
                              "*scenarios/clog_sweep.yaml::clog_sweep?gamma=0.7? PASSED*",
                              "*scenarios/clog_sweep.yaml::clog_sweep?gamma=0.5? PASSED*"])
    if _INSTALLED:
        res.stdout.fnmatch_lines(["plugins:*enginebench*"])
    # the outputs and the suite summary of enginebench run, in the same place
    summary = json.loads((out_dir / "summary.json").read_text())
    assert [r["name"] for r in summary["runs"]] == [
        "clog", "clog_sweep[gamma=0.7]", "clog_sweep[gamma=0.5]"]
    assert (out_dir / "clog_sweep_gamma-0.5" / "summary.json").is_file()
    assert (out_dir / "cache").is_dir()
    # a node id picks one sweep point
    res = run(pt, out_dir, "scenarios/clog_sweep.yaml::clog_sweep[gamma=0.5]")
    res.assert_outcomes(passed=1)


def test_cache_is_shared_with_enginebench_run(pt: pytest.Pytester, out_dir: Path) -> None:
    from bench.cli import main

    path = pt.path / "scenarios" / "clog.yaml"
    path.write_text(scenario("clog_cli"))
    run(pt, out_dir, "scenarios").assert_outcomes(passed=1)
    assert main(["run", str(path), "--out", str(out_dir), "--jobs", "1"]) == 0
    cached = json.loads((out_dir / "summary.json").read_text())["runs"][0]["cached"]
    assert cached == {"data": True, "baseline": True, "model": True, "measurement": True}


def test_failure_shows_measured_vs_expected_without_traceback(pt: pytest.Pytester,
                                                              out_dir: Path) -> None:
    (pt.path / "scenarios" / "late.yaml").write_text(
        scenario("late", "{alarm: true, detect_within: {samples: 0}}"))
    res = run(pt, out_dir, "scenarios")
    res.assert_outcomes(failed=1)
    res.stdout.fnmatch_lines([
        "*_ scenario late _*",
        "expect.detect_within FAILED: measured detection delay * samples (* s); "
        "expected at most 0 samples",
        "1 of 2 check(s) failed; FAIL  late  alarm +*",
        "FAILED scenarios/late.yaml::late - expect.detect_within FAILED: measured*"])
    text = res.stdout.str()
    assert "Traceback" not in text and "runtest" not in text and "ScenarioFailure" not in text
    assert "expect.alarm" not in text  # the check that held is not shown


def test_bench_error_fails_the_item_on_one_line(pt: pytest.Pytester, out_dir: Path,
                                                monkeypatch: pytest.MonkeyPatch) -> None:
    # an error the bench finds only when it runs (data that cannot be identified, say); the
    # inner run is in this process, so the worker can be made to raise one
    from bench.suite.runner import Worker

    execute = Worker.execute

    def failing(self: Worker, run: object) -> object:
        if run.name == "unidentifiable":
            raise run.error("the baseline's data do not vary: nothing to identify", "identify")
        return execute(self, run)

    monkeypatch.setattr(Worker, "execute", failing)
    (pt.path / "scenarios" / "clog.yaml").write_text(scenario("clog"))
    (pt.path / "scenarios" / "unidentifiable.yaml").write_text(
        scenario("unidentifiable", extra="identify: {max_order: 5}\n"))
    res = run(pt, out_dir, "scenarios")
    res.assert_outcomes(failed=1, passed=1)  # the other scenario still runs
    res.stdout.fnmatch_lines(["ScenarioError: scenarios/unidentifiable.yaml:11: field "
                              "'identify': the baseline's data do not vary: nothing to identify",
                              "FAILED scenarios/unidentifiable.yaml::unidentifiable - "
                              "ScenarioError: *"])
    assert "Traceback" not in res.stdout.str() and "def failing" not in res.stdout.str()


def test_tags_are_markers_for_m(pt: pytest.Pytester, out_dir: Path) -> None:
    (pt.path / "scenarios" / "clog.yaml").write_text(scenario("clog", tags="[ci, clog]"))
    (pt.path / "scenarios" / "other.yaml").write_text(scenario("other", tags="[nightly]"))
    (pt.path / "tests" / "test_unit.py").write_text("def test_unit():\n    assert True\n")
    # --scenarios with no path named: the scenarios only, instead of testpaths
    res = run(pt, out_dir, "--scenarios", "scenarios", "-m", "ci")
    res.assert_outcomes(passed=1, deselected=1)
    res.stdout.no_fnmatch_line("*test_unit*")
    res = run(pt, out_dir, "--scenarios", "scenarios", "--collect-only", "-q", "-m",
              "nightly or clog")
    res.stdout.fnmatch_lines(["scenarios/clog.yaml::clog", "scenarios/other.yaml::other"])
    # with a path named, --scenarios adds to it
    res = run(pt, out_dir, "tests", "--scenarios", "scenarios", "--collect-only", "-q")
    res.stdout.fnmatch_lines(["tests/test_unit.py::test_unit", "scenarios/clog.yaml::clog",
                              "scenarios/other.yaml::other"], consecutive=True)


@pytest.mark.parametrize(("text", "message"), [
    (scenario("bad", extra="bogus: 3\n"),
     "bad.yaml:11: field 'bogus': unknown key 'bogus' in the top level*"),
    ("name: nofault\nseed: 1\nsample_time: 0.01\nduration: 30\n"
     "profile: {kind: constant, operating_point: {rpm: 2000, TPS: 12}}\n"
     "expect: {detect_within: {seconds: 1}}\n",
     "bad.yaml:6: field 'expect.detect_within': needs a fault with an onset*"),
    (scenario("bad", tags="[ci, xfail]"),
     "bad.yaml:10: field 'tags': tag 'xfail' is a pytest marker that changes how a test runs*"),
    (scenario("bad", extra='sweep: {"faults[3].gamma": [0.5]}\n'),
     "bad.yaml:11: field 'sweep.faults?3?.gamma': no item ?3? in faults (1 item(s)) to sweep"),
], ids=["unknown key", "inapplicable check", "reserved tag", "bad sweep"])
def test_bad_scenario_is_a_one_line_collection_error(pt: pytest.Pytester, out_dir: Path,
                                                     text: str, message: str) -> None:
    (pt.path / "scenarios" / "bad.yaml").write_text(text)
    (pt.path / "scenarios" / "good.yaml").write_text(scenario("good"))
    res = run(pt, out_dir, "scenarios")
    assert res.ret == pytest.ExitCode.INTERRUPTED
    res.assert_outcomes(errors=1)  # nothing ran
    res.stdout.fnmatch_lines(["*ERROR collecting scenarios/bad.yaml*", f"scenarios/{message}"])
    assert "Traceback" not in res.stdout.str()


def test_same_name_in_two_files_stops_before_running(pt: pytest.Pytester,
                                                     out_dir: Path) -> None:
    (pt.path / "scenarios" / "a.yaml").write_text(scenario("twin"))
    (pt.path / "scenarios" / "b.yaml").write_text(scenario("twin"))
    res = run(pt, out_dir, "scenarios")
    assert res.ret == pytest.ExitCode.USAGE_ERROR
    res.stderr.fnmatch_lines(["ERROR: two scenarios have the same name 'twin'*"])
