"""The scenario suite's loader and its input errors (:mod:`bench.suite.load`, the schema of
:mod:`bench.suite.spec`, :func:`bench.suite.checks.check_applicable`, ``enginebench run``).

Nothing here simulates: every input error is found before anything runs, so each case goes
through ``main(["run", ...])`` and must give exit status 2, one line ``enginebench: error:
FILE:LINE: field 'FIELD': ...`` naming the file the offending key came from, and no output.
Line numbers are looked up in the YAML text the test wrote (:func:`line_of`), not typed in.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from bench.cli import main
from bench.scenario import NAME_PATTERN
from bench.suite.checks import check_applicable
from bench.suite.load import MAX_RUNS, discover, load_runs
from bench.suite.runner import select

from short_scenario import CLOG, SHORT  # nothing here simulates it

BASE = f"name: base\n{SHORT}{CLOG}monitor:\n  threshold: {{h0_max_factor: 2.0}}\n"
_ERROR = re.compile(r"^enginebench: error: (?P<file>.+?):(?P<line>\d+): "
                    r"field '(?P<field>[^']+)': (?P<message>.+)$")


def write(root: Path, files: dict[str, str]) -> None:
    for name, text in files.items():
        p = root / name
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(text, encoding="utf-8")


def line_of(text: str, needle: str, nth: int = 1) -> int:
    """The 1-based line of the ``nth`` line of ``text`` that contains ``needle``."""
    hits = [i + 1 for i, line in enumerate(text.splitlines()) if needle in line]
    assert len(hits) >= nth, f"{needle!r} not in the test's YAML"
    return hits[nth - 1]


def run_error(capsys: pytest.CaptureFixture[str], out: Path, *args: str) -> re.Match[str]:
    """``enginebench run ARGS --out OUT``: exit 2, one parsed error line, nothing written."""
    status = main(["run", *args, "--out", str(out), "--jobs", "1"])
    captured = capsys.readouterr()
    assert status == 2, captured
    lines = captured.err.splitlines()
    assert len(lines) == 1, captured.err
    assert captured.out == ""
    m = _ERROR.match(lines[0])
    assert m is not None, lines[0]
    assert not out.exists(), "an input error must write nothing"
    return m


def assert_at(m: re.Match[str], file: Path, line: int, field: str, *fragments: str) -> None:
    assert Path(m["file"]).resolve() == file.resolve(), m.string
    assert (int(m["line"]), m["field"]) == (line, field), m.string
    for fragment in fragments:
        assert fragment in m["message"], m.string


# ------------------------------------------------------------------ extends
def test_extends_merges_mappings_replaces_lists(tmp_path: Path) -> None:
    parent = (f"name: base\n{SHORT}{CLOG}identify: {{basis: linear, max_order: 12}}\n"
              "monitor:\n  threshold: {h0_max_factor: 2.0}\n  window: 100\n  robust: true\n"
              "tags: [ci, base]\n")
    write(tmp_path, {
        "common/base.yaml": parent,
        "suite/child.yaml": "extends: ../common/base.yaml\nname: child\n"
                            "faults:\n  - {kind: afr_sensor_bias, size: 0.5, onset: 150}\n"
                            "monitor: {window: 50}\nidentify: {max_order: 8}\ntags: [child]\n"})
    (run,) = load_runs(tmp_path / "suite/child.yaml")
    assert run.name == run.run_id == run.scenario.name == "child"
    # mappings merged key by key, the child winning
    assert run.monitor.window == 50
    assert run.monitor.robust is True
    assert run.monitor.threshold.h0_max_factor == 2.0
    assert (run.identify.basis, run.identify.max_order) == ("linear", 8)
    # lists replaced, not appended
    assert [f.kind for f in run.scenario.faults] == ["afr_sensor_bias"]
    assert run.scenario.faults[0].onset == 150.0
    assert run.tags == ("child",)
    # inherited scalars
    assert (run.scenario.seed, run.scenario.samples) == (3, 30000)
    # each key keeps the file it came from
    path, line = run.lines["monitor.threshold"]
    assert Path(path).resolve() == (tmp_path / "common/base.yaml").resolve()
    assert line == line_of(parent, "threshold:")
    err = run.error("bad", "monitor.threshold.h0_max_factor")
    assert (Path(err.path).resolve(), err.line) == ((tmp_path / "common/base.yaml").resolve(),
                                                    line_of(parent, "threshold:"))
    path, line = run.lines["monitor.window"]
    assert Path(path).resolve() == (tmp_path / "suite/child.yaml").resolve()


def test_extends_replaces_a_choice_whole(tmp_path: Path) -> None:
    # merging {h0_max_factor: 2} with {alpha: 0.05} would give two rules at once
    write(tmp_path, {
        "base.yaml": BASE + "expect:\n  alarm: true\n  detect_within: {seconds: 2}\n",
        "child.yaml": "extends: base.yaml\nname: child\nmonitor:\n  threshold: {alpha: 0.05}\n"
                      "expect:\n  detect_within: {samples: 50}\n",
        "other.yaml": "extends: base.yaml\nname: other\nsamples: 2000\n"
                      "profile: {kind: constant, operating_point: {rpm: 1500, TPS: 12}}\n"
                      "faults:\n  - {kind: injector_clog, gamma: 0.7, onset: 10}\n",
        "refine.yaml": "extends: base.yaml\nname: refine\nprofile: {idle_time: 40}\n"})
    (child,) = load_runs(tmp_path / "child.yaml")
    assert (child.monitor.threshold.alpha, child.monitor.threshold.h0_max_factor) == (0.05, None)
    assert (child.expect.detect_within.samples, child.expect.detect_within.seconds) == (50, None)
    assert child.expect.alarm is True  # the rest of expect is still merged
    (other,) = load_runs(tmp_path / "other.yaml")
    assert other.scenario.profile.kind == "constant"  # another kind: not merged with idle_time
    (refine,) = load_runs(tmp_path / "refine.yaml")
    assert (refine.scenario.profile.kind, refine.scenario.profile.idle_time) == \
        ("identification", 40.0)
    assert refine.scenario.profile.block_time == 50.0


@pytest.mark.parametrize("depth", [1, 2])
def test_error_in_inherited_key_names_the_parent(tmp_path: Path, depth: int,
                                                 capsys: pytest.CaptureFixture[str]) -> None:
    bad = BASE + "monitor:\n  window: 0\n"
    bad = bad.replace("monitor:\n  threshold: {h0_max_factor: 2.0}\n", "")
    files = {"lib/grand.yaml": bad}
    if depth == 2:
        files["lib/parent.yaml"] = "extends: grand.yaml\nname: parent\nseed: 4\n"
    top = "parent.yaml" if depth == 2 else "grand.yaml"
    files["child.yaml"] = f"name: child\nextends: lib/{top}\nexpect: {{alarm: true}}\n"
    write(tmp_path, files)
    m = run_error(capsys, tmp_path / "out", str(tmp_path / "child.yaml"))
    assert_at(m, tmp_path / "lib/grand.yaml", line_of(bad, "window: 0"), "monitor.window",
              "out of range")


def test_missing_extends_target(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    text = "name: m\nseed: 2\nextends: nothere.yaml\n"
    write(tmp_path, {"m.yaml": text})
    m = run_error(capsys, tmp_path / "out", str(tmp_path / "m.yaml"))
    assert_at(m, tmp_path / "m.yaml", 3, "extends", "no such file", "nothere.yaml")


@pytest.mark.parametrize("files, start, where", [
    ({"a.yaml": "extends: b.yaml\nname: a\n", "b.yaml": "name: b\nextends: a.yaml\n"},
     "a.yaml", ("b.yaml", 2)),
    ({"s.yaml": "name: s\nextends: ./s.yaml\n"}, "s.yaml", ("s.yaml", 2)),
], ids=["two-files", "itself"])
def test_extends_cycle(tmp_path: Path, files: dict, start: str, where: tuple,
                       capsys: pytest.CaptureFixture[str]) -> None:
    write(tmp_path, files)
    m = run_error(capsys, tmp_path / "out", str(tmp_path / start))
    assert_at(m, tmp_path / where[0], where[1], "extends", "cycle")


# -------------------------------------------------------------------- sweep
def test_sweep_is_the_cartesian_product_in_list_order(tmp_path: Path) -> None:
    text = (BASE + "tags: [ci]\nexpect: {alarm: true}\n"
            "sweep:\n  seed: [1, 2]\n  faults[0].gamma: [0.9, 0.5]\n"
            "  monitor.threshold.h0_max_factor: [3]\n")
    write(tmp_path, {"s.yaml": text})
    runs = load_runs(tmp_path / "s.yaml")
    assert [r.name for r in runs] == [
        "base[seed=1,gamma=0.9,h0_max_factor=3]", "base[seed=1,gamma=0.5,h0_max_factor=3]",
        "base[seed=2,gamma=0.9,h0_max_factor=3]", "base[seed=2,gamma=0.5,h0_max_factor=3]"]
    assert [(r.scenario.seed, r.scenario.faults[0].gamma) for r in runs] == [
        (1, 0.9), (1, 0.5), (2, 0.9), (2, 0.5)]
    assert all(r.monitor.threshold.h0_max_factor == 3.0 for r in runs)
    ids = [r.run_id for r in runs]
    assert len(set(ids)) == 4 and all(re.fullmatch(NAME_PATTERN, i) for i in ids)
    assert all(r.scenario.name == r.run_id for r in runs)
    assert all(r.tags == ("ci",) and r.expect.alarm is True for r in runs)
    # the untouched fields are the file's
    assert all(r.scenario.faults[0].onset == 200.0 for r in runs)


def test_sweep_labels_by_full_path_when_two_paths_end_alike(tmp_path: Path) -> None:
    text = (f"name: two\n{SHORT}faults:\n  - {{kind: injector_clog, gamma: 0.7, onset: 100}}\n"
            "  - {kind: afr_sensor_bias, size: 0.5, onset: 150}\n"
            "sweep:\n  faults[0].onset: [100, 120]\n  faults[1].onset: [150]\n")
    write(tmp_path, {"two.yaml": text})
    runs = load_runs(tmp_path / "two.yaml")
    assert [r.name for r in runs] == ["two[faults[0].onset=100,faults[1].onset=150]",
                                      "two[faults[0].onset=120,faults[1].onset=150]"]
    assert [r.scenario.faults[0].onset for r in runs] == [100.0, 120.0]


@pytest.mark.parametrize("sweep, needle, field, fragment", [
    ("  nosuch: [1, 2]\n", "nosuch", "nosuch", "unknown key 'nosuch'"),
    ("  monitor.threshold.nosuch: [1]\n", "nosuch", "monitor.threshold.nosuch",
     "unknown key 'nosuch'"),
    ("  faults[0].gammma: [0.5]\n", "gammma", "faults[0].gammma", "unknown key 'gammma'"),
    ("  faults[1].gamma: [0.5]\n", "faults[1]", "sweep.faults[1].gamma", "no item [1]"),
    ("  seed: []\n", "seed: []", "sweep.seed", "expands to nothing"),
    ("  seed: 3\n", "seed: 3", "sweep.seed", "expected a list"),
    ("  seed: [1, -1]\n", "seed: [1, -1]", "seed", "out of range"),
    ("  name: [a, b]\n", "name: [a", "sweep.name", "cannot sweep"),
    ("  seed.x: [1]\n", "seed.x", "sweep.seed.x", "not a mapping"),
    ("  faults[0]gamma: [1]\n", "faults[0]gamma", "sweep.faults[0]gamma", "field path"),
], ids=["unknown", "unknown-nested", "unknown-in-item", "no-item", "empty", "not-a-list",
        "bad-value", "name", "through-scalar", "bad-path"])
def test_sweep_errors(tmp_path: Path, sweep: str, needle: str, field: str, fragment: str,
                      capsys: pytest.CaptureFixture[str]) -> None:
    text = BASE + "sweep:\n" + sweep
    write(tmp_path, {"s.yaml": text})
    m = run_error(capsys, tmp_path / "out", str(tmp_path / "s.yaml"))
    assert_at(m, tmp_path / "s.yaml", line_of(text, needle, 1 + (needle == "seed: 3")),
              field, fragment)


def test_sweep_too_large(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    n = int(MAX_RUNS ** 0.5) + 1
    text = (BASE + f"sweep:\n  seed: {list(range(n))}\n"
            f"  faults[0].onset: {list(range(100, 100 + n))}\n")
    write(tmp_path, {"s.yaml": text})
    m = run_error(capsys, tmp_path / "out", str(tmp_path / "s.yaml"))
    assert_at(m, tmp_path / "s.yaml", line_of(text, "sweep:"), "sweep", f"at most {MAX_RUNS}")


# ------------------------------------------------------ the new sections
@pytest.mark.parametrize("section, needle, field", [
    ("baseline: {scenario: n.yaml, bogus: 1}\n", "bogus", "baseline.bogus"),
    ("identify: {basis: linear, bogus: 1}\n", "bogus", "identify.bogus"),
    ("monitor:\n  bogus: 1\n", "bogus", "monitor.bogus"),
    ("monitor:\n  threshold: {alpha: 0.01, bogus: 2}\n", "bogus", "monitor.threshold.bogus"),
    ("monitor:\n  faults:\n    - {name: c, kind: input_gain, channel: fpw, bogus: 1}\n",
     "bogus", "monitor.faults[0].bogus"),
    ("expect:\n  alarm: true\n  detect_quickly: 3\n", "detect_quickly",
     "expect.detect_quickly"),
    ("expect:\n  detect_within: {seconds: 3, bogus: 1}\n", "bogus",
     "expect.detect_within.bogus"),
    ("expect:\n  channel_mean:\n    - {channel: afr, between: [0, 10], range: [13, 16], "
     "bogus: 1}\n", "bogus", "expect.channel_mean[0].bogus"),
], ids=["baseline", "identify", "monitor", "threshold", "monitor-fault", "expect",
        "detect_within", "channel_mean"])
def test_unknown_key_in_each_new_section(tmp_path: Path, section: str, needle: str, field: str,
                                         capsys: pytest.CaptureFixture[str]) -> None:
    text = BASE.replace("monitor:\n  threshold: {h0_max_factor: 2.0}\n", "") + section
    write(tmp_path, {"u.yaml": text})
    m = run_error(capsys, tmp_path / "out", str(tmp_path / "u.yaml"))
    key = field.rpartition(".")[2]
    assert_at(m, tmp_path / "u.yaml", line_of(text, needle), field, f"unknown key '{key}'",
              "allowed keys")


@pytest.mark.parametrize("section, needle, field, fragment", [
    ("tags: {ci: 1}\n", "tags", "tags", "expected a list"),
    ("tags: [ci, -bad]\n", "tags", "tags[1]", "invalid value"),
    ("baseline: {scenario: a.yaml, model: m.json}\n", "baseline", "baseline.model",
     "give one of scenario, model"),
    ("baseline: {}\n", "baseline", "baseline.scenario", "give scenario"),
    ("monitor:\n  threshold: {alpha: 0.01, value: 3}\n", "threshold",
     "monitor.threshold.value", "give one of"),
    ("monitor:\n  glr_window: 5\n  glr_min_window: 9\n", "glr_min_window",
     "monitor.glr_min_window", "must be <="),
    ("monitor:\n  faults:\n    - {name: c, kind: input_gain, channel: fpw}\n"
     "    - {name: c, kind: output_bias, channel: afr}\n", "  faults:", "monitor.faults",
     "distinct"),
    ("monitor:\n  faults:\n    - {name: c, kind: gain, channel: fpw}\n", "kind: gain",
     "monitor.faults[0].kind", "invalid value"),
    ("identify: {inputs: 'fpw,afr'}\n", "identify", "identify.inputs", "both as output"),
    ("expect:\n  detect_within: {}\n", "detect_within", "expect.detect_within.samples",
     "give samples, seconds or theory_factor"),
    ("expect:\n  slope_ratio: [2, 1]\n", "slope_ratio", "expect.slope_ratio", "low <= high"),
    ("expect:\n  theta_hat: {clog: [1, 0.5]}\n", "clog: [1", "expect.theta_hat.clog",
     "low <= high"),
    ("expect:\n  no_alarm_before: soon\n", "no_alarm_before", "expect.no_alarm_before",
     "onset"),
], ids=["tags-mapping", "tag-pattern", "two-baselines", "no-baseline", "two-rules",
        "glr-windows", "same-fault-names", "fault-kind", "output-as-input", "detect-empty",
        "slope-order", "theta-order", "no-alarm-text"])
def test_invalid_values_in_new_sections(tmp_path: Path, section: str, needle: str, field: str,
                                        fragment: str,
                                        capsys: pytest.CaptureFixture[str]) -> None:
    text = BASE.replace("monitor:\n  threshold: {h0_max_factor: 2.0}\n", "") + section
    write(tmp_path, {"v.yaml": text})
    m = run_error(capsys, tmp_path / "out", str(tmp_path / "v.yaml"))
    assert_at(m, tmp_path / "v.yaml", line_of(text, needle), field, fragment)


@pytest.mark.parametrize("expect, needle, field, fragment", [
    ("  detect_within: {seconds: 3}\n", "detect_within", "expect.detect_within",
     "needs a fault"),
    ("  slope_ratio: [0.5, 2]\n", "slope_ratio", "expect.slope_ratio", "needs a fault"),
    ("  no_alarm_before: onset\n", "no_alarm_before", "expect.no_alarm_before",
     "'onset' needs a fault"),
    ("  theta_hat: {gain: [0.5, 1]}\n", "theta_hat", "expect.theta_hat",
     "unknown fault name(s) ['gain']"),
    ("  isolated: [clog, leak]\n", "isolated", "expect.isolated",
     "unknown fault name(s) ['leak']"),
], ids=["detect_within", "slope_ratio", "no_alarm_before", "theta_hat", "isolated"])
def test_expectation_the_scenario_cannot_have(tmp_path: Path, expect: str, needle: str,
                                              field: str, fragment: str,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    text = f"name: quiet\n{SHORT}faults: []\nexpect:\n  alarm: false\n{expect}"
    write(tmp_path, {"q.yaml": text})
    m = run_error(capsys, tmp_path / "out", str(tmp_path / "q.yaml"))
    assert_at(m, tmp_path / "q.yaml", line_of(text, needle), field, fragment)


def test_expectation_inherited_by_a_fault_free_child(tmp_path: Path,
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    parent = BASE + "expect:\n  alarm: true\n  detect_within: {seconds: 2}\n"
    write(tmp_path, {"p.yaml": parent, "c.yaml": "extends: p.yaml\nname: c\nfaults: []\n"})
    m = run_error(capsys, tmp_path / "out", str(tmp_path / "c.yaml"))
    assert_at(m, tmp_path / "p.yaml", line_of(parent, "detect_within"), "expect.detect_within",
              "needs a fault")


@pytest.mark.parametrize("monitor, needle, field, fragment", [
    ("monitor:\n  faults:\n    - {name: clog, kind: input_gain, channel: fpw}\n"
     "    - {name: x, kind: input_bias, channel: lambda}\n", "lambda",
     "monitor.faults[1].channel", "input 'lambda'"),
    ("monitor:\n  faults:\n    - {name: x, kind: output_bias, channel: rpm}\n", "rpm}",
     "monitor.faults[0].channel", "output 'rpm'"),
    # the table's default fault for the clog acts on fpw, which these inputs leave out
    ("identify: {inputs: 'TPS,maf,rpm'}\n", "identify", "identify.inputs", "input 'fpw'"),
], ids=["input", "output", "default-fault"])
def test_monitor_fault_on_a_channel_identify_leaves_out(tmp_path: Path, monitor: str,
                                                         needle: str, field: str, fragment: str,
                                                         capsys: pytest.CaptureFixture[str]
                                                         ) -> None:
    # known before anything runs (a model file's channels only at run time: test_suite_run)
    text = f"name: chan\n{SHORT}{CLOG}{monitor}"
    write(tmp_path, {"c.yaml": text})
    m = run_error(capsys, tmp_path / "out", str(tmp_path / "c.yaml"))
    assert_at(m, tmp_path / "c.yaml", line_of(text, needle), field, fragment, "lacks")


@pytest.mark.parametrize("baseline, extra, field, fragment", [
    ("baseline: {scenario: nominal.yaml}\n", {}, "baseline.scenario", "no such scenario file"),
    ("baseline: {model: model.json}\n", {}, "baseline.model", "no such model file"),
    ("baseline: {scenario: faulty.yaml}\n", {"faulty.yaml": BASE.replace("base", "faulty")},
     "baseline.scenario", "fault-free"),
    ("baseline: {scenario: swept.yaml}\n",
     {"swept.yaml": f"name: swept\n{SHORT}sweep:\n  seed: [1, 2]\n"}, "baseline.scenario",
     "one run"),
    ("baseline: {scenario: coarse.yaml}\n",
     {"coarse.yaml": f"name: coarse\n{SHORT}".replace("0.01", "0.02")}, "baseline.scenario",
     "sample_time"),
], ids=["missing-scenario", "missing-model", "faulty", "sweep", "sample-time"])
def test_bad_baseline(tmp_path: Path, baseline: str, extra: dict, field: str, fragment: str,
                      capsys: pytest.CaptureFixture[str]) -> None:
    text = BASE + baseline
    write(tmp_path, {"b.yaml": text, **extra})
    m = run_error(capsys, tmp_path / "out", str(tmp_path / "b.yaml"))
    assert_at(m, tmp_path / "b.yaml", line_of(text, "baseline"), field, fragment)


def test_error_in_a_baseline_scenario_names_that_file(tmp_path: Path,
                                                      capsys: pytest.CaptureFixture[str]) -> None:
    nominal = f"name: nominal\n{SHORT}ecu: {{trim_limit: 9}}\n"
    write(tmp_path, {"b.yaml": BASE + "baseline: {scenario: nominal.yaml}\n",
                     "nominal.yaml": nominal})
    m = run_error(capsys, tmp_path / "out", str(tmp_path / "b.yaml"))
    assert_at(m, tmp_path / "nominal.yaml", line_of(nominal, "trim_limit"), "ecu.trim_limit")


def test_every_file_is_checked_before_anything_runs(tmp_path: Path,
                                                    capsys: pytest.CaptureFixture[str]) -> None:
    # a valid scenario first, a broken one last: nothing runs, nothing is written
    bad = BASE.replace("base", "late") + "expect:\n  h0_max_below: -1\n"
    write(tmp_path, {"a.yaml": BASE, "z.yaml": bad})
    m = run_error(capsys, tmp_path / "out", str(tmp_path))
    assert_at(m, tmp_path / "z.yaml", line_of(bad, "h0_max_below"), "expect.h0_max_below",
              "out of range")


def test_two_scenarios_with_one_name(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    write(tmp_path, {"a/s.yaml": BASE, "b/s.yaml": BASE})
    out = tmp_path / "out"
    assert main(["run", str(tmp_path), "--out", str(out), "--jobs", "1"]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and "same name ['base']" in err[0], err
    assert str(tmp_path / "a/s.yaml") in err[0] and str(tmp_path / "b/s.yaml") in err[0]
    assert not out.exists()


def test_out_that_cannot_be_a_directory(tmp_path: Path,
                                        capsys: pytest.CaptureFixture[str]) -> None:
    write(tmp_path, {"s.yaml": BASE, "taken": "a file\n"})
    assert main(["run", str(tmp_path / "s.yaml"), "--out", str(tmp_path / "taken"),
                 "--jobs", "1"]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith("enginebench: error: ") and "taken" in err[0]
    assert "output directory" in err[0]


@pytest.mark.parametrize("args, fragment", [
    (["nothere.yaml"], "no such scenario file or directory"),
    (["empty"], "no scenario files"),
    (["s.yaml", "-k", "nomatch"], "no scenario matches -k 'nomatch'"),
    (["s.yaml", "--tags", "nightly"], "no scenario matches --tags nightly"),
    (["s.yaml", "-k", "sw*", "--tags", "nightly"],
     "no scenario matches -k 'sw*' and --tags nightly (of 2 in s.yaml)"),
    (["s.yaml", "--tags", "ci,"], "--tags"),
    (["s.yaml", "--jobs", "0"], "--jobs"),
    (["s.yaml", "--junit", "nodir/j.xml"], "does not exist"),
], ids=["missing", "empty-dir", "k", "tags", "both", "bad-tags", "jobs", "junit-dir"])
def test_usage_errors(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, args: list, fragment: str,
                      capsys: pytest.CaptureFixture[str]) -> None:
    write(tmp_path, {"s.yaml": BASE.replace("name: base", "name: sw") + "tags: [ci]\n"
                     "sweep:\n  seed: [1, 2]\n"})
    (tmp_path / "empty").mkdir()
    monkeypatch.chdir(tmp_path)
    assert main(["run", *args, "--out", "out"]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith("enginebench: error: ") and fragment in err[0], err
    assert not (tmp_path / "out").exists()


# ---------------------------------------------------------------- selection
def test_select_by_name_glob_sweep_point_and_tags(tmp_path: Path) -> None:
    write(tmp_path, {
        "a/clog.yaml": BASE.replace("name: base", "name: clog") + "tags: [ci, clog]\n"
                       "sweep:\n  seed: [1, 2]\n  faults[0].gamma: [0.9, 0.5]\n",
        "b/bias.yaml": BASE.replace("name: base", "name: bias") + "tags: [ci]\n"})
    files = discover([tmp_path])
    assert [f.name for f in files] == ["clog.yaml", "bias.yaml"]  # sorted by path: a/, b/
    runs = [r for f in files for r in load_runs(f)]
    assert len(runs) == 5

    def names(**kw: object) -> list[str]:
        return [r.name for r in select(runs, **kw)]

    assert names(pattern="bias") == ["bias"]
    assert names(pattern="gamma=0.5") == ["clog[seed=1,gamma=0.5]", "clog[seed=2,gamma=0.5]"]
    seed2 = ["clog[seed=2,gamma=0.9]", "clog[seed=2,gamma=0.5]"]
    assert names(pattern="*seed=2*") == seed2
    assert names(pattern="clog[seed=2*") == seed2  # an unclosed [ is literal in a glob
    assert names(pattern="clog[[]seed=2,*") == seed2
    # a sweep point's name, copied from the report, selects that point
    assert names(pattern="clog[seed=1,gamma=0.9]") == ["clog[seed=1,gamma=0.9]"]
    assert names(tags=["ci"]) == [r.name for r in runs]
    assert names(tags=["ci", "clog"]) == [r.name for r in runs[:4]]
    assert names(pattern="bias", tags=["clog"]) == []


def test_discover_dedupes_and_keeps_order(tmp_path: Path) -> None:
    write(tmp_path, {"d/x.yaml": BASE, "d/y.yml": BASE.replace("base", "y"), "d/n.txt": ""})
    got = discover([tmp_path / "d/y.yml", tmp_path / "d"])
    assert [p.name for p in got] == ["y.yml", "x.yaml"]


def test_the_default_suite_loads() -> None:
    from importlib import resources

    from bench.cmd_run import DEFAULT_SUITE

    files = discover([str(resources.files("bench") / DEFAULT_SUITE)])
    assert [f.name for f in files] == ["clog_in_loop.yaml"]
    (run,) = load_runs(files[0])
    check_applicable(run)
    assert run.name == "default" and "ci" in run.tags
    assert run.expect is not None and run.expect.alarm is True
    assert run.monitor.threshold.h0_max_factor == 2.0
    assert run.scenario.samples == 117230


def test_simulate_reads_a_whole_scenario_file(tmp_path, capsys):
    """`simulate` takes the same files as `run`: extends and test sections; one run only."""
    base = tmp_path / "base.yaml"
    base.write_text("name: base\nseed: 4\nduration: 3\n"
                    "profile: {kind: constant, operating_point: {rpm: 1500, TPS: 8}}\n"
                    "expect: {alarm: false}\ntags: [ci]\n", encoding="utf-8")
    child = tmp_path / "child.yaml"
    child.write_text("extends: base.yaml\nname: child\nseed: 5\n", encoding="utf-8")
    out = tmp_path / "c.csv"
    assert main(["simulate", str(child), "-o", str(out)]) == 0
    from bench.dataset import read_dataset

    ds = read_dataset(out)
    assert ds.metadata["seed"] == 5 and ds.metadata["scenario_name"] == "child"
    swept = tmp_path / "swept.yaml"
    swept.write_text("extends: base.yaml\nname: swept\nsweep:\n  seed: [1, 2]\n", encoding="utf-8")
    capsys.readouterr()
    assert main(["simulate", str(swept), "-o", str(tmp_path / "s.csv")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "has a sweep of 2 runs" in err and "enginebench run" in err
    assert not (tmp_path / "s.csv").exists()


def test_sweep_over_mapping_values_names_the_runs(tmp_path):
    from bench.suite.load import load_runs

    p = tmp_path / "m.yaml"
    p.write_text("name: m\nseed: 4\nduration: 3\n"
                 "profile: {kind: constant, operating_point: {rpm: 1500, TPS: 8}}\n"
                 "sweep:\n  ecu: [{trim_limit: 0.5}, {trim_limit: 0.3}]\n", encoding="utf-8")
    runs = load_runs(p)
    assert [r.name for r in runs] == ["m[ecu={trim_limit: 0.5}]", "m[ecu={trim_limit: 0.3}]"]
    assert [r.scenario.ecu.trim_limit for r in runs] == [0.5, 0.3]


def test_null_removes_an_inherited_optional_value(tmp_path):
    from bench.suite.load import load_runs

    (tmp_path / "base.yaml").write_text(
        "name: base\nseed: 4\nduration: 3\n"
        "profile: {kind: constant, operating_point: {rpm: 1500, TPS: 8}}\n"
        "expect: {alarm: false, theta_hat: {clog: [0.5, 0.9]}, h0_max_below: 5}\n",
        encoding="utf-8")
    (tmp_path / "child.yaml").write_text(
        "extends: base.yaml\nname: child\nexpect: {theta_hat: null, h0_max_below: null}\n",
        encoding="utf-8")
    (run,) = load_runs(tmp_path / "child.yaml")
    assert run.expect.theta_hat is None and run.expect.h0_max_below is None
    assert run.expect.alarm is False


@pytest.mark.parametrize("plant, kind, fmu", [
    ("surrogate", "surrogate", None),
    ("{kind: fmu, fmu: e.fmu}", "fmu", "e.fmu"),
    ("{fmu: e.fmu, map: {afr: AFR}}", "fmu", "e.fmu"),  # the shorthand without kind
])
def test_plant_forms(tmp_path: Path, plant: str, kind: str, fmu: str | None) -> None:
    write(tmp_path, {"p.yaml": f"name: p\n{SHORT}faults: []\nplant: {plant}\n"})
    (run,) = load_runs(tmp_path / "p.yaml")
    spec = run.scenario.sections["plant"]
    assert (spec.kind, spec.fmu) == (kind, fmu)


def test_plant_without_kind_or_fmu(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    write(tmp_path, {"p.yaml": f"name: p\n{SHORT}faults: []\nplant: {{map: {{afr: AFR}}}}\n"})
    m = run_error(capsys, tmp_path / "out", str(tmp_path / "p.yaml"))
    line = line_of((tmp_path / "p.yaml").read_text(), "plant:")
    assert_at(m, tmp_path / "p.yaml", line, "plant.kind", "missing key 'kind'")


# ------------------------------------------------------- channel-name lists
def test_channel_names_as_a_list_are_the_comma_separated_string(tmp_path: Path) -> None:
    """``identify.inputs``/``output`` and ``delay_schedule.inputs`` take a YAML list too: the
    same identification (so the same cached model) as the comma-separated spelling."""
    schedule = "  delay_schedule: {{inputs: {s}, features: [120/rpm]}}\n"
    as_text = BASE + ("identify:\n  output: afr\n  inputs: 'TPS,fpw,maf,rpm'\n"
                      + schedule.format(s="'fpw,maf'"))
    as_list = BASE + ("identify:\n  output: [afr]\n  inputs:\n    - TPS\n    - fpw\n"
                      "    - maf\n    - rpm\n" + schedule.format(s="[fpw, maf]"))
    write(tmp_path, {"text.yaml": as_text, "list.yaml": as_list})
    (a,) = load_runs(tmp_path / "text.yaml")
    (b,) = load_runs(tmp_path / "list.yaml")
    assert b.identify.input_names == ("TPS", "fpw", "maf", "rpm")
    assert b.identify.delay_schedule.input_names == ("fpw", "maf")
    assert a.identify == b.identify
    assert b.lines["identify.inputs[2]"][1] == line_of(as_list, "- maf")


@pytest.mark.parametrize("identify, needle, field, fragment", [
    ("  inputs: []\n", "inputs: []", "identify.inputs", "at least one name"),
    ("  inputs: [TPS, {a: 1}]\n", "inputs:", "identify.inputs[1]", "expected str"),
    ("  inputs: ['TPS,fpw', maf]\n", "inputs:", "identify.inputs[0]", "one channel name"),
    ("  inputs: [fpw, maf, fpw]\n", "inputs:", "identify.inputs", "distinct"),
    ("  inputs: {TPS: 1}\n", "inputs:", "identify.inputs", "or a list of names"),
    ("  output: [afr]\n  inputs: [TPS, afr]\n", "inputs:", "identify.inputs", "both as output"),
    ("  inputs: [TPS, fpw]\n  delay_schedule: {inputs: [fpw, TPS, fpw], features: [1/fpw]}\n",
     "delay_schedule", "identify.delay_schedule.inputs", "distinct"),
], ids=["empty", "not-a-name", "comma-in-item", "repeated", "mapping", "output-as-input",
        "schedule-repeated"])
def test_bad_channel_name_lists(tmp_path: Path, identify: str, needle: str, field: str,
                                fragment: str, capsys: pytest.CaptureFixture[str]) -> None:
    text = BASE + "identify:\n" + identify
    write(tmp_path, {"v.yaml": text})
    m = run_error(capsys, tmp_path / "out", str(tmp_path / "v.yaml"))
    assert_at(m, tmp_path / "v.yaml", line_of(text, needle), field, fragment)
