"""``enginebench export``: the identified model and its streaming monitor as FMI 2.0 CS FMUs.

The model FMU is checked against the model's own simulation (``InnovationsModel.simulate``,
noise off, and with the FMU's innovations re-drawn in Python by ``bench.export._rng``), the
monitor FMU against the batch ``monitoring.monitor``, both to 1e-10 relative; both through
FMPy (stepped, and ``simulate_fmu``), through a plain C master without Python
(``benchmarks/c/run_export_fmu.c``) and rebuilt from the sources in the archive (the
source-code FMU).  ``fmpy.validation`` finds no problem in either.

The test model is written by hand (so the truth is known exactly): 3 states, two correlated
outputs, raw channels ``a``, ``b`` with the terms ``a, b, a^2, a*b, b^3`` (offsets, scales,
delays 0..3, a delay-0 direct feedthrough in ``A``).  Each FMU is built once per module.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import zipfile
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

from bench.cli import main
from bench.export import (ExportError, Xoshiro256, build_model_fmu, build_monitor_fmu,
                          innovation_sequence, model_fmu_variables, reference_simulation)
from cli_checks import assert_user_error
from fmu_stepper import FmuStepper
from identification import Basis, InnovationsModel
from monitoring import input_bias, input_gain, monitor, output_bias

DRIVER = Path(__file__).resolve().parents[2] / "benchmarks" / "c" / "run_export_fmu.c"
FMI_INCLUDE = Path(os.path.dirname(fmpy.__file__)) / "c-code"
N = 1500
TOL = 1e-10
FAULTS = [output_bias("afr", name="bias"), input_gain("b", name="clog"), input_bias("a", name="drift")]


def _model() -> InnovationsModel:
    basis = Basis.from_names(["a", "b"], ["a", "b", "a^2", "a*b", "b^3"])
    rng = np.random.default_rng(11)
    Phi = np.array([[0.6, 0.3, 0.0], [-0.3, 0.6, 0.1], [0.0, 0.0, 0.4]])
    G = rng.standard_normal((3, 5)) * 0.4
    H = np.array([[1.0, 0.5, -0.4], [0.2, -0.3, 0.8]])
    A = np.zeros((2, 5))
    A[0, 0] = 0.3  # term a has delay 0: direct feedthrough
    A[1, 4] = -0.2  # b^3, delay 0
    K = np.array([[0.3, 0.05], [0.1, -0.1], [-0.2, 0.15]])
    R = np.array([[0.04, 0.01], [0.01, 0.09]])
    return InnovationsModel(
        Phi=Phi, G=G, H=H, A=A, K=K, R=R, output_names=("afr", "torque"), basis=basis,
        input_delays=(0, 2, 1, 3, 0), term_offset=np.array([1.0, 1.0, 1.2, 1.0, 1.5]),
        term_scale=np.array([0.5, 0.4, 1.1, 0.6, 2.0]), output_offset=np.array([14.7, 100.0]),
        sample_time=0.01)


def _inputs(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    e = rng.standard_normal((n, 2))
    u = np.empty_like(e)
    u[0] = e[0]
    for t in range(1, n):
        u[t] = 0.7 * u[t - 1] + e[t]
    return 1.0 + 0.3 * u


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b) / np.maximum(1.0, np.abs(b))))


@pytest.fixture(scope="module")
def model() -> InnovationsModel:
    return _model()


@pytest.fixture(scope="module")
def built(model, tmp_path_factory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("export")
    return {"model": build_model_fmu(model, d / "surrogate.fmu"),
            "monitor": build_monitor_fmu(model, FAULTS, d / "monitor.fmu")}


@pytest.fixture(scope="module")
def driver(tmp_path_factory) -> Path:
    gcc = shutil.which("gcc")
    assert gcc is not None, "gcc builds the FMUs and the driver"
    out = tmp_path_factory.mktemp("driver") / "run_export_fmu"
    subprocess.run([gcc, "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-D_POSIX_C_SOURCE=200809L",
                    f"-I{FMI_INCLUDE}", f"-I{DRIVER.parents[2] / 'fmus' / 'master'}", str(DRIVER),
                    "-o", str(out), "-ldl"], check=True,
                   capture_output=True, text=True)
    return out


@pytest.fixture(scope="module")
def model_slave(built, tmp_path_factory):
    st = FmuStepper(built["model"], tmp_path_factory.mktemp("slave"))
    yield st
    st.close()


@pytest.fixture(scope="module")
def monitor_slave(built, tmp_path_factory):
    st = FmuStepper(built["monitor"], tmp_path_factory.mktemp("slave"))
    yield st
    st.close()


# ------------------------------------------------------------------ the model FMU

def test_fmus_validate(built):
    assert validate_fmu(str(built["model"])) == []
    assert validate_fmu(str(built["monitor"])) == []
    with zipfile.ZipFile(built["model"]) as z:
        names = set(z.namelist())
    assert {"modelDescription.xml", "binaries/linux64/surrogate.so", "sources/model.c",
            "sources/config.h", "sources/fmi2_glue.c", "sources/prng.h", "sources/fmu_guid.h"} <= names


def test_model_fmu_variables(model, model_slave):
    md = model_slave.md
    by_name = {v.name: v for v in md.modelVariables}
    assert [v.name for v in md.modelVariables if v.causality == "output"] == ["afr", "torque"]
    assert {n: by_name[n].start for n in ("a", "b", "bias_afr", "bias_torque", "gain_a", "gain_b",
                                          "bias_a", "bias_b")} == {
        "a": "0.0", "b": "0.0", "bias_afr": "0.0", "bias_torque": "0.0", "gain_a": "1.0",
        "gain_b": "1.0", "bias_a": "0.0", "bias_b": "0.0"}
    assert by_name["seed"].type == "Integer" and by_name["noise_enable"].type == "Boolean"
    assert float(md.defaultExperiment.stepSize) == model.sample_time
    assert [v.name for v in model_fmu_variables(model)] == [v.name for v in md.modelVariables]


def test_noise_free_equals_model_simulate(model, model_slave):
    u = _inputs(N, 1)
    y = model_slave.run(model.input_channels, u, model.output_names, params={"noise_enable": False})
    assert _rel(y, model.simulate(u)) < TOL


def test_same_noise_as_python(model, model_slave):
    u = _inputs(N, 2)
    y = model_slave.run(model.input_channels, u, model.output_names, params={"seed": 7})
    ref = reference_simulation(model, u, seed=7)
    assert _rel(y, ref) < TOL
    # the noise is really on: the innovations are what the seed gives, and another seed differs
    resid = y - model.simulate(u)
    assert np.std(resid[:, 0]) > 0.1
    other = model_slave.run(model.input_channels, u, model.output_names, params={"seed": 8})
    assert np.max(np.abs(other - y)) > 0.1


def test_innovations_have_covariance_R(model):
    """nu ~ N(0, R): mean within 4 standard errors, covariance within 5 % (n = 20000:
    the standard error of a variance is sqrt(2/n) = 1 %), lag-1 correlation ~ 0."""
    n = 20000
    nu = innovation_sequence(model.R, n, seed=123)
    se = np.sqrt(np.diag(model.R) / n)
    assert np.all(np.abs(nu.mean(axis=0)) < 4 * se)
    C = np.cov(nu, rowvar=False)
    assert np.all(np.abs(C - model.R) < 0.05 * np.sqrt(np.outer(np.diag(model.R), np.diag(model.R))))
    z = nu[:, 0] / np.sqrt(model.R[0, 0])
    assert abs(np.mean(z[1:] * z[:-1])) < 4 / np.sqrt(n)


def test_rng_is_xoshiro256starstar():
    """splitmix64 of 0 gives e220a8397b1dcdaf first (Vigna's splitmix64.c); the first
    xoshiro256** output is rotl(s1 * 5, 7) * 9 of the seeded state (Blackman & Vigna)."""
    from bench.export._rng import _splitmix64

    assert _splitmix64(0)[1] == 0xE220A8397B1DCDAF
    g = Xoshiro256(0)
    s = list(g._s)
    expected = ((((s[1] * 5) & (2**64 - 1)) << 7 | ((s[1] * 5) & (2**64 - 1)) >> 57) & (2**64 - 1)) * 9
    assert g.next_u64() == expected & (2**64 - 1)
    x = [Xoshiro256(5).uniform() for _ in range(3)]
    assert all(0.0 < v < 1.0 for v in x)


def test_fault_inputs(model, model_slave):
    u = _inputs(800, 3)
    faults = {"bias_afr": 0.4, "gain_b": 0.7, "bias_a": 0.1}
    names = list(model.input_channels) + list(faults)
    data = np.column_stack([u, np.tile(list(faults.values()), (u.shape[0], 1))])
    y = model_slave.run(names, data, model.output_names, params={"seed": 3})
    assert _rel(y, reference_simulation(model, u, seed=3, faults=faults)) < TOL


@pytest.mark.parametrize("fault, name, size", [(FAULTS[0], "bias_afr", 0.3),
                                               (FAULTS[1], "gain_b", 0.95),
                                               (FAULTS[2], "bias_a", 0.05)])
def test_fault_inputs_follow_table_ii(model, fault, name, size):
    """The fault inputs mean what the monitor's faults mean (Table II's signs): on data of the
    FMU (reference_simulation, equal to it above) the one-step estimate theta0 + I^-1 U of
    the same fault is near the injected size."""
    u = _inputs(4000, 7)
    y = reference_simulation(model, u, seed=5, faults={name: size})
    res = monitor(model, [fault], y, u)
    assert res.theta_hat[0] == pytest.approx(size, abs=0.02)


def test_wrong_step_is_an_error(model, model_slave):
    s = model_slave.slave
    model_slave.messages.clear()
    s.reset()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    with pytest.raises(Exception, match="fmi2DoStep"):
        s.doStep(0.0, 2 * model.sample_time)
    assert any("is not the model's sample time" in m for m in model_slave.messages), \
        model_slave.messages
    s.doStep(0.0, model.sample_time)  # the state was left as it was: a retry works
    s.terminate()


def test_simulate_fmu_constant_inputs(model, built):
    """FMPy's own master (it reads outputs after doStep, inputs held): with constant inputs
    every row is the model's simulation at those inputs."""
    res = fmpy.simulate_fmu(str(built["model"]), stop_time=2.0, output_interval=model.sample_time,
                            start_values={"a": 1.3, "b": 0.8, "noise_enable": False})
    u = np.tile([1.3, 0.8], (res.shape[0], 1))
    ref = model.simulate(u)
    assert _rel(np.column_stack([res["afr"], res["torque"]]), ref) < TOL


def _driver_run(driver: Path, fmu: Path, tmp: Path, names, data, outputs, *, mode: str,
                params: str = "", so: Path | None = None) -> np.ndarray:
    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    if so is None:
        d = tmp / f"bin_{fmu.stem}"
        with zipfile.ZipFile(fmu) as z:
            z.extractall(d)
        so = d / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"
    args = [str(driver), str(so), md.guid, repr(float(md.defaultExperiment.stepSize)), mode,
            ",".join(str(vr[n]) for n in names), ",".join(str(vr[n]) for n in outputs)]
    args += [p.replace("NAME", "") for p in params.split()]
    text = "\n".join(",".join(repr(float(x)) for x in row) for row in data) + "\n"
    proc = subprocess.run(args, input=text, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    return np.array([[float(x) for x in ln.split(",")] for ln in proc.stdout.splitlines()])


def test_c_driver_runs_model_fmu(model, built, driver, tmp_path):
    u = _inputs(N, 4)
    vr = {v.name: v.value_reference for v in model_fmu_variables(model)}
    y = _driver_run(driver, built["model"], tmp_path, model.input_channels, u, model.output_names,
                    mode="feedthrough", params=f"i:{vr['seed']}=11")
    assert _rel(y, reference_simulation(model, u, seed=11)) < TOL


def test_source_code_fmu_builds(model, built, driver, tmp_path):
    """The sources in the archive compile on their own (FMI 2.0 source-code FMU) to the same FMU."""
    d = tmp_path / "src"
    with zipfile.ZipFile(built["model"]) as z:
        z.extractall(d)
        xml = z.read("modelDescription.xml").decode()
    files = sorted(p.name for p in (d / "sources").glob("*.c"))
    assert all(f'<File name="{f}"/>' in xml for f in files)
    so = tmp_path / "rebuilt.so"
    subprocess.run(["gcc", "-std=c99", "-O2", "-fPIC", "-shared", "-ffp-contract=off",
                    f"-I{d / 'sources'}", f"-I{FMI_INCLUDE}",
                    *[str(d / "sources" / f) for f in files], "-o", str(so), "-lm"],
                   check=True, capture_output=True, text=True)
    u = _inputs(300, 5)
    vr = {v.name: v.value_reference for v in model_fmu_variables(model)}
    y = _driver_run(driver, built["model"], tmp_path, model.input_channels, u, model.output_names,
                    mode="feedthrough", params=f"b:{vr['noise_enable']}=0", so=so)
    assert _rel(y, model.simulate(u)) < TOL


def test_build_is_reproducible(model, built, tmp_path):
    again = build_model_fmu(model, tmp_path / "surrogate.fmu")
    assert again.read_bytes() == built["model"].read_bytes()


def test_name_clash_is_an_error(tmp_path):
    m = _model()
    clash = InnovationsModel(Phi=m.Phi, G=m.G, H=m.H, A=m.A, K=m.K, R=m.R,
                             output_names=("seed", "torque"), basis=m.basis,
                             input_delays=m.input_delays, term_offset=m.term_offset,
                             term_scale=m.term_scale, output_offset=m.output_offset,
                             sample_time=m.sample_time)
    with pytest.raises(ExportError, match="'seed' is used twice"):
        build_model_fmu(clash, tmp_path / "x.fmu")
    assert list(tmp_path.iterdir()) == []


# ------------------------------------------------------------------ the monitor FMU

@pytest.fixture(scope="module")
def faulty_data(model):
    """Data of the model with a clog (gamma = 0.85) from sample 600: recorded fpw / gamma."""
    u = _inputs(N, 6)
    y = reference_simulation(model, u, seed=21)  # the plant acts on the commanded b ...
    u_rec = u.copy()
    u_rec[600:, 1] /= 0.85  # ... the record shows b / gamma (the paper's simulated clog)
    return y, u_rec


def test_monitor_fmu_equals_batch(model, monitor_slave, faulty_data):
    y, u = faulty_data
    res = monitor(model, FAULTS, y, u)
    outs = ["W_U", *[f"W_U[{f.name}]" for f in FAULTS]]
    got = monitor_slave.run([*model.output_names, *model.input_channels], np.column_stack([y, u]),
                            outs, feedthrough=False)
    ok = np.isfinite(res.W_U)
    assert ok.sum() > N - 100
    assert _rel(got[ok, 0], res.W_U[ok]) < TOL
    assert np.all(got[~ok, 0] == 0.0)
    okm = np.isfinite(res.W_marginal)
    assert _rel(got[:, 1:][okm], res.W_marginal[okm]) < TOL
    # alarm and valid flags
    s = monitor_slave.slave
    vr = monitor_slave.vr
    assert s.getBoolean([vr["valid"]]) == [True]
    assert s.getBoolean([vr["alarm"]]) == [bool(res.W_U[-1] > res.threshold)]
    assert res.alarm.index is not None and res.alarm.index > 600


def test_monitor_alarm_flag_and_parameters(model, monitor_slave, faulty_data):
    y, u = faulty_data
    res = monitor(model, FAULTS, y, u, burn_in=40)
    md = monitor_slave.md
    start = {v.name: v.start for v in md.modelVariables if v.causality == "parameter"}
    assert float(start["threshold"]) == pytest.approx(res.chi2_threshold, rel=1e-12)
    got = monitor_slave.run([*model.output_names, *model.input_channels], np.column_stack([y, u]),
                            ["W_U"], params={"burn_in": 40, "threshold": 30.0}, feedthrough=False)
    ok = np.isfinite(res.W_U)
    assert _rel(got[ok, 0], res.W_U[ok]) < TOL
    assert int(np.argmax(got[:, 0] > 30.0)) == int(np.argmax(np.nan_to_num(res.W_U, nan=0) > 30.0))


def test_c_driver_runs_monitor_fmu(model, built, driver, faulty_data, tmp_path):
    y, u = faulty_data
    res = monitor(model, FAULTS, y, u)
    got = _driver_run(driver, built["monitor"], tmp_path, [*model.output_names, *model.input_channels],
                      np.column_stack([y, u]), ["W_U"], mode="step")
    ok = np.isfinite(res.W_U)
    assert _rel(got[ok, 0], res.W_U[ok]) < TOL


# ------------------------------------------------------------------ the command line

def test_cli_exports_model_and_monitor(model, tmp_path, capsys):
    mp = model.save(tmp_path / "model.json")
    out = tmp_path / "m.fmu"
    assert main(["export", str(mp), "-o", str(out)]) == 0
    assert "wrote" in capsys.readouterr().out
    assert validate_fmu(str(out)) == []
    mon = tmp_path / "mon.fmu"
    assert main(["export", str(mp), "--monitor", "--fault", "bias:output_bias:afr",
                 "--fault", "clog:input_gain:b", "--threshold", "25", "-o", str(mon)]) == 0
    md = read_model_description(str(mon))
    by = {v.name: v for v in md.modelVariables}
    assert {"W_U", "W_U[bias]", "W_U[clog]", "alarm", "valid"} <= set(by)
    assert float(by["threshold"].start) == 25.0


def _assert_nothing_written(tmp_path: Path, keep: set[str]) -> None:
    assert {p.name for p in tmp_path.iterdir()} == keep


def test_cli_bad_model_file(tmp_path, capsys):
    bad = tmp_path / "notmodel.json"
    bad.write_text('{"format": "something else"}')
    rc = main(["export", str(bad), "-o", str(tmp_path / "m.fmu")])
    assert_user_error(capsys, rc, "notmodel.json", "format")
    _assert_nothing_written(tmp_path, {"notmodel.json"})


def test_cli_unwritable_output(model, tmp_path, capsys):
    mp = model.save(tmp_path / "model.json")
    rc = main(["export", str(mp), "-o", str(tmp_path / "no" / "m.fmu")])
    assert_user_error(capsys, rc, "does not exist")
    rc = main(["export", str(mp), "-o", str(tmp_path / "m.zip")])
    assert_user_error(capsys, rc, ".fmu")
    _assert_nothing_written(tmp_path, {"model.json"})


def test_cli_fault_on_missing_channel(model, tmp_path, capsys):
    mp = model.save(tmp_path / "model.json")
    rc = main(["export", str(mp), "--monitor", "--fault", "clog:input_gain:fpw",
               "-o", str(tmp_path / "mon.fmu")])
    assert_user_error(capsys, rc, "fpw", "lacks")
    rc = main(["export", str(mp), "--monitor", "-o", str(tmp_path / "mon.fmu")])
    assert_user_error(capsys, rc, "--fault")
    rc = main(["export", str(mp), "--fault", "b:output_bias:afr", "-o", str(tmp_path / "mon.fmu")])
    assert_user_error(capsys, rc, "--monitor")
    rc = main(["export", str(mp), "--monitor", "--fault", "bad", "-o", str(tmp_path / "mon.fmu")])
    assert_user_error(capsys, rc, "NAME:KIND:CHANNEL")
    _assert_nothing_written(tmp_path, {"model.json"})


# ------------------------------------------------------------------ expression terms

def _expression_model() -> InnovationsModel:
    m = _model()
    basis = Basis.from_names(["a", "b"], ["a", "a/b", "log(b)", "sqrt(a)*b^2", "exp(-a)+b^-1.5"])
    return InnovationsModel(Phi=m.Phi, G=m.G, H=m.H, A=m.A, K=m.K, R=m.R,
                            output_names=m.output_names, basis=basis,
                            input_delays=(0, 1, 2, 0, 3), term_offset=m.term_offset,
                            term_scale=m.term_scale, output_offset=m.output_offset,
                            sample_time=m.sample_time)


def test_expression_terms_in_the_model_fmu(tmp_path):
    """Basis terms written as expressions (maf/fpw, log(maf), ...) are C in the FMU too."""
    model = _expression_model()
    fmu = build_model_fmu(model, tmp_path / "expr.fmu")
    assert validate_fmu(str(fmu)) == []
    with zipfile.ZipFile(fmu) as z:
        config = z.read("sources/config.h").decode()
    assert "log(ue[1])" in config and "sqrt(ue[0])" in config
    st = FmuStepper(fmu, tmp_path)
    try:
        u = 1.0 + 0.3 * np.abs(_inputs(N, 8))  # positive: log, sqrt and b^-1.5 are defined
        y = st.run(model.input_channels, u, model.output_names, params={"noise_enable": False})
        assert _rel(y, model.simulate(u)) < TOL
        y = st.run(model.input_channels, u, model.output_names, params={"seed": 4})
        assert _rel(y, reference_simulation(model, u, seed=4)) < TOL
    finally:
        st.close()
    with pytest.raises(ExportError, match="monomial"):
        build_monitor_fmu(model, FAULTS[:1], tmp_path / "mon.fmu")
    assert not (tmp_path / "mon.fmu").exists()
