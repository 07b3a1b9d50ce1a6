"""The ``expect:`` checks: each judged on a run's measurements, reported measured vs expected.

Every check present in the scenario is evaluated (not only up to the first failure), so a failed
scenario shows all that broke.  A check that needs something the scenario lacks (``detect_within``
without a fault) is rejected when the scenario is loaded, not here: see :func:`check_applicable`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from collections.abc import Callable
from typing import Any

import numpy as np

from ..dataset import Dataset
from ..scenario import Scenario
from .load import Run, load_runs
from .measure import check_fault_channels, monitor_fault_names

__all__ = ["Check", "evaluate", "check_applicable", "baseline_scenario"]


@dataclass(frozen=True, slots=True, kw_only=True)
class Check:
    """One expectation's verdict.

    Attributes
    ----------
    name : str
        ``expect.<key>`` (``expect.channel_mean[0]`` for list items).
    passed : bool
    measured, expected : str
        Both in words with numbers, for the report line.
    """

    name: str
    passed: bool
    measured: str
    expected: str

    @property
    def message(self) -> str:
        verdict = "holds" if self.passed else "FAILED"
        return f"{self.name} {verdict}: measured {self.measured}; expected {self.expected}"

    def to_json_dict(self) -> dict:
        return {"name": self.name, "passed": self.passed, "measured": self.measured,
                "expected": self.expected}


def check_applicable(run: Run) -> None:
    """Reject what the scenario cannot run or check (one-line error naming file and field):
    a monitor fault on a channel the ``identify`` section leaves out of the model, and
    expectations the scenario cannot have."""
    b = run.baseline
    if b is not None and b.model is not None:
        if not (run.source.parent / b.model).is_file():
            raise run.error(f"no such model file {str(run.source.parent / b.model)!r}",
                            "baseline.model")
    else:  # a model file's channels are known when it is read
        if b is not None and b.data is not None and not (run.source.parent / b.data).is_file():
            raise run.error(f"no such recording {str(run.source.parent / b.data)!r}",
                            "baseline.data")
        baseline_scenario(run)
        check_fault_channels(run, run.identify.output_names, run.identify.input_names,
                             what="the baseline model (the 'identify' section)")
    e = run.expect
    if e is None:
        return
    computed = {"cumulative": True, "window": run.monitor.window is not None,
                "glr": run.monitor.glr_window is not None, "robust": run.monitor.robust}
    if not computed[e.statistic]:
        option = {"window": "window", "glr": "glr_window", "robust": "robust"}[e.statistic]
        raise run.error(f"the {e.statistic} statistic is not computed: give monitor.{option}",
                        "expect.statistic")
    if e.detect_within is not None and e.detect_within.theory_factor is not None \
            and e.statistic != "cumulative":
        raise run.error("theory_factor is the cumulative statistic's theory (eq. 20); judge "
                        f"the {e.statistic} statistic with samples or seconds",
                        "expect.detect_within.theory_factor")
    if e.delays is not None and set(e.delays) - set(run.identify.input_names):
        raise run.error(f"unknown input(s) {sorted(set(e.delays) - set(run.identify.input_names))};"
                        f" identify.inputs are {list(run.identify.input_names)}", "expect.delays")
    if not run.scenario.faults:
        for key in ("detect_within", "slope_ratio"):
            if getattr(e, key) is not None:
                raise run.error("needs a fault with an onset; the scenario has no faults",
                                f"expect.{key}")
        if e.no_alarm_before == "onset":
            raise run.error("'onset' needs a fault; the scenario has no faults (give a time in "
                            "seconds)", "expect.no_alarm_before")
    names = set(monitor_fault_names(run))
    for key, given in (("isolated", e.isolated), ("theta_hat", e.theta_hat)):
        if given is not None and not set(given) <= names:
            raise run.error(f"unknown fault name(s) {sorted(set(given) - names)}; the monitor's "
                            f"are {sorted(names)}", f"expect.{key}")


def baseline_scenario(run: Run) -> Scenario:
    """The scenario whose data the baseline model is identified on: ``baseline.scenario``
    (one fault-free run at the same sample time), else the NoFault twin (``faults: []``)."""
    from dataclasses import replace

    b = run.baseline
    if b is None or b.scenario is None:
        return replace(run.scenario, faults=())
    path = run.source.parent / b.scenario
    if not path.is_file():
        raise run.error(f"no such scenario file {str(path)!r}", "baseline.scenario")
    base_runs = load_runs(path)
    if len(base_runs) != 1:
        raise run.error(f"the baseline scenario must be one run; {path} has a sweep of "
                        f"{len(base_runs)}", "baseline.scenario")
    scen = base_runs[0].scenario
    if scen.faults:
        raise run.error(f"the baseline scenario must be fault-free (NoFault data); {path} has "
                        f"{len(scen.faults)} fault(s)", "baseline.scenario")
    if scen.sample_time != run.scenario.sample_time:
        raise run.error(f"the baseline scenario's sample_time is {scen.sample_time:g} s; this "
                        f"scenario's is {run.scenario.sample_time:g} s (a model predicts at "
                        "its own sample time)", "baseline.scenario")
    return scen


def _fmt(x: float | None, unit: str = "") -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "undefined"
    return f"{x:.4g}{unit}"


def evaluate(run: Run, m: dict[str, Any], data: Dataset | Callable[[], Dataset]
             ) -> tuple[Check, ...]:
    """Every check of ``run.expect`` on the measurements ``m`` (:func:`bench.suite.measure.
    measure`) and the scenario's data (for ``channel_mean``; a callable is called only then)."""
    e = run.expect
    if e is None:
        return ()
    out: list[Check] = []
    alarm = m["alarms"][e.statistic]
    onset = m["onset_time"]
    which = "" if e.statistic == "cumulative" else f" ({e.statistic} statistic)"
    if e.alarm is not None:
        happened = alarm["detected"] if onset is not None else alarm["episodes"] > 0
        where = "at or after the onset" if onset is not None else "anywhere"
        out.append(Check(name="expect.alarm", passed=happened == e.alarm,
                         measured=f"{'an' if happened else 'no'} alarm {where}"
                         + (f" (at {_fmt(alarm['detection_time'], ' s')})"
                            if happened and onset is not None else ""),
                         expected=f"{'an' if e.alarm else 'no'} alarm {where}"))
    if e.no_alarm_before is not None:
        t = onset if e.no_alarm_before == "onset" else float(e.no_alarm_before)
        first = _first_episode_start(m, e.statistic)
        ok = first is None or first >= t
        out.append(Check(name="expect.no_alarm_before", passed=ok,
                         measured="no alarm episode" if first is None else
                         f"first alarm episode starts at {_fmt(first, ' s')}",
                         expected=f"none before {_fmt(t, ' s')}"
                         + (" (the onset)" if e.no_alarm_before == "onset" else "")))
    if e.detect_within is not None:
        out.append(_detect_within(e.detect_within, m, alarm))
    if e.slope_ratio is not None:
        lo, hi = e.slope_ratio
        r = m["slope_ratio"]
        ok = r is not None and lo <= r <= hi
        th = m["theory"]
        out.append(Check(name="expect.slope_ratio", passed=ok,
                         measured=f"slope {_fmt(m['slope'])} / delta_s "
                         f"{_fmt(th['delta_s'] if th else None)} = {_fmt(r)}",
                         expected=f"in [{lo:g}, {hi:g}]"))
    if e.isolated is not None:
        got, want = sorted(m["isolated"]), sorted(e.isolated)
        out.append(Check(name="expect.isolated", passed=got == want,
                         measured=f"projected tests over their thresholds: {got} ("
                         + ", ".join(f"{k} {_fmt(v)} vs {_fmt(m['projected_levels'][k])}"
                                     for k, v in m["projected_final"].items()) + ")",
                         expected=f"exactly {want}"))
    if e.h0_max_below is not None:
        mx = m["nofault_max"].get("cumulative")
        out.append(Check(name="expect.h0_max_below", passed=mx is not None and mx < e.h0_max_below,
                         measured=f"NoFault maximum of W_U {_fmt(mx)}",
                         expected=f"below {e.h0_max_below:g}"))
    if e.theta_hat is not None:
        for name, (lo, hi) in e.theta_hat.items():
            v = m["theta_hat"].get(name)
            out.append(Check(name=f"expect.theta_hat.{name}",
                             passed=v is not None and lo <= v <= hi,
                             measured=f"theta_hat {_fmt(v)}", expected=f"in [{lo:g}, {hi:g}]"))
    if e.channel_mean:
        ds = data() if callable(data) else data
        for i, cm in enumerate(e.channel_mean):
            out.append(_channel_mean(i, cm, ds))
    ident = m.get("identification") or {}
    if e.order is not None:
        lo, hi = e.order
        n = ident.get("order")
        out.append(Check(name="expect.order", passed=n is not None and lo <= n <= hi,
                         measured=f"state order {n} ({ident.get('criterion')})",
                         expected=f"in [{lo:g}, {hi:g}]"))
    if e.delays is not None:
        got = ident.get("delays") or {}
        for name, (lo, hi) in e.delays.items():
            v = got.get(name)
            out.append(Check(name=f"expect.delays.{name}",
                             passed=v is not None and lo <= v <= hi,
                             measured=f"delay {v} samples" if v is not None else
                             f"{name} not among the model's inputs",
                             expected=f"in [{lo:g}, {hi:g}]"))
    if which:
        out = [replace(c, measured=c.measured + which)
               if c.name.split(".")[1] in ("alarm", "no_alarm_before", "detect_within") else c
               for c in out]
    return tuple(out)


def _first_episode_start(m: dict[str, Any], statistic: str) -> float | None:
    det = m["detection"][statistic]
    starts = [fa["start_time"] for fa in det["false_alarms"]]
    if starts:
        return min(starts)
    alarm = m["alarms"][statistic]
    return alarm["detection_time"] if alarm["detected"] else None


def _detect_within(d: Any, m: dict[str, Any], alarm: dict[str, Any]) -> Check:
    h = m["sample_time"]
    delay = alarm["delay_samples"]
    measured = ("not detected" if delay is None else
                f"detection delay {delay} samples ({_fmt(alarm['delay_seconds'], ' s')})")
    if d.samples is not None:
        bound, expected = d.samples, f"at most {d.samples} samples"
    elif d.seconds is not None:
        bound, expected = d.seconds / h, f"at most {d.seconds:g} s ({d.seconds / h:.0f} samples)"
    else:
        th = m["theory"]
        least = None if th is None else th["least_n"]
        if least is None:
            return Check(name="expect.detect_within", passed=False, measured=measured,
                         expected=f"{d.theory_factor:g} x the theoretical least N, which is "
                         "undefined here (zero noncentrality, or beyond the search limit)")
        bound = d.theory_factor * least
        expected = (f"at most {d.theory_factor:g} x theory {least} = {bound:.0f} samples "
                    f"(noncentral chi-square, power {th['power']:g}, delta_s "
                    f"{_fmt(th['delta_s'])}; mean path {_fmt(th['mean_path_n'])})")
    ok = delay is not None and delay <= bound + 1e-9
    return Check(name="expect.detect_within", passed=ok, measured=measured, expected=expected)


def _channel_mean(i: int, cm: Any, data: Dataset) -> Check:
    name = f"expect.channel_mean[{i}]"
    if cm.channel not in data.channels:
        return Check(name=name, passed=False, measured=f"no channel {cm.channel!r} in the data",
                     expected=f"mean of {cm.channel} in [{cm.range[0]:g}, {cm.range[1]:g}]")
    t = data.column("time")
    sel = (t >= cm.between[0]) & (t <= cm.between[1])
    mean = float(np.mean(data.column(cm.channel)[sel])) if sel.any() else None
    lo, hi = cm.range
    return Check(name=name, passed=mean is not None and lo <= mean <= hi,
                 measured=(f"mean of {cm.channel} over {cm.between[0]:g}-{cm.between[1]:g} s "
                           f"{_fmt(mean)}" if mean is not None else
                           f"no sample of {cm.channel} in {cm.between[0]:g}-{cm.between[1]:g} s"),
                 expected=f"in [{lo:g}, {hi:g}]")
