"""What one scenario's report page shows: its figures (PNG) and the numbers beside them.

:func:`run_content` is called by the suite's worker right after a run's measurement, with the
monitor results still in memory, and its JSON-ready result is cached under the measurement's
key (:data:`CONTENT_FORMAT` in the key), so that a warm ``enginebench run --report`` renders
nothing.  The figures are the paper's:

- the criterion (AIC) curve of the baseline identification against state order (Fig. 1), with
  the delays' sequential LR tests (§II) and the selected basis terms beside it;
- ``W_U`` on the baseline's fault-free data with each maximum and the chi-square level
  (Fig. 2, 4);
- ``W_U`` under the fault with the theoretical mean path ``delta_s (t - onset)`` (eq. 19), the
  threshold, the measured alarm and the theoretical least N (eq. 20), and the magnified start
  (Fig. 3, 5, 7);
- the per-sample gradient with its flagged outliers, and the robust statistic beside the plain
  one when the scenario monitors it (Fig. 6);
- for several faults the joint, marginal and nuisance-projected statistics (§VIII);
- the simulated channels around the onset (afr with afr_true, stft with ltft, fpw, maf).
"""

from __future__ import annotations

import base64
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

__all__ = ["CONTENT_FORMAT", "CHANNELS_SHOWN", "run_content", "encode_figure"]

#: Part of the cached content's key: raise it when what :func:`run_content` draws changes.
CONTENT_FORMAT = 1
#: The channels drawn around the onset, where the data have them (the ECU's reaction).
CHANNELS_SHOWN = ("afr", "afr_true", "stft", "ltft", "fpw", "maf")
#: Seconds either side of the onset in the channel figure.
CHANNEL_WINDOW = 20.0


def encode_figure(fig: Any) -> dict[str, str]:
    """A :class:`bench.report.figures.Figure` as JSON (the PNG in base64)."""
    return {"name": fig.name, "caption": fig.caption,
            "png": base64.b64encode(fig.png).decode("ascii")}


def _num(x: Any) -> float | None:
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def _identification(model: Any, m: Mapping[str, Any]) -> dict[str, Any] | None:
    """The baseline model's structure: order, criterion curve, delays with their tests, terms."""
    if model is None:
        return None
    info = getattr(model, "info", None) or {}
    ident = m.get("identification") or {}
    return {"order": int(model.n_states), "criterion": info.get("criterion"),
            "criterion_curve": info.get("criterion_curve") or ident.get("criterion_curve"),
            "delays": dict(info.get("delays") or {}),
            "delay_alpha": info.get("delay_alpha"),
            "delay_tests": info.get("delay_tests"),
            "selected_terms": list(info.get("selected_terms") or ()),
            "basis": info.get("basis_kind"),
            "past_lag": info.get("past_lag"),
            "outputs": list(model.output_names), "inputs": list(model.input_channels)}


def _numbers(m: Mapping[str, Any], res: Any) -> dict[str, Any]:
    """The table of the page: I_s, delta_s, slope and ratio, detection vs theory, H0 maxima."""
    th = m.get("theory") or {}
    alarm = m["alarm"]
    onset_index = m.get("onset_index")
    detected_sample = None
    if alarm.get("detected") and alarm.get("delay_samples") is not None:
        detected_sample = int(alarm["delay_samples"])
    return {
        "faults": list(m["faults"]),
        "fault_descriptions": list(m["fault_descriptions"]),
        "information_per_sample": m["information_per_sample"],
        "score_correlation": m["score_correlation"],
        "dtheta": th.get("dtheta"),
        "delta_s": th.get("delta_s"),
        "slope": m.get("slope"),
        "slope_ratio": m.get("slope_ratio"),
        "onset_time": m.get("onset_time"),
        "onset_index": onset_index,
        "detection_samples": detected_sample,
        "detection_time": alarm.get("detection_time"),
        "theory_least_n": th.get("least_n"),
        "theory_mean_path_n": th.get("mean_path_n"),
        "theory_power": th.get("power"),
        "false_alarms": alarm.get("false_alarms"),
        "h0_max": m["nofault_max"],
        "thresholds": m["thresholds"],
        "chi2_threshold": m["chi2_threshold"],
        "threshold_rule": m["threshold_rule"],
        "outliers_flagged": int(np.asarray(res.outliers.flagged).size),
        "outlier_threshold": _num(res.outliers.threshold),
        "statistic": m.get("statistic"),
        "projected_final": m["projected_final"],
        "projected_levels": m["projected_levels"],
        "isolated": list(m["isolated"]),
        "theta_hat": m["theta_hat"],
        "n_samples": m["n_samples"],
        "sample_time": m["sample_time"],
        "burn_in": m["burn_in"],
    }


def _reproducibility(run: Any, data: Any) -> dict[str, Any]:
    """What reproduces the run: the scenario as run, seeds, FMU checksums, version (the
    command line is the report's, added when the page is written: it is not cached)."""
    from .. import __version__

    meta = dict(getattr(data, "metadata", {}) or {})
    return {"scenario_text": run.scenario.text, "source": str(run.source),
            "seed": int(run.scenario.seed), "noise_seed": meta.get("noise_seed"),
            "fmu_sha256": meta.get("fmu_sha256"),
            "package_version": __version__, "data_version": meta.get("package_version")}


def _figures(run: Any, m: Mapping[str, Any], mon: Any, data: Any, model: Any,
             ident: Mapping[str, Any] | None) -> list[Any]:
    from . import figures as F

    res, base = mon.result, mon.nofault
    h = float(m["sample_time"])
    names = list(m["faults"])
    out = []
    curve = (ident or {}).get("criterion_curve")
    if curve:
        orders = [int(o) for o, _ in curve]
        values = [float(v) for _, v in curve]
        out.append(F.criterion_curves([(f"{ident.get('basis') or 'basis'}", orders, values,
                                        int(ident["order"]))],
                                      criterion=ident.get("criterion") or "aic",
                                      yscale="symlog"))
    paths = {name: values for name, values, _ in base.statistic_paths()}
    for a, nm in enumerate(names):
        if len(names) > 1:
            paths[f"W_U[{nm}]"] = base.W_marginal[:, a]
    out.append(F.statistic_nofault(base.time, paths, chi2_level=float(base.chi2_threshold),
                                   thresholds=dict(m["thresholds"])))
    th = m.get("theory") or {}
    onset = m.get("onset_time")
    if onset is not None:
        least_time = th.get("least_time")
        mean_n = th.get("mean_path_n")
        out.append(F.statistic_fault(
            res.time, res.W_U, onset_time=float(onset), threshold=float(res.threshold),
            delta_s=th.get("delta_s"), sample_time=h,
            detection_time=m["alarm"].get("detection_time"),
            theory_time=least_time,
            mean_path_time=None if mean_n is None else float(onset) + float(mean_n) * h))
    out.append(F.gradient_outliers(res.time, res.outliers.gradient, res.outliers.flagged,
                                   names=names, w=res.W_U, w_robust=res.W_robust))
    if len(names) > 1:
        out.append(F.isolation(res.time, res.W_U,
                               {nm: res.W_marginal[:, a] for a, nm in enumerate(names)},
                               {nm: res.W_projected[:, a] for a, nm in enumerate(names)},
                               levels=dict(m["projected_levels"])))
    shown = {c: data.column(c) for c in CHANNELS_SHOWN if c in data.channels}
    if shown:
        import fmus

        from ..cosim import channel_units

        units = channel_units(fmus.ensure_fmu("engine"), fmus.ensure_fmu("ecu"), tuple(shown))
        out.append(F.channels(data.column("time"), shown,
                              onset_time=None if onset is None else float(onset),
                              window=CHANNEL_WINDOW if onset is not None else None,
                              units={c: u for c, u in units.items() if u}))
    return out


def run_content(run: Any, m: Mapping[str, Any], mon: Any, data: Any, model: Any
                ) -> dict[str, Any]:
    """A scenario's report content, JSON-ready.

    Parameters
    ----------
    run : bench.suite.load.Run
    m : mapping
        The run's measurement (:func:`bench.suite.measure.measure`).
    mon : bench.suite.measure.Monitored
        The monitor results on the scenario's and the baseline's fault-free data.
    data : bench.dataset.Dataset
        The scenario's data.
    model : identification.InnovationsModel
        The baseline model.

    Returns
    -------
    dict
        ``figures`` (list of name, caption, base64 PNG), ``numbers``, ``identification``,
        ``reproducibility``.
    """
    ident = _identification(model, m)
    figs = _figures(run, m, mon, data, model, ident)
    return {"format": CONTENT_FORMAT,
            "figures": [encode_figure(f) for f in figs],
            "numbers": _numbers(m, mon.result),
            "identification": ident,
            "reproducibility": _reproducibility(run, data)}
