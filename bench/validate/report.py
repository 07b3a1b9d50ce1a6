"""The page of ``enginebench validate --report DIR``: the Monte Carlo against the theory.

``DIR/validate-<scenario>.html``, self-contained like the suite's pages (:mod:`bench.report.html`):
the table of the comparisons (KS statistics and p-values of ``W_U`` at a fixed N under H0 and
under the fault, the false-alarm rate against alpha, the detection probability at the least N
against the power, the slope against delta_s, the paper's rule) and the figures: the QQ plots
against chi-square(d) (eq. 12) and the noncentral chi-square(d, N delta_s) (eq. 19), and the
distribution of the detection times against the least N of eq. 20 and the mean path.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["validation_figures", "validation_page", "write_validation_report", "ROWS"]

#: The table's rows: (dotted key in the result's JSON, label).
ROWS = (
    ("h0.n", "fixed N of the distribution tests [samples]"),
    ("h0.distribution", "H0 distribution"),
    ("h0.ks_statistic", "H0: KS statistic of W_U(N)"),
    ("h0.ks_pvalue", "H0: KS p-value"),
    ("h0.mean", "H0: mean of W_U(N) (theory: d)"),
    ("false_alarm.level", "chi-square level"),
    ("false_alarm.alpha", "alpha"),
    ("false_alarm.rate", "false-alarm rate at the level"),
    ("false_alarm.mc_se", "its Monte Carlo standard error"),
    ("false_alarm.z", "z against alpha"),
    ("false_alarm.any_alarm_rate", "runs with any alarm on the NoFault record"),
    ("fault.distribution", "fault distribution"),
    ("fault.ks_statistic", "fault: KS statistic of W_U(N)"),
    ("fault.ks_pvalue", "fault: KS p-value"),
    ("fault.mean", "fault: mean of W_U(N)"),
    ("fault.theory_mean", "fault: theoretical mean d + N delta_s"),
    ("fault_exact.distribution", "fault distribution of the exact mean shift"),
    ("fault_exact.ks_statistic", "fault: KS statistic against it"),
    ("fault_exact.ks_pvalue", "fault: KS p-value against it"),
    ("fault_exact.power_at_least_n", "its power at the least N"),
    ("fault_exact.detection.z", "z of the detection probability against it"),
    ("detection.least_n", "least N at the power (eq. 20) [samples]"),
    ("detection.achieved_power", "its power"),
    ("detection.probability", "detection probability at the least N"),
    ("detection.mc_se", "its Monte Carlo standard error"),
    ("detection.z", "z against the power"),
    ("detection.mean_path_n", "mean path at the threshold [samples]"),
    ("detection.first_passage.median", "first passage, median [samples]"),
    ("slope.delta_s", "delta_s per sample (eq. 19)"),
    ("slope.ratio_mean", "measured slope / delta_s, mean"),
    ("slope.ratio_sd", "its spread (s.d.)"),
    ("slope.delta_exact", "delta_exact: slope of the exact mean shift's noncentrality"),
    ("slope.ratio_exact_mean", "measured slope / delta_exact, mean"),
    ("slope.delta_s_over_exact", "delta_s / delta_exact"),
    ("rule.factor", "the paper's rule: K x the NoFault maximum"),
    ("rule.threshold.mean", "rule threshold, mean"),
    ("rule.predicted_samples.mean", "N = threshold / slope, mean [samples]"),
    ("rule.detection_samples.mean", "alarm at the rule's threshold, mean [samples]"),
)


def _get(d: Mapping[str, Any], dotted: str) -> Any:
    for part in dotted.split("."):
        if not isinstance(d, Mapping) or part not in d:
            return None
        d = d[part]
    return d


def _plotting_positions(k: int) -> np.ndarray:
    return (np.arange(1, k + 1) - 0.5) / k


def validation_figures(result: Mapping[str, Any]) -> list[Any]:
    """The QQ plots and the detection-time distribution of a validation (its JSON)."""
    import scipy.stats

    from ..report import figures as F

    reps = result["replications"]
    d = int(result["df"])
    panels = []
    h0 = np.sort([r["h0_fixed"] for r in reps if r.get("h0_fixed") is not None])
    if h0.size:
        q = scipy.stats.chi2(d).ppf(_plotting_positions(h0.size))
        panels.append((f"H0: W_U({result['h0']['n']}) vs chi2({d})", h0, q))
    fault = result.get("fault")
    out = []
    if fault is not None:
        fv = np.sort([r["fault_fixed"] for r in reps if r.get("fault_fixed") is not None])
        if fv.size:
            lam = float(fault["noncentrality"])
            dist = scipy.stats.ncx2(d, lam) if lam > 0 else scipy.stats.chi2(d)
            panels.append((f"fault: W_U({fault['n']}) vs {fault['distribution']}", fv,
                           dist.ppf(_plotting_positions(fv.size))))
            exact = result.get("fault_exact")
            if exact is not None and not np.isclose(exact["noncentrality"], lam, rtol=1e-6):
                lx = float(exact["noncentrality"])
                dx = scipy.stats.ncx2(d, lx) if lx > 0 else scipy.stats.chi2(d)
                panels.append((f"fault: W_U({fault['n']}) vs {exact['distribution']} (exact "
                               "mean shift)", fv, dx.ppf(_plotting_positions(fv.size))))
    if panels:
        out.append(F.qq_plot(panels))
    det = result.get("detection")
    if det is not None:
        samples = [np.nan if r.get("detection_samples") is None else r["detection_samples"]
                   for r in reps]
        out.append(F.detection_times(samples, least_n=det.get("least_n"),
                                     mean_path_n=det.get("mean_path_n"),
                                     power=det.get("achieved_power"),
                                     sample_time=(result.get("setup") or {}).get("sample_time")))
    return out


def validation_page(result: Mapping[str, Any], figures: list[Mapping[str, str]]) -> str:
    """The HTML page: the comparisons' table (``data-key`` = the dotted JSON key) and the
    figures."""
    from ..report.html import _e, fmt, figure_html, page

    rows = "".join(f'<tr><th>{_e(label)}</th><td data-key="{_e(key)}">'
                   f"{_e(fmt(_get(result, key)))}</td></tr>"
                   for key, label in ROWS if _get(result, key) is not None)
    body = (f"<h1>Validation of {_e(result['scenario'])} on the {_e(result['plant'])} plant</h1>"
            f"<p class=\"muted\">{_e(result['runs'])} noise replications (the excitation and the "
            "baseline model fixed); every number is also in the JSON that "
            "<code>enginebench validate</code> wrote.</p>"
            f'<h2>Monte Carlo against the theory</h2><table id="validation">{rows}</table>'
            "<h2>Figures</h2>" + "".join(figure_html(f) for f in figures))
    return page(f"validate {result['scenario']} - enginebench", body)


def write_validation_report(result: Mapping[str, Any], report_dir: str | Path,
                            stem: str) -> Path:
    """Write ``report_dir/validate-<stem>.html`` (atomically) and return its path."""
    from ..dataset import atomic_write
    from ..report.content import encode_figure
    from ..report.write import check_report_dir

    out = check_report_dir(Path(report_dir))
    figs = [encode_figure(f) for f in validation_figures(result)]
    text = validation_page(result, figs)
    path = out / f"validate-{stem}.html"
    atomic_write(path, lambda tmp: Path(tmp).write_text(text, encoding="utf-8"),
                 what="the report")
    return path
