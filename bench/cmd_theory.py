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
import math

import numpy as np

from .errors import MonitorCommandError

__all__ = ["NAME", "add_parser", "run", "parse_matrix"]

NAME = "theory"
#: Largest sample size searched; a fault needing more is reported as undetectable.
MAX_SAMPLES = 10 ** 12


def parse_matrix(text: str, option: str) -> np.ndarray:
    """``"1.3"`` -> [[1.3]]; ``"100,3;3,1.3"`` -> 2 x 2."""
    try:
        rows = [[float(v) for v in r.split(",")] for r in text.split(";")]
    except ValueError:
        raise MonitorCommandError(f"{option}: expected numbers like '1.3' or '100,3;3,1.3'; "
                                  f"got {text!r}") from None
    if len({len(r) for r in rows}) != 1:
        raise MonitorCommandError(f"{option}: expected rows of equal length; got {text!r}")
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


def _bad(option: str, expected: str, found: object) -> MonitorCommandError:
    return MonitorCommandError(f"{option}: expected {expected}; got {found}")


def _check_options(args: argparse.Namespace) -> tuple[np.ndarray, np.ndarray, int]:
    """``I_S``, ``D`` and ``df`` from ``args``; every bad value named by its option."""
    info = parse_matrix(args.info, "--info")
    delta = parse_matrix(args.delta, "--delta")
    if delta.shape[0] != 1:
        raise _bad("--delta", "a number or 'd1,d2'", repr(args.delta))
    delta = delta[0]
    d = delta.size
    if info.shape != (d, d):
        raise _bad("--info", f"shape ({d}, {d}) for the {d} parameter(s) of --delta",
                   f"shape {info.shape} from {args.info!r}")
    for option, value, text in (("--info", info, args.info), ("--delta", delta, args.delta)):
        if not np.all(np.isfinite(value)):
            raise _bad(option, "finite numbers", repr(text))
    eig = np.linalg.eigvalsh((info + info.T) / 2)
    if eig.min() < -1e-12 * max(1.0, np.abs(info).max()):
        raise _bad("--info", "a positive semi-definite matrix (a Fisher information)",
                   f"{args.info!r} with eigenvalue {eig.min():.6g}")
    if args.df is not None and args.df < 1:
        raise _bad("--df", "a positive integer", args.df)
    if args.alpha is not None and not 0 < args.alpha < 1:
        raise _bad("--alpha", "a level in (0, 1)", args.alpha)
    if args.threshold is not None and not (math.isfinite(args.threshold)
                                           and args.threshold > 0):
        raise _bad("--threshold", "a positive finite number", args.threshold)
    if not 0 < args.power < 1:
        raise _bad("--power", "a probability in (0, 1)", args.power)
    return info, delta, args.df if args.df is not None else d


def run(args: argparse.Namespace) -> int:
    """Run ``theory`` with parsed ``args``."""
    from monitoring import MonitoringError, detection_sample_size, noncentrality

    info, delta, df = _check_options(args)
    alpha = 0.01 if args.threshold is None and args.alpha is None else args.alpha
    ds = noncentrality(delta, info)  # shape, finiteness and definiteness checked above
    if not ds > 0:
        raise _bad("--delta, --info", "a positive noncentrality D' I_S D (a nonzero --delta "
                   "in a direction that --info carries information about)", f"{ds:g}")
    try:
        res = detection_sample_size(ds, df=df, alpha=alpha, threshold=args.threshold,
                                    power=args.power, max_samples=MAX_SAMPLES)
    except MonitoringError:  # the options are checked: only "more than MAX_SAMPLES" is left
        raise _bad("--delta, --info", f"a fault detectable within {MAX_SAMPLES:.0e} samples",
                   f"delta_s = {ds:g}") from None
    if args.json:
        print(json.dumps(res.to_json_dict(), indent=1, allow_nan=False))
    else:
        print(res.summary())
    return 0
