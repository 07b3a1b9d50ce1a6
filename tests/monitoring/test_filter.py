"""Accuracy of the compiled LTI filter (identification/_filter.py) against a plain loop.

Oracle: ``x[t+1] = a @ x[t] + drive[t]`` in a Python loop.  Covered: real and
complex poles, a non-zero initial state, an ill-conditioned eigenbasis (the
Schur route), the lfilter fallback without the C kernel, and several records
through one decomposition (``lti_outputs_many``).
"""

from __future__ import annotations

import numpy as np
import pytest

import identification._filter as filt
from identification import lti_states
from identification._filter import lti_outputs_many


def _loop(a, drive, x0):
    x = np.empty((drive.shape[0], a.shape[0]))
    x[0] = x0
    for t in range(drive.shape[0] - 1):
        x[t + 1] = a @ x[t] + drive[t]
    return x


def _stable(rng, n, radius=0.97):
    a = rng.standard_normal((n, n))
    return a / np.max(np.abs(np.linalg.eigvals(a))) * radius


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
@pytest.mark.parametrize("n", [1, 2, 5, 7])
def test_lti_states_matches_loop(seed, n):
    rng = np.random.default_rng(seed)
    a = _stable(rng, n)
    drive = rng.standard_normal((700, n))
    x0 = rng.standard_normal(n)
    ref = _loop(a, drive, x0)
    got = lti_states(a, drive, x0)
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-11 * np.abs(ref).max())
    np.testing.assert_allclose(lti_states(a, drive), _loop(a, drive, np.zeros(n)),
                               rtol=0, atol=1e-11 * np.abs(ref).max())


def test_lti_states_repeated_and_slow_poles():
    # A Jordan-like (defective) matrix: eigenvectors ill-conditioned -> Schur route.
    a = np.array([[0.9, 1.0, 0.0], [0.0, 0.9, 1.0], [0.0, 0.0, 0.9]])
    rng = np.random.default_rng(5)
    drive = rng.standard_normal((400, 3))
    ref = _loop(a, drive, np.ones(3))
    np.testing.assert_allclose(lti_states(a, drive, np.ones(3)), ref, rtol=1e-10, atol=1e-9)
    # Poles near the unit circle (slow modes of an engine model).
    th = 0.01
    rot = 0.999 * np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
    b = np.block([[rot, np.zeros((2, 1))], [np.zeros((1, 2)), np.array([[0.9995]])]])
    drive = rng.standard_normal((3000, 3))
    ref = _loop(b, drive, np.zeros(3))
    np.testing.assert_allclose(lti_states(b, drive), ref, rtol=0, atol=1e-10 * np.abs(ref).max())


def test_lfilter_fallback_agrees(monkeypatch):
    rng = np.random.default_rng(7)
    a = _stable(rng, 6)
    drive = rng.standard_normal((500, 6))
    x0 = rng.standard_normal(6)
    fast = lti_states(a, drive, x0)
    monkeypatch.setattr(filt, "_kernel", lambda: None)
    slow = lti_states(a, drive, x0)
    np.testing.assert_allclose(slow, fast, rtol=0, atol=1e-11 * np.abs(fast).max())


def test_kernel_is_in_use():
    # gcc is present on the bench machines; a silent fallback would hide a 3x slowdown.
    assert filt._kernel() is not None, filt.kernel_unavailable_reason


def test_outputs_many_matches_separate_runs():
    rng = np.random.default_rng(11)
    n, p, N = 7, 2, 600
    a = _stable(rng, n)
    c = rng.standard_normal((p, n))
    b1, v1 = rng.standard_normal((n, 5)), rng.standard_normal((N, 5))
    b2, v2 = rng.standard_normal((n, 1)), rng.standard_normal((N, 1))
    v3 = np.asfortranarray(rng.standard_normal((N, 3)))  # a non-contiguous layout
    b3 = rng.standard_normal((n, 3))
    x0 = rng.standard_normal((3, n))
    out = lti_outputs_many(a, c, [[(b1, v1), (b2, v2)], (b3, v3), (b2, v2[:, :1])], x0=x0)
    refs = [_loop(a, v1 @ b1.T + v2 @ b2.T, x0[0]) @ c.T,
            _loop(a, v3 @ b3.T, x0[1]) @ c.T,
            _loop(a, v2 @ b2.T, x0[2]) @ c.T]
    for j, ref in enumerate(refs):
        np.testing.assert_allclose(out[j], ref, rtol=0, atol=1e-11 * np.abs(ref).max())


def test_edge_sizes():
    a = np.array([[0.5]])
    assert lti_states(a, np.zeros((0, 1))).shape == (0, 1)
    np.testing.assert_array_equal(lti_states(a, np.ones((1, 1)), np.array([2.0])), [[2.0]])
    assert lti_states(np.zeros((0, 0)), np.zeros((4, 0))).shape == (4, 0)
