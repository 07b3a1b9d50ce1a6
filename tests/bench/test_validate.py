"""``enginebench validate`` and the plants (issue #10, parts 3-5).

The Monte Carlo on the surrogate plant, where the chi-square theory is exact, is the oracle of
the monitor: W_U at a fixed N is chi2(1) under H0 and ncx2(1, N delta_s) under the bias, so KS
p-values are not tiny and the false-alarm rate is alpha within its binomial Monte Carlo error.
Seeds are fixed (replications 1..R of SHORT's seed 3): the numbers are deterministic (40
replications: KS p-values 0.14 (H0) and 0.45 (fault), false-alarm rate 0.025 +- 0.016).
"""

from __future__ import annotations

import json
import math
import zipfile
from pathlib import Path

import numpy as np
import pytest

from bench.cli import main
from bench.errors import BenchError
from bench.seeds import derive_seeds
from bench.validate import check_engine_fmu, replication_noise_seed, validate

from short_scenario import SHORT

BIAS = ("faults:\n  - {kind: afr_sensor_bias, size: 0.2, onset: 0.0}\ninjection: recorded\n"
        "monitor:\n  faults: [{name: bias, kind: output_bias, channel: afr}]\n  burn_in: 500\n"
        "  threshold: {h0_max_factor: 2}\n")


@pytest.fixture(scope="module")
def cache(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One suite cache for the module: SHORT's baseline is identified once."""
    return tmp_path_factory.mktemp("validate-cache")


@pytest.fixture(scope="module")
def surrogate_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    p = tmp_path_factory.mktemp("validate") / "bias_surrogate.yaml"
    p.write_text(f"name: bias_surrogate\n{SHORT}{BIAS}plant: surrogate\n", encoding="utf-8")
    return p


def _comparisons(res) -> dict:
    d = res.to_json_dict()
    d.pop("elapsed")
    return d


def test_noise_seed_of_a_replication_is_fixed_and_new() -> None:
    seeds = [replication_noise_seed(3, r) for r in range(1, 6)]
    assert seeds == [replication_noise_seed(3, r) for r in range(1, 6)]  # stateless
    assert len(set(seeds)) == 5 and derive_seeds(3).noise_seed not in seeds
    assert all(0 <= s < 2 ** 31 for s in seeds)
    with pytest.raises(ValueError, match="replication"):
        replication_noise_seed(3, 0)


def test_only_the_noise_changes_between_replications(bench, scenario) -> None:
    scen = scenario("profile: {kind: constant, operating_point: {rpm: 1500, TPS: 8}}\n",
                    duration=2.0, noise=True, seed=5)
    a = bench.run(scen, noise_seed=replication_noise_seed(5, 1))
    b = bench.run(scen, noise_seed=replication_noise_seed(5, 2))
    nominal = bench.run(scen)
    assert nominal.metadata["noise_seed"] == derive_seeds(5).noise_seed
    for c in ("TPS", "VIgnition"):  # the excitation is the scenario's
        np.testing.assert_array_equal(a.column(c), b.column(c))
    assert not np.array_equal(a.column("afr"), b.column("afr"))  # the sensor noise is not
    np.testing.assert_array_equal(a.data, bench.run(scen, noise_seed=a.metadata["noise_seed"]).data)


def test_surrogate_monte_carlo_agrees_with_the_theory(surrogate_file: Path, cache: Path) -> None:
    res = validate(surrogate_file, runs=40, cache_dir=cache)
    s = res.summary_numbers
    assert res.plant == "surrogate" and res.runs == 40 and s["df"] == 1
    # KS of W_U(N) against chi2(1) and ncx2(1, N delta_s) (eq. 11, 19): not rejected
    assert s["h0"]["ks_pvalue"] > 0.01
    assert s["fault"]["ks_pvalue"] > 0.01
    assert s["fault"]["noncentrality"] == pytest.approx(s["fault"]["n"] * s["slope"]["delta_s"])
    fa = s["false_alarm"]
    assert fa["mc_se"] == pytest.approx(math.sqrt(0.01 * 0.99 / 40))
    assert abs(fa["rate"] - fa["alpha"]) <= 4 * fa["mc_se"]
    det = s["detection"]
    assert det["least_n"] == s["fault"]["n"]  # the default fixed N
    assert abs(det["probability"] - det["achieved_power"]) <= 4 * det["mc_se"]
    assert 0.85 < s["slope"]["ratio_mean"] < 1.15
    # the bias is linear in theta: the exact mean shift's noncentrality is N delta_s
    fx = s["fault_exact"]
    assert fx["noncentrality"] == pytest.approx(s["fault"]["noncentrality"], rel=1e-9)
    assert s["slope"]["delta_exact"] == pytest.approx(s["slope"]["delta_s"], rel=1e-9)
    qq = s["h0"]["qq"]
    assert len(qq["theoretical"]) == len(qq["empirical"]) == 40


def test_surrogate_clog_follows_its_exact_mean_shift(tmp_path: Path, cache: Path) -> None:
    """A clog through a quadratic basis: (gamma fpw)^2 makes the log-likelihood non-quadratic,
    so W_U(N) is not ncx2(d, N delta_s) (eq. 19 is a first-order expansion), but on the
    surrogate it is exactly ncx2(d, m' I^-1 m) of the fault's exact mean shift of the score.
    Measured (40 replications): KS p 2e-4 against N delta_s, 0.48 against the exact law;
    slope / delta_exact 0.997 +- 0.018, delta_s / delta_exact 0.89."""
    p = tmp_path / "clog_surrogate.yaml"
    p.write_text(
        f"name: clog_surrogate\n{SHORT}faults:\n  - {{kind: injector_clog, gamma: 0.95, "
        "onset: 0.0}\ninjection: recorded\nidentify: {basis: quadratic}\nmonitor:\n"
        "  faults: [{name: clog, kind: input_gain, channel: fpw}]\n  burn_in: 500\n"
        "plant: surrogate\n", encoding="utf-8")
    s = validate(p, runs=40, cache_dir=cache).summary_numbers
    fx = s["fault_exact"]
    assert fx["ks_pvalue"] > 0.01
    assert s["fault"]["ks_pvalue"] < fx["ks_pvalue"]
    assert 0.95 < s["slope"]["ratio_exact_mean"] < 1.05
    assert abs(s["slope"]["delta_s_over_exact"] - 1) > 0.05  # the expansion is off here
    if "detection" in fx:
        assert abs(fx["detection"]["z"]) < 4


def test_replications_are_deterministic_and_seeded(surrogate_file: Path, cache: Path) -> None:
    a = validate(surrogate_file, runs=3, cache_dir=cache)
    b = validate(surrogate_file, runs=3, cache_dir=cache)
    assert _comparisons(a) == _comparisons(b)  # fixed seeds: bit-identical
    assert [r["noise_seed"] for r in a.replications] == [replication_noise_seed(3, r)
                                                         for r in (1, 2, 3)]


def test_same_summaries_for_one_and_two_jobs(surrogate_file: Path, cache: Path) -> None:
    one = validate(surrogate_file, runs=6, jobs=1, cache_dir=cache)
    two = validate(surrogate_file, runs=6, jobs=2, cache_dir=cache)
    assert _comparisons(one) == _comparisons(two)


@pytest.mark.slow
def test_same_summaries_local_and_dask(surrogate_file: Path, cache: Path) -> None:
    pytest.importorskip("dask.distributed")
    local = validate(surrogate_file, runs=6, jobs=1, cache_dir=cache)
    dask = validate(surrogate_file, runs=6, jobs=2, executor="dask", cache_dir=cache)
    assert _comparisons(local) == _comparisons(dask)


def test_cli_writes_the_json(surrogate_file: Path, tmp_path: Path, capsys) -> None:
    out = tmp_path / "out"
    extra = tmp_path / "v.json"
    assert main(["validate", str(surrogate_file), "--runs", "4", "--jobs", "1", "--out",
                 str(out), "--json", str(extra)]) == 0
    text = capsys.readouterr().out
    assert "KS" in text and "false alarms" in text
    written = json.loads((out / "validate" / "bias_surrogate.json").read_text())
    assert written == json.loads(extra.read_text())
    assert written["runs"] == 4 and len(written["replications"]) == 4
    assert {"h0", "false_alarm", "fault", "detection", "slope", "rule"} <= set(written)


@pytest.mark.parametrize("args, message", [
    (["--runs", "0"], "--runs"),
    (["--runs", "2", "--scheduler", "tcp://127.0.0.1:1"], "--scheduler needs --executor dask"),
    (["--runs", "2", "--executor", "mpi"], "--executor"),
])
def test_bad_arguments_are_one_line_errors(surrogate_file: Path, tmp_path: Path, capsys,
                                           args: list[str], message: str) -> None:
    out = tmp_path / "out"
    assert main(["validate", str(surrogate_file), "--out", str(out), *args]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1
    assert not (out / "validate").exists()


def test_a_model_file_that_is_not_a_model(surrogate_file: Path, tmp_path: Path, capsys) -> None:
    bad = tmp_path / "model.json"
    bad.write_text('{"not": "a model"}', encoding="utf-8")
    out = tmp_path / "out"
    assert main(["validate", str(surrogate_file), "--runs", "2", "--model", str(bad),
                 "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "--model" in err and str(bad) in err and len(err.strip().splitlines()) == 1
    assert not (out / "validate").exists()


def test_an_unreachable_scheduler(surrogate_file: Path, tmp_path: Path, capsys,
                                  monkeypatch: pytest.MonkeyPatch) -> None:
    pytest.importorskip("dask.distributed")
    import bench.distributed as dist

    monkeypatch.setattr(dist, "SCHEDULER_TIMEOUT", 1.0)
    out = tmp_path / "out"
    assert main(["validate", str(surrogate_file), "--runs", "2", "--executor", "dask",
                 "--scheduler", "tcp://127.0.0.1:9", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "--scheduler tcp://127.0.0.1:9: cannot connect" in err
    assert len(err.strip().splitlines()) == 1
    assert not (out / "validate").exists()


def test_a_sweep_is_refused(tmp_path: Path) -> None:
    p = tmp_path / "sweep.yaml"
    p.write_text(f"name: s\n{SHORT}{BIAS}plant: surrogate\nsweep: {{seed: [1, 2]}}\n",
                 encoding="utf-8")
    with pytest.raises(BenchError, match="one scenario"):
        validate(p, runs=2)


# ------------------------------------------------------------------ a user's engine FMU
def _edited_engine(tmp_path: Path, edits: dict[str, str], name: str = "my_engine.fmu") -> Path:
    """The built-in engine FMU with its modelDescription's text edited (``{old: new}``, each
    present), the binary unchanged."""
    import fmus

    src = fmus.ensure_fmu("engine")
    dst = tmp_path / name
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "modelDescription.xml":
                text = data.decode("utf-8")
                for old, new in edits.items():
                    assert old in text, old
                    text = text.replace(old, new)
                data = text.encode("utf-8")
            zout.writestr(item, data)
    return dst


def _renamed_engine(tmp_path: Path, renames: dict[str, str]) -> Path:
    """The built-in engine FMU with variables renamed in its modelDescription (same binary:
    the FMU looks variables up by value reference)."""
    return _edited_engine(tmp_path, {f'name="{old}"': f'name="{new}"'
                                     for old, new in renames.items()})


RENAMES = {"afr": "AFR_meas", "TPS": "throttle", "seed": "noise_seed"}


def test_a_user_fmu_with_a_map_runs_a_scenario(tmp_path: Path, bench, capsys) -> None:
    _renamed_engine(tmp_path, RENAMES)
    mapping = ", ".join(f"{k}: {v}" for k, v in RENAMES.items())
    body = f"{SHORT}faults: []\n"
    (tmp_path / "mine.yaml").write_text(
        f"name: mine\n{body}plant: {{fmu: my_engine.fmu, map: {{{mapping}}}}}\n",
        encoding="utf-8")
    assert main(["run", str(tmp_path / "mine.yaml"), "--jobs", "1", "--out",
                 str(tmp_path / "out")]) == 0
    from bench.dataset import read_dataset
    from bench.scenario import parse_scenario

    mine = next((tmp_path / "out" / "mine").glob("data.*"))
    ours = bench.run(parse_scenario(f"name: mine\n{body}", "<test>"))
    np.testing.assert_array_equal(read_dataset(mine).column("afr"), ours.column("afr"))


def test_a_user_fmu_lacking_a_variable(tmp_path: Path, capsys) -> None:
    fmu = _renamed_engine(tmp_path, RENAMES)
    with pytest.raises(BenchError, match=r"missing input TPS, output afr, parameter seed"):
        check_engine_fmu(fmu)
    check_engine_fmu(fmu, RENAMES)  # the map makes it whole
    # a good scenario first: the bad FMU of the second is refused before the first runs
    (tmp_path / "good.yaml").write_text(f"name: good\n{SHORT}faults: []\n", encoding="utf-8")
    (tmp_path / "bad.yaml").write_text(
        f"name: bad\n{SHORT}faults: []\nplant: {{kind: fmu, fmu: my_engine.fmu}}\n",
        encoding="utf-8")
    for command in (["run", str(tmp_path / "good.yaml")], ["validate", "--runs", "2"]):
        assert main([*command, str(tmp_path / "bad.yaml"), "--jobs", "1", "--out",
                     str(tmp_path / command[0])]) == 2
        err = capsys.readouterr().err
        line = 1 + f"{SHORT}faults: []\n".count("\n") + 1  # the plant line
        assert f"bad.yaml:{line}:" in err and "field 'plant.fmu'" in err, err
        assert "my_engine.fmu" in err and "missing input TPS" in err
        assert len(err.strip().splitlines()) == 1
        assert not (tmp_path / command[0] / "good").exists()


@pytest.mark.parametrize("edits, message", [
    ({'fmiVersion="2.0"': 'fmiVersion="1.0"'}, "FMI 1.0"),
    ({"<CoSimulation": "<ModelExchange", "</CoSimulation>": "</ModelExchange>"},
     "model-exchange FMU; the bench needs co-simulation"),
])
def test_an_fmu_that_is_not_fmi2_co_simulation(tmp_path: Path, capsys, edits: dict,
                                               message: str) -> None:
    fmu = _edited_engine(tmp_path, edits)
    with pytest.raises(BenchError, match=message):
        check_engine_fmu(fmu)
    (tmp_path / "s.yaml").write_text(f"name: s\n{SHORT}faults: []\nplant: {{fmu: my_engine.fmu}}\n",
                                     encoding="utf-8")
    assert main(["validate", str(tmp_path / "s.yaml"), "--runs", "2", "--out",
                 str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "out" / "validate").exists()


def test_not_an_fmu(tmp_path: Path) -> None:
    junk = tmp_path / "junk.fmu"
    junk.write_bytes(b"not a zip")
    with pytest.raises(BenchError, match="not an FMU"):
        check_engine_fmu(junk)
    with pytest.raises(BenchError, match="no such FMU"):
        check_engine_fmu(tmp_path / "absent.fmu")


def test_the_surrogate_as_an_fmu(surrogate_file: Path, cache: Path, tmp_path: Path) -> None:
    """The ``fmu`` backend co-simulates bench.export's model FMU: what its reference says."""
    export = pytest.importorskip("bench.export")
    from bench.suite.load import load_runs
    from bench.suite.runner import Worker
    from bench.validate import surrogate_simulator

    worker = Worker(cache, cache)
    try:
        model, nofault, _, _ = worker._baseline(load_runs(surrogate_file)[0])
        u = np.column_stack([nofault.get().column(c) for c in model.input_channels])[:3000]
    finally:
        worker.close()
    simulate, release = surrogate_simulator(model, "fmu", workdir=tmp_path)
    try:
        y = simulate(u, 7)
        np.testing.assert_allclose(y, export.reference_simulation(model, u, seed=7),
                                   rtol=0, atol=1e-9)
        np.testing.assert_array_equal(simulate(u, 7), y)  # the instance is reset per run
    finally:
        release()
    with pytest.raises(BenchError, match="backend"):
        surrogate_simulator(model, "matlab")


def test_the_benchmark_script_runs(surrogate_file: Path, capsys) -> None:
    """benchmarks/bench_validate.py keeps running (a benchmark nothing runs rots)."""
    from benchmark_scripts import benchmark_module

    with benchmark_module("bench_validate") as module:
        status = module.main(["--scenario", str(surrogate_file), "--runs", "2",
                              "--workers", "1", "--executors", "local"])
    assert status == 0
    out = capsys.readouterr().out
    assert "runs/s" in out and "identical comparisons across executors and workers: True" in out
