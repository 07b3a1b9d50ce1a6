"""The report's figures (bench.report.figures): PNG out, captions, decimation, edge cases.

The decimation oracle is a brute-force per-bin min/max; the figures are checked as files (PNG
signature, chunks, decoded size), by their captions' numbers against values worked out here
(the mean path's threshold crossing ``onset + threshold / delta_s * h``, each path's maximum)
and by not raising on the edge cases a scenario catalogue produces (all-NaN paths, no alarm,
no theory, no outliers).
"""

from __future__ import annotations

import io
import struct
import zlib

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from bench.report import figures as F

# matplotlib's own warnings (identical limits, log of non-positive data) are failures here
pytestmark = pytest.mark.filterwarnings("error")

H = 0.01  # s


# --------------------------------------------------------------------------------------------
# synthetic but realistic data: chi-square-like noise before the onset, slope delta_s after


def _record(n: int = 3000, onset_k: int = 1000, delta_s: float = 0.5, seed: int = 0):
    rng = np.random.default_rng(seed)
    t = H * np.arange(n)
    z = np.cumsum(rng.standard_normal(n)) / np.sqrt(np.arange(1, n + 1))
    w = z**2
    w[onset_k:] += delta_s * np.arange(n - onset_k)
    w[:29] = np.nan  # burn-in
    return t, w


def _png_chunks(png: bytes) -> list[bytes]:
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    out, k = [], 8
    while k < len(png):
        (length,) = struct.unpack(">I", png[k:k + 4])
        kind = png[k + 4:k + 8]
        crc = png[k + 8 + length:k + 12 + length]
        assert struct.unpack(">I", crc)[0] == zlib.crc32(png[k + 4:k + 8 + length])
        out.append(kind)
        k += 12 + length
    return out


def _check(fig: F.Figure, name: str) -> np.ndarray:
    """The file-level contract of every figure; returns the decoded image."""
    import matplotlib.image as mpimg

    assert isinstance(fig, F.Figure)
    assert fig.name == name
    assert fig.png.startswith(b"\x89PNG")
    assert b"http" not in fig.png.lower()
    chunks = _png_chunks(fig.png)
    # pixels only: no text/time chunks (no software name, no URL, nothing that varies)
    assert set(chunks) <= {b"IHDR", b"PLTE", b"tRNS", b"pHYs", b"IDAT", b"IEND"}, chunks
    img = mpimg.imread(io.BytesIO(fig.png))
    assert img.shape[:2] == (fig.height, fig.width)
    assert 800 <= fig.width <= 900  # 8-9 in at 100 dpi
    assert 250 <= fig.height <= 1400
    # something was drawn: not a blank page
    assert float(np.std(img[..., :3])) > 0.02
    assert fig.caption and fig.caption.endswith(".")
    assert name in fig.summary()
    return img


# --------------------------------------------------------------------------------------------
# decimate


def _brute_envelope(y: np.ndarray, max_points: int) -> list[tuple[float, float]]:
    """Per-bin (min, max) of the finite values, bins as documented: b = ceil(n / (mp // 2))."""
    n = y.size
    b = -(-n // (max_points // 2))
    out = []
    for start in range(0, n, b):
        seg = y[start:start + b]
        seg = seg[np.isfinite(seg)]
        out.append((float(seg.min()), float(seg.max())) if seg.size else (np.nan, np.nan))
    return out


def test_decimate_is_exact_for_short_inputs():
    t = np.arange(7.0)
    y = np.array([1.0, np.nan, 3.0, -2.0, 5.0, 5.0, 0.0])
    t2, y2 = F.decimate(t, y, max_points=7)
    np.testing.assert_array_equal(t2, t)
    np.testing.assert_array_equal(y2, y)
    assert t2 is not t and y2 is not y  # copies
    t3, y3 = F.decimate(list(t), list(y))
    np.testing.assert_array_equal(y3, y)


@pytest.mark.parametrize("n, max_points", [(2001, 2000), (10_000, 2000), (100_000, 2000),
                                           (12_345, 100), (5, 2), (1000, 3)])
def test_decimate_against_brute_force_envelope(n, max_points):
    rng = np.random.default_rng(n)
    t = H * np.arange(n) + 3.0
    y = np.cumsum(rng.standard_normal(n))
    y[rng.random(n) < 0.01] = np.nan
    t2, y2 = F.decimate(t, y, max_points=max_points)
    assert t2.shape == y2.shape and t2.size <= max_points
    env = _brute_envelope(y, max_points)
    assert t2.size == 2 * len(env)
    got = list(zip(y2[0::2], y2[1::2]))
    for (lo, hi), (a, b) in zip(env, got):
        if np.isnan(lo):
            assert np.isnan(a) and np.isnan(b)
        else:
            assert sorted((a, b)) == [lo, hi]
    # every point is a sample of the input, in time order
    assert np.all(np.diff(t2) >= 0)
    k = np.round((t2 - 3.0) / H).astype(int)
    np.testing.assert_allclose(t[k], t2)
    same = np.isfinite(y2)
    np.testing.assert_array_equal(y[k][same], y2[same])
    assert np.nanmin(y2) == np.nanmin(y) and np.nanmax(y2) == np.nanmax(y)


def test_decimate_keeps_nan_gaps_and_constant_input():
    n = 50_000
    t = np.arange(n, dtype=float)
    y = np.ones(n)
    t2, y2 = F.decimate(t, y)
    assert np.all(y2 == 1.0) and t2[0] == 0.0
    y[:10_000] = np.nan  # burn-in: whole bins of NaN stay NaN (a gap, not a line to zero)
    t2, y2 = F.decimate(t, y)
    assert np.isnan(y2[t2 < 9_900]).all()
    assert np.isfinite(y2[t2 >= 10_100]).all()
    allnan = np.full(n, np.nan)
    t2, y2 = F.decimate(t, allnan)
    assert np.isnan(y2).all() and np.all(np.diff(t2) >= 0) and t2.max() < n


def test_decimate_rejects_bad_arguments():
    with pytest.raises(ValueError, match=r"same shape"):
        F.decimate(np.arange(5.0), np.arange(4.0))
    with pytest.raises(ValueError, match="at least 2"):
        F.decimate(np.arange(5.0), np.arange(5.0), max_points=1)
    with pytest.raises(TypeError, match="max_points"):
        F.decimate(np.arange(5.0), np.arange(5.0), max_points=2.5)


@settings(max_examples=60, deadline=None)
@given(y=arrays(np.float64, st.integers(1, 3000),
                elements=st.one_of(st.floats(-1e6, 1e6), st.just(np.nan))),
       max_points=st.integers(2, 400))
def test_decimate_properties(y, max_points):
    t = np.arange(y.size, dtype=float)
    t2, y2 = F.decimate(t, y, max_points=max_points)
    assert t2.size <= max_points
    assert np.all(np.diff(t2) >= 0)
    if np.isfinite(y).any():
        assert np.nanmin(y2) == np.nanmin(y) and np.nanmax(y2) == np.nanmax(y)
    else:
        assert np.isnan(y2).all()


# --------------------------------------------------------------------------------------------
# Fig. 1


def _aic_curve(orders, best, base):
    return base + 40.0 * (orders - best) ** 2


def test_criterion_curves_several_structures():
    o = np.arange(1, 21)
    curves = [("quadratic, delays removed", o, _aic_curve(o, 7, -434_466.0), 7),
              ("quadratic, delays not removed", o, _aic_curve(o, 16, -433_900.0), 16)]
    fig = F.criterion_curves(curves)
    _check(fig, "criterion")
    assert "Fig. 1" in fig.caption
    assert "-434,466" in fig.caption  # the common offset is stated
    assert "7 states" in fig.caption and "16 states" in fig.caption


def test_criterion_curves_single_curve_lists_and_options():
    fig = F.criterion_curves([("quadratic", [1, 2, 3, 4], [5.0, 2.0, 1.0, 3.0], 3)],
                             criterion="bic", relative="each", yscale="symlog", name="bic-1")
    _check(fig, "bic-1")
    assert "BIC" in fig.caption and "own minimum" in fig.caption
    # a NaN order (not computed) and no offset
    fig = F.criterion_curves([("q", [1, 2, 3], [np.nan, 2.0, 1.0], 3)], relative="none")
    _check(fig, "criterion")


def test_criterion_curves_rejects_bad_curves():
    with pytest.raises(ValueError, match="at least one"):
        F.criterion_curves([])
    with pytest.raises(ValueError, match=r"chosen must be one of its orders \[1, 2, 3\]"):
        F.criterion_curves([("q", [1, 2, 3], [3.0, 2.0, 1.0], 5)])
    with pytest.raises(ValueError, match=r"values must have shape \(3,\) like orders"):
        F.criterion_curves([("q", [1, 2, 3], [3.0, 2.0], 2)])
    with pytest.raises(ValueError, match="integers"):
        F.criterion_curves([("q", [1, 2.5, 3], [3.0, 2.0, 1.0], 3)])
    with pytest.raises(ValueError, match="relative"):
        F.criterion_curves([("q", [1, 2], [3.0, 2.0], 2)], relative="median")
    with pytest.raises(TypeError):
        F.criterion_curves([("q", [1, 2], [3.0, 2.0], 2)], "aic")  # keyword-only


# --------------------------------------------------------------------------------------------
# Fig. 2 / 4


def test_statistic_nofault_maxima_in_caption():
    t, w = _record(delta_s=0.0)
    _, w2 = _record(delta_s=0.0, seed=1)
    fig = F.statistic_nofault(t, {"cumulative": w, "W_U[afr_bias]": w2}, chi2_level=6.635,
                              thresholds={"cumulative": 30.0, "window": float("inf")})
    _check(fig, "statistic-nofault")
    assert "Fig. 2" in fig.caption and "4" in fig.caption
    k = int(np.nanargmax(w))
    assert f"cumulative max {np.nanmax(w):.3g} at {t[k]:.3g} s" in fig.caption
    assert "thresholds in use cumulative 30" in fig.caption
    assert "window" not in fig.caption.split("thresholds in use")[1]  # inf: disabled, not drawn


def test_statistic_nofault_all_nan_path_and_level_dict():
    t, w = _record(delta_s=0.0)
    fig = F.statistic_nofault(t, {"cumulative": w, "glr": np.full(t.size, np.nan)},
                              chi2_level={"d=1": 6.63, "d=2": 9.21}, logy=True)
    _check(fig, "statistic-nofault")
    assert "glr no finite values" in fig.caption
    fig = F.statistic_nofault(t[:1], {"w": w[30:31]}, chi2_level=None)
    _check(fig, "statistic-nofault")


def test_statistic_nofault_rejects_bad_paths():
    t, w = _record()
    with pytest.raises(ValueError, match=r"paths\['x'\] must have shape \(3000,\) like time"):
        F.statistic_nofault(t, {"x": w[:-1]}, chi2_level=6.6)
    with pytest.raises(TypeError, match="dict"):
        F.statistic_nofault(t, [w], chi2_level=6.6)
    with pytest.raises(ValueError, match="chi2_level must be finite"):
        F.statistic_nofault(t, {"x": w}, chi2_level=float("nan"))
    with pytest.raises(ValueError, match="non-decreasing"):
        F.statistic_nofault(t[::-1], {"x": w}, chi2_level=6.6)


# --------------------------------------------------------------------------------------------
# Fig. 3 / 5 / 7


def test_statistic_fault_theory_and_alarm():
    ds, thr, onset = 0.5, 40.0, 10.0
    t, w = _record(delta_s=ds)
    det = float(t[np.flatnonzero((w > thr) & (t >= onset))[0]])
    fig = F.statistic_fault(t, w, onset_time=onset, threshold=thr, delta_s=ds, sample_time=H,
                            detection_time=det, theory_time=onset + 95 * H)
    _check(fig, "statistic-fault")
    assert "Fig. 3" in fig.caption and "eq. 19" in fig.caption and "eq. 20" in fig.caption
    # the mean path reaches the threshold after thr / delta_s samples (eq. 19)
    assert f"at the threshold +{thr / ds * H:.3g} s" in fig.caption
    assert f"alarm +{det - onset:.3g} s" in fig.caption
    assert "95 samples" in fig.caption
    # magnified span: 3x the longest delay (0.95 s), from 15 % of it before the onset
    assert "magnified start (3.28 s from 9.57 s)" in fig.caption


def test_statistic_fault_without_alarm_or_theory():
    t, w = _record(delta_s=0.0)
    fig = F.statistic_fault(t, w, onset_time=10.0, threshold=float("inf"), delta_s=None,
                            sample_time=H)
    _check(fig, "statistic-fault")
    assert "not detected" in fig.caption and "eq. 19" not in fig.caption
    # fault present from the start, magnified span given, all-NaN statistic, no threshold
    fig = F.statistic_fault(t, np.full(t.size, np.nan), onset_time=0.29, threshold=None,
                            delta_s=0.1, sample_time=H, magnify_seconds=1.0, name="nan-fault")
    _check(fig, "nan-fault")
    # the onset after the record's end
    fig = F.statistic_fault(t, w, onset_time=1e4, threshold=5.0, delta_s=0.1, sample_time=H)
    _check(fig, "statistic-fault")


def test_statistic_fault_rejects_bad_numbers():
    t, w = _record()
    kw = dict(onset_time=10.0, threshold=40.0, delta_s=0.5, sample_time=H)
    with pytest.raises(ValueError, match="sample_time must be positive"):
        F.statistic_fault(t, w, **{**kw, "sample_time": 0.0})
    with pytest.raises(ValueError, match="threshold must be finite"):
        F.statistic_fault(t, w, **{**kw, "threshold": float("nan")})
    with pytest.raises(ValueError, match="delta_s must be non-negative"):
        F.statistic_fault(t, w, **{**kw, "delta_s": -1.0})
    with pytest.raises(TypeError, match="onset_time must be a number"):
        F.statistic_fault(t, w, **{**kw, "onset_time": "10"})
    with pytest.raises(ValueError, match=r"w must have shape \(3000,\) like time"):
        F.statistic_fault(t, w[:10], **kw)
    with pytest.raises(ValueError, match="slug"):
        F.statistic_fault(t, w, **kw, name="Fig 3")


# --------------------------------------------------------------------------------------------
# Fig. 6


def test_gradient_outliers_with_statistics():
    n = 5000
    rng = np.random.default_rng(3)
    t = H * np.arange(n)
    score = rng.standard_normal((n, 2))
    flagged = np.array([100, 2500, 4000])
    score[flagged, 1] = 30.0
    w = np.cumsum(score[:, 1] ** 2) / np.arange(1, n + 1)
    fig = F.gradient_outliers(t, score, flagged, names=["afr_bias", "injector"], w=w,
                              w_robust=0.9 * w)
    img = _check(fig, "gradient-outliers")
    assert "Fig. 6" in fig.caption and "3 flagged" in fig.caption
    # three panels are taller than one
    one = F.gradient_outliers(t, score[:, 0], [], names=["afr_bias"])
    _check(one, "gradient-outliers")
    assert img.shape[0] > one.height
    assert "0 flagged" in one.caption


def test_gradient_outliers_mask_and_bad_indices():
    n = 400
    t = H * np.arange(n)
    score = np.zeros((n, 1))
    mask = np.zeros(n, dtype=bool)
    mask[[5, 7]] = True
    fig = F.gradient_outliers(t, score, mask, names=["b"], w=np.full(n, np.nan))
    _check(fig, "gradient-outliers")
    assert "2 flagged" in fig.caption
    with pytest.raises(ValueError, match=r"flagged indices must lie in \[0, 400\)"):
        F.gradient_outliers(t, score, [400], names=["b"])
    with pytest.raises(ValueError, match="names must hold 1"):
        F.gradient_outliers(t, score, [], names=["a", "b"])
    with pytest.raises(ValueError, match=r"score must have shape \(400, d\)"):
        F.gradient_outliers(t, score.T, [], names=["b"])


# --------------------------------------------------------------------------------------------
# §VIII


def test_isolation_joint_marginal_projected():
    t, w = _record(delta_s=0.5)
    _, w0 = _record(delta_s=0.0, seed=5)
    fig = F.isolation(t, w + w0, {"afr_bias": w0, "injector": w}, {"afr_bias": w0 * 0.9,
                                                                   "injector": w * 0.95},
                      levels={"afr_bias": 6.63, "injector": 6.63}, onset_time=10.0)
    _check(fig, "isolation")
    assert "§VIII" in fig.caption and "levels afr_bias 6.63" in fig.caption
    fig = F.isolation(t, w, {}, {"a": np.full(t.size, np.nan)}, yscale="linear")
    _check(fig, "isolation")
    assert "a n/a" in fig.caption
    with pytest.raises(ValueError, match="yscale"):
        F.isolation(t, w, {}, {}, yscale="log")


# --------------------------------------------------------------------------------------------
# channels


def test_channel_groups():
    g = F._groups(["afr", "afr_true", "stft", "ltft", "fpw", "maf"])
    assert g == [["afr", "afr_true"], ["stft", "ltft"], ["fpw"], ["maf"]]
    # order of first appearance; a lone _true or trim has its own panel
    assert F._groups(["ltft", "maf", "stft", "map_true"]) == [["ltft", "stft"], ["maf"],
                                                              ["map_true"]]
    assert F._groups(["afr_true", "afr"]) == [["afr_true", "afr"]]


def test_channels_around_onset_with_units():
    n = 6000
    t = H * np.arange(n)
    rng = np.random.default_rng(2)
    ch = {"afr": 14.7 + 0.1 * rng.standard_normal(n), "afr_true": np.full(n, 14.7),
          "stft": np.where(t > 30, 0.05, 0.0), "ltft": np.zeros(n),
          "fpw": 3 + np.sin(t), "maf": 20 + np.cos(t)}
    fig = F.channels(t, ch, onset_time=30.0, window=5.0, units={"fpw": "ms", "maf": "g/s"})
    _check(fig, "channels")
    assert "from 25 s to 35 s" in fig.caption and "onset at 30 s" in fig.caption
    # default span 10 s either side, clipped to the record; no onset: the whole record
    assert "from 20 s to 40 s" in F.channels(t, ch, onset_time=30.0).caption
    assert "from 0 s to 60 s" in F.channels(t, {"maf": ch["maf"]}).caption
    # an onset outside the record shows its nearest end
    fig = F.channels(t, {"fpw": ch["fpw"]}, onset_time=500.0, window=5.0)
    _check(fig, "channels")
    assert "from 50 s to 60 s" in fig.caption
    with pytest.raises(ValueError, match="at least one channel"):
        F.channels(t, {})
    with pytest.raises(ValueError, match="window must be positive"):
        F.channels(t, ch, onset_time=30.0, window=-1.0)


# --------------------------------------------------------------------------------------------
# sweeps


def test_sweep_detection_with_misses_and_theory():
    sizes = np.repeat([0.05, 0.1, 0.2, 0.4], 2)
    theory = 40.0 / (sizes**2 * 100.0) * H
    measured = theory * 1.2
    measured[:2] = np.nan
    fig = F.sweep_detection(sizes, measured, theory_least=theory * 1.3, theory_mean=theory,
                            xlabel="afr bias [-]")
    _check(fig, "sweep-detection")
    assert "2 not detected" in fig.caption and "eq. 20" in fig.caption
    # nothing detected, a single point, an undetectable theory
    fig = F.sweep_detection([0.1], [np.nan], theory_least=[np.inf], xlabel="gamma [-]",
                            logy=False)
    _check(fig, "sweep-detection")
    with pytest.raises(TypeError, match="xlabel"):
        F.sweep_detection([0.1], [1.0], xlabel="")
    with pytest.raises(ValueError, match=r"measured must have shape \(2,\) like sizes"):
        F.sweep_detection([0.1, 0.2], [1.0], xlabel="x [-]")


# --------------------------------------------------------------------------------------------
# the module as a whole


def test_rendering_is_deterministic_and_figure_is_frozen():
    t, w = _record()
    a = F.statistic_fault(t, w, onset_time=10.0, threshold=40.0, delta_s=0.5, sample_time=H)
    b = F.statistic_fault(t, w, onset_time=10.0, threshold=40.0, delta_s=0.5, sample_time=H)
    assert a == b  # same bytes: report content can be cached and compared
    with pytest.raises(AttributeError):
        a.caption = "x"  # type: ignore[misc]


def test_legend_goes_to_the_emptiest_corner():
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure as MplFigure

    fig = MplFigure(figsize=(8, 3))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    x = np.linspace(0, 1, 500)
    ax.plot(x, 1 - x, label="falling")  # data fill the upper left and the lower right
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1)
    assert F._quiet_corner(ax, 1, 7) in ("upper right", "lower left")
    ax.plot(x, np.full_like(x, 0.05), label="floor")
    assert F._quiet_corner(ax, 2, 7) == "upper right"


def test_public_surface_is_documented():
    import inspect

    for nm in F.__all__:
        obj = getattr(F, nm)
        doc = inspect.getdoc(obj) or ""
        assert doc, nm
        if inspect.isfunction(obj):
            sig = inspect.signature(obj)
            for p in sig.parameters:
                assert f"{p} :" in doc or f", {p}" in doc or f"{p}," in doc, (nm, p)
            if nm != "decimate":
                assert any(s in doc for s in ("Fig. ", "§")), nm


# --------------------------------------------------------------------------------------------
# validation


def test_qq_plot_panels_and_bad_shapes():
    import scipy.stats

    rng = np.random.default_rng(2)
    obs = np.sort(scipy.stats.chi2(1).rvs(100, random_state=rng))
    q = scipy.stats.chi2(1).ppf((np.arange(1, 101) - 0.5) / 100)
    fig = F.qq_plot([("H0: W_U vs chi2(1)", obs, q), ("fault", obs + 3, q + 3)])
    _check(fig, "qq")
    assert "H0: W_U vs chi2(1); fault" in fig.caption and "eq. 19" in fig.caption
    with pytest.raises(ValueError, match="one length"):
        F.qq_plot([("x", obs, q[:-1])])
    with pytest.raises(ValueError, match="at least one"):
        F.qq_plot([])


def test_detection_times_with_misses_and_theory():
    x = np.r_[np.arange(40.0), [np.nan] * 5]
    fig = F.detection_times(x, least_n=30, mean_path_n=12.5, power=0.9, sample_time=H)
    _check(fig, "detection-times")
    assert "45 replications (40 detected)" in fig.caption
    _check(F.detection_times([np.nan, np.nan]), "detection-times")  # nothing detected
