"""Detection-time theory (§IX, eqs. 19-20) against brute force and the paper's numbers."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.stats
from hypothesis import given, settings
from hypothesis import strategies as st

from monitoring import detection_sample_size, noncentrality


def test_paper_growth_rates():
    assert noncentrality(0.2, 100.0) == pytest.approx(4.0)          # eq. 14
    assert noncentrality(-0.3, 1.3) == pytest.approx(0.117)         # eq. 18
    Is = np.array([[100.0, 3.0], [3.0, 1.3]])
    dt = np.array([0.2, -0.3])
    assert noncentrality(dt, Is) == pytest.approx(4.0 + 0.117 - 2 * 0.06 * 3.0)


def _brute(delta_s, df, h, power):
    n = 0
    while True:
        p = scipy.stats.chi2.sf(h, df) if n == 0 else scipy.stats.ncx2.sf(h, df, n * delta_s)
        if p >= power:
            return n
        n += 1


@pytest.mark.parametrize("delta_s,df,alpha,power", [
    (0.117, 1, 0.01, 0.9), (4.0, 1, 0.001, 0.99), (0.01, 2, 0.05, 0.5), (0.3, 3, 1e-4, 0.8)])
def test_least_sample_size_is_exact(delta_s, df, alpha, power):
    res = detection_sample_size(delta_s, df=df, alpha=alpha, power=power)
    h = scipy.stats.chi2.isf(alpha, df)
    assert res.threshold == pytest.approx(h)
    assert res.n_samples == _brute(delta_s, df, h, power)
    assert res.achieved_power >= power
    assert res.mean_path == pytest.approx((h - df) / delta_s)
    assert res.slope == delta_s


def test_given_threshold_and_paper_example():
    # §IX: threshold 500 at slope 0.25 -> about 2000 samples on the mean path (the paper
    # divides h by delta_s; the mean path d + N delta_s crosses at (h - d) / delta_s).
    res = detection_sample_size(0.25, df=1, threshold=500.0, power=0.5)
    assert res.mean_path == pytest.approx(499 / 0.25)
    assert res.n_samples == _brute(0.25, 1, 500.0, 0.5)
    assert abs(res.n_samples - res.mean_path) < 10  # the median path is close to the mean
    assert "least N" in res.summary()


def test_mean_path_is_never_negative():
    # A threshold below the mean d of the central chi-square: the mean path d + N delta_s is
    # above h from the start, so it "crosses" at N = 0, not at the negative (h - d) / delta_s.
    res = detection_sample_size(4.0, df=1, threshold=0.5, power=0.9)
    assert res.mean_path == 0.0
    assert res.n_samples == _brute(4.0, 1, 0.5, 0.9)
    res = detection_sample_size(0.5, df=3, threshold=2.0, power=0.5)
    assert res.mean_path == 0.0


@settings(max_examples=30, deadline=None)
@given(st.floats(0.01, 5.0), st.floats(1.01, 3.0), st.integers(1, 3))
def test_sample_size_decreases_with_fault_size(delta_s, factor, df):
    small = detection_sample_size(delta_s, df=df, alpha=0.01, power=0.9).n_samples
    large = detection_sample_size(delta_s * factor, df=df, alpha=0.01, power=0.9).n_samples
    assert large <= small
