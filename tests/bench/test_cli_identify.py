"""CLI tests of ``enginebench identify`` and ``enginebench predict`` (bench/cmd_identify.py, cmd_predict.py).

Data: the known truth system of tests/support/systems.py with all delay
blocks zero (so ``--delays none`` is exact), written as a bench dataset.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from bench.cli import main
from identification import fit_percent
from bench.dataset import Dataset, read_dataset
from identification import InnovationsModel
from systems import simulate_delayed_feedback, simulate_truth, truth_system

NAMES = [f"u{j}" for j in range(1, 8)] + [f"u{j}sq" for j in range(1, 8)]


@pytest.fixture(scope="module")
def dataset_path(tmp_path_factory):
    tc = simulate_truth(20000, rng=21, model=truth_system(delays=(0,) * 14))
    n = tc.y.shape[0]
    data = np.column_stack([np.arange(n) * 0.01, tc.y, tc.u])
    path = tmp_path_factory.mktemp("data") / "truth.csv"
    Dataset(channels=("time", "y", *NAMES), data=data,
            metadata={"sample_time": 0.01}).write(path)
    return path


def _identify(capsys, data, model, *extra):
    rc = main(["identify", str(data), "-o", str(model), "--output", "y", "--inputs",
               ",".join(NAMES), "--basis", "linear", "--delays", "none", *extra])
    return rc, capsys.readouterr()


def test_identify_json_figures_and_model_file(capsys, dataset_path, tmp_path):
    model_path = tmp_path / "m.json"
    rc, out = _identify(capsys, dataset_path, model_path, "--json", "--max-order", "12")
    assert rc == 0, out.err
    fig = json.loads(out.out)
    for key in ("order", "delays", "aic", "selected_terms", "past_lag", "innovation_covariance"):
        assert key in fig
    assert fig["order"] == 7
    assert fig["delays"] == {n: 1 for n in NAMES}
    assert [a[0] for a in fig["aic"]] == list(range(1, 13))
    assert fig["criterion_curve"] == fig["aic"] and fig["criterion"] in ("aic", "bic")
    assert min(fig["aic"], key=lambda a: a[1])[0] == 7
    assert fig["selected_terms"] == NAMES
    assert fig["innovation_covariance"][0][0] == pytest.approx(0.25, rel=0.03)
    model = InnovationsModel.load(model_path)
    assert model.n_states == 7 and model.sample_time == 0.01
    assert model.info["criterion_curve"][6][1] == pytest.approx(fig["aic"][6][1])


def test_identify_prints_summary_table(capsys, dataset_path, tmp_path):
    rc, out = _identify(capsys, dataset_path, tmp_path / "m.json", "--max-order", "9",
                        "--criterion", "bic")
    assert rc == 0, out.err
    assert "state order 7 (BIC)" in out.out
    assert "u7sq" in out.out and "<-" in out.out
    assert (tmp_path / "m.json").is_file()


def test_predict_writes_columns_and_compare_fit(capsys, dataset_path, tmp_path):
    model_path = tmp_path / "m.json"
    rc, _ = _identify(capsys, dataset_path, model_path, "--max-order", "9")
    assert rc == 0
    fits = {}
    for horizon in ("1", "5", "inf"):
        out_path = tmp_path / f"pred_{horizon}.csv"
        rc = main(["predict", str(model_path), str(dataset_path), "--horizon", horizon, "-o",
                   str(out_path)])
        printed = capsys.readouterr().out
        assert rc == 0
        ds = read_dataset(out_path)
        assert ds.channels == ("time", "y", "y_pred")
        src = read_dataset(dataset_path)
        np.testing.assert_array_equal(ds.column("y"), src.column("y"))
        f = fit_percent(ds.data[:, [1]], ds.data[:, [2]])[0]
        assert f"y: fit {f:.2f} %" in printed
        assert ds.metadata["fit_percent"]["y"] == pytest.approx(f)
        fits[horizon] = f
        # the file's predictions are the model's
        model = InnovationsModel.load(model_path)
        u = np.column_stack([src.column(c) for c in NAMES])
        h = math.inf if horizon == "inf" else int(horizon)
        np.testing.assert_array_equal(ds.column("y_pred"),
                                      model.predict(src.data[:, [1]], u, horizon=h)[:, 0])
    assert fits["1"] > fits["5"] > fits["inf"]


def test_fit_percent_by_hand():
    y = np.array([[1.0], [2.0], [3.0]])
    y_hat = np.array([[1.0], [2.0], [4.0]])
    # ||y - yhat|| = 1, ||y - mean|| = sqrt(2)
    assert fit_percent(y, y_hat)[0] == pytest.approx(100 * (1 - 1 / math.sqrt(2)))


@pytest.mark.parametrize(("argv", "message"), [
    (["identify", "{data}", "-o", "{tmp}/m.json", "--output", "afr"], "no channel(s) ['afr'"),
    (["identify", "{data}", "-o", "{tmp}/nodir/m.json", "--output", "y"], "does not exist"),
    (["identify", "{data}", "-o", "{tmp}/m.txt", "--output", "y"], "must end in .json"),
    (["identify", "{data}", "-o", "{tmp}/m.json", "--output", "y", "--inputs", "u1,u1"],
     "repeated channel"),
    (["identify", "{data}", "-o", "{tmp}/m.json", "--output", "y", "--inputs", "y,u1"],
     "both as output and input"),
    (["identify", "{data}", "-o", "{tmp}/m.json", "--output", "y", "--max-order", "0"],
     "positive integer"),
    (["predict", "{tmp}/absent.json", "{data}", "-o", "{tmp}/p.csv"], "cannot read model file"),
    (["predict", "{tmp}/bad.json", "{data}", "-o", "{tmp}/p.csv"], "not valid JSON"),
    (["predict", "{tmp}/bad.json", "{data}", "-o", "{tmp}/p.csv", "--horizon", "0"],
     "positive integer or 'inf'"),
])
def test_user_mistakes_exit_2_with_one_line(capsys, dataset_path, tmp_path, argv, message):
    (tmp_path / "bad.json").write_text("{not json")
    args = [a.format(data=dataset_path, tmp=tmp_path) for a in argv]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.startswith("enginebench: error: ")
    assert err.count("\n") == 1
    assert message in err


def test_predict_rejects_data_without_model_channels(capsys, dataset_path, tmp_path):
    model_path = tmp_path / "m.json"
    rc, _ = _identify(capsys, dataset_path, model_path, "--max-order", "8")
    assert rc == 0
    other = tmp_path / "other.csv"
    Dataset(channels=("time", "y"), data=np.zeros((10, 2)), metadata={}).write(other)
    assert main(["predict", str(model_path), str(other), "-o", str(tmp_path / "p.csv")]) == 2
    assert "no channel(s) ['u1'" in capsys.readouterr().err


def test_identify_with_delay_tests(capsys, dataset_path, tmp_path):
    rc = main(["identify", str(dataset_path), "-o", str(tmp_path / "m.json"), "--output", "y",
               "--inputs", ",".join(NAMES), "--basis", "linear", "--delays", "auto",
               "--max-order", "9", "--json"])
    out = capsys.readouterr()
    assert rc == 0, out.err
    fig = json.loads(out.out)
    assert fig["delays"] == {n: 1 for n in NAMES}
    assert fig["delay_test"]["delays"] == [1] * 14
    assert fig["order"] == 7


@pytest.fixture(scope="module")
def nan_dataset_path(dataset_path, tmp_path_factory):
    src = read_dataset(dataset_path)
    data = src.data.copy()
    data[50, src.channels.index("u3")] = np.nan
    path = tmp_path_factory.mktemp("nan") / "nan.csv"
    Dataset(channels=src.channels, data=data, metadata=dict(src.metadata)).write(path)
    return path


@pytest.mark.parametrize(("argv", "message"), [
    (["identify", "{tmp}/absent.csv", "-o", "{tmp}/out.json", "--output", "y"],
     "no such dataset file"),
    (["identify", "{nan}", "-o", "{tmp}/out.json", "--output", "y", "--inputs", "u1,u2,u3"],
     "NaN or inf in channel(s) ['u3']"),
    (["identify", "{data}", "-o", "{tmp}/out.json", "--output", "y", "--inputs", "u1,nope"],
     "no channel(s) ['nope']"),
    (["predict", "{model}", "{tmp}/absent.csv", "-o", "{tmp}/out.csv"], "no such dataset file"),
    (["predict", "{model}", "{nan}", "-o", "{tmp}/out.csv"], "NaN or inf in channel(s) ['u3']"),
    (["predict", "{model}", "{nan_y}", "-o", "{tmp}/out.csv"], "NaN or inf in channel(s) ['y']"),
    # the simulation does not read the measured outputs, but they are written and scored
    (["predict", "{model}", "{nan_y}", "-o", "{tmp}/out.csv", "--horizon", "inf"],
     "NaN or inf in channel(s) ['y']"),
    (["predict", "{tmp}/notmodel.json", "{data}", "-o", "{tmp}/out.csv"],
     "field 'format' must be"),
    (["predict", "{model}", "{data}", "-o", "{tmp}/out.csv", "--horizon", "soon"],
     "positive integer or 'inf'"),
])
def test_bad_input_one_line_exit_2_and_no_output_file(capsys, dataset_path, nan_dataset_path,
                                                      tmp_path, argv, message):
    model_path = tmp_path / "m.json"
    rc, _ = _identify(capsys, dataset_path, model_path, "--max-order", "8")
    assert rc == 0
    (tmp_path / "notmodel.json").write_text('{"order": 7}')
    src = read_dataset(dataset_path)
    data = src.data.copy()
    data[70, src.channels.index("y")] = np.inf
    nan_y = tmp_path.parent / f"{tmp_path.name}_nan_y.csv"
    Dataset(channels=src.channels, data=data, metadata=dict(src.metadata)).write(nan_y)
    args = [a.format(data=dataset_path, nan=nan_dataset_path, nan_y=nan_y, model=model_path,
                     tmp=tmp_path) for a in argv]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.startswith("enginebench: error: ") and err.count("\n") == 1
    assert "Traceback" not in err
    assert message in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.json", "notmodel.json"]


def test_identify_prints_identifiability_warnings_as_one_line(capsys, tmp_path):
    rng = np.random.default_rng(14)
    n = 8000
    v, x = rng.choice([12.0, 13.5, 14.0], size=n), rng.uniform(-1, 1, n)
    y = np.zeros(n)
    for t in range(1, n):
        y[t] = 0.5 * y[t - 1] + 0.3 * v[t - 1] + x[t - 1] ** 2 + 0.1 * rng.standard_normal()
    data = tmp_path / "three_levels.csv"
    Dataset(channels=("time", "y", "v", "x"), data=np.column_stack([np.arange(n), y, v, x]),
            metadata={}).write(data)
    rc = main(["identify", str(data), "-o", str(tmp_path / "m.json"), "--output", "y",
               "--inputs", "v,x", "--basis", "cubic", "--delays", "none", "--max-order", "4"])
    out = capsys.readouterr()
    assert rc == 0, out.err
    assert out.err == ("enginebench: warning: input term(s) ['v^3'] are linear combinations of "
                       "earlier terms over these data (e.g. a channel with few distinct values) "
                       "and are left out\n")
    assert InnovationsModel.load(tmp_path / "m.json").basis.names == ("v", "x", "v^2", "x^2", "x^3")


def test_unwritable_model_path_is_found_before_identifying(capsys, dataset_path, monkeypatch):
    # /proc refuses new files even to root (os.access says yes there); the check must create
    # a probe file before any work, as the dataset writer's does, not only ask os.access
    import identification

    def must_not_run(*args, **kwargs):
        raise AssertionError("identify() ran although the model file cannot be written")

    monkeypatch.setattr(identification, "identify", must_not_run)
    rc = main(["identify", str(dataset_path), "-o", "/proc/enginebench-model.json",
               "--output", "y", "--inputs", ",".join(NAMES)])
    err = capsys.readouterr().err
    assert rc == 2
    assert err.startswith("enginebench: error: /proc/enginebench-model.json: cannot write")
    assert err.count("\n") == 1


def _delayed_feedback_dataset(path):
    d = simulate_delayed_feedback(8000, rng=31)
    n = d["y"].size
    Dataset(channels=("time", "y", "w", "u"),
            data=np.column_stack([np.arange(n) * 0.01, d["y"], d["w"], d["u"]]),
            metadata={"sample_time": 0.01}).write(path)
    return path


def test_identify_refines_an_input_fed_back_without_excitation(capsys, tmp_path):
    data = _delayed_feedback_dataset(tmp_path / "fb.csv")
    rc = main(["identify", str(data), "-o", str(tmp_path / "m.json"), "--output", "y",
               "--inputs", "w,u", "--basis", "linear", "--max-order", "5", "--criterion", "bic",
               "--json"])
    out = capsys.readouterr()
    assert rc == 0, out.err
    assert out.err == ""
    d = json.loads(out.out)
    assert d["order"] == 1 and d["delays"] == {"w": 1, "u": 6}
    assert d["refinement"]["fed_back"] == ["u"]
    assert d["refinement"]["delay_tests"]["u"]["delay"] == 6
    m = InnovationsModel.load(tmp_path / "m.json")
    assert m.input_delays == (0, 5)
    # open-loop pole and gains recovered: Phi = 0.7, H G = (1, 0.5) in raw units
    assert m.Phi[0, 0] == pytest.approx(0.7, abs=0.02)
    hg = (m.H @ m.G)[0] / m.term_scale
    np.testing.assert_allclose(hg, [1.0, 0.5], atol=0.03)
    # CVA alone: one warning line naming u, and u's delay untested (1)
    rc = main(["identify", str(data), "-o", str(tmp_path / "m2.json"), "--output", "y",
               "--inputs", "w,u", "--basis", "linear", "--max-order", "5", "--json",
               "--refine", "none"])
    out = capsys.readouterr()
    assert rc == 0
    assert out.err.startswith("enginebench: warning: input(s) ['u'] are (nearly) functions of the "
                              "current and past outputs") and out.err.count("\n") == 1
    assert json.loads(out.out)["delays"]["u"] == 1
