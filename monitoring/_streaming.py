"""Streaming score-statistic monitor, one sample at a time (eq. 11 on line).

:class:`StreamingMonitor` takes raw outputs and raw input channels, applies
the basis, the term scaling and the delay buffers itself, runs the one-step
predictor and the derivative filters, and keeps the cumulative score and
information, so that after each sample ``W_U(t) = U(t)' I(t)^-1 U(t)`` is the
number the batch :func:`monitoring.monitor` gives at t (to rounding).

The per-sample update runs in a small C kernel (``_stream_kernel.c``, loaded
by :func:`identification.load_kernel`); a pure-Python engine with the same
recursions is the oracle in the tests and the fallback for what the kernel
does not cover (user transforms, function basis terms) or where it is
unavailable (``engine='auto'``).
"""

from __future__ import annotations

import ctypes
import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from identification import InnovationsModel, KernelUnavailableError, MonomialTerm, load_kernel

from ._errors import MonitoringError, SingularInformationWarning
from ._faults import Fault, check_model_faults
from ._startup import startup_samples
from ._stats import quad_inv

__all__ = ["StreamingMonitor", "StreamKernelLayout", "stream_kernel_layout",
           "STREAM_FAULT_KINDS"]

_SRC = Path(__file__).with_name("_stream_kernel.c")
_VP = ctypes.c_void_p
_FUNCTIONS = {"eb_stream_run": (ctypes.c_int, [_VP, _VP, _VP, ctypes.c_long, _VP, _VP, _VP])}
_KIND_CODE = {"output_bias": 0, "input_gain": 1, "input_bias": 2}
#: The fault kinds the C kernel covers (with monomial bases).
STREAM_FAULT_KINDS = tuple(_KIND_CODE)


@dataclass(frozen=True, slots=True, kw_only=True)
class StreamKernelLayout:
    """The arguments of the C kernel ``eb_stream_run`` (``_stream_kernel.c``) for one model.

    Attributes
    ----------
    ip : (k,) intc ndarray
        Sizes, burn-in, window, the basis's monomials (offsets, channels, powers), the delay
        blocks, fault kinds and channels, and which terms are read behind the delay schedule
        (then each input row carries ``v(t)`` after the channels).
    dp : (m,) float ndarray
        ``Phi - K H``, ``G - K A``, ``K``, ``H``, ``A``, ``L^-1`` (``R = L L'``) and the offsets
        and scales.
    n_state : int
        Length of the kernel's state vector.
    n_out : int
        Values it writes per sample (``2 + p + d + d^2``).
    u_offset : int
        Where the cumulative score ``U`` starts in the state (the information follows).
    """

    ip: np.ndarray
    dp: np.ndarray
    n_state: int
    n_out: int
    u_offset: int


def stream_kernel_layout(model: InnovationsModel, faults: Sequence[Fault], burn_in: int,
                         window: int | None = None) -> StreamKernelLayout:
    """Pack a monomial-basis model and ``faults`` (kinds :data:`STREAM_FAULT_KINDS`) for the C
    kernel: what :class:`StreamingMonitor` runs and the exported monitor FMU compiles in.

    Parameters
    ----------
    model : InnovationsModel
        With monomial basis terms only.
    faults : sequence of Fault
    burn_in : int
        Samples before the statistic is scored (eq. 11's sums start after it).
    window : int, optional
        Length of the sliding-window statistic (none: the cumulative one only).

    Returns
    -------
    StreamKernelLayout
    """
    m = model
    n, p, nt, nc, d = m.n_states, m.n_outputs, m.n_inputs, len(m.input_channels), len(faults)
    ring = m.max_delay + 1
    L = window or 0
    col = {c: i for i, c in enumerate(m.input_channels)}
    off, chs, pws = [0], [], []
    for t in m.basis.terms:
        for c, pw in t.powers:
            chs.append(col[c])
            pws.append(pw)
        off.append(len(chs))
    kinds = [_KIND_CODE[f.kind] for f in faults]
    idx = [m.output_names.index(f.channel) if f.kind == "output_bias" else col[f.channel]
           for f in faults]
    sched = set(m.scheduled_terms)
    ip = np.array([n, p, nt, nc, d, ring, int(burn_in), L] + off + chs + pws
                  + list(m.input_delays) + kinds + idx
                  + [int(j in sched) for j in range(nt)], dtype=np.intc)
    linv = np.linalg.inv(np.linalg.cholesky(m.R))
    dp = np.concatenate([a.ravel() for a in (
        m.Phi - m.K @ m.H, m.G - m.K @ m.A, m.K, m.H, m.A, linv, m.output_offset,
        m.term_offset, m.term_scale)]).astype(float)
    u_offset = 1 + n + d * n + ring * nt + ring * d * nt
    n_state = u_offset + d + d * d + (L + 1) * (d + d * d) + ring
    return StreamKernelLayout(ip=ip, dp=dp, n_state=n_state, n_out=2 + p + d + d * d,
                              u_offset=u_offset)


class StreamingMonitor:
    """Cumulative (and sliding-window) score statistic updated one sample at a time.

    Parameters
    ----------
    model : InnovationsModel
    faults : sequence of Fault
    burn_in : int
        Samples at the start excluded from the sums (default
        :func:`~monitoring.startup_samples`, as the batch).
    window : int, optional
        Also keep the sliding-window statistic over the last ``window`` samples.
    engine : {'auto', 'c', 'python'}
        ``auto``: the C kernel when it covers the model and faults (monomial
        basis; output/input bias and input gain faults) and can be loaded,
        else Python (the same numbers, slower).  ``c`` raises
        :class:`MonitoringError` where the kernel does not cover them or is
        unavailable (the message gives the reason).

    Attributes
    ----------
    t : int
        Samples processed.
    W_U : float
        Current joint statistic (NaN while ``I(t)`` is singular).
    W_window : float
        Current windowed statistic (NaN without ``window``).
    U : (d,) ndarray
        Cumulative score (a copy).
    information : (d, d) ndarray
        Cumulative expected information (a copy).
    nu, score, information_increment
        The last sample's innovation (p,), score (d,) and information (d, d).

    Warns
    -----
    SingularInformationWarning
        Once, when ``W_U`` is still NaN after ``max(burn_in, max_delay) +
        n_states + d`` samples: the information is singular (a fault the
        data cannot see, named); the batch :func:`monitor` raises instead.

    Notes
    -----
    Same steady-state start-up as the batch default (``x(0|-1) = 0``, burn-in),
    expected information only.  Per sample: terms ``z_j = (prod_c u_c^p_c -
    off_j) / scale_j`` and their theta-derivatives, ring buffers give
    ``w_j(t) = z_j(t - d_j)``; ``nu = y - y_off - H x - A w``, ``dnu_a = dy_a
    - H dx_a - A dw_a``, ``s_a = -de_a' e``, ``I_ab = de_a' de_b`` (whitened
    by ``R = L L'``); then ``x <- F x + (G - K A) w + K (y - y_off)`` and
    ``dx_a <- F dx_a + (G - K A) dw_a + K dy_a`` with ``F = Phi - K H``.
    """

    def __init__(self, model: InnovationsModel, faults: Sequence[Fault], *, burn_in: int | None = None,
                 window: int | None = None, engine: str = "auto") -> None:
        if not isinstance(model, InnovationsModel):
            raise MonitoringError(f"model must be an InnovationsModel; got {type(model).__name__}")
        self.model = model
        self.faults = check_model_faults(faults, model)
        if burn_in is None:
            burn_in = startup_samples(model)
        if int(burn_in) != burn_in or burn_in < 0:
            raise MonitoringError(f"burn_in must be a non-negative integer; got {burn_in!r}")
        if window is not None and (int(window) != window or window < 1):
            raise MonitoringError(f"window must be a positive integer; got {window!r}")
        if engine not in ("auto", "c", "python"):
            raise MonitoringError(f"engine must be 'auto', 'c' or 'python'; got {engine!r}")
        self.burn_in = int(burn_in)
        self.window = None if window is None else int(window)
        covered = (all(isinstance(t, MonomialTerm) for t in model.basis.terms)
                   and all(f.kind in _KIND_CODE for f in self.faults))
        if engine == "c" and not covered:
            raise MonitoringError("the C engine covers monomial bases and output_bias, "
                                  "input_bias, input_gain faults only; use engine='python'")
        self.engine = "c" if (engine == "c" or (engine == "auto" and covered)) else "python"
        if self.engine == "c":
            try:
                lib = load_kernel(_SRC, _FUNCTIONS)
            except KernelUnavailableError as exc:
                if engine == "c":
                    raise MonitoringError(f"the streaming C kernel is unavailable ({exc}); "
                                          "use engine='python'") from None
                self.engine = "python"  # same numbers, slower
            else:
                self._setup_c(lib)
        if self.engine == "python":
            self._py = _PythonEngine(model, self.faults, self.burn_in, self.window)
        self._last = np.full(2 + model.n_outputs + self.n_params + self.n_params ** 2, np.nan)
        # After this many samples a NaN W_U means a fault the data cannot see (not a start-up
        # still short of samples): warn once, naming it (the batch monitor raises).
        self._nan_grace = max(self.burn_in, model.max_delay) + model.n_states + self.n_params
        self._nan_warned = False

    @property
    def n_params(self) -> int:
        return len(self.faults)

    # ------------------------------------------------------------ C engine
    def _setup_c(self, lib: ctypes.CDLL) -> None:
        m = self.model
        p, nc = m.n_outputs, len(m.input_channels)
        layout = stream_kernel_layout(m, self.faults, self.burn_in, self.window)
        # a scheduled model's rows carry v(t) after the channels (evaluated here, in numpy)
        self._scheduled = bool(m.scheduled_terms)
        nin = nc + int(self._scheduled)
        self._ip, self._dp = layout.ip, layout.dp
        self._st = np.zeros(layout.n_state)
        self._nout = layout.n_out
        self._yarr = (ctypes.c_double * p)()
        self._uarr = (ctypes.c_double * nin)()
        self._ybuf = np.frombuffer(self._yarr, dtype=float)
        self._ubuf = np.frombuffer(self._uarr, dtype=float)
        self._obuf = np.zeros(self._nout)
        self._run = lib.eb_stream_run
        vp = ctypes.c_void_p
        self._args = (vp(self._ip.ctypes.data), vp(self._dp.ctypes.data), vp(self._st.ctypes.data))
        # Pre-built ctypes arguments: the per-sample call converts nothing.
        self._call1 = self._args + (ctypes.c_long(1), vp(ctypes.addressof(self._yarr)),
                                    vp(ctypes.addressof(self._uarr)), vp(self._obuf.ctypes.data))
        self._p1 = p == 1
        self._u_off = layout.u_offset

    # ------------------------------------------------------------ updating
    def update(self, y: Sequence[float] | np.ndarray | float,
               u: Sequence[float] | np.ndarray) -> float:
        """Process one sample; return the joint statistic ``W_U(t)``.

        Parameters
        ----------
        y : (p,) array_like or float
            Raw outputs (model order).
        u : (n_channels,) array_like
            Raw input channels (model order).

        Returns
        -------
        float
            ``W_U`` after this sample (NaN while the information is singular).
        """
        if self.engine == "c":
            if self._scheduled:
                row = np.asarray(u, dtype=float).reshape(1, -1)
                if row.shape[1] == len(self.model.input_channels):
                    u = self._with_delay(row)[0]  # may raise, naming a feature
            try:
                if self._p1 and isinstance(y, float):
                    self._yarr[0] = y
                else:
                    self._ybuf[:] = y
                self._uarr[:] = u
            except (TypeError, ValueError):
                try:
                    self._ybuf[:] = y
                    self._ubuf[:] = u
                except ValueError:
                    raise MonitoringError(
                        f"sample {self.t}: y must have {self.model.n_outputs} value(s) and u "
                        f"{len(self.model.input_channels)}") from None
            if self._run(*self._call1):
                raise MonitoringError(f"sample {self.t}: NaN or inf in the data")
            w = float(self._obuf[0])
        else:
            out = self._py.step(np.asarray(y, dtype=float).reshape(-1),
                                np.asarray(u, dtype=float).reshape(-1))
            self._last = out
            w = float(out[0])
        if w != w and not self._nan_warned:
            self._check_nan()
        return w

    def _with_delay(self, u: np.ndarray) -> np.ndarray:
        """Rows of raw channels with the schedule's ``v(t)`` appended, ``(k, n_channels + 1)``
        (the C kernel's input rows for a scheduled model); rows with NaN or inf keep them, for
        the kernel to report."""
        v = np.full(u.shape[0], np.nan)
        ok = np.all(np.isfinite(u), axis=1)
        if np.any(ok):
            v[ok] = _variable_delay(self.model, u[ok], self.t)
        return np.column_stack([u, v])

    def _check_nan(self) -> None:
        """Warn (once) when ``W_U`` is still NaN past the start-up: singular information."""
        if self.t <= self._nan_grace:
            return
        from ._monitor import check_information

        self._nan_warned = True
        try:
            check_information(self.information, self.faults)
            why = "the information matrix is singular"
        except MonitoringError as exc:
            why = str(exc)
        warnings.warn(f"after {self.t} samples W_U is NaN: {why}", SingularInformationWarning,
                      stacklevel=3)

    def update_many(self, y: np.ndarray, u: np.ndarray) -> dict[str, np.ndarray]:
        """Process a chunk of samples (same numbers as repeated :meth:`update`).

        Parameters
        ----------
        y : (k, p) array_like
        u : (k, n_channels) array_like

        Returns
        -------
        dict
            ``W_U`` (k,), ``W_window`` (k,), ``nu`` (k, p), ``score`` (k, d),
            ``information`` (k, d, d) per sample.
        """
        try:
            y2, u2 = self.model.check_data(y, u)
        except ValueError as exc:
            raise MonitoringError(str(exc)) from None
        assert y2 is not None
        k = y2.shape[0]
        p, d = self.model.n_outputs, self.n_params
        if self.engine == "c":
            out = np.empty((k, self._nout))
            yc = np.ascontiguousarray(y2)
            uc = np.ascontiguousarray(self._with_delay(u2) if self._scheduled else u2)
            ip, dp, st = self._args
            rc = self._run(ip, dp, st, k, yc.ctypes.data, uc.ctypes.data, out.ctypes.data)
            if rc:
                raise MonitoringError(f"sample {self.t}: NaN or inf in the data "
                                      f"(row {rc - 1} of the chunk)")
            if k:
                self._obuf[:] = out[-1]
        else:
            out = np.empty((k, 2 + p + d + d * d))
            for r in range(k):
                out[r] = self._py.step(y2[r], u2[r])
            if k:
                self._last = out[-1]
        if k and out[-1, 0] != out[-1, 0] and not self._nan_warned:
            self._check_nan()
        return {"W_U": out[:, 0], "W_window": out[:, 1], "nu": out[:, 2:2 + p],
                "score": out[:, 2 + p:2 + p + d],
                "information": out[:, 2 + p + d:].reshape(k, d, d)}

    # ------------------------------------------------------------ state
    def _out(self) -> np.ndarray:
        return self._obuf if self.engine == "c" else self._last

    @property
    def t(self) -> int:
        return int(self._st[0]) if self.engine == "c" else self._py.t

    @property
    def W_U(self) -> float:
        return float(self._out()[0])

    @property
    def W_window(self) -> float:
        return float(self._out()[1])

    @property
    def nu(self) -> np.ndarray:
        p = self.model.n_outputs
        return self._out()[2:2 + p].copy()

    @property
    def score(self) -> np.ndarray:
        p, d = self.model.n_outputs, self.n_params
        return self._out()[2 + p:2 + p + d].copy()

    @property
    def information_increment(self) -> np.ndarray:
        p, d = self.model.n_outputs, self.n_params
        return self._out()[2 + p + d:].reshape(d, d).copy()

    @property
    def U(self) -> np.ndarray:
        d = self.n_params
        if self.engine == "c":
            return self._st[self._u_off:self._u_off + d].copy()
        return self._py.U.copy()

    @property
    def information(self) -> np.ndarray:
        d = self.n_params
        if self.engine == "c":
            o = self._u_off + d
            return self._st[o:o + d * d].reshape(d, d).copy()
        return self._py.I.copy()


class _PythonEngine:
    """The same recursions in plain numpy, one sample at a time (oracle and fallback)."""

    def __init__(self, model: InnovationsModel, faults: tuple[Fault, ...], burn_in: int,
                 window: int | None) -> None:
        self.m = model
        self.faults = faults
        self.burn_in = burn_in
        self.window = window
        n, d, nt = model.n_states, len(faults), model.n_inputs
        self.F = model.Phi - model.K @ model.H
        self.Bw = model.G - model.K @ model.A
        self.linv = np.linalg.inv(np.linalg.cholesky(model.R))
        self.x = np.zeros(n)
        self.dx = np.zeros((d, n))
        self.ring = model.max_delay + 2
        self.zr = np.zeros((self.ring, nt))
        self.dzr = np.zeros((self.ring, d, nt))
        self.sched = set(model.scheduled_terms)
        self.vr = np.zeros(self.ring)  # the schedule's v(s), for the scheduled terms' reads
        self.U = np.zeros(d)
        self.I = np.zeros((d, d))
        self.hist: list[tuple[np.ndarray, np.ndarray]] = []
        self.t = 0
        self.out_idx = [model.output_names.index(f.channel) if f.channel in model.output_names
                        else None for f in faults]
        self.in_idx = [model.input_channels.index(f.channel) if f.channel in model.input_channels
                       and f.kind != "output_bias" else None for f in faults]

    def step(self, y: np.ndarray, u: np.ndarray) -> np.ndarray:
        m = self.m
        p, d = m.n_outputs, len(self.faults)
        if y.shape != (p,) or u.shape != (len(m.input_channels),):
            raise MonitoringError(
                f"sample {self.t}: y must have {p} value(s) and u {len(m.input_channels)}; "
                f"got {y.shape[0]} and {u.shape[0]}")
        if not (np.all(np.isfinite(y)) and np.all(np.isfinite(u))):
            raise MonitoringError(f"sample {self.t}: NaN or inf in the data")
        ym, um = y.copy(), u.copy()
        du = np.zeros((1, d, u.shape[0]))
        dy = np.zeros((d, p))
        for a, f in enumerate(self.faults):
            if self.in_idx[a] is not None:
                c = self.in_idx[a]
                v, d1, _ = f.apply(u[[c]], f.null_value)
                um[c] = v[0]
                du[0, a, c] = d1[0]
            else:
                k = self.out_idx[a]
                v, d1, _ = f.apply(y[[k]], f.null_value)
                ym[k] = v[0]
                dy[a, k] = d1[0]
        z = m.scale_terms(m.basis.evaluate(um[None]))[0]
        dT, _ = m.basis.derivatives(um[None], du)
        dz = dT[0] / m.term_scale
        slot = self.t % self.ring
        self.zr[slot] = z
        self.dzr[slot] = dz
        if self.sched:
            self.vr[slot] = _variable_delay(m, u[None], self.t)[0]
        w = np.zeros(m.n_inputs)
        dw = np.zeros((d, m.n_inputs))
        for j, dl in enumerate(m.input_delays):
            if j in self.sched:
                self._read_scheduled(j, dl, w, dw)
            elif self.t >= dl:
                s_ = (self.t - dl) % self.ring
                w[j] = self.zr[s_, j]
                dw[:, j] = self.dzr[s_, :, j]
        yc = ym - m.output_offset
        nu = yc - m.H @ self.x - m.A @ w
        dnu = dy - self.dx @ m.H.T - dw @ m.A.T
        e = self.linv @ nu
        de = dnu @ self.linv.T
        used = self.t >= self.burn_in
        s = -(de @ e) if used else np.zeros(d)
        It = de @ de.T if used else np.zeros((d, d))
        self.U = self.U + s
        self.I = self.I + It
        W = quad_inv(self.U[None], self.I[None])[0]
        Ww = math.nan
        if self.window is not None:
            self.hist.append((self.U.copy(), self.I.copy()))
            if len(self.hist) > self.window + 1:
                self.hist.pop(0)
            if self.t - self.window < 0:
                Ww = quad_inv(self.U[None], self.I[None])[0]
            else:
                U0, I0 = self.hist[0]
                Ww = quad_inv((self.U - U0)[None], (self.I - I0)[None])[0]
        self.x = self.F @ self.x + self.Bw @ w + m.K @ yc
        self.dx = self.dx @ self.F.T + dw @ self.Bw.T + dy @ m.K.T
        self.t += 1
        return np.concatenate([[W, Ww], nu, s, It.ravel()])

    def _read_scheduled(self, j: int, dl: int, w: np.ndarray, dw: np.ndarray) -> None:
        """Term ``j`` at ``s - v(s)``, ``s = t - dl``, between samples (``fractional_delay``)."""
        s_ = self.t - dl
        if s_ < 0:
            return
        v = self.vr[s_ % self.ring]
        i = int(math.floor(v))
        f = v - i
        for pos, wt in ((s_ - i, 1.0 - f), (s_ - i - 1, f)):
            if pos >= 0 and wt != 0.0:
                w[j] += wt * self.zr[pos % self.ring, j]
                dw[:, j] += wt * self.dzr[pos % self.ring, :, j]


def _variable_delay(model: InnovationsModel, u: np.ndarray, t: int) -> np.ndarray:
    """The model's ``v(t)`` on finite rows ``u``; a feature that is not finite (``1/maf`` at
    ``maf = 0``) is a :class:`MonitoringError` naming it and the sample."""
    from identification import DataError

    try:
        return model.variable_delay(u)
    except DataError as exc:
        raise MonitoringError(f"sample {t}: {exc}") from None
