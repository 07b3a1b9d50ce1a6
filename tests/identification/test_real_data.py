"""Identification on real plant data (DaISy), not only on simulated systems.

The data live in ``../shared/data/daisy`` beside the checkout (see its README for the
provenance and column layouts); a user's clone has no shared folder, so these tests skip
when it is absent.  Oracle: on held-out data the identified model's one-step prediction
must beat the persistence predictor ``y_hat(t) = y(t-1)`` on every output, and its
innovation covariance must be positive definite and of the scale of the held-out
one-step errors.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from identification import fit_percent, identify

DAISY = Path(__file__).resolve().parents[2].parent / "shared" / "data" / "daisy"

pytestmark = pytest.mark.skipif(not DAISY.is_dir(), reason=f"real plant data not present ({DAISY})")

# name, input columns, output columns, training samples (layouts from shared/data/README.md)
CASES = [
    ("dryer2", [1, 2, 3], [4, 5, 6], 600),
    ("steamgen", [1, 2, 3, 4], [5, 6, 7, 8], 6000),
]


@pytest.mark.parametrize("name, ucols, ycols, n_train", CASES, ids=[c[0] for c in CASES])
def test_one_step_prediction_beats_persistence_on_held_out_data(name, ucols, ycols, n_train):
    data = np.loadtxt(DAISY / f"{name}.dat")
    u, y = data[:, ucols], data[:, ycols]
    inputs = [f"u{i + 1}" for i in range(len(ucols))]
    outputs = [f"y{i + 1}" for i in range(len(ycols))]
    res = identify(y[:n_train], u[:n_train], output_names=outputs, input_names=inputs,
                   basis="linear", max_order=20, max_delay=10)
    assert 1 <= res.order <= 20
    model = res.model
    pred = model.predict(y, u, horizon=1)[n_train:]
    held = y[n_train:]
    fit_model = fit_percent(held[1:], pred[1:])
    fit_naive = fit_percent(held[1:], held[:-1])
    assert np.all(fit_model > fit_naive), (fit_model, fit_naive)
    # the innovation covariance is the right scale for the held-out one-step errors: within
    # a factor 3 (measured: dryer2 2.15 / 1.60 / 0.69, steamgen 0.99 to 1.21 -- real plants
    # drift, so held-out errors exceed the in-sample ones, but not by orders of magnitude)
    err_var = np.var(held[1:] - pred[1:], axis=0)
    ratio = err_var / np.diag(model.R)
    assert np.all((ratio > 1 / 3) & (ratio < 3.0)), ratio
    assert np.all(np.linalg.eigvalsh(model.R) > 0)
