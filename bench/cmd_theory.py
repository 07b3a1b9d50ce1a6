"""``enginebench theory --info I_S --delta D [--df N] [--alpha A | --threshold H] [--power P]``.

Detection-time theory of the score statistic (Larimore §IX, eqs. 19-20): the per-sample
noncentrality ``delta_s = D' I_S D``, the least sample size N with
``P[ncx2(df, N delta_s) > h] >= P`` (exact, scipy.stats.ncx2) and the mean-path estimate
``max(0, (h - df) / delta_s)``.  ``I_S`` is a number or a matrix written ``a,b;c,d``; ``D`` a
number or ``d1,d2``.  Example (eq. 18 of the paper)::

    enginebench theory --info 1.3 --delta -0.3 --alpha 0.01 --power 0.9
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from .cmd_monitor import MonitorCommandError

__all__ = ["NAME", "add_parser", "run", "parse_matrix"]

NAME = "theory"


def parse_matrix(text: str, option: str) -> np.ndarray:
    """``"1.3"`` -> [[1.3]]; ``"100,3;3,1.3"`` -> 2 x 2."""
    try:
        rows = [[float(v) for v in r.split(",")] for r in text.split(";")]
    except ValueError:
        raise MonitorCommandError(f"{option}: expected numbers like '1.3' or '100,3;3,1.3'; "
                                  f"got {text!r}") from None
    if len({len(r) for r in rows}) != 1:
        raise MonitorCommandError(f"{option}: rows of different lengths in {text!r}")
    return np.array(rows)


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register ``theory`` on the CLI's subparsers."""
    p = subparsers.add_parser(NAME, help="detection sample size of the score statistic",
                              description="Least sample size to detect a fault (Larimore "
                              "eqs. 19-20) and the mean-path estimate.")
    p.add_argument("--info", required=True, metavar="I_S",
                   help="per-sample Fisher information: a number or 'a,b;c,d'")
    p.add_argument("--delta", required=True, metavar="D",
                   help="fault size theta* - theta0: a number or 'd1,d2'")
    p.add_argument("--df", type=int, metavar="N",
                   help="degrees of freedom of the test (default: number of parameters)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--alpha", type=float, help="level: threshold chi2.isf(alpha, df) "
                   "(default 0.01)")
    g.add_argument("--threshold", type=float, metavar="H", help="detection threshold h")
    p.add_argument("--power", type=float, default=0.9, metavar="P",
                   help="detection probability 1 - beta (default 0.9)")
    p.add_argument("--json", action="store_true", help="print JSON instead of text")
    p.set_defaults(run=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Run ``theory`` with parsed ``args``."""
    from monitoring import MonitoringError, detection_sample_size, noncentrality

    info = parse_matrix(args.info, "--info")
    delta = parse_matrix(args.delta, "--delta")
    if delta.shape[0] != 1:
        raise MonitorCommandError(f"--delta: expected a number or 'd1,d2'; got {args.delta!r}")
    delta = delta[0]
    df = args.df if args.df is not None else delta.size
    alpha = args.alpha if args.threshold is None and args.alpha is not None else None
    if args.threshold is None and alpha is None:
        alpha = 0.01
    try:
        ds = noncentrality(delta, info)
        res = detection_sample_size(ds, df=df, alpha=alpha, threshold=args.threshold,
                                    power=args.power)
    except MonitoringError as exc:
        raise MonitorCommandError(str(exc)) from None
    if args.json:
        print(json.dumps({"delta_s": res.delta_s, "slope": res.slope, "df": res.df,
                          "threshold": res.threshold, "alpha": res.alpha, "power": res.power,
                          "n_samples": res.n_samples, "achieved_power": res.achieved_power,
                          "mean_path": res.mean_path}, indent=1))
    else:
        print(res.summary())
    return 0
