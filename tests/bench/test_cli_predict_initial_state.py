"""``enginebench predict --horizon inf --initial-state estimate`` (MATLAB compare's fitted x0, #13).

Oracle: data simulated noise-free by the model itself from a known, non-zero initial state,
so the fitted state is that state and the simulation from it reproduces the record; with a
zero state the start-up transient costs fit.  A finite horizon with the option is a one-line
error naming it.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from bench.cli import main
from bench.dataset import Dataset, read_dataset
from identification import Basis, InnovationsModel, fit_percent

X0 = np.array([4.0, -3.0])


def _model() -> InnovationsModel:
    return InnovationsModel(
        Phi=np.array([[0.95, 0.1], [-0.1, 0.9]]), G=np.array([[1.0], [0.5]]),
        H=np.array([[1.0, 0.4]]), A=np.zeros((1, 1)), K=np.array([[0.3], [0.03]]),
        R=np.array([[0.04]]), output_names=("y",), basis=Basis.linear(["u"]), input_delays=(0,),
        term_offset=np.zeros(1), term_scale=np.ones(1), output_offset=np.array([2.0]),
        sample_time=0.01)


@pytest.fixture()
def files(tmp_path):
    model = _model()
    rng = np.random.default_rng(5)
    u = rng.standard_normal((300, 1))
    y = model.predict(np.zeros((300, 1)), u, horizon=math.inf, x0=X0)  # noise-free, from X0
    data = Dataset(channels=("time", "y", "u"),
                   data=np.column_stack([np.arange(300) * 0.01, y, u]),
                   metadata={"sample_time": 0.01}).write(tmp_path / "d.csv")
    return model.save(tmp_path / "m.json"), data, model, y, u


def test_the_fitted_state_is_the_record_s_own(files):
    _, _, model, y, u = files
    np.testing.assert_allclose(model.fit_initial_state(y, u), X0, atol=1e-9)


def test_cli_simulates_from_the_fitted_state(capsys, files, tmp_path):
    model_path, data_path, model, y, u = files
    out = {}
    for state in ("zero", "estimate"):
        path = tmp_path / f"p_{state}.csv"
        rc = main(["predict", str(model_path), str(data_path), "--horizon", "inf",
                   "--initial-state", state, "-o", str(path), "--json"])
        printed = capsys.readouterr()
        assert rc == 0, printed.err
        d = json.loads(printed.out)
        assert d["initial_state"] == state
        ds = read_dataset(path)
        assert ds.metadata["initial_state"] == state
        out[state] = (d["fit_percent"]["y"], ds.column("y_pred"))
    fit_zero, _ = out["zero"]
    fit_est, pred = out["estimate"]
    np.testing.assert_allclose(pred, y[:, 0], atol=1e-6)  # the CSV's own rounding
    assert fit_est == pytest.approx(100.0, abs=1e-3)
    assert fit_zero < 95.0  # the transient of X0 scored from a zero state
    assert fit_zero == pytest.approx(
        fit_percent(y, model.predict(y, u, horizon=math.inf))[0], rel=1e-9)


def test_initial_state_needs_the_simulation(capsys, files, tmp_path):
    model_path, data_path, *_ = files
    out = tmp_path / "p.csv"
    rc = main(["predict", str(model_path), str(data_path), "--horizon", "5",
               "--initial-state", "estimate", "-o", str(out)])
    err = capsys.readouterr().err
    assert rc == 2
    assert "--initial-state estimate needs --horizon inf" in err and "--horizon 5" in err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert not out.exists()
