"""How well the validation third resolves enginebench's simulation fit against the better peer (#13).

Run:  python benchmarks/simulation_fit_uncertainty.py [--sets powerplant] [--boot 2000]

The split, models and fits are ``benchmarks/bench_simulation_fit.py``'s: enginebench with
``focus="simulation"``, SIPPY CVA with the default BLAS threads and with one, SLICOT n4sid
through Octave (skipped on steamgen, where it does not finish in 180 s); per output the
better peer is the one with the higher point figure, as in the test's ``PEERS``.

The fit % of an output is a statistic of one validation record, ``100 (1 - |e| / |y - mean
y|)``, so a difference of two fits has a sampling error.  The errors are coloured, so it
is measured by the moving-block bootstrap (Kuensch 1989): blocks of ``L`` consecutive
validation samples drawn with replacement, the same blocks for the measured output and both
errors (the comparison is paired), both fits recomputed on each resample (the mean of ``y``
too).  Printed per set: how far the validation inputs' means lie from the identification
means, in identification standard deviations (an extrapolation a linear model may not
carry).  Printed per output: the two figures, their difference, its 90 % percentile interval
for ``L = ceil(N^(1/3))`` and ``L = ceil(N^(1/2))``, the share of the first's resamples in
which enginebench is at or above the peer, and for each of the two the share of the squared error
that is its mean (the level it misses).  A shortfall whose interval holds 0 is one the
validation record does not resolve; the same is printed for passes, and for n4sid against
SIPPY, so the reader sees how often the peers' own per-output ordering is resolved.

The bootstrap draws come from ``numpy.random.default_rng(seed)`` (``--seed``, 2026).
Writes ``benchmarks/simulation_fit_uncertainty.out.txt`` on a full run.
"""

from __future__ import annotations

import argparse
import math
import shutil
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent
sys.path.insert(0, str(ROOT))

import bench_simulation_fit as bench  # noqa: E402

OUT = Path(__file__).with_suffix(".out.txt")
#: Share of the bootstrap distribution outside the printed interval, split between its tails.
ALPHA = 0.10


def fit_percent_columns(y: np.ndarray, err: np.ndarray) -> np.ndarray:
    """``100 (1 - |e| / |y - mean y|)`` along the last axis.

    Parameters
    ----------
    y, err : (..., N) ndarray
        Measured output and the simulation error, time last.

    Returns
    -------
    (...) ndarray
    """
    dev = y - y.mean(axis=-1, keepdims=True)
    return 100.0 * (1.0 - np.sqrt(np.sum(err ** 2, axis=-1) / np.sum(dev ** 2, axis=-1)))


def block_indices(n: int, block: int, n_boot: int, rng: np.random.Generator) -> np.ndarray:
    """Sample indices of ``n_boot`` moving-block resamples of a record of ``n`` samples.

    Returns
    -------
    (n_boot, n) int ndarray
        Each row is ``ceil(n / block)`` blocks of ``block`` consecutive indices, their starts
        uniform on ``0 .. n - block``, cut to ``n``.
    """
    block = max(1, min(int(block), n))
    n_blocks = math.ceil(n / block)
    starts = rng.integers(0, n - block + 1, size=(n_boot, n_blocks))
    idx = (starts[:, :, None] + np.arange(block)[None, None, :]).reshape(n_boot, -1)
    return idx[:, :n]


def fit_difference(y: np.ndarray, err_a: np.ndarray, err_b: np.ndarray, block: int,
                   n_boot: int, rng: np.random.Generator) -> np.ndarray:
    """Bootstrap distribution of ``fit(a) - fit(b)`` on one output, the resamples paired.

    Parameters
    ----------
    y, err_a, err_b : (N,) ndarray
        The measured output and two models' simulation errors on it.
    block : int
        Block length ``L``.
    n_boot : int
    rng : numpy.random.Generator

    Returns
    -------
    (n_boot,) ndarray
    """
    idx = block_indices(y.size, block, n_boot, rng)
    yb = y[idx]
    return fit_percent_columns(yb, err_a[idx]) - fit_percent_columns(yb, err_b[idx])


def input_shift(u: np.ndarray, n_train: int) -> np.ndarray:
    """``|mean(u_val) - mean(u_id)| / std(u_id)`` per input: how far validation extrapolates.

    Parameters
    ----------
    u : (N, m) ndarray
    n_train : int
        The first ``n_train`` samples identify, the rest validate.

    Returns
    -------
    (m,) ndarray
    """
    ui, uv = u[:n_train], u[n_train:]
    sd = ui.std(axis=0)
    return np.abs(uv.mean(axis=0) - ui.mean(axis=0)) / np.where(sd > 0, sd, 1.0)


def level_share(err: np.ndarray) -> float:
    """The share of ``|e|^2`` that is the error's mean: ``N mean(e)^2 / |e|^2``.

    Near 1 when a simulation misses the validation record's level (its DC gain carried to
    inputs away from the identification ones), near 0 when it misses the dynamics.
    """
    err = np.asarray(err, dtype=float)
    return float(err.mean() ** 2 / np.mean(err ** 2))


def _describe(y, err_a, err_b, n_boot, rng) -> tuple[float, list[tuple[int, float, float]], float]:
    """Point difference, ``(L, lo, hi)`` per block length, the share of resamples with a >= b.

    The share is of the first block length's resamples, ``L = ceil(N^(1/3))``.
    """
    point = float(fit_percent_columns(y, err_a) - fit_percent_columns(y, err_b))
    n = y.size
    blocks = (math.ceil(n ** (1 / 3)), math.ceil(n ** 0.5))
    draws = [fit_difference(y, err_a, err_b, block, n_boot, rng) for block in blocks]
    rows = [(block, *map(float, np.quantile(d, [ALPHA / 2, 1 - ALPHA / 2])))
            for block, d in zip(blocks, draws)]
    return point, rows, float(np.mean(draws[0] >= 0))


def _resolved(rows: list[tuple[int, float, float]]) -> bool:
    """Every interval excludes 0."""
    return all(lo > 0 or hi < 0 for _, lo, hi in rows)


def _intervals(rows: list[tuple[int, float, float]]) -> str:
    return "  ".join(f"[{lo:7.1f}, {hi:7.1f}] ({b})" for b, lo, hi in rows)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sets", default=",".join(bench.SETS))
    ap.add_argument("--boot", type=int, default=2000)
    ap.add_argument("--seed", type=int, default=2026)
    args = ap.parse_args()
    missing = bench.missing_for_peers()
    if missing:
        print(f"{missing}; nothing to do")
        return 0
    rng = np.random.default_rng(args.seed)
    lines = [f"python benchmarks/simulation_fit_uncertainty.py   (moving-block bootstrap, "
             f"{args.boot} resamples, seed {args.seed}, {100 * (1 - ALPHA):.0f} % intervals)",
             "set            output  enginebench  better peer            difference   "
             "interval (L)                         P(eb >= peer)  level share (eb / peer)"]
    print(*lines, sep="\n", flush=True)
    tally = {"short": [0, 0], "pass": [0, 0]}   # [resolved, not resolved]
    peer_tally = [0, 0]
    for name in args.sets.split(","):
        u, y, nt = bench.load(name)
        yv = y[nt:]
        ym = y[:nt].mean(axis=0)
        shift = np.array2string(input_shift(u, nt), precision=2)
        lines.append(f"{name}: validation input means {shift} identification s.d. from the "
                     "identification means")
        print(lines[-1], flush=True)
        ours = bench.enginebench_fit(name, "simulation")
        err_ours = yv - ours["y_sim"]
        peers = {"SIPPY": bench.sippy_fit(name), "SIPPY 1 thr": bench.sippy_fit(name, threads=1)}
        if name != "steamgen" and shutil.which("octave"):
            try:
                peers["n4sid"] = bench.n4sid_fit(name)
            except RuntimeError as exc:
                print(f"{name}: n4sid skipped ({exc})")
        errs = {k: (yv - ym) - r["y_sim"] for k, r in peers.items()}
        for j in range(yv.shape[1]):
            best = max(peers, key=lambda k: np.atleast_1d(peers[k]["sim"])[j])
            f_peer = float(np.atleast_1d(peers[best]["sim"])[j])
            f_ours = float(np.atleast_1d(ours["sim"])[j])
            point, rows, share = _describe(yv[:, j], err_ours[:, j], errs[best][:, j],
                                           args.boot, rng)
            kind = "pass" if round(f_ours, 1) >= round(f_peer, 1) else "short"
            tally[kind][0 if _resolved(rows) else 1] += 1
            level = (level_share(err_ours[:, j]), level_share(errs[best][:, j]))
            lines.append(f"{name:<14} y{j + 1:<5} {f_ours:10.1f}  {f_peer:7.1f} {best:<12} "
                         f"{point:+9.1f}   {_intervals(rows)}   {share:.2f}  {kind:<5}  "
                         f"{level[0]:.2f} / {level[1]:.2f}")
            print(lines[-1], flush=True)
            if "n4sid" in errs:
                pt, prow, _ = _describe(yv[:, j], errs["n4sid"][:, j], errs["SIPPY"][:, j],
                                        args.boot, rng)
                peer_tally[0 if _resolved(prow) else 1] += 1
                lines.append(f"{'':<14} {'':<6} n4sid - SIPPY (default threads) {pt:+9.1f}   "
                             + _intervals(prow))
                print(lines[-1], flush=True)
    for kind in ("short", "pass"):
        res, unres = tally[kind]
        lines.append(f"{kind:<5}: {res + unres} outputs; the interval excludes 0 at both block "
                     f"lengths on {res}, holds 0 on {unres}")
    lines.append(f"n4sid against SIPPY: resolved on {peer_tally[0]} of {sum(peer_tally)} outputs")
    print(*lines[-3:], sep="\n")
    bench.write_figures(OUT, lines, complete=args.sets == ",".join(bench.SETS))
    return 0


if __name__ == "__main__":
    sys.exit(main())
