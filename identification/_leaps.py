"""Exact best-subset selection of groups of regressors by leaps and bounds (§II).

The paper adds and deletes nonlinear input terms of the NARX model "using
subset selection (Furnival and Wilson, 1974) and the AIC".  This module is
that step: for every number ``s`` of free groups it finds the ``nbest``
subsets with the smallest residual sum of squares (``det(E'E)`` for several
outputs) and the subset that minimises AIC or BIC, exactly, without
enumerating all ``2^G`` subsets.

Algorithm (Furnival & Wilson, "Regressions by leaps and bounds",
Technometrics 16:499-511, 1974).  A branch is a pair ``R ⊆ B`` of group sets
and holds every subset ``U`` with ``R ⊆ U ⊆ B``.  Because the residual
cross-product matrix can only grow (in the positive semi-definite order)
when regressors are removed, ``f(U) = ln det S(U) >= f(B)`` for every ``U``
of the branch: ``f(B)`` bounds the whole branch.  A branch is expanded by
computing, from the inverse Gram matrix of ``B``, the loss of every
``B \\ {x}`` for the free ``x`` at once (each is a rank-``q`` update); the
free groups are ordered by that loss, most important first, and child ``i``
is the branch ``R ∪ {x_1..x_{i-1}} ⊆ U ⊆ B \\ {x_i}``, so the children
partition the branch.  A child is discarded when its bound cannot beat the
``nbest``-th best subset of any size it contains (and, with a criterion,
when ``n ln det(S(B_i)/n)`` plus the penalty of its smallest member cannot
beat the best criterion found).  Children are visited smallest-subtree
first (a greedy backward path), and the bounds are seeded by a forward
stepwise path, so good subsets of every size are known early.  A second,
additive bound (``kappa`` in ``_Search.expand``) makes the loss of dropping
several groups at least ``1/kappa`` times the sum of their single losses.

Cost (measured on 2 shared cores, benchmarks/bench_basis_selection.py): 15
groups, full table: ~0.5 s and ~3,800 of 32,768 subsets; NARX selection over
25 polynomial groups (nb = 3): BIC ~0.2 s, AIC median ~6 s; over 33 groups:
BIC ~1 s, AIC ~80 s.  AIC is the hard case: its penalty (2 per coefficient)
is close to the chi-square gain of a null group, so many subsets of null
groups stay competitive and bounds built from RSS alone prune little.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Hashable, Sequence
from dataclasses import dataclass

import numpy as np

from ._criteria import check_criterion, penalty
from ._errors import DataError, IdentificationError
from ._linalg import collinear_columns

__all__ = ["SubsetResult", "leaps_and_bounds", "best_subsets_brute_force", "leaps_from_moments"]


@dataclass(frozen=True, slots=True, kw_only=True)
class SubsetResult:
    """Best subsets of groups per size, and the criterion's choice.

    Attributes
    ----------
    group_labels : tuple
        The free (candidate) groups, in order of first appearance.
    forced : tuple
        Groups always in the model.
    sizes : tuple of int
        ``0 .. max_size`` (number of free groups).
    subsets : tuple of tuple of tuple
        ``subsets[s]`` lists the ``nbest`` best subsets of size ``s`` (fewer
        when fewer exist), best first, each a tuple of labels in the order of
        ``group_labels``.
    rss : tuple of tuple of float
        Their residual sums of squares (``p = 1``) or generalised residual
        variance ``det(E'E)`` (``p > 1``).
    criterion : str or None
        ``"aic"``, ``"bic"`` or None.
    chosen : tuple or None
        The subset minimising the criterion (over all sizes ``<= max_size``).
    chosen_value : float
        Its criterion value (see Notes); nan without criterion.
    chosen_rss : float
        Its RSS (``det(E'E)`` for ``p > 1``); nan without criterion.
    n_obs : int
        Number of observations ``n``.
    n_outputs : int
        ``p``.
    n_evaluated : int
        Regressions evaluated (subsets whose RSS was computed).
    n_total : int
        Subsets of size ``<= max_size`` (``2^G`` when unrestricted), what brute
        force evaluates.
    method : str
        ``"leaps-and-bounds"`` or ``"brute-force"``.
    table_exact : bool
        Whether ``subsets``/``rss`` are guaranteed best for every size (always
        for brute force; for leaps and bounds unless run with ``table=False``,
        when only ``chosen`` is guaranteed and the table lists the best
        subsets met during the search).
    search_complete : bool
        False when the search stopped at its ``max_evaluations`` budget: then
        ``chosen`` is the best subset met (the greedy forward path and the
        branches visited), not proven optimal, and ``table_exact`` is False.

    Notes
    -----
    With ``k`` the number of regression coefficients of a subset, all
    outputs counted (``p`` times intercept + forced columns + the subset's
    columns), the criteria are::

        AIC = n ln det(E'E / n) + 2 k,      BIC = n ln det(E'E / n) + k ln n

    (for ``p = 1``: ``n ln(RSS / n) + 2 k``).  The Gaussian ``-2 llf + 2 M``
    with ``M = k + p (p + 1) / 2`` equals ``AIC + n p (ln 2 pi + 1) +
    p (p + 1)``, a constant over subsets, so both order subsets identically.
    """

    group_labels: tuple
    forced: tuple
    sizes: tuple[int, ...]
    subsets: tuple
    rss: tuple
    criterion: str | None
    chosen: tuple | None
    chosen_value: float
    chosen_rss: float
    n_obs: int
    n_outputs: int
    n_evaluated: int
    n_total: int
    method: str
    table_exact: bool = True
    search_complete: bool = True

    def best(self, size: int) -> tuple:
        """The best subset of ``size`` free groups."""
        return self.subsets[size][0]

    def summary(self) -> str:
        """Plain-text table: size, RSS, subset."""
        lines = [f"Best subsets ({self.method}): {len(self.group_labels)} free groups, "
                 f"forced {list(self.forced)}, n={self.n_obs}, p={self.n_outputs}",
                 f"  evaluated {self.n_evaluated} of {self.n_total} subsets"
                 + ("" if self.search_complete else " (budget reached: not proven optimal)")]
        what = "RSS" if self.n_outputs == 1 else "det(E'E)"
        for s in self.sizes:
            for r, (sub, v) in enumerate(zip(self.subsets[s], self.rss[s])):
                lines.append(f"  {s:3d}{'' if r == 0 else f'.{r}':3s} {what}={v:.10g}  "
                             f"{[str(x) for x in sub]}")
        if self.criterion is not None:
            lines.append(f"  {self.criterion.upper()} choice: {[str(x) for x in self.chosen]}"
                         f"  ({self.criterion.upper()}={self.chosen_value:.10g})")
        return "\n".join(lines)


# ============================================================ validation
def _prepare(X: object, y: object, groups: Sequence[Hashable], forced: Sequence[Hashable],
             max_size: int | None, criterion: str | None, nbest: int
             ) -> tuple[np.ndarray, np.ndarray, list, list, list, int]:
    try:
        Xa = np.asarray(X, dtype=float)
        ya = np.asarray(y, dtype=float)
    except (TypeError, ValueError) as exc:
        raise TypeError("X and y must be numeric arrays") from exc
    if Xa.ndim != 2:
        raise DataError(f"X must have shape (n_samples, k); got {Xa.shape}")
    if ya.ndim == 1:
        ya = ya[:, None]
    if ya.ndim != 2 or ya.shape[0] != Xa.shape[0]:
        raise DataError(f"y must have shape ({Xa.shape[0]},) or ({Xa.shape[0]}, p); "
                        f"got {np.shape(y)}")
    if not (np.all(np.isfinite(Xa)) and np.all(np.isfinite(ya))):
        raise DataError("X or y contains NaN or inf")
    labels = list(groups)
    if len(labels) != Xa.shape[1]:
        raise DataError(f"groups must give one label per column of X ({Xa.shape[1]}); "
                        f"got {len(labels)}")
    order = list(dict.fromkeys(labels))
    forced_l = list(forced)
    unknown = [f for f in forced_l if f not in order]
    if unknown:
        raise IdentificationError(f"forced groups {unknown} are not among the groups {order}")
    free = [g for g in order if g not in forced_l]
    check_criterion(criterion, allow_none=True)
    if isinstance(nbest, bool) or not isinstance(nbest, (int, np.integer)) or nbest < 1:
        raise IdentificationError(f"nbest must be a positive integer; got {nbest!r}")
    ms = len(free) if max_size is None else int(max_size)
    if ms < 0:
        raise IdentificationError(f"max_size must be >= 0; got {max_size}")
    return Xa, ya, labels, forced_l, free, min(ms, len(free))


def _moments(X: np.ndarray, y: np.ndarray, intercept: bool
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    if intercept:
        X = X - X.mean(axis=0)
        y = y - y.mean(axis=0)
    return X.T @ X, X.T @ y, y.T @ y


# ============================================================ the search
class _Search:
    """Leaps and bounds on the reduced problem (forced columns projected out)."""

    def __init__(self, A: np.ndarray, c: np.ndarray, S0: np.ndarray, cols: list[np.ndarray],
                 n: int, base_coef: int, max_size: int, criterion: str | None, nbest: int,
                 table: bool = True, max_evals: int | None = None):
        self.A, self.c, self.S0, self.cols = A, c, S0, cols
        self.max_evals = max_evals
        self.truncated = False
        self.n, self.p = n, S0.shape[0]
        self.G = len(cols)
        self.qs = np.array([len(ci) for ci in cols], dtype=int)
        self.base_coef = base_coef
        self.max_size = max_size
        self.pen = None if criterion is None else penalty(criterion, n)
        self.nbest = nbest
        self.table = table
        self.best: list[list[tuple[float, tuple[int, ...]]]] = [[] for _ in range(max_size + 1)]
        self.seen: list[set[tuple[int, ...]]] = [set() for _ in range(max_size + 1)]
        self.thr = np.full(max_size + 1, math.inf)
        self.crit_best = (math.inf, None, math.nan)
        self.n_eval = 0

    # ------------------------------------------------------------ helpers
    def _logdet(self, S: np.ndarray) -> float:
        if self.p == 1:
            v = float(S[0, 0])
            return math.log(v) if v > 0 else -math.inf
        sign, ld = np.linalg.slogdet(S)
        return float(ld) if sign > 0 else -math.inf

    def _crit(self, f: float, ncols: int) -> float:
        k = self.p * (self.base_coef + ncols)
        return self.n * (f - self.p * math.log(self.n)) + self.pen * k

    def _thresh(self, s: int) -> float:
        b = self.best[s]
        return b[-1][0] if len(b) >= self.nbest else math.inf

    def record(self, subset: tuple[int, ...], f: float, count: bool = True) -> None:
        if count:
            self.n_eval += 1
        s = len(subset)
        if s > self.max_size:
            return
        if f < self._thresh(s) and subset not in self.seen[s]:
            b = self.best[s]
            b.append((f, subset))
            b.sort(key=lambda t: t[0])
            self.seen[s].add(subset)
            if len(b) > self.nbest:
                self.seen[s].discard(b.pop()[1])
            if len(b) >= self.nbest:
                self.thr[s] = b[-1][0]
        if self.pen is not None:
            ncols = int(self.qs[list(subset)].sum()) if subset else 0
            v = self._crit(f, ncols)
            if v < self.crit_best[0]:
                self.crit_best = (v, subset, f)

    # ------------------------------------------------------ forward path
    def forward(self) -> None:
        """Greedy forward stepwise path: seeds the per-size bounds."""
        A, c = self.A.copy(), self.c.copy()
        S = self.S0.copy()
        inside: list[int] = []
        self.record((), self._logdet(S))
        remaining = list(range(self.G))
        for _ in range(min(self.G, self.max_size)):
            best = None
            for g in remaining:
                ix = self.cols[g]
                Agg = A[np.ix_(ix, ix)]
                try:
                    sol = np.linalg.solve(Agg, c[ix])
                except np.linalg.LinAlgError:
                    continue
                Sg = S - c[ix].T @ sol
                fg = self._logdet(Sg)
                if best is None or fg < best[0]:
                    best = (fg, g, Sg)
            if best is None:
                break
            fg, g, Sg = best
            ix = self.cols[g]
            # sweep g in: residualise A and c on the columns of g
            Agg = A[np.ix_(ix, ix)]
            T = np.linalg.solve(Agg, A[ix])
            c = c - A[:, ix] @ np.linalg.solve(Agg, c[ix])
            A = A - A[:, ix] @ T
            S = Sg
            inside.append(g)
            remaining.remove(g)
            self.record(tuple(sorted(inside)), fg)

    # ------------------------------------------------------ branch & bound
    def _drops(self, J: list[int], pos: dict[int, np.ndarray], free: list[int],
               V: np.ndarray, Bt: np.ndarray, S: np.ndarray
               ) -> tuple[np.ndarray, list[np.ndarray], list[np.ndarray], np.ndarray | None]:
        """Loss of B without each free group: f values, the S's and inv(V_PP)."""
        fs = np.empty(len(free))
        Ss: list[np.ndarray] = []
        Ws: list[np.ndarray] = []
        qs = {len(pos[g]) for g in free}
        if len(qs) == 1:
            P = np.array([pos[g] for g in free])  # (F, q)
            VPP = V[P[:, :, None], P[:, None, :]]  # (F, q, q)
            BP = Bt[P]  # (F, q, p)
            W = np.linalg.inv(VPP)
            inc = np.einsum("fqa,fqr,frb->fab", BP, W, BP)
            Sall = S[None] + inc
            if self.p == 1:
                with np.errstate(divide="ignore"):
                    fs[:] = np.log(Sall[:, 0, 0])
            else:
                sign, ld = np.linalg.slogdet(Sall)
                fs[:] = np.where(sign > 0, ld, -np.inf)
            return fs, list(Sall), list(W), P
        for r, g in enumerate(free):
            P = pos[g]
            W = np.linalg.inv(V[np.ix_(P, P)])
            BP = Bt[P]
            Sg = S + BP.T @ W @ BP
            fs[r] = self._logdet(Sg)
            Ss.append(Sg)
            Ws.append(W)
        return fs, Ss, Ws, None

    def _kappa(self, V: np.ndarray, P: np.ndarray | None, pos: dict[int, np.ndarray],
               free: list[int], Ws: list[np.ndarray]) -> float:
        """``kappa >= lambda_max(Delta^-1/2 V_ff Delta^-1/2)``, ``Delta = blockdiag(V_xx)``.

        Then ``inv(V_DD) >= inv(Delta_D) / kappa`` for every set ``D`` of free
        groups (interlacing), which makes the loss of dropping ``D`` at least
        ``1/kappa`` times the sum of the single-group losses (see ``expand``).
        """
        if P is not None:  # equal group sizes: batched
            F, q = P.shape
            Cb = np.linalg.cholesky(np.asarray(Ws))  # (F, q, q), C C' = inv(V_xx)
            flat = P.reshape(-1)
            Vff = V[flat[:, None], flat[None, :]]
            C = np.zeros((F * q, F * q))
            r = (np.arange(F)[:, None, None] * q + np.arange(q)[None, :, None])
            cidx = (np.arange(F)[:, None, None] * q + np.arange(q)[None, None, :])
            C[np.broadcast_to(r, Cb.shape), np.broadcast_to(cidx, Cb.shape)] = Cb
            N = C.T @ (Vff @ C)
        else:
            idx = np.concatenate([pos[g] for g in free])
            Vff = V[np.ix_(idx, idx)]
            C = np.zeros_like(Vff)
            off = 0
            for W in Ws:
                q = W.shape[0]
                C[off:off + q, off:off + q] = np.linalg.cholesky(0.5 * (W + W.T))
                off += q
            N = C.T @ Vff @ C
        lam = float(np.linalg.eigvalsh(0.5 * (N + N.T))[-1])
        return max(lam * (1.0 + 1e-9) + 1e-12, 1.0)

    def _record_children(self, B: list[int], free: list[int], fs: np.ndarray,
                         cols_B: int) -> None:
        """Record the children ``B \\ {x}`` (loss ``fs``) that can enter a best list."""
        self.n_eval += len(free)
        if len(B) - 1 > self.max_size:
            return
        good = fs < self.thr[len(B) - 1]
        if self.pen is not None:
            cr = self.n * (fs - self.p * math.log(self.n)) + self.pen * self.p * (
                self.base_coef + cols_B - self.qs[free])
            good |= cr < self.crit_best[0]
        for r in np.nonzero(good)[0]:
            g = free[r]
            self.record(tuple(x for x in B if x != g), float(fs[r]), count=False)

    def expand(self, B: list[int], free: list[int], V: np.ndarray, Bt: np.ndarray,
               S: np.ndarray) -> None:
        """Branch ``B \\ free ⊆ U ⊆ B``; ``V = inv(A_BB)``, ``Bt = V c_B``.

        Bounds for child ``i`` (branch ``R_i ⊆ U ⊆ B \\ {x_i}``), where ``U``
        drops ``x_i`` and ``j`` more groups ``D'`` of the child's free list:
        ``f(U) >= f(B \\ {x_i})`` (monotonicity) and
        ``f(U) >= f(B) + ln(1 + (tau_{x_i} + sum_{D'} tau) / kappa)`` with
        ``tau_x = tr(S_B^-1 T_x)``, ``T_x`` the single-drop increment of ``S``:
        ``S(U) - S(B) = B_D' inv(V_DD) B_D >= sum_{x in D} T_x / kappa`` and
        ``det(S + M) >= det(S) (1 + tr(S^-1 M))`` for ``M >= 0``.  The free
        groups are ordered by decreasing ``tau``, so the ``j`` smallest ``tau``
        of any child are the last ``j``: a bound for every size at once.
        """
        if self.max_evals is not None and self.n_eval >= self.max_evals:
            self.truncated = True
            return
        pos: dict[int, np.ndarray] = {}
        off = 0
        for g in B:
            pos[g] = np.arange(off, off + self.qs[g])
            off += self.qs[g]
        fs, Ss, Ws, P = self._drops(B, pos, free, V, Bt, S)
        nB = len(B)
        nF = len(free)
        qf = self.qs[free]
        cols_B = int(self.qs[B].sum())
        self._record_children(B, free, fs, cols_B)
        nfixed0 = nB - nF
        hi = min(nB - 2, self.max_size)
        if hi < nfixed0 or nF < 2:
            return
        fB = self._logdet(S)
        if self.p == 1:
            tau = np.expm1(fs - fB)
        else:
            Sinv = np.linalg.inv(S)
            tau = np.einsum("ab,fba->f", Sinv, np.asarray(Ss) - S[None])
        tau = np.maximum(tau, 0.0)
        order = np.argsort(-tau, kind="stable")  # most important first
        ofs, otau, oq = fs[order], tau[order], qf[order]
        kappa = self._kappa(V, P, pos, free, Ws)
        # LB[i, j]: child i, j further groups dropped (sizes nB-1-j), j = 1..nF-1
        j = np.arange(1, nF)
        suf = np.cumsum(otau[::-1])[:nF - 1]  # sum of the j smallest tau
        LB = np.maximum(ofs[:nF - 1, None],
                        fB + np.log1p((otau[:nF - 1, None] + suf[None, :]) / kappa)) - 1e-10
        ii = np.arange(nF - 1)
        valid = (j[None, :] <= (nF - 1 - ii)[:, None]) & (j[None, :] >= nB - 1 - hi)
        sizes = nB - 1 - j
        qd = np.cumsum(np.sort(qf)[::-1])[:nF - 1]
        if self.pen is not None:
            crit = self.n * (LB - self.p * math.log(self.n)) + self.pen * self.p * (
                self.base_coef + cols_B - oq[:nF - 1, None] - qd[None, :])
        ofree = [free[k] for k in order]
        # visit the smallest subtrees (last children) first
        for i in range(nF - 2, -1, -1):
            row = valid[i]
            if not row.any():
                continue
            alive = self.table and bool(np.any(LB[i, row] < self.thr[np.clip(sizes[row], 0, None)]))
            if not alive and self.pen is not None:
                alive = bool(np.any(crit[i, row] < self.crit_best[0]))
            if not alive:
                continue
            r = order[i]
            x = ofree[i]
            Px = pos[x]
            keep = np.concatenate([pos[g] for g in B if g != x])
            W = Ws[r]
            VkP = V[np.ix_(keep, Px)]
            Vn = V[np.ix_(keep, keep)] - VkP @ W @ VkP.T
            Btn = Bt[keep] - VkP @ (W @ Bt[Px])
            self.expand([g for g in B if g != x], ofree[i + 1:], Vn, Btn, Ss[r])

    def run(self) -> None:
        self.forward()
        B = list(range(self.G))
        if self.G == 0:
            return
        A = self.A
        try:
            La = np.linalg.cholesky(A)
            Li = np.linalg.solve(La, np.eye(A.shape[0]))
            V = Li.T @ Li
        except np.linalg.LinAlgError as exc:
            raise IdentificationError(
                "the candidate groups are collinear given the forced ones; remove the "
                "redundant columns (fit_narx warns which)") from exc
        Bt = V @ self.c
        S = self.S0 - self.c.T @ Bt
        self.record(tuple(B), self._logdet(S))
        self.expand(B, list(B), V, Bt, S)
        self.thr_final = self.thr.copy()


def leaps_from_moments(XtX: np.ndarray, Xty: np.ndarray, yty: np.ndarray, *, n_obs: int,
                       groups: Sequence[Hashable], forced: Sequence[Hashable] = (),
                       max_size: int | None = None, criterion: str | None = "aic",
                       nbest: int = 1, extra_coef: int = 0, table: bool = True,
                       max_evaluations: int | None = None) -> SubsetResult:
    """Leaps and bounds from cross-products (intercept, if any, already projected out).

    ``extra_coef`` is the number of coefficients per output outside ``XtX``
    (1 for a projected-out intercept); it enters only the criterion.
    """
    labels = list(groups)
    order = list(dict.fromkeys(labels))
    forced_l = list(forced)
    free = [g for g in order if g not in forced_l]
    ms = len(free) if max_size is None else min(int(max_size), len(free))
    lab = np.array([order.index(g) for g in labels])
    F = np.nonzero(np.isin(lab, [order.index(g) for g in forced_l]))[0]
    cols_free = [np.nonzero(lab == order.index(g))[0] for g in free]
    fidx = np.concatenate(cols_free) if cols_free else np.zeros(0, dtype=int)
    # project the forced columns out
    A = XtX[np.ix_(fidx, fidx)]
    c = Xty[fidx]
    S0 = yty.copy()
    if F.size:
        GFF = XtX[np.ix_(F, F)]
        try:
            Lf = np.linalg.cholesky(GFF)
        except np.linalg.LinAlgError as exc:
            raise IdentificationError("the forced columns are collinear") from exc
        rhs = np.hstack([XtX[np.ix_(F, fidx)], Xty[F]])
        T = np.linalg.solve(Lf.T, np.linalg.solve(Lf, rhs))
        A = A - XtX[np.ix_(fidx, F)] @ T[:, :fidx.size]
        c = c - XtX[np.ix_(fidx, F)] @ T[:, fidx.size:]
        S0 = S0 - Xty[F].T @ T[:, fidx.size:]
    # unit diagonal: RSS is invariant, conditioning improves
    d = np.sqrt(np.clip(np.diag(A), 0.0, None))
    if np.any(d <= 1e-14 * max(1.0, float(np.max(d, initial=0.0)))):
        bad = [free[int(lab_i)] for lab_i in {int(np.searchsorted(np.cumsum(
            [len(ci) for ci in cols_free]), j, side="right")) for j in np.nonzero(d <= 1e-14 * max(
                1.0, float(np.max(d, initial=0.0))))[0]}]
        raise IdentificationError(f"groups {bad} are explained exactly by the forced columns")
    A = A / np.outer(d, d)
    c = c / d[:, None]
    found = collinear_columns(A)
    if found is not None:
        col_group = [free[i] for i, ci in enumerate(cols_free) for _ in ci]
        dep = list(dict.fromkeys(col_group[j] for j in found[0]))
        inv = list(dict.fromkeys(col_group[j] for j in found[1]))
        raise IdentificationError(
            f"candidate groups are collinear (given the forced ones): {dep} are linear "
            f"combinations of {inv}; remove the redundant columns")
    offs = np.cumsum([0] + [len(ci) for ci in cols_free])
    local = [np.arange(offs[i], offs[i + 1]) for i in range(len(free))]
    base_coef = F.size + extra_coef
    if not table and criterion is None:
        raise IdentificationError("table=False needs a criterion (nothing would be exact)")
    if max_evaluations is not None and max_evaluations < 1:
        raise IdentificationError(f"max_evaluations must be >= 1; got {max_evaluations}")
    search = _Search(A, c, 0.5 * (S0 + S0.T), local, n_obs, base_coef, ms, criterion, nbest,
                     table=table, max_evals=max_evaluations)
    search.run()
    return _result(search, free, forced_l, n_obs, criterion, ms, "leaps-and-bounds",
                   table_exact=table and not search.truncated)


def _result(search: _Search, free: list, forced: list, n: int, criterion: str | None,
            ms: int, method: str, table_exact: bool = True) -> SubsetResult:
    subsets = tuple(tuple(tuple(free[i] for i in sub) for _, sub in search.best[s])
                    for s in range(ms + 1))
    rss = tuple(tuple(math.exp(f) for f, _ in search.best[s]) for s in range(ms + 1))
    if criterion is not None:
        v, sub, f = search.crit_best
        chosen = tuple(free[i] for i in sub)
        cv, cr = float(v), math.exp(f)
    else:
        chosen, cv, cr = None, math.nan, math.nan
    n_total = sum(math.comb(len(free), s) for s in range(ms + 1))
    return SubsetResult(group_labels=tuple(free), forced=tuple(forced),
                        sizes=tuple(range(ms + 1)), subsets=subsets, rss=rss,
                        criterion=criterion, chosen=chosen, chosen_value=cv, chosen_rss=cr,
                        n_obs=n, n_outputs=search.p, n_evaluated=search.n_eval,
                        n_total=n_total, method=method, table_exact=table_exact,
                        search_complete=not getattr(search, "truncated", False))


# ============================================================ public API
def leaps_and_bounds(X: object, y: object, groups: Sequence[Hashable], *,
                     forced: Sequence[Hashable] = (), max_size: int | None = None,
                     criterion: str | None = "aic", nbest: int = 1,
                     intercept: bool = True, table: bool = True,
                     max_evaluations: int | None = None) -> SubsetResult:
    """Exact best subsets of groups of columns by leaps and bounds (Furnival & Wilson 1974).

    Parameters
    ----------
    X : (n_samples, k) array_like
        Candidate regressors.
    y : (n_samples,) or (n_samples, p) array_like
        Response(s).
    groups : sequence of k hashable
        Group label of each column; a group enters or leaves whole (a NARX
        input term with all its lags is one group).
    forced : sequence of hashable
        Groups always in the model (e.g. the AR terms).
    max_size : int, optional
        Largest number of free groups considered (default: all).
    criterion : {"aic", "bic"} or None
        Also find the subset minimising this criterion (see Notes).
    nbest : int
        Subsets kept per size.
    intercept : bool
        Every model includes a constant (not a group; counted in ``k``).
    table : bool
        Guarantee the best subsets of every size (default).  With ``False``
        (needs a criterion) branches are pruned on the criterion alone: the
        choice is still exact and the search much smaller.
    max_evaluations : int, optional
        Budget of subset regressions.  The search is exponential in the worst
        case (e.g. AIC over 30+ groups that all carry some signal); once the
        budget is spent it stops and reports ``search_complete=False``, with
        the best subset met so far.  Default: no budget (always exact).

    Returns
    -------
    SubsetResult

    Raises
    ------
    DataError
        Shapes, NaN/inf.
    IdentificationError
        Collinear candidates (the full model must be of full rank).

    Notes
    -----
    Exact: the result equals :func:`best_subsets_brute_force` (up to exact
    ties).  The loss is ``det S(U)``, ``S(U) = E'E`` the residual
    cross-product matrix of subset ``U`` (the RSS for one output).  For
    nested ``U ⊆ V``, ``S(U) - S(V)`` is positive semi-definite (it is the
    explained part of the extra regressors given ``U``), so
    ``det S(U) >= det S(V)``: the bound is monotone for several outputs too.
    Criteria, with ``k`` the number of regression coefficients (all outputs):
    ``AIC = n ln det(S/n) + 2k``, ``BIC = n ln det(S/n) + k ln n``; these equal
    ``-2 llf + 2M`` (resp. ``M ln n``), ``M = k + p(p+1)/2``, up to a constant
    that is the same for every subset.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> X = rng.standard_normal((100, 4))
    >>> y = X[:, 1] - 2 * X[:, 3] + 0.1 * rng.standard_normal(100)
    >>> r = leaps_and_bounds(X, y, ["a", "b", "c", "d"], criterion="bic")
    >>> r.best(2), r.chosen
    (('b', 'd'), ('b', 'd'))
    """
    Xa, ya, labels, forced_l, free, ms = _prepare(X, y, groups, forced, max_size,
                                                  criterion, nbest)
    XtX, Xty, yty = _moments(Xa, ya, intercept)
    return leaps_from_moments(XtX, Xty, yty, n_obs=Xa.shape[0], groups=labels,
                              forced=forced_l, max_size=ms, criterion=criterion,
                              nbest=nbest, extra_coef=int(bool(intercept)), table=table,
                              max_evaluations=max_evaluations)


def best_subsets_brute_force(X: object, y: object, groups: Sequence[Hashable], *,
                             forced: Sequence[Hashable] = (), max_size: int | None = None,
                             criterion: str | None = "aic", nbest: int = 1,
                             intercept: bool = True) -> SubsetResult:
    """The oracle: every subset fitted by ``numpy.linalg.lstsq`` on the raw columns.

    Same parameters and result as :func:`leaps_and_bounds`; cost ``2^G``
    least-squares fits (use for ``G <= ~15``).
    """
    Xa, ya, labels, forced_l, free, ms = _prepare(X, y, groups, forced, max_size,
                                                  criterion, nbest)
    n, p = ya.shape
    cols = {g: [i for i, lb in enumerate(labels) if lb == g] for g in dict.fromkeys(labels)}
    base = [np.ones((n, 1))] if intercept else []
    base += [Xa[:, cols[g]] for g in forced_l]
    base_coef = int(bool(intercept)) + sum(len(cols[g]) for g in forced_l)
    search = _Search(np.zeros((0, 0)), np.zeros((0, p)), np.eye(p),
                     [np.array(cols[g]) for g in free], n, base_coef, ms, criterion, nbest)
    for s in range(ms + 1):
        for sub in itertools.combinations(range(len(free)), s):
            Z = np.hstack(base + [Xa[:, cols[free[i]]] for i in sub]) if (base or sub) \
                else np.zeros((n, 0))
            if Z.shape[1]:
                coef = np.linalg.lstsq(Z, ya, rcond=None)[0]
                E = ya - Z @ coef
            else:
                E = ya
            search.record(sub, search._logdet(E.T @ E))
    return _result(search, free, forced_l, n, criterion, ms, "brute-force")
