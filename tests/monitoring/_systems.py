"""Small linear Gaussian systems built directly as InnovationsModel (true model known)."""

from __future__ import annotations

import numpy as np
import scipy.signal

from identification import Basis, InnovationsModel


def linear_model(*, quadratic: bool = False, delays: tuple[int, ...] | None = None,
                 seed: int = 3) -> InnovationsModel:
    """A 3-state, 1-output model with raw inputs ``a``, ``b`` (and their squares)."""
    rng = np.random.default_rng(seed)
    n = 3
    basis = Basis.polynomial(["a", "b"], degree=2 if quadratic else 1)
    m = basis.n_terms
    Phi = np.array([[0.6, 0.3, 0.0], [-0.3, 0.6, 0.1], [0.0, 0.0, 0.4]])
    G = rng.standard_normal((n, m)) * 0.5
    H = np.array([[1.0, 0.5, -0.4]])
    A = np.zeros((1, m))
    A[0, 0] = 0.3
    K = np.array([[0.3], [0.1], [-0.2]])
    R = np.array([[0.25]])
    return InnovationsModel(
        Phi=Phi, G=G, H=H, A=A, K=K, R=R, output_names=("y",), basis=basis,
        input_delays=delays if delays is not None else tuple([0, 1] * (m // 2)),
        term_offset=np.zeros(m), term_scale=np.ones(m), output_offset=np.array([0.5]),
        sample_time=0.1)


def inputs(n: int, rng: np.random.Generator) -> np.ndarray:
    """Raw inputs: a smooth-ish random signal around 1 (so gains are visible)."""
    e = rng.standard_normal((n, 2))
    return 1.0 + 0.5 * scipy.signal.lfilter([1.0], [1.0, -0.7], e, axis=0)
