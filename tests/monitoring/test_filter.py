"""Accuracy of the compiled LTI filter (identification/_filter.py) against a plain loop.

Oracle: ``x[t+1] = a @ x[t] + drive[t]`` in a Python loop.  Covered: real and
complex poles, a non-zero initial state, an ill-conditioned eigenbasis (the
Schur route), the lfilter fallback without the C kernel, several records
through one decomposition (``lti_outputs_many``), Markov parameters, and the
one loading pattern of the C kernels (``load_kernel``: a typed error with the
reason; the filter and the streaming monitor fall back, ``engine='c'`` raises).
"""

from __future__ import annotations

import numpy as np
import pytest

import identification._ckernel as ckernel
import identification._filter as filt
import monitoring._streaming as streaming
from identification import (KernelUnavailableError, load_kernel, lti_outputs_many, lti_states,
                            markov_parameters)
from monitoring import MonitoringError, StreamingMonitor, input_gain, output_bias
from systems import linear_model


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


@pytest.mark.parametrize("scale", [1e-14, 1e-13, 1e-3])
def test_a_tiny_complex_pair_is_filtered_as_a_pair(scale):
    # A deadbeat predictor (Phi - K H = 0 but for rounding: CVA with past lag 1 and n = p)
    # can have a complex pair of modulus 1e-14; its imaginary part is under any absolute
    # tolerance, but its eigenvectors are complex.  Taken as two real poles, the modal
    # transform was not inverse to its back-transform (T Tinv - I = 0.5) and powerplant's
    # one-step innovations came out 5x too large on machines whose LAPACK returned such a
    # pair (found comparing BLAS kernels: OPENBLAS_CORETYPE=Sandybridge gave real ones)
    rng = np.random.default_rng(3)
    q = rng.standard_normal((3, 3))
    block = np.array([[0.6, -0.8, 0.0], [0.8, 0.6, 0.0], [0.0, 0.0, -1.2]])
    a = scale * (q @ block @ np.linalg.inv(q))
    vals = np.linalg.eigvals(a)
    assert np.count_nonzero(vals.imag) == 2 and np.max(np.abs(vals)) < 1.3 * scale
    form = filt._RealModalForm.of(a)
    assert form is not None
    np.testing.assert_allclose(form.T @ form.Tinv, np.eye(3), atol=1e-12)
    drive = rng.standard_normal((300, 3))
    x0 = rng.standard_normal(3)
    ref = _loop(a, drive, x0)
    np.testing.assert_allclose(lti_states(a, drive, x0), ref, rtol=0,
                               atol=1e-12 * np.abs(ref).max())
    c = rng.standard_normal((2, 3))
    many = lti_outputs_many(a, c, [(np.eye(3), drive)])
    np.testing.assert_allclose(many[0], _loop(a, drive, np.zeros(3)) @ c.T, rtol=0,
                               atol=1e-12 * np.abs(ref).max())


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
    load_kernel(filt._KERNEL_SRC, filt._KERNEL_FUNCTIONS)  # raises with the reason
    assert filt._kernel() is not None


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


def test_markov_parameters_match_impulse_response():
    rng = np.random.default_rng(3)
    n, m, p = 4, 2, 3
    a, b = _stable(rng, n), rng.standard_normal((n, m))
    c, d = rng.standard_normal((p, n)), rng.standard_normal((p, m))
    h = markov_parameters(a, b, c, d, 6)
    # Oracle: the loop's response to a unit impulse on input j at t = 0, y = c x + d w.
    for j in range(m):
        w = np.zeros((6, m))
        w[0, j] = 1.0
        x = _loop(a, w @ b.T, np.zeros(n))
        np.testing.assert_allclose(h[:, :, j], x @ c.T + w @ d.T, rtol=0, atol=1e-14)
    assert markov_parameters(a, b, c, d, 0).shape == (0, p, m)
    with pytest.raises(ValueError, match="n_lags"):
        markov_parameters(a, b, c, d, -1)


@pytest.fixture()
def no_compiler(monkeypatch, tmp_path):
    """A process without a working C compiler: empty cache, CC missing, nothing remembered."""
    monkeypatch.setenv("ENGINEBENCH_CACHE", str(tmp_path))
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    monkeypatch.setattr(ckernel, "_loaded", {})


def test_unavailable_kernel_raises_with_reason_and_filter_falls_back(no_compiler):
    rng = np.random.default_rng(8)
    a = _stable(rng, 5)
    drive = rng.standard_normal((300, 5))
    with pytest.raises(KernelUnavailableError, match="no-such-cc"):
        load_kernel(filt._KERNEL_SRC, filt._KERNEL_FUNCTIONS)
    assert filt._kernel() is None
    ref = _loop(a, drive, np.zeros(5))
    np.testing.assert_allclose(lti_states(a, drive), ref, rtol=0, atol=1e-11 * np.abs(ref).max())


def test_unavailable_kernel_streaming_auto_falls_back_c_raises(no_compiler):
    model = linear_model(quadratic=True)
    faults = [output_bias("y"), input_gain("b")]
    assert StreamingMonitor(model, faults).engine == "python"
    with pytest.raises(MonitoringError, match="unavailable.*no-such-cc.*engine='python'"):
        StreamingMonitor(model, faults, engine="c")


def test_kernel_disabled_by_environment(monkeypatch):
    monkeypatch.setenv("ENGINEBENCH_NO_CKERNEL", "1")
    monkeypatch.setattr(ckernel, "_loaded", {})
    with pytest.raises(KernelUnavailableError, match="ENGINEBENCH_NO_CKERNEL"):
        load_kernel(streaming._SRC, streaming._FUNCTIONS)
