"""One virtual test's measurements: monitor the scenario's data with the baseline model, set the
threshold by the scenario's rule, and compare with the detection-time theory.

The figures (a JSON-ready mapping, so that the cache can keep them) are those the expectations
judge and the reports show: the NoFault maxima (the paper's Fig. 2 and 4), the alarm against the
fault onset (detection delay, false alarms), the measured slope of ``W_U`` after the onset against
the theoretical ``delta_s = dtheta' I_s dtheta`` (eq. 19, with ``I_s`` of the baseline's
fault-free data and ``dtheta`` from the bench's fault table), the least N of eq. 20 at the
threshold in use, the isolation verdict of the nuisance-projected tests (§VIII) and the one-step
estimates ``theta_hat``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.stats

from ..dataset import Dataset
from ..faults import MONITORED_AS, monitor_fault
from .load import Run

__all__ = ["MEASUREMENT_FORMAT", "Monitored", "monitor_faults", "monitor_fault_names", "check_fault_channels",
           "run_monitor", "measure", "DEFAULT_FAULT_NAMES", "POWER"]

#: Names of the monitor parameters made from the bench's fault table.
DEFAULT_FAULT_NAMES = {"afr_sensor_bias": "bias", "injector_clog": "clog"}
#: The detection probability of the theoretical least N (eq. 20).
POWER = 0.9
#: Part of every cached measurement's key: raise it when what :func:`measure` computes changes,
#: so that caches made by an earlier version are not read as this one's.
MEASUREMENT_FORMAT = 3


def monitor_faults(run: Run) -> tuple[Any, ...]:
    """The monitor's fault parameters: ``monitor.faults``, else one per scenario fault by the
    bench's table, else (a fault-free scenario) both the bias and the clog parameter."""
    from monitoring import MonitoringError, parse_fault

    if run.monitor.faults:
        try:
            return tuple(parse_fault(f.text) for f in run.monitor.faults)
        except MonitoringError as exc:
            raise run.error(str(exc), "monitor.faults") from None
    kinds = [f.kind for f in run.scenario.faults] or list(MONITORED_AS)
    out = []
    for kind in kinds:
        how = MONITORED_AS[kind]
        out.append(parse_fault(f"{DEFAULT_FAULT_NAMES[kind]}:{how.kind}:{how.channel}"))
    return tuple(out)


def monitor_fault_names(run: Run) -> tuple[str, ...]:
    """The names of :func:`monitor_faults`, without building them."""
    if run.monitor.faults:
        return tuple(f.name for f in run.monitor.faults)
    kinds = [f.kind for f in run.scenario.faults] or list(MONITORED_AS)
    return tuple(DEFAULT_FAULT_NAMES[k] for k in kinds)


def check_fault_channels(run: Run, outputs: tuple[str, ...], inputs: tuple[str, ...], *,
                         what: str) -> None:
    """Reject a monitor fault on a channel that the baseline model lacks (or will lack).

    Called with the ``identify`` section's channels before anything runs, and with the
    model's after it is identified or loaded (a constant input is left out of the model, a
    model file has its own channels).  The error names the fault's ``channel`` key (for the
    table's default faults, the ``identify`` key that lacks the channel).
    """
    if run.monitor.faults:
        specs = [(f"monitor.faults[{i}].channel", f.name, f.kind, f.channel)
                 for i, f in enumerate(run.monitor.faults)]
    else:
        specs = []
        for kind in [f.kind for f in run.scenario.faults] or list(MONITORED_AS):
            how = MONITORED_AS[kind]
            key = "identify.output" if how.kind == "output_bias" else "identify.inputs"
            specs.append((key, DEFAULT_FAULT_NAMES[kind], how.kind, how.channel))
    for key, name, kind, channel in specs:
        role = "output" if kind == "output_bias" else "input"
        have = outputs if role == "output" else inputs
        if channel not in have:
            raise run.error(f"fault '{name}' ({kind}) acts on {role} '{channel}', which {what} "
                            f"lacks; its {role}s are {list(have)}", key)


@dataclass(frozen=True, slots=True, kw_only=True)
class Monitored:
    """The monitor results of a run (not cached: the per-sample arrays are large)."""

    faults: tuple        # the monitor's fault parameters (monitoring.Fault)
    result: Any          # monitoring.MonitorResult on the scenario's data
    nofault: Any         # monitoring.MonitorResult on the baseline's fault-free data
    calibration: Any     # monitoring.Calibration or None


def _model_data(model: Any, ds: Dataset, run: Run, what: str) -> tuple[np.ndarray, np.ndarray]:
    need = list(model.input_channels) + list(model.output_names)
    missing = [c for c in need if c not in ds.channels]
    if missing:
        raise run.error(f"the {what} data have no channel(s) {missing} that the model needs",
                        "identify")
    return (np.column_stack([ds.column(c) for c in model.output_names]),
            np.column_stack([ds.column(c) for c in model.input_channels]))


def _score(model: Any, faults: tuple, ds: Dataset, run: Run, what: str,
           thresholds: dict | None = None) -> Any:
    from identification import IdentificationError
    from monitoring import MonitoringError, monitor, state_spread

    y, u = _model_data(model, ds, run, what)
    spec = run.monitor
    p0 = None
    if spec.start == "kalman":
        p0 = state_spread(model, y, u)
    try:
        return monitor(model, faults, y, u, time=ds.column("time"), burn_in=spec.burn_in,
                       initial_covariance=p0, information=spec.information,
                       alpha=spec.threshold.level, window=spec.window,
                       glr_window=spec.glr_window, glr_min_window=spec.glr_min_window,
                       robust=spec.robust, thresholds=thresholds)
    except (MonitoringError, IdentificationError) as exc:
        raise run.error(f"monitoring the {what} data: {exc}",
                        "monitor.faults" if run.monitor.faults else "monitor") from None


def run_monitor(run: Run, data: Dataset, model: Any, nofault: Dataset) -> Monitored:
    """Score the NoFault data, set the thresholds by the rule, score the scenario's data."""
    from monitoring import calibrate

    check_fault_channels(run, tuple(model.output_names), tuple(model.input_channels),
                         what="the baseline model")
    faults = monitor_faults(run)
    base = _score(model, faults, nofault, run, "baseline's fault-free")
    rule = run.monitor.threshold
    calibration = None
    if rule.h0_max_factor is not None:
        calibration = calibrate(base, rule.h0_max_factor)
        thresholds = dict(calibration.thresholds)
    elif rule.value is not None:
        thresholds = {name: rule.value for name, _, _ in base.statistic_paths()}
    else:
        thresholds = None
    res = _score(model, faults, data, run, "scenario's", thresholds)
    return Monitored(faults=faults, result=res, nofault=base, calibration=calibration)


def _finite(x: float | None) -> float | None:
    return None if x is None or not math.isfinite(x) else float(x)


def _slope(w: np.ndarray, k0: int) -> float | None:
    """Least-squares slope per sample of ``w[k0:]`` (with intercept); None if undefined."""
    seg = w[k0:]
    ok = np.isfinite(seg)
    if ok.sum() < 3:
        return None
    k = np.arange(seg.size, dtype=float)[ok]
    return float(np.polyfit(k, seg[ok], 1)[0])


def _alarm_summary(a: Any, res: Any) -> dict[str, Any]:
    """A statistic's alarms against the onset, in the figures the checks and reports use."""
    return {"detected": a.detected, "detection_time": a.detection_time,
            "delay_samples": a.delay_samples, "delay_seconds": a.delay_seconds,
            "false_alarms": len(a.false_alarms),
            "first_false_alarm": None if not a.false_alarms else a.false_alarms[0].start_time,
            "episodes": len(res.episodes(a.statistic))}


def _identification(model: Any) -> dict[str, Any]:
    """The baseline model's state order, delays and criterion curve (the paper's Fig. 1)."""
    info = getattr(model, "info", None) or {}
    return {"order": int(model.n_states), "criterion": info.get("criterion"),
            "delays": dict(info.get("delays") or {}),
            "criterion_curve": info.get("criterion_curve")}


def measure(run: Run, mon: Monitored, model: Any = None) -> dict[str, Any]:
    """The JSON-ready figures of a monitored run (see the module docstring)."""
    from monitoring import MonitoringError, detection_sample_size, noncentrality

    res, base = mon.result, mon.nofault
    names = list(res.fault_names)
    faults = run.scenario.faults
    fault_onset = min((f.onset for f in faults), default=None)
    h = run.scenario.sample_time
    # the statistic starts at the first scored sample: a fault present before it (from t = 0, as
    # in the paper) is judged from there, as the theory's least N counts
    scored_from = float(res.time[res.burn_in])
    onset = None if fault_onset is None else max(fault_onset, scored_from)
    found = res.assess(onset)
    assessments = {a.statistic: a.to_json_dict() for a in found}
    cumulative = found[0]
    # theory: dtheta of each monitor parameter from the bench's fault table
    dtheta = np.zeros(len(names))
    for f in faults:
        param, theta_star = monitor_fault(f)
        for a, mf in enumerate(mon.faults):
            if (mf.kind, mf.channel) == (param.kind, param.channel):
                dtheta[a] = theta_star - param.null_value
    Is = base.information_per_sample
    theory = None
    if onset is not None and np.any(dtheta):
        delta_s = float(noncentrality(dtheta, Is))
        least = mean_path = None
        if delta_s > 0:
            try:
                det = detection_sample_size(delta_s, df=res.df, threshold=res.threshold,
                                            power=POWER)
                least, mean_path = int(det.n_samples), float(det.mean_path)
            except MonitoringError:
                least = None
        theory = {"delta_s": delta_s, "dtheta": dict(zip(names, dtheta.tolist())),
                  "least_n": least, "mean_path_n": mean_path, "power": POWER,
                  "least_time": None if least is None else onset + least * h}
    k0 = cumulative.onset_index
    slope = _slope(res.W_U, k0) if k0 is not None else None
    ratio = (slope / theory["delta_s"] if slope is not None and theory is not None
             and theory["delta_s"] > 0 else None)
    # isolation (§VIII): the projected tests at the end, against the projected statistic's own
    # threshold by the same rule (K x its NoFault maximum, or the chi-square(1) level)
    rule = run.monitor.threshold
    levels = []
    for a in range(len(names)):
        if rule.h0_max_factor is not None:
            mx = float(np.nanmax(base.W_projected[:, a]))
            levels.append(max(rule.h0_max_factor * mx, float(scipy.stats.chi2.isf(rule.level, 1))))
        elif rule.value is not None:
            levels.append(rule.value)
        else:
            levels.append(float(scipy.stats.chi2.isf(rule.level, 1)))
    final_proj = res.W_projected[-1]
    isolated = [n for n, w, lv in zip(names, final_proj, levels) if w > lv]
    return {
        "faults": names,
        "fault_descriptions": list(res.fault_descriptions),
        "onset_time": onset,
        "onset_index": k0,
        "fault_onset_time": fault_onset,
        "scored_from_time": scored_from,
        "sample_time": h,
        "n_samples": int(res.time.shape[0]),
        "burn_in": res.burn_in,
        "threshold_rule": rule.describe(),
        "thresholds": res.thresholds_in_use(),
        "chi2_threshold": res.chi2_threshold,
        "nofault_max": {name: _finite(float(np.nanmax(v))) for name, v, _ in
                        base.statistic_paths()},
        "calibration": None if mon.calibration is None else mon.calibration.to_json_dict(),
        "detection": assessments,
        "alarm": _alarm_summary(cumulative, res),
        "alarms": {a.statistic: _alarm_summary(a, res) for a in found},
        "identification": None if model is None else _identification(model),
        "theory": theory,
        "slope": slope,
        "slope_ratio": ratio,
        "statistic": _finite(res.statistic),
        "projected_final": dict(zip(names, [_finite(v) for v in final_proj.tolist()])),
        "projected_levels": dict(zip(names, levels)),
        "isolated": isolated,
        "theta_hat": dict(zip(names, [_finite(v) for v in res.theta_hat.tolist()])),
        "information_per_sample": Is.tolist(),
        "score_correlation": base.score_correlation.tolist(),
    }
