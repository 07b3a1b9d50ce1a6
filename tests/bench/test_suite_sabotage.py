"""The suite can fail: break the pipeline on purpose and the scenarios whose expectations hold
must fail, each failure naming the expectation and both numbers.

Three breaks, each through a public seam, in-process (``--jobs 1``) with a cache that holds only
the simulated data (and, where the break is downstream of it, the model), so that nothing
computed by the unbroken pipeline hides the break:

(a) the Fisher information halved (the result of :func:`monitoring.monitor` rebuilt with
    ``I / 2``, as from a missing factor 2 in the information): ``W_U`` and the NoFault maximum
    double, the one-step estimate's deviation ``I^-1 U`` doubles, the measured slope doubles
    and the theoretical ``delta_s`` halves;
(b) the sign of the gain transform's derivative flipped (:meth:`monitoring.Fault.apply`,
    ``u -> theta u`` with ``d/dtheta = -u``): ``W_U`` is quadratic in ``U`` and does not
    change, the estimate moves to the other side of 1;
(c) the identified model's input delays dropped (:func:`bench.suite.runner._identify`): the
    predictor sees the inputs up to 19 samples early, the NoFault maximum grows 3x (one
    parameter) to 20x (two), and with two parameters the clog is found 9 s late, not 0.4 s.

The bounds hold on the unbroken pipeline (the fixture checks it) with margin: measured on these
seeds, theta_hat(clog) 0.89 in [0.85, 0.95], slope / delta_s 0.42 in [0.25, 0.8], NoFault
maximum 6.0 below 9 (29.9 below 45 with two parameters), detection 0.35-0.4 s within 2 s.
"""

from __future__ import annotations

import dataclasses
import json
import re
import shutil
from pathlib import Path

import pytest

import bench.suite.runner as runner_module
from bench.cli import main
from bench.suite.load import discover, load_runs
from bench.suite.runner import SuiteResult, run_suite

from short_scenario import CLOG, CLOG_CHECKS
from short_scenario import SHORT as _PROFILE

SHORT = _PROFILE + CLOG
FILES = {
    "one.yaml": f"name: one\n{SHORT}{CLOG_CHECKS}",
    "two.yaml": f"""\
name: two
{SHORT}monitor:
  faults:
    - {{name: bias, kind: output_bias, channel: afr}}
    - {{name: clog, kind: input_gain, channel: fpw}}
  threshold: {{h0_max_factor: 2.0}}
expect:
  alarm: true
  no_alarm_before: onset
  detect_within: {{seconds: 2}}
  h0_max_below: 45
""",
}
_CHECK = re.compile(r"^      (?P<name>expect\.\S+) FAILED: measured (?P<measured>.+); "
                    r"expected (?P<expected>.+)$")


@pytest.fixture(scope="module")
def unbroken(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path, SuiteResult]:
    """The suite's directory, its cache and the unbroken pipeline's results (all pass)."""
    root = tmp_path_factory.mktemp("sabotage")
    for name, text in FILES.items():
        (root / name).write_text(text, encoding="utf-8")
    runs = [r for f in discover([root]) for r in load_runs(f)]
    res = run_suite(runs, out_dir=root / "out", cache_dir=root / "cache", jobs=1)
    assert [(r.name, r.passed) for r in res.runs] == [("one", True), ("two", True)], \
        [c.message for r in res.runs for c in r.failures]
    return root, root / "cache", res


def sabotaged(unbroken: tuple[Path, Path, SuiteResult], tmp_path: Path,
              capsys: pytest.CaptureFixture[str], keep: tuple[str, ...]
              ) -> tuple[dict[str, dict], dict[str, dict[str, tuple[str, str]]]]:
    """``enginebench run`` of the suite from the cache entries ``keep`` only; returns the
    unbroken measurements and, per run, the failed checks' (measured, expected) texts."""
    root, cache, res = unbroken
    out = tmp_path / "out"
    for kind in keep:
        shutil.copytree(cache / kind, out / "cache" / kind)
    status = main(["run", str(root / "one.yaml"), str(root / "two.yaml"), "--out", str(out),
                   "--jobs", "1", "--json", str(tmp_path / "s.json")])
    lines = capsys.readouterr().out.splitlines()
    assert status == 1
    summary = json.loads((tmp_path / "s.json").read_text())
    assert all(not r["cached"]["measurement"] for r in summary["runs"])  # computed afresh
    failed: dict[str, dict[str, tuple[str, str]]] = {}
    current = None
    for line in lines:
        if line.startswith(("PASS  ", "FAIL  ")):
            current = line.split()[1]
            failed[current] = {}
        elif (m := _CHECK.match(line)) is not None:
            failed[current][m["name"]] = (m["measured"], m["expected"])
    for r in summary["runs"]:  # the report lines and the JSON agree
        assert {c["name"] for c in r["checks"] if not c["passed"]} == set(failed[r["name"]])
    return {r.name: r.measurement for r in res.runs}, failed


def fmt(x: float) -> str:
    return f"{x:.4g}"


def test_halved_information(unbroken: tuple, tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                            capsys: pytest.CaptureFixture[str]) -> None:
    import monitoring

    real = monitoring.monitor

    def halved(*args: object, **kwargs: object) -> object:
        res = real(*args, **kwargs)
        extra = {k: 2 * getattr(res, k) for k in ("W_window", "W_glr", "W_robust")
                 if getattr(res, k) is not None}
        return dataclasses.replace(
            res, information=res.information / 2, information_obs=res.information_obs / 2,
            information_per_sample=res.information_per_sample / 2, W_U=2 * res.W_U,
            W_marginal=2 * res.W_marginal, W_projected=2 * res.W_projected,
            theta_hat=res.theta0 + 2 * (res.theta_hat - res.theta0),
            statistic=2 * res.statistic, **extra)

    monkeypatch.setattr(monitoring, "monitor", halved)
    good, failed = sabotaged(unbroken, tmp_path, capsys, keep=("datasets", "models"))
    one = good["one"]
    assert set(failed["one"]) == {"expect.theta_hat.clog", "expect.slope_ratio",
                                  "expect.h0_max_below"}
    assert failed["one"]["expect.theta_hat.clog"] == (
        f"theta_hat {fmt(1 + 2 * (one['theta_hat']['clog'] - 1))}", "in [0.85, 0.95]")
    slope, delta_s = 2 * one["slope"], one["theory"]["delta_s"] / 2
    assert failed["one"]["expect.slope_ratio"] == (
        f"slope {fmt(slope)} / delta_s {fmt(delta_s)} = {fmt(slope / delta_s)}",
        "in [0.25, 0.8]")
    assert failed["one"]["expect.h0_max_below"] == (
        f"NoFault maximum of W_U {fmt(2 * one['nofault_max']['cumulative'])}", "below 9")
    # the K x maximum threshold doubles with W_U: the alarm is where it was
    assert set(failed["two"]) == {"expect.h0_max_below"}
    assert failed["two"]["expect.h0_max_below"][0] == \
        f"NoFault maximum of W_U {fmt(2 * good['two']['nofault_max']['cumulative'])}"


def test_flipped_gain_transform(unbroken: tuple, tmp_path: Path,
                                monkeypatch: pytest.MonkeyPatch,
                                capsys: pytest.CaptureFixture[str]) -> None:
    import monitoring

    real = monitoring.Fault.apply

    def flipped(self: monitoring.Fault, x: object, theta: float) -> tuple:
        value, first, second = real(self, x, theta)
        return (value, -first, -second) if self.kind == "input_gain" else (value, first, second)

    monkeypatch.setattr(monitoring.Fault, "apply", flipped)
    good, failed = sabotaged(unbroken, tmp_path, capsys, keep=("datasets", "models"))
    # U changes sign, W_U = U' I^-1 U does not: only the estimate breaks, mirrored about 1
    assert failed["one"] == {"expect.theta_hat.clog": (
        f"theta_hat {fmt(2 - good['one']['theta_hat']['clog'])}", "in [0.85, 0.95]")}
    assert failed["two"] == {}  # no expectation on the two-parameter estimates


def test_dropped_delays(unbroken: tuple, tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                        capsys: pytest.CaptureFixture[str]) -> None:
    real = runner_module._identify
    delays: list[tuple[int, ...]] = []

    def undelayed(run: object, data: object) -> object:
        model = real(run, data)
        delays.append(model.input_delays)
        return dataclasses.replace(model, input_delays=(0,) * len(model.input_delays))

    monkeypatch.setattr(runner_module, "_identify", undelayed)
    good, failed = sabotaged(unbroken, tmp_path, capsys, keep=("datasets",))
    assert len(delays) == 1 and max(delays[0]) > 0  # one model for both, and it had delays
    assert set(failed["one"]) == {"expect.h0_max_below"}
    assert set(failed["two"]) == {"expect.detect_within", "expect.h0_max_below"}
    measured, expected = failed["two"]["expect.detect_within"]
    assert expected == "at most 2 s (200 samples)"
    m = re.fullmatch(r"detection delay (\d+) samples \(([0-9.]+) s\)", measured)
    assert m is not None and int(m[1]) > 200, measured
    assert good["two"]["alarm"]["delay_samples"] <= 50  # unbroken: 0.4 s
    for name, bound in (("one", 9), ("two", 45)):
        text, want = failed[name]["expect.h0_max_below"]
        value = float(text.rpartition(" ")[2])
        assert want == f"below {bound}" and value >= bound
        assert value > 3 * good[name]["nofault_max"]["cumulative"]


# ------------------------------------------------------------------ the catalogue itself
CATALOGUE = Path(__file__).resolve().parents[2] / "scenarios" / "paper"
PAPER = ("bias_recorded.yaml", "clog_recorded.yaml", "both_recorded.yaml")


def _halve(monkeypatch: pytest.MonkeyPatch) -> None:
    import monitoring

    real = monitoring.monitor

    def halved(*args: object, **kwargs: object) -> object:
        res = real(*args, **kwargs)
        return dataclasses.replace(
            res, information=res.information / 2, information_obs=res.information_obs / 2,
            information_per_sample=res.information_per_sample / 2, W_U=2 * res.W_U,
            W_marginal=2 * res.W_marginal, W_projected=2 * res.W_projected,
            theta_hat=res.theta0 + 2 * (res.theta_hat - res.theta0),
            statistic=2 * res.statistic)

    monkeypatch.setattr(monitoring, "monitor", halved)


def _flip(monkeypatch: pytest.MonkeyPatch) -> None:
    import monitoring

    real = monitoring.Fault.apply

    def flipped(self: monitoring.Fault, x: object, theta: float) -> tuple:
        value, first, second = real(self, x, theta)
        return (value, -first, -second) if self.kind == "input_gain" else (value, first, second)

    monkeypatch.setattr(monitoring.Fault, "apply", flipped)


def _undelay(monkeypatch: pytest.MonkeyPatch) -> None:
    real = runner_module._identify

    def undelayed(run: object, data: object) -> object:
        model = real(run, data)
        return dataclasses.replace(model, input_delays=(0,) * len(model.input_delays))

    monkeypatch.setattr(runner_module, "_identify", undelayed)


@pytest.fixture(scope="module")
def paper_cache(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The paper scenarios on the unbroken pipeline: all pass; their cache for the breaks."""
    out = tmp_path_factory.mktemp("paper")
    runs = [r for f in PAPER for r in load_runs(CATALOGUE / f)]
    res = run_suite(runs, out_dir=out, jobs=1)
    assert res.passed, [c.message for r in res.runs for c in r.failures]
    return out / "cache"


@pytest.mark.slow
@pytest.mark.parametrize("brk,keep,broken", [
    (_halve, ("datasets", "models"), {"bias_recorded", "clog_recorded", "both_recorded"}),
    (_flip, ("datasets", "models"), {"clog_recorded", "both_recorded"}),
    # measured: only the joint test breaks.  The engine model's fuel-path delays are 1 sample
    # (the transport delay varies 5-34 samples and is not modelled, see the issue on the engine's
    # regime), so dropping the blocks moves fpw and maf by one sample and the single-fault
    # expectations still hold; the two-fault isolation and estimates do not.
    (_undelay, ("datasets",), {"both_recorded"}),
], ids=["halved-information", "flipped-gain", "dropped-delays"])
def test_breaks_fail_the_paper_catalogue(paper_cache: Path, tmp_path: Path,
                                         monkeypatch: pytest.MonkeyPatch,
                                         capsys: pytest.CaptureFixture[str], brk, keep,
                                         broken: set[str]) -> None:
    """The catalogue's paper scenarios (recorded bias, clog, both) fail under each break that
    touches them, each failure naming the expectation and both numbers; the flipped gain leaves
    the bias alone (it has no gain parameter), the dropped delays only the joint test."""
    for kind in keep:
        shutil.copytree(paper_cache / kind, tmp_path / "out" / "cache" / kind)
    brk(monkeypatch)
    status = main(["run", *[str(CATALOGUE / f) for f in PAPER], "--out", str(tmp_path / "out"),
                   "--jobs", "1"])
    lines = capsys.readouterr().out.splitlines()
    assert status == 1
    verdicts = {ln.split()[1]: ln.split()[0] for ln in lines if ln.startswith(("PASS", "FAIL"))}
    assert {n for n, v in verdicts.items() if v == "FAIL"} == broken, lines
    checks = [m for ln in lines if (m := _CHECK.match(ln)) is not None]
    assert checks and all(m["measured"] and m["expected"] for m in checks)
