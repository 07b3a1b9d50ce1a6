"""Simulation fit on the shared DaISy plants against the better of SLICOT n4sid and SIPPY CVA (#13).

Split and score as ``benchmarks/bench_simulation_fit.py``: the first two thirds identify
(``identify(basis="linear", delays="auto", focus="simulation")``), the last third validates;
fit % = 100 (1 - |y - yhat| / |y - mean y|) of the simulation from a zero state
(``predict --horizon inf``).  The data live in ``../shared/data/daisy`` beside the checkout;
a user's clone has no shared folder, so these tests skip when it is absent.

Peer figures (PEERS): per output the better of the two simulation fits printed by
``python benchmarks/bench_simulation_fit.py`` on 2026-12-16 (2 cores) (SIPPY sippy-unipi 1.0.1
``select_order_SIM(f=20, weights="CVA", method="AIC", orders=[1, 19])``; SLICOT n4sid
through GNU Octave 7.3.0, control 3.4.0, ``n4sid(dat, 's', min(20, default), 'tol', -1)``;
both on the identification data less its means, simulated from a zero state), rounded to
0.1 as printed.  SIPPY's AIC order moves with the BLAS thread count on powerplant (n = 9 and
y3 28.8 with two threads, n = 3 and 34.9 with one); the benchmark runs both and the better
figure is kept.  It moves with the BLAS kernels too: rerun on 2026-12-25 on a 2-core
machine with AVX-512, SIPPY gave n = 5 and 6 there (y3 -76.2 and -121.7), and n = 4 (y3
42.7) under ``OPENBLAS_CORETYPE=Sandybridge``; n4sid gave 9.0 in all three.  The figures of
2026-12-16 are kept.  steamgen: n4sid did not finish in 180 s there, so SIPPY's figure.  An
output where enginebench falls short is an ``xfail`` (strict: it fails once the
shortfall is gone, so the mark goes with it) with the measured figure in its reason.
Each identification takes under 2 s (steamgen, the largest, about 1 s on the 2-core machine).
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np
import pytest

from identification import fit_percent, identify

DAISY = Path(__file__).resolve().parents[2].parent / "shared" / "data" / "daisy"

pytestmark = pytest.mark.skipif(not DAISY.is_dir(), reason=f"real plant data not present ({DAISY})")

#: name -> (input columns, output columns), from shared/data/README.md
LAYOUT = {
    "dryer2": ([1, 2, 3], [4, 5, 6]),
    "steamgen": ([1, 2, 3, 4], [5, 6, 7, 8]),
    "glassfurnace": ([1, 2, 3], [4, 5, 6, 7, 8, 9]),
    "CD_player_arm": ([0, 1], [2, 3]),
    "powerplant": ([1, 2, 3, 4, 5], [6, 7, 8]),
}

#: name -> per output (better peer's simulation fit %, which peer)
PEERS = {
    "dryer2": [(-90.9, "SIPPY n=4"), (-103.4, "SIPPY n=4"), (-60.9, "n4sid n=1")],
    "steamgen": [(80.2, "SIPPY n=10"), (49.4, "SIPPY n=10"), (81.6, "SIPPY n=10"),
                 (86.4, "SIPPY n=10")],
    "glassfurnace": [(35.0, "n4sid n=2"), (36.0, "n4sid n=2"), (36.8, "n4sid n=2"),
                     (55.1, "n4sid n=2"), (61.9, "SIPPY n=7"), (44.6, "SIPPY n=7")],
    "CD_player_arm": [(63.0, "SIPPY n=5"), (77.2, "n4sid n=13")],
    "powerplant": [(-25.5, "n4sid n=3"), (-169.1, "n4sid n=3"), (34.9, "SIPPY n=3, 1 thread")],
}

#: (name, output index) -> enginebench's measured figure where it falls short
SHORT = {
    ("steamgen", 0): 80.1,
    ("powerplant", 2): -2.6,
}

_cache: dict[str, np.ndarray] = {}


def _identified(name: str, outputs: list[int] | None = None):
    """``(result, y, u, nt)``: the set (or the ``outputs`` of it) identified on its first two
    thirds as the benchmark does, and its data."""
    data = np.loadtxt(DAISY / f"{name}.dat")
    uc, yc = LAYOUT[name]
    yc = yc if outputs is None else [yc[i] for i in outputs]
    u, y = data[:, uc], data[:, yc]
    nt = 2 * data.shape[0] // 3
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = identify(y[:nt], u[:nt], output_names=[f"y{i + 1}" for i in range(len(yc))],
                       input_names=[f"u{i + 1}" for i in range(len(uc))], basis="linear",
                       delays="auto", focus="simulation")
    return res, y, u, nt


def _validation_fit(res, y: np.ndarray, u: np.ndarray, nt: int) -> np.ndarray:
    """Fit % per output of the simulation of the last third from a zero state."""
    return np.atleast_1d(fit_percent(y[nt:], res.model.predict(y[nt:], u[nt:],
                                                                 horizon=math.inf)))


def _simulation_fit(name: str) -> np.ndarray:
    """Validation simulation fit per output (computed once per set)."""
    if name not in _cache:
        res, y, u, nt = _identified(name)
        assert res.model.info["focus"] == "simulation"
        _cache[name] = _validation_fit(res, y, u, nt)
    return _cache[name]


def _cases(peer_table: dict = PEERS, short: dict = SHORT):
    for name, peers in peer_table.items():
        for i, (figure, who) in enumerate(peers):
            marks = []
            if (name, i) in short:
                marks.append(pytest.mark.xfail(
                    strict=True, reason=f"enginebench {short[name, i]} < {figure} ({who})"))
            yield pytest.param(name, i, figure, marks=marks, id=f"{name}-y{i + 1}")


@pytest.mark.parametrize("name, output, peer", list(_cases()))
def test_simulation_fit_at_or_above_the_better_peer(name, output, peer):
    sim = _simulation_fit(name)
    assert sim[output] >= peer, (name, output, sim)


def test_powerplant_with_the_predictor_delays_identifies():
    """The lag-1 structure of powerplant has a Phi mode at z = 0 that H does not see.

    Its least-squares G once reached 8.5e12 (a rank threshold at rounding) and the model's R
    came out indefinite, so ``identify`` raised; now the unseen mode gets no gain.
    """
    data = np.loadtxt(DAISY / "powerplant.dat")
    uc, yc = LAYOUT["powerplant"]
    u, y = data[:, uc], data[:, yc]
    nt = 2 * data.shape[0] // 3
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = identify(y[:nt], u[:nt], output_names=["y1", "y2", "y3"],
                       input_names=[f"u{i + 1}" for i in range(5)], basis="linear",
                       delays=[1, 1, 1, 1, 2], focus="simulation")
    model = res.model
    assert model.info["focus"] == "simulation"
    assert np.all(np.isfinite(model.G)) and np.max(np.abs(model.G)) < 1e3
    assert np.all(np.linalg.eigvalsh(model.R) > 0)
    sim = fit_percent(y[nt:], model.predict(y[nt:], u[nt:], horizon=math.inf))
    assert np.all(np.isfinite(sim)) and np.all(sim > -1000), sim


# ----------------------------------------------------------------- one output
# The 18 one-output problems of the five sets: every input, one output, the same split and
# score.  With one output focus "simulation" scores the fresh-record form and searches the
# past lag (``identification._pipeline.simulation_rule``); before it, 6 of the 18 reached the
# better peer, now 11.  Peer figures: per problem the better zero-state fit of the peer runs
# printed by ``python benchmarks/simulation_fit_single_output.py`` on 2026-12-17 (2 cores;
# SIPPY with one BLAS thread and with two, n4sid as above; n4sid did not finish on steamgen
# y2 in 180 s), rounded to 0.1 as printed.  enginebench's figure is compared rounded to 0.1
# too: two problems are level with their peer at that precision.

#: name -> per output (better peer's zero-state fit % with that output alone, which peer)
ONE_OUTPUT_PEERS = {
    "dryer2": [(-87.6, "SIPPY n=1"), (-97.2, "SIPPY n=2"), (-86.3, "n4sid n=1")],
    "steamgen": [(79.6, "n4sid n=2"), (46.9, "SIPPY n=4"), (79.7, "SIPPY n=7"),
                 (85.8, "SIPPY n=3")],
    "glassfurnace": [(37.3, "n4sid n=1"), (39.3, "n4sid n=1"), (39.6, "n4sid n=1"),
                     (73.6, "n4sid n=3"), (65.9, "n4sid n=3"), (50.1, "n4sid n=3")],
    "CD_player_arm": [(65.7, "SIPPY n=2"), (79.0, "n4sid n=1")],
    "powerplant": [(-39.4, "n4sid n=1"), (-178.0, "n4sid n=2"), (0.1, "n4sid n=1")],
}

#: (name, output index) -> enginebench's measured figure where it falls short, one output
ONE_OUTPUT_SHORT = {
    ("dryer2", 0): -99.4,
    ("dryer2", 1): -99.1,
    ("glassfurnace", 1): 35.5,
    ("glassfurnace", 2): 36.2,
    ("glassfurnace", 5): 49.9,
    ("powerplant", 1): -687.9,
    ("powerplant", 2): -14.8,
}


def _one_output_fit(name: str, output: int) -> float:
    res, y, u, nt = _identified(name, [output])
    info = res.model.info
    assert info["focus"] == "simulation" and info["simulation_rule"] == "fresh record"
    assert res.past_lag in [lag for lag, _ in info["past_lag_search"]]
    return float(_validation_fit(res, y, u, nt)[0])


@pytest.mark.parametrize("name, output, peer", list(_cases(ONE_OUTPUT_PEERS, ONE_OUTPUT_SHORT)))
def test_one_output_simulation_fit_at_or_above_the_better_peer(name, output, peer):
    got = _one_output_fit(name, output)
    assert round(got, 1) >= peer, (name, output, got)
