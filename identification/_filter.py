"""Discrete linear time-invariant state-space systems: fast filtering and Markov parameters.

``x(t+1) = A x(t) + B w(t)``, ``y(t) = C x(t) + D w(t)`` over a long record,
without a Python loop over samples.  The state recursion is rotated into the
real modal form of ``A`` (one real coordinate per real pole, two per
complex-conjugate pair; :class:`_RealModalForm`, the one modal decomposition
of the packages) and every coordinate is a first- or second-order recursion:

* a real pole ``lambda``: ``xi(t+1) = lambda xi(t) + f(t)``, a first-order
  real filter;
* a pair ``lambda, conj(lambda)`` (only one of the two is filtered): with
  ``z = u' x`` (``u'`` the left eigenvector) ``z(t+1) = lambda z(t) + f(t)``,
  and ``Z = (q - conj(lambda)) F / (q^2 - 2 Re(lambda) q + |lambda|^2)``,
  so the real and imaginary parts of ``f`` go through one *real* second-order
  filter and ``z(t) = h(t) - conj(lambda) h(t-1)``.

The per-sample recursion runs in a tiny C kernel (``_lti_kernel.c``, loaded by
:func:`~identification.load_kernel`); without it the same real modal form runs
through :func:`scipy.signal.lfilter` (slower, same numbers to rounding).  If
the eigenvector matrix is ill conditioned the complex Schur route (unitary,
always accurate) is used instead.  A non-zero initial state is added as the
free response ``A^t x0`` (superposition).

Used by the innovations model for Kalman prediction (the predictor is LTI
once the steady-state gain K is fixed) and for simulation, by the order
selection for each order's one-step innovations, and by the monitoring
package, which filters the innovations and their derivatives with respect to
the fault parameters through one modal decomposition
(:func:`lti_outputs_many`).  :func:`markov_parameters` gives the impulse
response ``D, C B, C A B, ...`` of the same systems.
"""

from __future__ import annotations

import ctypes
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import scipy.linalg
import scipy.signal

from ._ckernel import KernelUnavailableError, load_kernel
from ._errors import IdentificationError

__all__ = ["lti_states", "lti_outputs_many", "markov_parameters"]

# Above this condition number of the eigenvector matrix the diagonal route
# loses digits; the Schur route is unitary and always accurate.
_MAX_EIGVEC_COND = 1e6
# A single record's terms at least this wide get their modal forcing from one BLAS product.
_BLAS_MIN_TERMS = 4


def lti_states(a: np.ndarray, drive: np.ndarray, x0: np.ndarray | None = None) -> np.ndarray:
    """States of ``x(t+1) = a x(t) + drive(t)``, ``x(0) = x0``.

    Parameters
    ----------
    a : (n, n) array_like
        State transition matrix.
    drive : (n_samples, n) array_like
        The forcing term ``B w(t)`` already multiplied out, time first.
    x0 : (n,) array_like, optional
        Initial state, zero by default.

    Returns
    -------
    x : (n_samples, n) ndarray
        ``x[t]`` is the state at time ``t`` (before ``drive[t]`` acts), so
        ``x[0] = x0`` and ``x[t+1] = a @ x[t] + drive[t]``.

    Notes
    -----
    With ``a = V diag(lambda) V^-1`` (well-conditioned V) each modal
    coordinate ``z_i = (V^-1 x)_i`` obeys ``z_i(t+1) = lambda_i z_i(t) +
    (V^-1 drive)_i(t)``; see the module docstring for the real form used.
    Otherwise the complex Schur form ``a = Q T Q^H`` (T upper triangular)
    gives ``z = Q^H x`` with ``z_i(t+1) = T_ii z_i(t) + sum_{j>i} T_ij z_j(t)
    + (Q^H drive)_i(t)``, solved from the last coordinate upwards, each a
    one-pole filter.
    """
    a = np.asarray(a, dtype=float)
    drive = np.asarray(drive, dtype=float)
    n = a.shape[0]
    n_samples = drive.shape[0]
    if n == 0:
        return np.zeros((n_samples, 0))
    x0 = np.zeros(n) if x0 is None else np.asarray(x0, dtype=float)
    if n_samples == 0:
        return np.zeros((0, n))
    form = _RealModalForm.of(a)
    if form is None:
        t, q = scipy.linalg.schur(a.astype(complex), output="complex")
        z = _triangular_states(t, drive @ q.conj(), q.conj().T @ x0)
        return np.ascontiguousarray((z @ q.T).real)
    xi0 = (form.T @ x0)[None] if np.any(x0 != 0.0) else None
    return form.outputs([[(form.T, drive)]], form.Tinv, xi0, n_samples)[0]


def lti_outputs_many(a: np.ndarray, c: np.ndarray, records: Sequence, x0: np.ndarray | None = None
                     ) -> np.ndarray:
    """Outputs ``c x_j`` of ``x_j(t+1) = a x_j(t) + sum_i b_ji v_ji(t)`` for several records.

    All records share one modal decomposition of ``a`` (the expensive part is
    done once), and each record may have its own, possibly narrow, input
    matrices — e.g. the derivative of the model inputs with respect to an
    input-gain fault is non-zero only in the terms of one channel.

    Parameters
    ----------
    a : (n, n) array_like
    c : (p, n) array_like
    records : sequence
        One entry per record: a pair ``(b, v)`` with ``b`` of shape (n, m_j)
        and ``v`` of shape (n_samples, m_j), or a list of such pairs whose
        drives are summed.  All records have the same number of samples.
    x0 : (k, n) array_like, optional
        Initial states, zero by default.

    Returns
    -------
    (k, n_samples, p) ndarray
        ``out[j, t] = c @ x_j(t)`` with ``x_j(0) = x0[j]``.
    """
    a = np.asarray(a, dtype=float)
    c = np.asarray(c, dtype=float)
    recs = [[r] if isinstance(r, tuple) else list(r) for r in records]
    k = len(recs)
    n = a.shape[0]
    p = c.shape[0]
    n_samples = np.asarray(recs[0][0][1]).shape[0] if k else 0
    if k == 0 or n == 0 or n_samples == 0:
        return np.zeros((k, n_samples, p))
    x0a = None if x0 is None else np.asarray(x0, dtype=float).reshape(k, n)
    form = _RealModalForm.of(a)
    if form is None:  # ill-conditioned modes: the Schur route, one record at a time
        out = np.empty((k, n_samples, p))
        for j, terms in enumerate(recs):
            drive = sum(np.asarray(v, dtype=float) @ np.asarray(b, dtype=float).T
                        for b, v in terms)
            xj = lti_states(a, drive, None if x0a is None else x0a[j])
            out[j] = xj @ c.T
        return out
    tb_recs = []
    for j, terms in enumerate(recs):
        rec = []
        for b, v in terms:
            v = np.asarray(v, dtype=float)
            if v.ndim != 2 or v.shape[0] != n_samples:
                raise ValueError(f"record {j} has input shape {v.shape}; expected "
                                 f"({n_samples}, m)")
            rec.append((form.T @ np.asarray(b, dtype=float), v))
        tb_recs.append(rec)
    xi0 = None if x0a is None or not np.any(x0a != 0.0) else x0a @ form.T.T
    return form.outputs(tb_recs, c @ form.Tinv, xi0, n_samples)


def markov_parameters(a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray,
                      n_lags: int) -> np.ndarray:
    """Markov parameters (impulse response) of ``x(t+1) = a x + b w``, ``y = c x + d w``.

    Parameters
    ----------
    a : (n, n) array_like
    b : (n, m) array_like
    c : (p, n) array_like
    d : (p, m) array_like
    n_lags : int
        Number of lags, 0..n_lags-1 (``>= 0``).

    Returns
    -------
    (n_lags, p, m) ndarray
        ``h[0] = d``, ``h[k] = c a^(k-1) b`` for ``k >= 1``.
    """
    if isinstance(n_lags, bool) or int(n_lags) != n_lags or n_lags < 0:
        raise IdentificationError(f"n_lags must be a non-negative integer; got {n_lags!r}")
    a, b, c, d = (np.asarray(v, dtype=float) for v in (a, b, c, d))
    out = np.empty((int(n_lags), c.shape[0], b.shape[1]))
    if n_lags > 0:
        out[0] = d
    ab = b
    for k in range(1, int(n_lags)):
        out[k] = c @ ab
        ab = a @ ab
    return out


class _RealModalForm:
    """Real modal coordinates ``xi = T x`` of a diagonalisable ``a``.

    ``blocks`` lists ``(row, lambda, is_pair)``: a real pole occupies row
    ``row``; a pair occupies rows ``row`` (Re z) and ``row + 1`` (Im z) with
    ``z = u' x`` for the member ``lambda`` with positive imaginary part.
    ``x = Tinv xi``.
    """

    __slots__ = ("T", "Tinv", "blocks")

    def __init__(self, T: np.ndarray, Tinv: np.ndarray, blocks: list[tuple[int, complex, bool]]):
        self.T = T
        self.Tinv = Tinv
        self.blocks = blocks

    @classmethod
    def of(cls, a: np.ndarray) -> _RealModalForm | None:
        eigvals, eigvecs = np.linalg.eig(a)
        if not np.all(np.isfinite(eigvecs)) or np.linalg.cond(eigvecs) >= _MAX_EIGVEC_COND:
            return None
        inv = np.linalg.inv(eigvecs)
        n = a.shape[0]
        T = np.empty((n, n))
        Tinv = np.empty((n, n))
        blocks: list[tuple[int, complex, bool]] = []
        used = np.zeros(n, dtype=bool)
        row = 0
        for i, lam in enumerate(eigvals):
            if used[i]:
                continue
            used[i] = True
            if lam.imag == 0.0:
                # Real pole: the eigenvector can be taken real.  LAPACK's real eigensolver
                # returns real eigenvalues with an exactly zero imaginary part and complex
                # ones in exact conjugate pairs, so the test is exact: a tolerance would take
                # a pair of tiny modulus (a deadbeat predictor's 1e-14 +- 6e-15j) for two real
                # poles and drop the imaginary parts of its complex eigenvectors.
                T[row] = inv[i].real
                Tinv[:, row] = eigvecs[:, i].real
                blocks.append((row, complex(lam.real, 0.0), False))
                row += 1
                continue
            # Find the conjugate partner and drop it; keep the member with Im > 0.
            cand = [j for j in range(n) if not used[j]]
            j = min(cand, key=lambda j: abs(eigvals[j] - np.conj(lam)))
            used[j] = True
            keep = i if lam.imag > 0 else j
            lam_k = eigvals[keep]
            u = inv[keep]
            v = eigvecs[:, keep]
            T[row] = u.real
            T[row + 1] = u.imag
            Tinv[:, row] = 2.0 * v.real
            Tinv[:, row + 1] = -2.0 * v.imag
            blocks.append((row, complex(lam_k), True))
            row += 2
        if row != n:
            return None
        return cls(T, Tinv, blocks)

    def outputs(self, records: list, ct: np.ndarray, xi0: np.ndarray | None,
                n_samples: int) -> np.ndarray:
        """``ct @ xi_r(t)`` with ``xi_r(t+1) = Lambda xi_r(t) + sum_i TB_ri v_ri(t)``.

        Parameters
        ----------
        records : list of list of (TB, v)
            Per record, the modal input matrices ``TB`` (n, m_i) and input
            records ``v`` (N, m_i).
        ct : (p, n) ndarray
        xi0 : (k, n) ndarray or None (zero)
        n_samples : int

        Returns
        -------
        (k, N, p) ndarray
        """
        ct = np.ascontiguousarray(ct, dtype=float)
        k = len(records)
        n = self.T.shape[0]
        lib = _kernel() if n <= 512 else None
        if lib is not None:
            keep = []  # keep the converted arrays alive during the call
            nterms, mterm, rs, cs, vps, tbs = [], [], [], [], [], []
            for rec in records:
                nterms.append(len(rec))
                for tb, v in rec:
                    if k == 1 and v.shape[1] >= _BLAS_MIN_TERMS:
                        # One record with wide inputs (a model's predictor or simulation): its
                        # (N, n) forcing by one BLAS product beats forming it sample by sample;
                        # with several records those arrays would cost more than they save.
                        v = np.asarray(v, dtype=float) @ np.asarray(tb, dtype=float).T
                        tb = None
                    elif v.dtype != np.float64 or v.strides[0] % 8 or v.strides[1] % 8:
                        v = np.ascontiguousarray(v, dtype=float)
                    if tb is not None:
                        tb = np.ascontiguousarray(np.asarray(tb, dtype=float).T)  # (m_j, n)
                    keep.extend((tb, v))
                    mterm.append(v.shape[1])
                    rs.append(v.strides[0] // 8)
                    cs.append(v.strides[1] // 8)
                    vps.append(v.ctypes.data)
                    tbs.append(None if tb is None else tb.ctypes.data)
            nt = len(mterm)
            out = np.empty((k, n_samples, ct.shape[0]))
            x0p = None if xi0 is None else np.ascontiguousarray(xi0, dtype=float)
            rc = lib.eb_modal_run(
                n, n_samples, k, len(self.blocks), _iptr(self._brow), _iptr(self._bpair),
                _dptr(self._bre), _dptr(self._bim),
                _iptr(np.array(nterms, dtype=np.intc)), _iptr(np.array(mterm, dtype=np.intc)),
                (ctypes.c_long * nt)(*rs), (ctypes.c_long * nt)(*cs),
                (ctypes.c_void_p * nt)(*vps),
                (ctypes.c_void_p * nt)(*tbs),
                None if x0p is None else _dptr(x0p), ct.shape[0], _dptr(ct), _dptr(out))
            del keep
            if rc != 0:
                raise MemoryError("lti kernel: could not allocate its work buffer")
            return out
        forcing = np.zeros((n, k, n_samples))
        for r, rec in enumerate(records):
            for tb, v in rec:
                forcing[:, r, :] += tb @ v.T
        xi = self._filter_lfilter(forcing)
        if xi0 is not None:
            xi = xi + self._free_response(np.asarray(xi0, dtype=float).T, n_samples)
        return np.einsum("pn,nkt->ktp", ct, xi, optimize=True)

    @property
    def _brow(self) -> np.ndarray:
        return np.array([b[0] for b in self.blocks], dtype=np.intc)

    @property
    def _bpair(self) -> np.ndarray:
        return np.array([int(b[2]) for b in self.blocks], dtype=np.intc)

    @property
    def _bre(self) -> np.ndarray:
        return np.array([b[1].real for b in self.blocks])

    @property
    def _bim(self) -> np.ndarray:
        return np.array([b[1].imag for b in self.blocks])

    def _filter_lfilter(self, forcing: np.ndarray) -> np.ndarray:
        """Zero-initial-state modal responses by lfilter; forcing and result (n, k, N)."""
        out = np.empty_like(forcing)
        out[:, :, 0] = 0.0
        if forcing.shape[2] < 2:
            return out
        for row, lam, pair in self.blocks:
            if not pair:
                out[row, :, 1:] = scipy.signal.lfilter(
                    [1.0], [1.0, -lam.real], forcing[row, :, :-1], axis=-1)
                continue
            al, be = lam.real, lam.imag
            # h = f / (1 - 2 al q^-1 + |lam|^2 q^-2), delayed by one sample.
            h = scipy.signal.lfilter([1.0], [1.0, -2.0 * al, al * al + be * be],
                                     forcing[row:row + 2, :, :-1], axis=-1)
            h1, h2 = h[0], h[1]
            re = out[row, :, 1:]
            im = out[row + 1, :, 1:]
            re[...] = h1
            im[...] = h2
            # z(t) = h(t) - conj(lam) h(t-1), conj(lam) h = (al h1 + be h2) + i (al h2 - be h1)
            re[:, 1:] -= al * h1[:, :-1] + be * h2[:, :-1]
            im[:, 1:] -= al * h2[:, :-1] - be * h1[:, :-1]
        return out

    def _free_response(self, xi0: np.ndarray, n_samples: int) -> np.ndarray:
        """``Lambda^t xi0`` for ``t = 0..n_samples-1``; ``xi0`` (n, k) -> (n, k, N)."""
        n, k = xi0.shape
        out = np.empty((n, k, n_samples))
        t = np.arange(n_samples)
        for row, lam, pair in self.blocks:
            if not pair:
                out[row] = xi0[row][:, None] * np.power(lam.real, t)[None, :]
                continue
            z = (xi0[row] + 1j * xi0[row + 1])[:, None] * np.power(lam, t)[None, :]
            out[row] = z.real
            out[row + 1] = z.imag
        return out


# ---------------------------------------------------------------- C kernel
_KERNEL_SRC = Path(__file__).with_name("_lti_kernel.c")
_DP = ctypes.POINTER(ctypes.c_double)
_IP = ctypes.POINTER(ctypes.c_int)
_LP = ctypes.POINTER(ctypes.c_long)
_VPP = ctypes.POINTER(ctypes.c_void_p)
_KERNEL_FUNCTIONS = {
    "eb_modal_run": (ctypes.c_int, [ctypes.c_int, ctypes.c_long, ctypes.c_int, ctypes.c_int,
                                    _IP, _IP, _DP, _DP, _IP, _IP, _LP, _LP, _VPP, _VPP,
                                    _DP, ctypes.c_int, _DP, _DP]),
}


def _dptr(a: np.ndarray):
    return a.ctypes.data_as(_DP)


def _iptr(a: np.ndarray):
    return a.ctypes.data_as(_IP)


def _kernel() -> ctypes.CDLL | None:
    """The compiled recursion, or None: the lfilter route gives the same numbers, slower.

    ``load_kernel(_KERNEL_SRC, _KERNEL_FUNCTIONS)`` raises with the reason.
    """
    try:
        return load_kernel(_KERNEL_SRC, _KERNEL_FUNCTIONS)
    except KernelUnavailableError:
        return None


def _one_pole(pole: complex, forcing: np.ndarray, z0: complex) -> np.ndarray:
    """``z(t+1) = pole z(t) + forcing(t)`` for t = 0..N-2, with ``z(0) = z0``."""
    out = np.empty(forcing.shape[0], dtype=complex)
    out[0] = z0
    if forcing.shape[0] > 1:
        zi = np.array([pole * z0])
        out[1:], _ = scipy.signal.lfilter([1.0], [1.0, -pole], forcing[:-1], zi=zi)
    return out


def _triangular_states(t: np.ndarray, forcing: np.ndarray, z0: np.ndarray) -> np.ndarray:
    n = t.shape[0]
    z = np.empty(forcing.shape, dtype=complex)
    for i in range(n - 1, -1, -1):
        f = forcing[:, i]
        if i + 1 < n:
            f = f + z[:, i + 1:] @ t[i, i + 1:]
        z[:, i] = _one_pole(t[i, i], f, z0[i])
    return z
