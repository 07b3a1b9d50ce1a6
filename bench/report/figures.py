"""The scenario report's figures: plain arrays in, PNG bytes and a caption out.

Each public function draws one of the paper's figures or sections (numbered as in ``../seed/``) from numpy
arrays, floats and dicts, and returns a :class:`Figure`: a stable slug (an HTML anchor or file
name), the caption (with the paper's figure number; not drawn on the image) and the PNG.

- :func:`criterion_curves` -- AIC (or another criterion) against state order (Fig. 1);
- :func:`statistic_nofault` -- ``W_U`` on fault-free data, maxima and chi-square level
  (Fig. 2, 4);
- :func:`statistic_fault` -- ``W_U`` under a fault with the threshold, the theoretical mean path
  ``delta_s (t - onset) / h`` (eq. 19), the measured alarm and the least ``N`` of eq. 20, and the
  magnified start (Fig. 3, 5, 7);
- :func:`gradient_outliers` -- the per-sample gradient with flagged outliers, plain and robust
  statistic (Fig. 6);
- :func:`isolation` -- joint, marginal and nuisance-projected statistics (§VIII);
- :func:`channels` -- the simulated channels around the onset (the data behind §VI-VII);
- :func:`sweep_detection` -- detection delay against fault size with the theory (§IX).

Rendering uses :class:`matplotlib.figure.Figure` with the Agg canvas directly, never pyplot: no
global figure registry, nothing to close, safe in worker threads and processes.  matplotlib is
imported inside the functions, so importing this module costs nothing.  Long series are
reduced by :func:`decimate` (a per-bin min/max envelope) before drawing, the layout has fixed
margins (no measuring pass) and the PNG is a 256-colour palette: a figure of 100,000-sample
records renders in 0.07-0.14 s on the 2-core machine, 15-45 kB.
"""

from __future__ import annotations

import io
import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure as MplFigure

__all__ = ["Figure", "decimate", "criterion_curves", "statistic_nofault", "statistic_fault",
           "gradient_outliers", "isolation", "channels", "sweep_detection", "qq_plot",
           "detection_times"]

#: Points per drawn line at most (the envelope of :func:`decimate`): ~2 per pixel column.
MAX_POINTS = 2000
_DPI = 100
_WIDTH = 8.5  # inches: 850 px at _DPI
# tab10, in order; fixed here so that a name keeps its colour across panels
_COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2",
            "#7f7f7f", "#bcbd22", "#17becf")
_LINESTYLES = ("-", "--", "-.", ":")
_MARKERS = ("o", "s", "^", "D", "v", "P", "X")
_GRID = {"color": "0.88", "linewidth": 0.6}
_THRESHOLD = "#d62728"
_ONSET = "0.35"
_ALARM = "#2ca02c"
_THEORY = "#9467bd"
_STEPS = (1, 2, 2.5, 5, 10)  # round tick steps (MaxNLocator's default has 1.5, 3, 4, ...)
_SLUG = re.compile(r"^[a-z0-9][a-z0-9_-]*$")
_CRITERIA = {"aic": "AIC", "aicc": "AICc", "bic": "BIC", "sic": "SIC", "hq": "HQ",
             "fpe": "FPE", "mdl": "MDL"}


@dataclass(frozen=True, slots=True, kw_only=True)
class Figure:
    """One rendered figure of the report.

    Attributes
    ----------
    name : str
        Stable slug (lower case, digits, ``-`` and ``_``): the HTML anchor and file name.
    caption : str
        The caption, with the paper's figure number; not drawn on the image.
    png : bytes
        The PNG file (no software or URL metadata).
    width, height : int
        The image's size in pixels (for ``<img width height>``).
    """

    name: str
    caption: str
    png: bytes
    width: int
    height: int

    def summary(self) -> str:
        """One line: slug, pixel size, bytes and the caption's start."""
        cap = self.caption if len(self.caption) <= 70 else self.caption[:67] + "..."
        return f"{self.name}: {self.width}x{self.height} px, {len(self.png)} bytes -- {cap}"


# --------------------------------------------------------------------------------------------
# decimation


def decimate(t: Any, y: Any, max_points: int = MAX_POINTS) -> tuple[np.ndarray, np.ndarray]:
    """Reduce a long series to its per-bin min/max envelope, in time order.

    Parameters
    ----------
    t : (n,) array_like
        Sample times (any unit; returned as given).
    y : (n,) array_like
        Values; NaN allowed.
    max_points : int, optional
        Most points returned (at least 2; default 2000).

    Returns
    -------
    t2, y2 : (m,) ndarray
        ``m <= max_points``.  When ``n <= max_points`` copies of the input (exact).  Otherwise
        the samples are cut into ``ceil(n / b)`` consecutive bins of ``b = ceil(n / (max_points
        // 2))`` samples (the last may be shorter) and each bin gives two samples of the input:
        the one with its smallest and the one with its largest finite value, the earlier one
        first (the same sample twice when they coincide).  A bin with no finite value gives two
        NaN points, so gaps in a line survive.

    Notes
    -----
    The envelope keeps every bin's extremes, hence the global minimum and maximum, and the
    drawn line covers the same vertical span in every pixel column as the full series: what a
    line plot of the full series would show at the figure's resolution.

    Examples
    --------
    >>> t = np.arange(10.0)
    >>> decimate(t, t ** 2, max_points=4)
    (array([0., 4., 5., 9.]), array([ 0., 16., 25., 81.]))
    """
    tt = np.asarray(t, dtype=float)
    yy = np.asarray(y, dtype=float)
    if tt.ndim != 1 or yy.shape != tt.shape:
        raise ValueError(f"t and y must have the same shape (n,); got {tt.shape} and {yy.shape}")
    if isinstance(max_points, bool) or not isinstance(max_points, (int, np.integer)):
        raise TypeError(f"max_points must be an int; got {type(max_points).__name__}")
    if max_points < 2:
        raise ValueError(f"max_points must be at least 2; got {max_points}")
    n = tt.size
    if n <= max_points:
        return tt.copy(), yy.copy()
    b = -(-n // (max_points // 2))
    nb = -(-n // b)
    pad = nb * b - n
    blocks = np.concatenate([yy, np.full(pad, np.nan)]).reshape(nb, b)
    finite = np.isfinite(blocks)
    lo = np.argmin(np.where(finite, blocks, np.inf), axis=1)
    hi = np.argmax(np.where(finite, blocks, -np.inf), axis=1)
    first = np.minimum(lo, hi)
    second = np.maximum(lo, hi)
    start = np.arange(nb) * b
    idx = np.empty(2 * nb, dtype=np.intp)
    idx[0::2] = start + first
    idx[1::2] = start + second
    # an all-NaN last bin can point into the padding: its values are NaN either way
    np.minimum(idx, n - 1, out=idx)
    y2 = yy[idx]
    empty = ~finite.any(axis=1)
    if empty.any():
        y2.reshape(nb, 2)[empty] = np.nan
    return tt[idx], y2


# --------------------------------------------------------------------------------------------
# validation (at the public boundary, once)


def _vector(name: str, x: Any, n: int | None = None, *, like: str = "time") -> np.ndarray:
    if x is None:
        raise TypeError(f"{name} must be a 1-D array of numbers; got None")
    try:
        a = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be a 1-D array of numbers; got {type(x).__name__}") from None
    if a.ndim != 1:
        raise ValueError(f"{name} must have shape (n_samples,); got {a.shape}")
    if n is not None and a.shape[0] != n:
        raise ValueError(f"{name} must have shape ({n},) like {like}; got {a.shape}")
    return a


def _time(x: Any, name: str = "time") -> np.ndarray:
    t = _vector(name, x)
    if t.size == 0:
        raise ValueError(f"{name} must have at least one sample; got shape {t.shape}")
    if not np.isfinite(t).all():
        raise ValueError(f"{name} must be finite; got {int((~np.isfinite(t)).sum())} "
                         f"non-finite value(s)")
    if t.size > 1 and (np.diff(t) < 0).any():
        raise ValueError(f"{name} must be non-decreasing; got a decrease at index "
                         f"{int(np.flatnonzero(np.diff(t) < 0)[0]) + 1}")
    return t


def _scalar(name: str, x: Any, *, optional: bool = False, positive: bool = False,
            allow_inf: bool = False) -> float | None:
    if x is None:
        if optional:
            return None
        raise TypeError(f"{name} must be a number; got None")
    if isinstance(x, (bool, np.bool_)) or not isinstance(x, (int, float, np.integer,
                                                             np.floating)):
        raise TypeError(f"{name} must be a number; got {type(x).__name__}")
    v = float(x)
    if math.isnan(v) or (math.isinf(v) and not allow_inf):
        raise ValueError(f"{name} must be finite; got {v}")
    if positive and not v > 0:
        raise ValueError(f"{name} must be positive; got {v}")
    return v


def _paths(name: str, x: Any, n: int) -> dict[str, np.ndarray]:
    if not isinstance(x, Mapping):
        raise TypeError(f"{name} must be a dict name -> (n_samples,) array; "
                        f"got {type(x).__name__}")
    return {str(k): _vector(f"{name}[{k!r}]", v, n) for k, v in x.items()}


def _levels(name: str, x: Any) -> dict[str, float]:
    """A dict name -> level; infinite levels (a disabled alarm) are dropped, NaN raises."""
    if x is None:
        return {}
    if not isinstance(x, Mapping):
        raise TypeError(f"{name} must be a dict name -> float; got {type(x).__name__}")
    out = {}
    for k, v in x.items():
        if v is None:
            continue
        f = _scalar(f"{name}[{k!r}]", v, allow_inf=True)
        if math.isfinite(f):
            out[str(k)] = f
    return out


def _slug(name: str) -> str:
    if not isinstance(name, str) or not _SLUG.match(name):
        raise ValueError(f"name must be a slug of lower-case letters, digits, '-' and '_'; "
                         f"got {name!r}")
    return name


# --------------------------------------------------------------------------------------------
# drawing helpers


def _figure(heights: Sequence[float], *, sharex: bool = True, title: bool = True,
            gap: float | None = None, bottom: float = 0.5,
            left: float = 0.9) -> tuple[MplFigure, list[Axes]]:
    """A figure of stacked panels ``heights`` inches tall, with fixed margins in inches.

    Fixed margins instead of ``tight_layout``: the latter draws the figure once more to
    measure it (a third of the render time), and the labels here are of known size.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure as MplFigure

    n = len(heights)
    top = 0.38 if title else 0.15
    if gap is None:
        gap = 0.12 if sharex else 0.6
    total = top + bottom + float(sum(heights)) + gap * (n - 1)
    fig = MplFigure(figsize=(_WIDTH, total), dpi=_DPI)
    FigureCanvasAgg(fig)
    gs = fig.add_gridspec(n, 1, height_ratios=list(heights), left=left / _WIDTH,
                          right=1.0 - 0.3 / _WIDTH, top=1.0 - top / total,
                          bottom=bottom / total, hspace=gap / (float(sum(heights)) / n))
    from matplotlib.ticker import MaxNLocator

    axes: list[Axes] = []
    for i in range(n):
        ax = fig.add_subplot(gs[i, 0], sharex=axes[0] if sharex and axes else None)
        if sharex and i < n - 1:
            ax.tick_params(labelbottom=False)
        # fewer ticks than matplotlib's "auto": a tick costs ~1 ms to make and draw
        ax.yaxis.set_major_locator(MaxNLocator(nbins=4 if heights[i] < 2.0 else 6,
                                               steps=_STEPS))
        if i == 0 or not sharex:
            ax.xaxis.set_major_locator(MaxNLocator(nbins=8, steps=_STEPS))
        ax.grid(True, **_GRID)
        ax.set_axisbelow(True)
        axes.append(ax)
    return fig, axes


def _render(fig: MplFigure, name: str, caption: str) -> Figure:
    """Draw once and encode: a 256-colour palette PNG, no text chunks."""
    from PIL import Image

    canvas = fig.canvas
    canvas.draw()
    w, h = canvas.get_width_height()
    rgba = Image.frombuffer("RGBA", (w, h), canvas.buffer_rgba(), "raw", "RGBA", 0, 1)
    # a plot has few colours but for antialiasing: a palette keeps it visually lossless at a
    # third of the RGB size (the report inlines ~250 figures) and encodes faster
    img = rgba.convert("RGB").quantize(256, method=2)  # 2: FASTOCTREE (named in Pillow 9.1)
    buf = io.BytesIO()
    img.save(buf, format="png", dpi=(_DPI, _DPI))
    # nothing to close: without pyplot no registry holds the figure, and fig.clear() would
    # rebuild every axis (a fifth of the render time) only for the garbage collector
    return Figure(name=_slug(name), caption=caption, png=buf.getvalue(), width=int(w),
                  height=int(h))


def _line(ax: Axes, t: np.ndarray, y: np.ndarray, **kw: Any) -> Any:
    t2, y2 = decimate(t, y)
    return ax.plot(t2, y2, linewidth=kw.pop("linewidth", 1.0), **kw)[0]


_CORNERS = ("upper left", "upper right", "lower left", "lower right")


def _quiet_corner(ax: Axes, n_entries: int, width_chars: int, ncols: int = 1) -> str:
    """The corner whose legend-sized box covers the fewest drawn points.

    matplotlib's ``loc="best"`` does this exactly but tests every segment of every line
    (tens of ms); this samples each line at a few hundred points in axes coordinates.
    """
    fig = ax.figure
    pos = ax.get_position()
    w_in = pos.width * fig.get_figwidth()
    h_in = pos.height * fig.get_figheight()
    rows = -(-n_entries // ncols)
    bw = min(0.95, ncols * (0.5 + 0.058 * width_chars) / w_in)
    bh = min(0.95, (0.1 + 0.17 * rows) / h_in)
    to_axes = ax.transAxes.inverted()
    pts = []
    for line in ax.get_lines():
        xy = np.asarray(line.get_xydata(), dtype=float)
        if xy.shape[0] == 0:
            continue
        if xy.shape[0] < 400:  # densify short lines (a 2-point mean path crosses boxes)
            k = np.linspace(0.0, xy.shape[0] - 1.0, 400)
            i = np.arange(xy.shape[0])
            xy = np.column_stack([np.interp(k, i, xy[:, 0]), np.interp(k, i, xy[:, 1])])
        else:
            xy = xy[:: max(1, xy.shape[0] // 1000)]
        with np.errstate(all="ignore"):
            a = to_axes.transform(line.get_transform().transform(xy))
        pts.append(a[np.isfinite(a).all(axis=1)])
    if not pts:
        return "upper left"
    p = np.concatenate(pts)
    # a line on the frame (an onset at the record's start) is not hidden by a legend
    p = p[(p[:, 0] > 0.01) & (p[:, 0] < 0.99) & (p[:, 1] > 0.01) & (p[:, 1] < 0.99)]
    counts = []
    for loc in _CORNERS:
        x0 = 0.0 if "left" in loc else 1.0 - bw
        y0 = 1.0 - bh if "upper" in loc else 0.0
        inside = (p[:, 0] >= x0) & (p[:, 0] <= x0 + bw) & (p[:, 1] >= y0) & (p[:, 1] <= y0 + bh)
        counts.append(int(inside.sum()))
    return _CORNERS[int(np.argmin(counts))]


def _legend(ax: Axes, loc: str | None = None, *, ncols: int = 1) -> None:
    handles, labels = ax.get_legend_handles_labels()
    if not handles:
        return
    if loc is None:
        ax.autoscale_view()
        loc = _quiet_corner(ax, len(labels), max(len(x) for x in labels), ncols)
    ax.legend(loc=loc, fontsize=8, framealpha=0.85, ncols=ncols)


def _g(x: float, digits: int = 3) -> str:
    """A number for a legend or caption: 3 significant digits, thousands separated."""
    if not math.isfinite(x):
        return str(x)
    if abs(x) >= 10 ** digits:
        return f"{x:,.0f}"
    return f"{x:.{digits}g}"


def _delay(t: float, onset: float) -> str:
    d = t - onset
    return f"{'+' if d >= 0 else '-'}{_g(abs(d))} s"


def _finite_max(y: np.ndarray) -> tuple[int, float] | None:
    ok = np.isfinite(y)
    if not ok.any():
        return None
    k = int(np.argmax(np.where(ok, y, -np.inf)))
    return k, float(y[k])


def _plain_formatter() -> Any:
    """Tick labels without mathtext (``10^4`` is parsed as TeX, a few ms a label)."""
    from matplotlib.ticker import FuncFormatter

    return FuncFormatter(lambda x, _pos: _g(x) if 1e-3 <= abs(x) < 1e6 or x == 0
                         else f"{x:.0e}")


def _log_y(ax: Axes) -> None:
    """A log y axis ticked at 1, 2, 5 per decade with plain labels (0.1, 0.2, 0.5, 1, ...)."""
    from matplotlib.ticker import LogLocator, NullFormatter

    ax.set_yscale("log")
    ax.yaxis.set_major_locator(LogLocator(base=10.0, subs=(1.0, 2.0, 5.0)))
    ax.yaxis.set_major_formatter(_plain_formatter())
    ax.yaxis.set_minor_formatter(NullFormatter())


def _final(y: np.ndarray) -> str:
    """The last finite value, for a caption."""
    f = y[np.isfinite(y)]
    return _g(float(f[-1])) if f.size else "n/a"


def _colour(i: int) -> str:
    return _COLOURS[i % len(_COLOURS)]


# --------------------------------------------------------------------------------------------
# Fig. 1


def criterion_curves(curves: Sequence[tuple[str, Any, Any, int]], *,
                     criterion: str = "aic",
                     relative: Literal["common", "each", "none"] = "common",
                     yscale: Literal["linear", "symlog"] = "linear",
                     name: str = "criterion", title: str | None = None) -> Figure:
    """The model-order criterion against the state order (the paper's Fig. 1).

    Parameters
    ----------
    curves : sequence of (label, orders, values, chosen)
        One entry per model structure (e.g. ``"quadratic, delays removed"``): ``label`` a str,
        ``orders`` the ``(k,)`` state orders (integers), ``values`` the ``(k,)`` criterion at
        each order (dimensionless, e.g. ``AIC = -2 llf + 2 M``; NaN where not computed) and
        ``chosen`` the selected order, one of ``orders``.  At least one curve.
    criterion : str, optional
        The criterion's name for the labels (``"aic"``, ``"bic"``, ...; default ``"aic"``).
    relative : {"common", "each", "none"}, optional
        What is subtracted before plotting, so that small differences between large values
        (AIC near -434,466) show: ``"common"`` (default) the smallest value over all curves,
        which keeps the curves comparable; ``"each"`` every curve's own minimum (shapes only);
        ``"none"`` nothing.  The y label says which.
    yscale : {"linear", "symlog"}, optional
        ``"symlog"`` when one curve lies far above the others (default ``"linear"``).
    name : str, optional
        The figure's slug (default ``"criterion"``).
    title : str, optional
        Replaces the default title.

    Returns
    -------
    Figure
        One axis, 850 x 380 px; the chosen order of each curve marked with a star and
        annotated.

    Notes
    -----
    Fig. 1 of the paper compares NARX structures by AIC against state order: quadratic terms
    with and without the delays removed (minima at 7 and 16 states), cubic and cross terms.
    The offset subtracted is stated in the y label and the caption, so values can be read back.
    """
    if isinstance(curves, (str, bytes)) or not isinstance(curves, Sequence):
        raise TypeError(f"curves must be a sequence of (label, orders, values, chosen); "
                        f"got {type(curves).__name__}")
    if len(curves) == 0:
        raise ValueError("curves must hold at least one (label, orders, values, chosen); got 0")
    if relative not in ("common", "each", "none"):
        raise ValueError(f"relative must be 'common', 'each' or 'none'; got {relative!r}")
    if yscale not in ("linear", "symlog"):
        raise ValueError(f"yscale must be 'linear' or 'symlog'; got {yscale!r}")
    crit = _CRITERIA.get(str(criterion).lower(), str(criterion))
    parsed = []
    for i, c in enumerate(curves):
        if not isinstance(c, Sequence) or isinstance(c, str) or len(c) != 4:
            raise ValueError(f"curves[{i}] must be (label, orders, values, chosen); got {c!r:.80}")
        label, orders, values, chosen = c
        o = _vector(f"curves[{i}] orders", orders)
        v = _vector(f"curves[{i}] values", values, o.size, like="orders")
        if o.size == 0:
            raise ValueError(f"curves[{i}] orders must not be empty")
        if not (np.isfinite(o).all() and (o == np.round(o)).all()):
            raise ValueError(f"curves[{i}] orders must be integers; got {o.tolist()}")
        ch = _scalar(f"curves[{i}] chosen", chosen)
        hit = np.flatnonzero(o == ch)
        if hit.size == 0:
            raise ValueError(f"curves[{i}] chosen must be one of its orders "
                             f"{o.astype(int).tolist()}; got {chosen}")
        parsed.append((str(label), o, v, int(ch), int(hit[0])))
    finite = [v[np.isfinite(v)] for _, _, v, _, _ in parsed]
    if relative == "common":
        pool = np.concatenate(finite)
        off = float(pool.min()) if pool.size else 0.0
        ylabel = f"{crit} \u2212 ({_g(off)}) [-]" if off != 0 else f"{crit} [-]"
        how = f"relative to the smallest value {_g(off)}"
    elif relative == "each":
        ylabel = f"{crit} \u2212 curve minimum [-]"
        how = "relative to each curve's own minimum"
    else:
        ylabel = f"{crit} [-]"
        how = "as computed"

    fig, (ax,) = _figure([2.9])
    notes = []
    for i, ((label, o, v, ch, k), fv) in enumerate(zip(parsed, finite)):
        if relative == "common":
            shift = off
        elif relative == "each":
            shift = float(fv.min()) if fv.size else 0.0
        else:
            shift = 0.0
        y = v - shift
        col = _colour(i)
        ax.plot(o, y, color=col, linestyle=_LINESTYLES[i % len(_LINESTYLES)],
                marker=_MARKERS[i % len(_MARKERS)], markersize=3.5, linewidth=1.3,
                label=f"{label} (chosen {ch})")
        if np.isfinite(y[k]):
            ax.plot([ch], [y[k]], marker="*", markersize=13, color=col, markeredgecolor="k",
                    markeredgewidth=0.6, linestyle="none", zorder=5)
            ax.annotate(f"{ch}", (ch, y[k]), xytext=(0, 9), textcoords="offset points",
                        ha="center", va="bottom", fontsize=8, color=col, fontweight="bold")
        notes.append(f"{label}: {ch} states ({crit} {_g(float(v[k]))})")
    ax.set_xlabel("state order [states]")
    ax.set_ylabel(ylabel)
    ax.set_yscale(yscale)
    from matplotlib.ticker import MaxNLocator, ScalarFormatter

    ax.xaxis.set_major_locator(MaxNLocator(integer=True, steps=[1, 2, 5, 10]))
    if yscale == "linear":
        fmt = ScalarFormatter(useOffset=False)
        fmt.set_scientific(False)
        ax.yaxis.set_major_formatter(fmt)
    ax.set_title(title or f"{crit} against state order")
    _legend(ax)
    caption = (f"{crit} against state order (cf. the paper's Fig. 1), {how}; the star marks "
               f"the selected order. " + "; ".join(notes) + ".")
    return _render(fig, name, caption)


# --------------------------------------------------------------------------------------------
# Fig. 2 / 4


def statistic_nofault(time: Any, paths: Mapping[str, Any], *,
                      chi2_level: float | Mapping[str, float] | None,
                      thresholds: Mapping[str, float] | None = None,
                      logy: bool = False, name: str = "statistic-nofault",
                      title: str | None = None) -> Figure:
    """Score statistics on fault-free data, their maxima and the chi-square level (Fig. 2, 4).

    Parameters
    ----------
    time : (n,) array_like
        Sample times [s], finite, non-decreasing.
    paths : dict str -> (n,) array_like
        Each statistic path (dimensionless), e.g. ``"cumulative"`` (the joint ``W_U`` of
        eq. 11), ``"window"``, ``"W_U[afr_bias]"`` (a marginal); NaN in the burn-in and
        all-NaN paths are fine.
    chi2_level : float or dict str -> float or None
        The chi-square quantile (e.g. ``chi2.ppf(0.99, d)``), drawn as a dotted horizontal
        line; a dict draws one per entry (different degrees of freedom); None draws none.
    thresholds : dict str -> float, optional
        The alarm thresholds in use, by path name, drawn dashed in the path's colour
        (infinite ones, disabled alarms, are left out).
    logy : bool, optional
        A logarithmic y axis (default False).
    name : str, optional
        Slug (default ``"statistic-nofault"``).
    title : str, optional
        Replaces the default title.

    Returns
    -------
    Figure
        One axis, 850 x 380 px; each path's maximum marked and written in the legend.

    Notes
    -----
    Under H0 each ``W_U(N)`` is chi-square on ``d`` degrees of freedom (mean ``d``, variance
    ``2 d``) at every ``N``; the paper's Fig. 2 (afr bias, maximum 23) and Fig. 4 (fpw gain,
    maximum 63) show how far mismodelling lifts it above that, which sets the thresholds.
    """
    t = _time(time)
    ps = _paths("paths", paths, t.size)
    if not ps:
        raise ValueError("paths must hold at least one statistic; got an empty dict")
    if isinstance(chi2_level, Mapping):
        chi = _levels("chi2_level", chi2_level)
    elif chi2_level is None:
        chi = {}
    else:
        chi = {"": _scalar("chi2_level", chi2_level)}
    thr = _levels("thresholds", thresholds)

    fig, (ax,) = _figure([2.9])
    colours = {}
    maxima = []
    for i, (nm, y) in enumerate(ps.items()):
        col = colours[nm] = _colour(i)
        m = _finite_max(y)
        if m is None:
            ax.plot([], [], color=col, label=f"{nm} (no finite values)")
            maxima.append(f"{nm} no finite values")
            continue
        k, v = m
        _line(ax, t, y, color=col, label=f"{nm} (max {_g(v)} at {_g(float(t[k]))} s)",
              zorder=3 if i == 0 else 2)
        ax.plot([t[k]], [v], marker="o", markersize=6, markerfacecolor="none",
                markeredgecolor=col, markeredgewidth=1.5, linestyle="none", zorder=4)
        maxima.append(f"{nm} max {_g(v)} at {_g(float(t[k]))} s")
    for k, v in chi.items():
        ax.axhline(v, color="k", linestyle=":", linewidth=1.1,
                   label=f"\u03c7\u00b2 quantile{' ' + k if k else ''} {_g(v)}")
    for k, v in thr.items():
        ax.axhline(v, color=colours.get(k, _THRESHOLD), linestyle="--", linewidth=1.0,
                   alpha=0.9, label=f"threshold {k} {_g(v)}")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("score statistic [-]")
    if logy:
        _log_y(ax)
    ax.set_xlim(float(t[0]), float(t[-1]) if t[-1] > t[0] else float(t[0]) + 1.0)
    ax.set_title(title or "Score statistics on the fault-free data")
    _legend(ax, ncols=2 if len(ps) + len(chi) + len(thr) > 5 else 1)
    caption = ("Score test statistics on the fault-free (NoFault) data (cf. the paper's Fig. 2 "
               "and 4): " + "; ".join(maxima))
    if chi:
        caption += "; \u03c7\u00b2 level " + ", ".join(
            f"{k + ' ' if k else ''}{_g(v)}" for k, v in chi.items())
    if thr:
        caption += "; thresholds in use " + ", ".join(f"{k} {_g(v)}" for k, v in thr.items())
    return _render(fig, name, caption + ".")


# --------------------------------------------------------------------------------------------
# Fig. 3 / 5 / 7


def statistic_fault(time: Any, w: Any, *, onset_time: float, threshold: float | None,
                    delta_s: float | None, sample_time: float,
                    detection_time: float | None = None, theory_time: float | None = None,
                    mean_path_time: float | None = None, magnify_seconds: float | None = None,
                    label: str = "W_U", name: str = "statistic-fault",
                    title: str | None = None) -> Figure:
    """The score statistic under a fault, with its theory, and the magnified start
    (Fig. 3, 5, 7).

    Parameters
    ----------
    time : (n,) array_like
        Sample times [s], finite, non-decreasing.
    w : (n,) array_like
        The statistic (dimensionless, e.g. the cumulative ``W_U`` of eq. 11); NaN in the
        burn-in is fine.
    onset_time : float
        The fault's onset [s] (or the first scored sample when the fault is there from the
        start), drawn as a vertical line.
    threshold : float or None
        The alarm threshold in use (dimensionless), drawn as a red dashed line; None or
        infinite (a disabled alarm): not drawn.
    delta_s : float or None
        The per-sample noncentrality ``delta_s = dtheta' I_s dtheta`` of eq. 19
        [1/sample]; the mean path ``delta_s (t - onset) / sample_time`` is drawn dashed for
        ``t > onset``.  None: no theory for this fault, no mean path.
    sample_time : float
        The sampling interval [s], positive.
    detection_time : float, optional
        The measured alarm [s] (absolute time); None: not detected.
    theory_time : float, optional
        The theoretical least-N detection [s] (absolute time ``onset + N h``, ``N`` the least
        sample size of eq. 20 at the chosen power); None: no theory.
    mean_path_time : float, optional
        Where the mean path reaches the threshold [s] (absolute time ``onset + threshold /
        delta_s * h``); computed from ``delta_s`` and ``threshold`` when None.
    magnify_seconds : float, optional
        The magnified panel's span after the onset [s].  Default: three times the longest of
        the theoretical, mean-path and measured delays, at least 20 samples, else 5 s.
    label : str, optional
        The statistic's name in the legend (default ``"W_U"``).
    name : str, optional
        Slug (default ``"statistic-fault"``).
    title : str, optional
        Replaces the default title of the upper panel.

    Returns
    -------
    Figure
        Two panels, 850 x 650 px: the whole record and the start magnified (with the samples
        after the onset on a top axis).

    Notes
    -----
    Under a fault of size ``dtheta`` the cumulative statistic is noncentral chi-square with
    noncentrality ``N delta_s`` (eq. 12), so its mean grows by ``delta_s`` per sample (eq. 19;
    ``(0.2)^2 * 100 = 4`` for the paper's afr bias, eq. 14, and ``(0.3)^2 * 1.3 = 0.117`` for
    the fpw gain, eq. 18, where Fig. 5 grew at 0.25).  The least ``N`` of eq. 20 is the
    smallest with ``P(ncx2(d, N delta_s) > threshold) >= 1 - beta``.
    """
    t = _time(time)
    y = _vector("w", w, t.size)
    onset = _scalar("onset_time", onset_time)
    thr = _scalar("threshold", threshold, optional=True, allow_inf=True)
    if thr is not None and math.isinf(thr):
        thr = None  # a disabled alarm
    ds = _scalar("delta_s", delta_s, optional=True)
    if ds is not None and ds < 0:
        raise ValueError(f"delta_s must be non-negative; got {ds}")
    h = _scalar("sample_time", sample_time, positive=True)
    det = _scalar("detection_time", detection_time, optional=True)
    theo = _scalar("theory_time", theory_time, optional=True)
    mpt = _scalar("mean_path_time", mean_path_time, optional=True)
    mag = _scalar("magnify_seconds", magnify_seconds, optional=True, positive=True)
    if mpt is None and ds is not None and ds > 0 and thr is not None:
        mpt = onset + max(thr, 0.0) / ds * h
    t0, t1 = float(t[0]), float(t[-1])

    if mag is None:
        delays = [x - onset for x in (theo, mpt, det) if x is not None and x > onset]
        mag = max(3.0 * max(delays), 20.0 * h) if delays else 5.0
    lo = max(t0, onset - 0.15 * mag)
    hi = min(t1, onset + mag)
    if hi <= lo:
        lo, hi = t0, max(t1, t0 + h)

    fig, axes = _figure([2.4, 2.4], sharex=False, gap=1.05)
    for p, ax in enumerate(axes):
        if p == 0:
            tt, yy = t, y
            xl = (t0, t1 if t1 > t0 else t0 + h)
        else:
            sel = (t >= lo) & (t <= hi)
            tt, yy = t[sel], y[sel]
            xl = (lo, hi)
        _line(ax, tt, yy, color=_COLOURS[0], label=label, zorder=3)
        if thr is not None:
            ax.axhline(thr, color=_THRESHOLD, linestyle="--", linewidth=1.1,
                       label=f"threshold {_g(thr)}")
        if ds is not None:
            te = np.array([max(onset, xl[0]), xl[1]])
            if te[1] > te[0]:
                ax.plot(te, ds * (te - onset) / h, color="k", linestyle="--", linewidth=1.0,
                        alpha=0.8, label=f"mean path \u03b4\u209b = {_g(ds)}/sample")
        ax.axvline(onset, color=_ONSET, linestyle="-", linewidth=1.2,
                   label=f"onset {_g(onset)} s")
        if theo is not None:
            ax.axvline(theo, color=_THEORY, linestyle=":", linewidth=1.6,
                       label=f"least N (eq. 20) {_delay(theo, onset)}")
        if mpt is not None and thr is not None:
            ax.plot([mpt], [thr], marker="D", markersize=6, markerfacecolor="none",
                    markeredgecolor="k", linestyle="none", zorder=5,
                    label=f"mean path at threshold {_delay(mpt, onset)}")
        if det is not None:
            ax.axvline(det, color=_ALARM, linestyle="-", linewidth=1.6,
                       label=f"alarm {_delay(det, onset)}")
        ax.set_xlim(*xl)
        ax.set_ylabel(f"{label} [-]")
        # the y range: the data shown, the threshold, and the mean path only as far as the data
        # reach (a far faster theory must not flatten the measured line)
        fin = yy[np.isfinite(yy)]
        top = [float(fin.max())] if fin.size else []
        bot = [float(fin.min())] if fin.size else []
        if thr is not None:
            top.append(thr)
            bot.append(thr)
        if ds is not None and not top:
            top.append(ds * (xl[1] - onset) / h)
        if top:
            ymin, ymax = min([*bot, 0.0]), max(top)
            span = ymax - ymin if ymax > ymin else 1.0
            ax.set_ylim(ymin - 0.04 * span, ymax + 0.08 * span)
    axes[0].set_title(title or f"{label} under the fault")
    axes[0].set_xlabel("time [s]")
    axes[1].set_xlabel("time [s]")
    sec = axes[1].secondary_xaxis("top", functions=(lambda x: (x - onset) / h,
                                                    lambda k: onset + k * h))
    sec.set_xlabel("magnified start: samples after the onset", fontsize=9)
    sec.tick_params(labelsize=8)
    _legend(axes[0])
    caption = (f"{label} under the fault (cf. the paper's Fig. 3, 5 and 7), whole record and "
               f"magnified start ({_g(hi - lo)} s from {_g(lo)} s); onset at {_g(onset)} s")
    if thr is not None:
        caption += f", threshold {_g(thr)}"
    if det is None:
        caption += ", not detected"
    else:
        caption += f", alarm {_delay(det, onset)} ({_g((det - onset) / h)} samples)"
    if ds is not None:
        caption += (f"; mean path \u03b4\u209b (t \u2212 onset)/h with \u03b4\u209b = {_g(ds)} "
                    f"per sample (eq. 19)")
        if mpt is not None:
            caption += f", at the threshold {_delay(mpt, onset)}"
    if theo is not None:
        caption += (f"; least N of eq. 20 {_delay(theo, onset)} ({_g((theo - onset) / h)} "
                    f"samples)")
    return _render(fig, name, caption + ".")


# --------------------------------------------------------------------------------------------
# Fig. 6


def gradient_outliers(time: Any, score: Any, flagged: Any, *, names: Sequence[str],
                      w: Any = None, w_robust: Any = None, name: str = "gradient-outliers",
                      title: str | None = None) -> Figure:
    """The per-sample gradient of the LLF with its flagged outliers (Fig. 6).

    Parameters
    ----------
    time : (n,) array_like
        Sample times [s], finite, non-decreasing.
    score : (n, d) or (n,) array_like
        Per-sample gradient (score contribution) of each fault parameter, e.g. in units of
        the average information ``s_ta / sqrt(Ibar_aa)`` (dimensionless); one panel each.
    flagged : (m,) array_like of int, or (n,) bool
        Indices of the samples flagged as outliers (or a mask), marked in red; may be empty.
    names : sequence of str
        The ``d`` fault parameters' names.
    w, w_robust : (n,) array_like, optional
        The plain and the robust cumulative statistic (dimensionless); given both or either,
        a last panel draws them together.
    name : str, optional
        Slug (default ``"gradient-outliers"``).
    title : str, optional
        Replaces the default title.

    Returns
    -------
    Figure
        ``d`` gradient panels (plus one for the statistics), 850 px wide, shared time axis.

    Notes
    -----
    The paper's Fig. 6 (fpw gain fault, ``gamma = 0.7``) traces the abrupt steps of ``W_U``
    near samples 20,000 and 90,000 (Fig. 5) to outliers of the per-sample gradient, which a
    robust statistic can set aside (§X).
    """
    t = _time(time)
    n = t.size
    try:
        s = np.asarray(score, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(f"score must be an (n_samples, d) array of numbers; "
                        f"got {type(score).__name__}") from None
    if s.ndim == 1:
        s = s[:, None]
    if s.ndim != 2 or s.shape[0] != n:
        raise ValueError(f"score must have shape ({n}, d) like time; got {s.shape}")
    d = s.shape[1]
    if isinstance(names, str) or not isinstance(names, Sequence):
        raise TypeError(f"names must be a sequence of str; got {type(names).__name__}")
    if len(names) != d:
        raise ValueError(f"names must hold {d} names, one per score column; got {len(names)}")
    fl = np.asarray(flagged if flagged is not None else [])
    if fl.dtype == bool:
        if fl.shape != (n,):
            raise ValueError(f"flagged as a mask must have shape ({n},); got {fl.shape}")
        fl = np.flatnonzero(fl)
    else:
        if fl.size == 0:
            fl = np.zeros(0, dtype=np.intp)
        if fl.ndim != 1 or not np.issubdtype(fl.dtype, np.integer):
            raise ValueError(f"flagged must be a (m,) array of sample indices; got shape "
                             f"{fl.shape} of {fl.dtype}")
        if fl.size and (fl.min() < 0 or fl.max() >= n):
            raise ValueError(f"flagged indices must lie in [0, {n}); got {int(fl.min())} .. "
                             f"{int(fl.max())}")
    wa = None if w is None else _vector("w", w, n)
    wr = None if w_robust is None else _vector("w_robust", w_robust, n)
    bottom = wa is not None or wr is not None

    heights = [1.5] * d + ([2.0] if bottom else [])
    fig, axes = _figure(heights if len(heights) > 1 else [2.4])
    for a in range(d):
        ax = axes[a]
        _line(ax, t, s[:, a], color=_colour(a), linewidth=0.8, label=str(names[a]))
        if fl.size:
            ax.plot(t[fl], s[fl, a], linestyle="none", marker="x", markersize=4,
                    color=_THRESHOLD, markeredgewidth=1.0, zorder=4,
                    label=f"flagged ({fl.size})" if a == 0 else None)
        ax.axhline(0.0, color="0.5", linewidth=0.6)
        ax.set_ylabel(f"{names[a]} [-]", fontsize=9)
        _legend(ax)
    if bottom:
        ax = axes[-1]
        if wa is not None:
            _line(ax, t, wa, color=_COLOURS[0], label="W_U (plain)")
        if wr is not None:
            _line(ax, t, wr, color=_COLOURS[1], label="robust", linestyle="--")
        if fl.size:
            ref = wa if wa is not None else wr
            ax.plot(t[fl], ref[fl], linestyle="none", marker="|", markersize=7,
                    color=_THRESHOLD, alpha=0.6, zorder=4)
        ax.set_ylabel("score statistic [-]")
        _legend(ax)
    axes[-1].set_xlabel("time [s]")
    axes[0].set_xlim(float(t[0]), float(t[-1]) if t[-1] > t[0] else float(t[0]) + 1.0)
    axes[0].set_title(title or "Per-sample gradient of the LLF and flagged outliers")
    caption = (f"Per-sample gradient of the log likelihood for {', '.join(map(str, names))} "
               f"(cf. the paper's Fig. 6) with {fl.size} flagged outlier sample(s) in red")
    if bottom:
        caption += "; below, the cumulative statistic " + (
            "with and without the flagged samples" if wa is not None and wr is not None
            else "")
        parts = [f"{lab} final {_final(y)}" for lab, y in (("plain", wa), ("robust", wr))
                 if y is not None]
        caption += " (" + ", ".join(parts) + ")"
    return _render(fig, name, caption.rstrip() + ".")


# --------------------------------------------------------------------------------------------
# §VIII


def isolation(time: Any, joint: Any, marginal: Mapping[str, Any], projected: Mapping[str, Any],
              *, levels: Mapping[str, float] | None = None, onset_time: float | None = None,
              yscale: Literal["symlog", "linear"] = "symlog", name: str = "isolation",
              title: str | None = None) -> Figure:
    """Detection and isolation of simultaneous faults: joint, marginal and projected tests (§VIII).

    Parameters
    ----------
    time : (n,) array_like
        Sample times [s], finite, non-decreasing.
    joint : (n,) array_like
        The joint statistic ``W_U`` on all ``d`` fault parameters (eq. 11; dimensionless).
    marginal : dict str -> (n,) array_like
        Each parameter's own ``W_U[name]`` (1 degree of freedom).
    projected : dict str -> (n,) array_like
        Each parameter's test with the other parameters as nuisance (the efficient score
        ``U_a - I_ab I_bb^-1 U_b`` against its information); NaN in the burn-in is fine.
    levels : dict str -> float, optional
        The projected tests' levels by name, dashed in the name's colour.
    onset_time : float, optional
        The fault's onset [s], a vertical line on both panels.
    yscale : {"symlog", "linear"}, optional
        Both panels' y scale.  The default ``"symlog"`` (linear up to 1, logarithmic above)
        shows a faulty parameter's statistic in the thousands and a sound one's near its
        level of a few units on one axis.
    name : str, optional
        Slug (default ``"isolation"``).
    title : str, optional
        Replaces the default title.

    Returns
    -------
    Figure
        Two panels, 850 x 600 px: joint and marginals above, projected tests below; a
        parameter keeps its colour in both.

    Notes
    -----
    When the cross second derivative of the LLF vanishes (Table II: afr bias and fpw gain),
    the marginal tests are independent and the projected ones equal them; otherwise only the
    projected test isolates one fault from the other.
    """
    t = _time(time)
    n = t.size
    j = _vector("joint", joint, n)
    mg = _paths("marginal", marginal, n)
    pj = _paths("projected", projected, n)
    lv = _levels("levels", levels)
    onset = _scalar("onset_time", onset_time, optional=True)
    if yscale not in ("symlog", "linear"):
        raise ValueError(f"yscale must be 'symlog' or 'linear'; got {yscale!r}")
    names = list(dict.fromkeys([*mg, *pj, *lv]))
    colour = {nm: _colour(i + 1) for i, nm in enumerate(names)}

    fig, (a0, a1) = _figure([2.4, 2.4])
    _line(a0, t, j, color=_COLOURS[0], linewidth=1.4, label="joint W_U", zorder=3)
    for nm, y in mg.items():
        _line(a0, t, y, color=colour[nm], label=f"marginal W_U[{nm}]")
    for nm, y in pj.items():
        _line(a1, t, y, color=colour[nm], label=f"projected W_proj[{nm}]")
    for nm, v in lv.items():
        a1.axhline(v, color=colour[nm], linestyle="--", linewidth=1.0,
                   label=f"level [{nm}] {_g(v)}")
    if onset is not None:
        for ax in (a0, a1):
            ax.axvline(onset, color=_ONSET, linewidth=1.2, label=f"onset {_g(onset)} s")
    for ax in (a0, a1):
        if yscale == "symlog":
            ax.set_yscale("symlog", linthresh=1.0, linscale=0.5)
            ax.yaxis.set_major_formatter(_plain_formatter())
    a0.set_ylabel("score statistic [-]")
    a1.set_ylabel("projected statistic [-]")
    a1.set_xlabel("time [s]")
    a0.set_xlim(float(t[0]), float(t[-1]) if t[-1] > t[0] else float(t[0]) + 1.0)
    a0.set_title(title or "Joint, marginal and nuisance-projected statistics")
    _legend(a0)
    _legend(a1)

    caption = ("Detection and isolation of simultaneous faults (cf. the paper's §VIII): joint "
               f"W_U (final {_final(j)}) and marginal W_U[name] above, the nuisance-projected "
               "tests below")
    if pj:
        caption += " (final " + ", ".join(f"{nm} {_final(y)}" for nm, y in pj.items()) + ")"
    if lv:
        caption += " with their levels " + ", ".join(f"{nm} {_g(v)}" for nm, v in lv.items())
    return _render(fig, name, caption + ".")


# --------------------------------------------------------------------------------------------
# channels


def _groups(names: Sequence[str]) -> list[list[str]]:
    """Panels: ``X`` with ``X_true``, ``stft`` with ``ltft``, every other channel alone."""
    out: list[list[str]] = []
    where: dict[str, int] = {}
    partner = {"stft": "ltft", "ltft": "stft"}
    for nm in names:
        key = None
        if nm.endswith("_true") and nm[:-5] in names:
            key = nm[:-5]
        elif nm in partner and partner[nm] in where:
            key = partner[nm]
        elif f"{nm}_true" in where:
            key = f"{nm}_true"
        if key is not None and key in where:
            out[where[key]].append(nm)
            where[nm] = where[key]
        else:
            where[nm] = len(out)
            out.append([nm])
    return out


def channels(time: Any, channels: Mapping[str, Any], *, onset_time: float | None = None,
             window: float | None = None, units: Mapping[str, str] | None = None,
             name: str = "channels", title: str | None = None) -> Figure:
    """The simulated channels around the fault's onset.

    Parameters
    ----------
    time : (n,) array_like
        Sample times [s], finite, non-decreasing.
    channels : dict str -> (n,) array_like
        The channels to draw, in order.  A channel ``X`` and ``X_true`` share a panel (the
        measured and the true air-fuel ratio), and so do ``stft`` and ``ltft`` (the ECU's fuel
        trims); every other channel has its own.
    onset_time : float, optional
        The fault's onset [s], a vertical line on every panel.
    window : float, optional
        Half-width [s] of the span drawn around the onset, ``[onset - window, onset +
        window]`` clipped to the record.  Default: 10 s with an onset, else the whole record.
        Without an onset a window is the record's first ``2 window`` seconds.
    units : dict str -> str, optional
        Each channel's unit, written in the y labels (none when missing).
    name : str, optional
        Slug (default ``"channels"``).
    title : str, optional
        Replaces the default title.

    Returns
    -------
    Figure
        One panel per group (850 px wide, 145 px a panel), a shared time axis.

    Notes
    -----
    Not a figure of the paper: the data behind its faults, the afr bias added to the measured
    afr (§VI, eq. 13) and the injector clog scaling the fuel delivered by ``gamma`` (§VII,
    eq. 15-17), and the ECU's closed-loop trims reacting to them.
    """
    t = _time(time)
    ch = _paths("channels", channels, t.size)
    if not ch:
        raise ValueError("channels must hold at least one channel; got an empty dict")
    onset = _scalar("onset_time", onset_time, optional=True)
    win = _scalar("window", window, optional=True, positive=True)
    if units is not None and not isinstance(units, Mapping):
        raise TypeError(f"units must be a dict name -> str; got {type(units).__name__}")
    un = {str(k): str(v) for k, v in (units or {}).items() if v}
    t0, t1 = float(t[0]), float(t[-1])
    if onset is not None:
        half = 10.0 if win is None else win
        lo, hi = max(t0, onset - half), min(t1, onset + half)
        if hi <= lo:  # the onset outside the record: show the nearest end
            lo, hi = (t0, min(t1, t0 + 2 * half)) if onset < t0 else (max(t0, t1 - 2 * half), t1)
    elif win is not None:
        lo, hi = t0, min(t1, t0 + 2 * win)
    else:
        lo, hi = t0, t1
    sel = (t >= lo) & (t <= hi)
    ts = t[sel]

    groups = _groups(list(ch))
    fig, axes = _figure([1.45] * len(groups) if len(groups) > 1 else [2.4])
    for ax, g in zip(axes, groups):
        for i, nm in enumerate(g):
            style = "--" if nm.endswith("_true") else "-"
            _line(ax, ts, ch[nm][sel], color=_colour(i), linestyle=style,
                  linewidth=1.0 if i == 0 else 1.2, label=nm)
        if onset is not None and lo <= onset <= hi:
            ax.axvline(onset, color=_ONSET, linewidth=1.2)
        gu = {un.get(nm) for nm in g}
        unit = f" [{gu.pop()}]" if len(gu) == 1 and None not in gu else ""
        joined = ", ".join(g)
        ax.set_ylabel(f"{joined if len(joined) <= 16 else g[0]}{unit}", fontsize=9)
        if len(g) > 1:
            _legend(ax, ncols=len(g))
    axes[-1].set_xlabel("time [s]")
    axes[0].set_xlim(lo, hi if hi > lo else lo + 1.0)
    axes[0].set_title(title or ("Simulated channels around the onset" if onset is not None
                                else "Simulated channels"))
    caption = (f"The simulated channels {', '.join(ch)} from {_g(lo)} s to {_g(hi)} s")
    if onset is not None:
        caption += f"; the vertical line is the fault's onset at {_g(onset)} s"
    return _render(fig, name, caption + ".")


# --------------------------------------------------------------------------------------------
# sweeps (§IX)


def sweep_detection(sizes: Any, measured: Any, *, theory_least: Any = None,
                    theory_mean: Any = None, xlabel: str,
                    ylabel: str = "detection delay [s]", logy: bool | None = None,
                    name: str = "sweep-detection", title: str | None = None) -> Figure:
    """Detection delay against fault size, measured and theoretical (§IX, eq. 19-20).

    Parameters
    ----------
    sizes : (k,) array_like
        The fault sizes swept (in the fault's unit, say so in ``xlabel``); repeats allowed
        (several seeds per size).
    measured : (k,) array_like
        The measured detection delay of each run (in ``ylabel``'s unit, seconds by default);
        NaN: not detected, drawn as a red triangle at the top of the axis.
    theory_least : (k,) array_like, optional
        The least-N delay of eq. 20 at each size (same unit); NaN/inf where undetectable.
    theory_mean : (k,) array_like, optional
        The mean-path delay ``threshold / delta_s * h`` at each size (same unit).
    xlabel : str
        The x label with the unit, e.g. ``"afr bias [-]"``.
    ylabel : str, optional
        The y label with the unit (default ``"detection delay [s]"``).
    logy : bool, optional
        A logarithmic y axis; default: when the positive delays span more than a factor 20.
    name : str, optional
        Slug (default ``"sweep-detection"``).
    title : str, optional
        Replaces the default title.

    Returns
    -------
    Figure
        One axis, 850 x 380 px.

    Notes
    -----
    With ``delta_s = dtheta' I_s dtheta`` (eq. 19) the delay falls as ``1 / dtheta^2``; the
    least N solves ``P(ncx2(d, N delta_s) > threshold) >= 1 - beta`` (eq. 20).
    """
    x = _vector("sizes", sizes)
    if x.size == 0:
        raise ValueError("sizes must hold at least one fault size; got 0")
    if not np.isfinite(x).all():
        raise ValueError("sizes must be finite")
    y = _vector("measured", measured, x.size, like="sizes")
    tl = None if theory_least is None else _vector("theory_least", theory_least, x.size,
                                                    like="sizes")
    tm = None if theory_mean is None else _vector("theory_mean", theory_mean, x.size,
                                                   like="sizes")
    if not isinstance(xlabel, str) or not xlabel:
        raise TypeError("xlabel must be a non-empty str (the fault size with its unit)")
    order = np.argsort(x, kind="stable")
    pos = np.concatenate([a[np.isfinite(a) & (a > 0)] for a in (y, tl, tm) if a is not None])
    if logy is None:
        logy = bool(pos.size >= 2 and pos.max() / pos.min() > 20.0)

    fig, (ax,) = _figure([2.9])
    for arr, lab, col, ls in ((tl, "least N (eq. 20)", _THEORY, "-"),
                              (tm, "mean path (threshold / \u03b4\u209b)", "k", "--")):
        if arr is None:
            continue
        xs, ys = x[order], arr[order].copy()
        ys[~np.isfinite(ys)] = np.nan
        ax.plot(xs, ys, color=col, linestyle=ls, linewidth=1.3, label=lab)
    ok = np.isfinite(y)
    ax.plot(x[ok], y[ok], linestyle="none", marker="o", markersize=5, color=_COLOURS[0],
            markeredgecolor="k", markeredgewidth=0.5, label=f"measured ({int(ok.sum())})",
            zorder=4)
    miss = ~ok
    if miss.any():
        from matplotlib.transforms import blended_transform_factory

        tr = blended_transform_factory(ax.transData, ax.transAxes)
        ax.plot(x[miss], np.full(int(miss.sum()), 0.96), transform=tr, linestyle="none",
                marker="v", markersize=7, color=_THRESHOLD, clip_on=False, zorder=4,
                label=f"not detected ({int(miss.sum())})")
    if logy and pos.size:
        _log_y(ax)
    elif pos.size:
        ax.set_ylim(0.0, float(pos.max()) * 1.15)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title or "Detection delay against fault size")
    _legend(ax)
    caption = (f"Detection delay against fault size over {x.size} run(s), "
               f"{int(miss.sum())} not detected (red triangles at the top)")
    lines = [what for arr, what in ((tl, "the least N at the power (eq. 20)"),
                                    (tm, "the mean path threshold / \u03b4\u209b with "
                                         "\u03b4\u209b of eq. 19")) if arr is not None]
    if lines:
        caption += "; lines: the theory of §IX, " + " and ".join(lines)
    return _render(fig, name, caption + ".")


# --------------------------------------------------------------------------------------------
# validation (the Monte Carlo of `enginebench validate`)


def qq_plot(panels: Sequence[tuple[str, Any, Any]], *, name: str = "qq",
            title: str | None = None) -> Figure:
    """Quantile-quantile plots of a Monte Carlo against its theoretical distribution (§IX:
    the score statistic's distribution under H0 and under a fault).

    Parameters
    ----------
    panels : sequence of (label, observed, theoretical)
        One panel each, side by side: ``observed`` (k,) the sorted values of the statistic over
        the replications (e.g. ``W_U`` at a fixed N under H0), ``theoretical`` (k,) the
        distribution's quantiles at the same plotting positions (chi-square(d) under H0, eq. 12;
        noncentral chi-square(d, N delta_s) under the fault, eq. 19); ``label`` names both.
    name : str, optional
        Slug (default ``"qq"``).
    title : str, optional
        Replaces the default title.

    Returns
    -------
    Figure
        A point per replication and the line y = x: points on the line are the theory holding.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure as MplFigure

    if not panels:
        raise ValueError("panels must hold at least one (label, observed, theoretical)")
    k = len(panels)
    fig = MplFigure(figsize=(_WIDTH, 3.6), dpi=_DPI)
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, k, squeeze=False)[0]
    fig.subplots_adjust(left=0.9 / _WIDTH, right=1 - 0.3 / _WIDTH, bottom=0.16, top=0.86,
                        wspace=0.3)
    parts = []
    for ax, (label, obs, theo) in zip(axes, panels):
        o = np.asarray(obs, dtype=float)
        q = np.asarray(theo, dtype=float)
        if o.shape != q.shape or o.ndim != 1:
            raise ValueError(f"panel {label!r}: observed and theoretical must be 1-D of one "
                             f"length; got {o.shape} and {q.shape}")
        ok = np.isfinite(o) & np.isfinite(q)
        ax.grid(True, **_GRID)
        ax.set_axisbelow(True)
        ax.plot(q[ok], o[ok], "o", markersize=3, color=_colour(0), label=f"{ok.sum()} runs")
        if ok.any():
            lo = float(min(q[ok].min(), o[ok].min()))
            hi = float(max(q[ok].max(), o[ok].max()))
            ax.plot([lo, hi], [lo, hi], "--", color=_THEORY, linewidth=1.2, label="y = x")
        ax.set_xlabel("theoretical quantile [-]")
        ax.set_ylabel("Monte Carlo quantile [-]")
        ax.set_title(label, fontsize=10)
        _legend(ax, "upper left")
        parts.append(label)
    fig.suptitle(title or "W_U at a fixed N against its distribution", fontsize=11)
    caption = ("Quantile-quantile plots of the score statistic over the noise replications "
               "against the chi-square theory (eq. 12 under H0; the noncentral chi-square of "
               f"eq. 19 under the fault): {'; '.join(parts)}.")
    return _render(fig, name, caption)


def detection_times(samples: Any, *, least_n: float | None = None,
                    mean_path_n: float | None = None, power: float | None = None,
                    sample_time: float | None = None, name: str = "detection-times",
                    title: str | None = None) -> Figure:
    """The distribution of the first-passage detection time over the replications, against
    the detection-time theory (§IX, eq. 20).

    Parameters
    ----------
    samples : (k,) array_like
        Samples after the onset at which each replication's ``W_U`` first crossed the
        threshold; NaN for a replication that never did.
    least_n : float, optional
        The theory's least N at the power (eq. 20), a vertical line.
    mean_path_n : float, optional
        Where the mean path ``N delta_s`` meets the threshold, a vertical line.
    power : float, optional
        The power of ``least_n`` (drawn as a horizontal line on the empirical CDF).
    sample_time : float, optional
        [s]; a top axis in seconds when given.
    name, title : str, optional

    Returns
    -------
    Figure
        The empirical CDF of the detection sample, with the theory's marks.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure as MplFigure

    x = np.asarray(samples, dtype=float).ravel()
    k = x.size
    det = np.sort(x[np.isfinite(x)])
    fig = MplFigure(figsize=(_WIDTH, 3.6), dpi=_DPI)
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    top = 0.78 if sample_time is not None and sample_time > 0 else 0.88
    fig.subplots_adjust(left=0.9 / _WIDTH, right=1 - 0.3 / _WIDTH, bottom=0.15, top=top)
    ax.grid(True, **_GRID)
    ax.set_axisbelow(True)
    if det.size:
        ecdf = np.arange(1, det.size + 1) / max(k, 1)
        ax.step(det, ecdf, where="post", color=_colour(0), linewidth=1.4,
                label=f"detected {det.size} of {k}")
    if least_n is not None and math.isfinite(least_n):
        ax.axvline(least_n, color=_THEORY, linestyle=":", linewidth=1.4,
                   label=f"least N (eq. 20) {_g(least_n)}")
    if mean_path_n is not None and math.isfinite(mean_path_n):
        ax.axvline(mean_path_n, color="0.2", linestyle="--", linewidth=1.0,
                   label=f"mean path at threshold {_g(mean_path_n)}")
    if power is not None and math.isfinite(power):
        ax.axhline(power, color=_THRESHOLD, linestyle="--", linewidth=1.0,
                   label=f"power {_g(power)}")
    ax.set_ylim(0, 1.02)
    ax.set_xlabel("detection [samples after the onset]")
    ax.set_ylabel("fraction of runs detected [-]")
    if sample_time is not None and sample_time > 0:
        sec = ax.secondary_xaxis("top", functions=(lambda n: n * sample_time,
                                                   lambda s: s / sample_time))
        sec.set_xlabel("[s]", fontsize=8)
    _legend(ax, "lower right")
    fig.suptitle(title or "Detection times over the noise replications", fontsize=11)
    caption = (f"Empirical distribution of the first-passage detection sample over {k} "
               f"replications ({det.size} detected), against the theory's least N at the power "
               "(eq. 20) and the mean path's crossing of the threshold (eq. 19).")
    return _render(fig, name, caption)
