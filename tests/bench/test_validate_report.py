"""The page of ``enginebench validate --report`` (:mod:`bench.validate.report`): it parses, shows
the QQ plots and the detection-time distribution, every number of its table is the JSON's, and
it refers to nothing on the network.  The result is a synthetic one with the shape that
:func:`bench.validate.validate` writes (its Monte Carlo is tested in test_validate.py)."""

from __future__ import annotations

import base64
import re

import numpy as np
import pytest
import scipy.stats

from bench.report.html import fmt
from bench.validate.report import ROWS, validation_page, write_validation_report

from .test_report import parse  # the report tests' strict parser


@pytest.fixture(scope="module")
def result() -> dict:
    rng = np.random.default_rng(4)
    k, lam = 60, 14.9
    h0 = scipy.stats.chi2(1).rvs(k, random_state=rng)
    fault = scipy.stats.ncx2(1, lam).rvs(k, random_state=rng)
    first = rng.integers(0, 500, k).astype(float)
    first[:3] = np.nan
    reps = [{"h0_fixed": float(a), "fault_fixed": float(b),
             "detection_samples": None if np.isnan(c) else int(c)}
            for a, b, c in zip(h0, fault, first)]
    return {"scenario": "bias_surrogate", "plant": "surrogate", "runs": k, "df": 1,
            "chi2_level": 6.635,
            "h0": {"n": 506, "distribution": "chi2(1)", "ks_statistic": 0.07, "ks_pvalue": 0.9,
                   "mean": float(h0.mean())},
            "false_alarm": {"level": 6.635, "alpha": 0.01, "rate": 0.0167, "mc_se": 0.0128,
                            "z": 0.5, "any_alarm_rate": 0.3},
            "fault": {"n": 506, "noncentrality": lam, "distribution": f"ncx2(1, {lam})",
                      "ks_statistic": 0.08, "ks_pvalue": 0.8, "mean": float(fault.mean()),
                      "theory_mean": 1 + lam},
            "fault_exact": {"n": 506, "noncentrality": 12.1, "distribution": "ncx2(1, 12.1)",
                            "ks_statistic": 0.09, "ks_pvalue": 0.7, "power_at_least_n": 0.85,
                            "detection": {"z": 0.3}},
            "detection": {"least_n": 506, "achieved_power": 0.9003, "probability": 0.9,
                          "mc_se": 0.04, "z": 0.0, "mean_path_n": 191.4,
                          "first_passage": {"median": 200.0}},
            "slope": {"delta_s": 0.0294, "ratio_mean": 1.0, "ratio_sd": 0.03,
                      "delta_exact": 0.024, "ratio_exact_mean": 1.0, "delta_s_over_exact": 1.2},
            "rule": {"factor": 2.0, "threshold": {"mean": 11.0},
                     "predicted_samples": {"mean": 380.0}, "detection_samples": {"mean": 330.0}},
            "setup": {"sample_time": 0.01}, "replications": reps}


def test_the_page_shows_the_figures_and_the_numbers(result: dict, tmp_path) -> None:
    path = write_validation_report(result, tmp_path / "rep", "bias_surrogate")
    assert path.name == "validate-bias_surrogate.html"
    text = path.read_text(encoding="utf-8")
    page = parse(text)
    assert page.figures == ["qq", "detection-times"]
    for src in page.images:
        assert base64.b64decode(src.split(",", 1)[1])[:4] == b"\x89PNG"
    cells = page.cells["validation"]
    assert len(cells) == len(ROWS)
    for key, shown in cells.items():
        value = result
        for part in key.split("."):
            value = value[part]
        assert shown == fmt(value), key
    assert b"http://" not in path.read_bytes() and b"https://" not in path.read_bytes()
    assert not re.search(r"<(script|link)\b", text)


def test_without_a_fault_only_the_h0_plot(result: dict) -> None:
    from bench.validate.report import validation_figures

    h0_only = {k: v for k, v in result.items() if k not in ("fault", "detection")}
    figs = validation_figures(h0_only)
    assert [f.name for f in figs] == ["qq"]
    page = parse(validation_page(h0_only, []))
    assert "fault.ks_pvalue" not in page.cells["validation"]
