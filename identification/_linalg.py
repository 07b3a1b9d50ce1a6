"""Linear algebra shared by the regressions of §II-III: factors, normal equations, rank.

Every regression of the package is solved from second moments (never from a
regressor matrix), so they share four operations: a Cholesky factor that
survives near-collinearity (:func:`stable_cholesky`), least squares from
moments (:func:`solve_normal`), the columns of a Gram matrix that are linear
combinations of others (:func:`collinear_columns`, :func:`check_rank`), and the
terms of a basis that add nothing over the earlier ones (:func:`dependent_terms`).
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence

import numpy as np
import scipy.linalg

from ._errors import DataError, IdentifiabilityWarning, IdentificationError

__all__ = ["stable_cholesky", "solve_normal", "collinear_columns", "check_rank",
           "dependent_terms"]

# Relative diagonal jitter tried in turn when a Cholesky factor does not exist.
_JITTERS = (0.0, 1e-13, 1e-11, 1e-9, 1e-7, 1e-5)


def stable_cholesky(s: np.ndarray, name: str = "covariance") -> np.ndarray:
    """Lower Cholesky factor of a symmetric PSD matrix, computed on the correlation scale.

    ``s = D C D`` with ``D = diag(sqrt(diag(s)))``; ``C + eps I = Lc Lc^T`` for
    the smallest ``eps`` in (0, 1e-13, ..., 1e-5) that works; returns ``D Lc``.

    Parameters
    ----------
    s : (k, k) ndarray
    name : str
        What ``s`` is, for the messages.

    Raises
    ------
    DataError
        A zero diagonal element (a constant channel).
    IdentificationError
        No jitter makes the factor exist.
    """
    d = np.sqrt(np.clip(np.diag(s), 0.0, None))
    if np.any(d <= 0):
        raise DataError(f"{name} has a zero-variance component (a constant channel?)")
    corr = s / np.outer(d, d)
    eye = np.eye(s.shape[0])
    for eps in _JITTERS:
        try:
            lc = np.linalg.cholesky(corr + eps * eye)
        except np.linalg.LinAlgError:
            continue
        return lc * d[:, None]
    raise IdentificationError(f"{name} is numerically singular (collinear channels)")


def solve_normal(sxx: np.ndarray, sxy: np.ndarray) -> np.ndarray:
    """``argmin_B E|y - B x|^2`` from second moments: ``B^T = Sxx^-1 Sxy``.

    Parameters
    ----------
    sxx : (k, k) ndarray
    sxy : (k, p) ndarray

    Returns
    -------
    (p, k) ndarray
        ``B``.
    """
    lx = stable_cholesky(sxx, "regressor covariance")
    return scipy.linalg.cho_solve((lx, True), sxy).T


def collinear_columns(gram: np.ndarray, *, rtol: float = 1e-10
                      ) -> tuple[list[int], list[int]] | None:
    """Columns of a Gram matrix that are (nearly) linear combinations of others.

    A pivoted Cholesky (LAPACK ``dpstrf``, the Gram-matrix form of QR with
    column pivoting) of the correlation matrix orders the columns by how much
    new information each adds; those past the numerical rank (pivot below
    ``rtol``) are the dependent ones.  Returns ``(dependent, involved)``
    column indices, or None at full rank.
    """
    k = gram.shape[0]
    if k == 0:
        return None
    d = np.sqrt(np.clip(np.diag(gram), 0.0, None))
    zero = d <= 0.0
    scale = np.where(zero, 1.0, d)
    C = gram / np.outer(scale, scale)
    C[zero, :] = 0.0
    C[:, zero] = 0.0
    np.fill_diagonal(C, np.where(zero, 0.0, 1.0))
    try:  # fast path: numpy's LAPACK (scipy's own OpenBLAS would contend for threads)
        Lc = np.linalg.cholesky(C)
        if np.min(np.diag(Lc)) ** 2 > rtol:
            return None
    except np.linalg.LinAlgError:
        pass
    U, piv, rank, info = scipy.linalg.lapack.dpstrf(C, lower=0, tol=rtol)
    if rank >= k:
        return None
    piv = piv - 1
    dep = [int(i) for i in piv[rank:]]
    basis = [int(i) for i in piv[:rank]]
    involved: set[int] = set()
    Cbb = C[np.ix_(basis, basis)]
    for j in dep:
        coef = np.linalg.lstsq(Cbb, C[basis, j], rcond=None)[0]
        big = np.abs(coef) > 1e-6 * max(1.0, np.abs(coef).max())
        involved.update(basis[i] for i in np.nonzero(big)[0])
    return sorted(dep), sorted(involved)


def check_rank(gram: np.ndarray, names: Sequence[str], *, rtol: float = 1e-10,
               context: str = "regressors") -> None:
    """Warn with :class:`IdentifiabilityWarning` naming collinear columns.

    See :func:`collinear_columns` for the test.
    """
    found = collinear_columns(gram, rtol=rtol)
    if found is None:
        return
    dep, involved = found
    warnings.warn(IdentifiabilityWarning(
        f"{context} are collinear (numerical rank {gram.shape[0] - len(dep)} of "
        f"{gram.shape[0]}): columns {[names[j] for j in dep]} are linear combinations of "
        f"{[names[j] for j in involved]}; their coefficients are not identified"),
        stacklevel=3)


def dependent_terms(z: np.ndarray, tol: float = 1e-8) -> list[int]:
    """Columns whose part not explained by the earlier kept columns has relative variance < tol.

    Sequential Gram-Schmidt on the correlation matrix in column order (a
    basis lists its linear terms first, so it is the higher-degree duplicate
    that goes).

    Parameters
    ----------
    z : (n_samples, m) ndarray
        Standardised columns.
    tol : float

    Returns
    -------
    list of int
        Indices of the dependent columns, ascending.
    """
    n = z.shape[0]
    corr = z.T @ z / n
    kept: list[int] = []
    dropped: list[int] = []
    chol = np.zeros((0, 0))
    for j in range(corr.shape[0]):
        c = corr[kept, j]
        if kept:
            v = scipy.linalg.solve_triangular(chol, c, lower=True)
            resid = corr[j, j] - v @ v
        else:
            v = np.zeros(0)
            resid = corr[j, j]
        if resid < tol * corr[j, j]:
            dropped.append(j)
            continue
        k = len(kept)
        new = np.zeros((k + 1, k + 1))
        new[:k, :k] = chol
        new[k, :k] = v
        new[k, k] = np.sqrt(resid)
        chol = new
        kept.append(j)
    return dropped
