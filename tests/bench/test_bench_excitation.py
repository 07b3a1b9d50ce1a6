"""Excitation profiles: exact lengths, seeds, independent streams, multi-level APRBS, §4 layout."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bench.base_tps import base_tps
from bench.excitation import (INPUT_NAMES, IdentificationProfile, StepPoint, StepsProfile, aprbs,
                              make_excitation)
from bench.seeds import STREAMS, derive_seeds

H = 0.01
N = 117_230
P = IdentificationProfile()


@pytest.fixture(scope="module")
def ident() -> np.ndarray:
    return make_excitation(P, samples=N, sample_time=H, seeds=derive_seeds(7)).values


def _windows(p: IdentificationProfile) -> list[slice]:
    """The 15 APRBS windows (after each block's settle), in samples."""
    n_idle, n_block, n_settle = (round(x / H) for x in (p.idle_time, p.block_time, p.settle_time))
    return [slice(n_idle + j * n_block + n_settle, n_idle + (j + 1) * n_block)
            for j in range(p.n_blocks)]


def test_default_length_and_shape(ident: np.ndarray) -> None:
    assert ident.shape == (N, len(INPUT_NAMES)) == (117_230, 5)
    assert IdentificationProfile.default_samples == 117_230
    assert not ident.flags.writeable and np.isfinite(ident).all()


@pytest.mark.parametrize("n", [113_300, 117_230, 120_001])
def test_lengths_exact(n: int) -> None:
    assert make_excitation(P, samples=n, sample_time=H, seeds=derive_seeds(1)).values.shape[0] == n


def test_too_short_raises() -> None:
    with pytest.raises(ValueError, match="needs >="):
        make_excitation(P, samples=1000, sample_time=H, seeds=derive_seeds(1))


def test_same_seed_bit_identical_other_seed_differs(ident: np.ndarray) -> None:
    again = make_excitation(P, samples=N, sample_time=H, seeds=derive_seeds(7)).values
    assert np.array_equal(ident.view(np.uint64), again.view(np.uint64))
    other = make_excitation(P, samples=N, sample_time=H, seeds=derive_seeds(8)).values
    assert not np.array_equal(ident, other)


def test_streams_are_independent_by_construction() -> None:
    """Replacing one input's stream changes that input only (separate seeds per input, §4)."""
    seeds = derive_seeds(7)
    k = STREAMS.index("SA_offset")
    children = list(seeds.children)
    children[k] = np.random.SeedSequence(99)
    swapped = dataclasses.replace(seeds, children=tuple(children))
    a = make_excitation(P, samples=N, sample_time=H, seeds=seeds).values
    b = make_excitation(P, samples=N, sample_time=H, seeds=swapped).values
    changed = [name for i, name in enumerate(INPUT_NAMES) if not np.array_equal(a[:, i], b[:, i])]
    assert changed == ["SA_offset"]
    assert seeds.noise_seed != derive_seeds(8).noise_seed and 0 <= seeds.noise_seed < 2**31


def test_low_cross_correlation(ident: np.ndarray) -> None:
    """Block-demeaned APRBS parts are nearly uncorrelated.

    TPS, SA, fuel and dyno speed switch every 0.2-10 s, ~4000 holds in all; the sample correlation
    of independent series with that many effective samples has s.d. ~ 1/sqrt(n_eff) < 0.02, so 0.1
    is > 5 s.d.  VIgnition holds 10-30 s (~45 holds): s.d. ~0.15, bound 0.5 (> 3 s.d.).
    """
    parts = []
    for w in _windows(P):
        seg = ident[w]
        parts.append(seg - seg.mean(axis=0))
    x = np.concatenate(parts)
    r = np.corrcoef(x.T)
    fast = [0, 1, 3, 4]  # TPS, rpm_setpoint, SA_offset, fuel_multiplier
    for i in fast:
        for j in fast:
            if i < j:
                assert abs(r[i, j]) < 0.1, (INPUT_NAMES[i], INPUT_NAMES[j], r[i, j])
    for i in fast:
        assert abs(r[2, i]) < 0.5


def test_aprbs_is_multilevel_not_binary(ident: np.ndarray) -> None:
    for w in _windows(P):
        seg = ident[w]
        tps = np.unique(seg[:, 0])
        assert tps.size == P.levels and tps.min() >= 0.0  # never clipped onto one level
        assert np.allclose(np.diff(tps), np.diff(tps)[0])  # evenly spread
        sa = np.unique(np.round(seg[:, 3], 9))
        fuel = np.unique(np.round(seg[:, 4], 9))
        assert 3 <= sa.size <= P.levels and 3 <= fuel.size <= P.levels
        assert set(np.round(sa, 9)) <= set(np.round(P.sa_amplitude * np.linspace(-1, 1, P.levels),
                                                    9))
    inside = np.concatenate([ident[w] for w in _windows(P)])
    assert np.unique(np.round(inside[:, 3], 9)).size == P.levels  # every level used
    assert set(np.unique(ident[:, 2])) == {12.8, 13.6, 14.4}


def test_layout_follows_section_4(ident: np.ndarray) -> None:
    idle = ident[: round(P.idle_time / H)]
    assert np.all(idle[:, 1] == P.idle_rpm) and np.allclose(idle[:, 0], base_tps(650, 38))
    visited = set()
    n_ramp, n_settle = round(P.ramp_time / H), round(P.settle_time / H)
    for w in _windows(P):
        hold = ident[w.start - n_settle + n_ramp: w.start]  # settled, before the APRBS
        rpm, tps = hold[0, 1], hold[0, 0]
        assert np.all(hold[:, 1] == rpm) and np.all(hold[:, 0] == tps) and rpm in P.rpm_grid
        maps = [m for m in P.map_grid if base_tps(rpm, m) == tps]
        assert len(maps) == 1
        visited.add((rpm, maps[0]))
        seg = ident[w]
        assert np.all(np.abs(seg[:, 1] - rpm) <= P.rpm_amplitude + 1e-9)
        assert np.all(np.abs(seg[:, 0] - tps) <= P.tps_amplitude + 1e-9)
        assert np.all(np.abs(seg[:, 3]) <= P.sa_amplitude + 1e-12)
        assert np.all(np.abs(seg[:, 4] - 1) <= P.fuel_amplitude + 1e-12)
    assert len(visited) == 15  # every grid point exactly once
    tail = ident[round((P.idle_time + 15 * P.block_time) / H):]
    tps = tail[:, 0]
    rises = np.flatnonzero((tps[1:] >= P.tipin_tps - 1e-9) & (tps[:-1] < P.tipin_tps - 1e-9))
    assert rises.size == P.tipins
    # sharp: idle to 30 % in less than 0.1 s
    for r in rises:
        start = r
        while tps[start - 1] > tps[start - 2] and start > 2:
            start -= 1
        assert (r + 1 - start + 1) * H < 0.1


def test_block_order_is_shuffled() -> None:
    def first_rpms(seed: int) -> list[float]:
        u = make_excitation(P, samples=N, sample_time=H, seeds=derive_seeds(seed)).values
        return [float(u[w.start - 1, 1]) for w in _windows(P)]

    orders = {tuple(first_rpms(s)) for s in (1, 2, 3)}
    assert len(orders) > 1


def test_steps_profile_holds_values() -> None:
    prof = StepsProfile(steps=(StepPoint(time=0, rpm=2000, TPS=12),
                               StepPoint(time=1.0, fuel_multiplier=1.2),
                               StepPoint(time=2.5, TPS=20, VIgnition=12.8)))
    u = make_excitation(prof, samples=400, sample_time=H, seeds=derive_seeds(0)).values
    assert np.all(u[:100] == [12, 2000, 13.6, 0, 1.0])
    assert np.all(u[100:250] == [12, 2000, 13.6, 0, 1.2])
    assert np.all(u[250:] == [20, 2000, 12.8, 0, 1.2])


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 3000), lo=st.integers(1, 50),
       extra=st.integers(0, 200), n_levels=st.integers(2, 9))
def test_aprbs_properties(seed: int, n: int, lo: int, extra: int, n_levels: int) -> None:
    """Length n, values among the levels, holds within [lo, hi] except the clipped last one,
    consecutive holds at different levels."""
    levels = np.linspace(-1.0, 1.0, n_levels)
    x = aprbs(np.random.default_rng(seed), n, levels, (lo, lo + extra))
    assert x.shape == (n,)
    assert np.isin(x, levels).all()
    change = np.flatnonzero(np.diff(x) != 0) + 1
    bounds = np.concatenate([[0], change, [n]])
    holds = np.diff(bounds)
    if holds.size > 1:
        assert holds[:-1].min() >= lo and holds[:-1].max() <= lo + extra
        assert holds[0] <= lo + extra
