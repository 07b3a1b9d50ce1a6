"""``enginebench export`` of a model with a scheduled delay block (identification/_schedule.py).

Both FMUs read the schedule: config.h carries ``eval_delay(ue)``, ``v = clip(sum_k c_k f_k(ue),
0, v_max)`` summed in the order of ``identification._schedule.delay_form``, and every scheduled
term is read at ``s - v(s)`` between samples (``fractional_delay``).  The model FMU is checked
against ``model.simulate`` / ``reference_simulation`` (faults on the FMU's gain inputs move the
delay too: the reference is the model on the faulted channels), the monitor FMU against
``StreamingMonitor(engine="c")`` (the same kernel, rows with ``v(t)`` appended) and the batch
``monitoring.monitor``.

The model is identified once per module on the truth of tests/monitoring/test_schedule_monitor.py:
``y = 1/(1 - 0.7 z^-1) [x1 + 0.5 x1(t-1) + 0.8 u2(t-1) + e]``, ``x1 = u1`` delayed by
``100 * 120/rpm`` samples.
"""

from __future__ import annotations

import dataclasses
import shutil
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy.validation import validate_fmu

from bench.export import ExportError, build_model_fmu, build_monitor_fmu, reference_simulation
from identification import Basis, DataError
from fmu_stepper import FmuStepper
from monitoring import StreamingMonitor, input_gain, monitor, output_bias
from systems import scheduled_delay_model, scheduled_delay_truth

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None,
                                reason="the exported FMUs are compiled with gcc")

CH = ("u1", "u2", "rpm")
FAULTS = (output_bias("y", name="bias"), input_gain("u1", name="gain"))
TOL = 1e-12


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b) / np.maximum(1.0, np.abs(b))))


@pytest.fixture(scope="module")
def model():
    return scheduled_delay_model(sample_time=0.01)


@pytest.fixture(scope="module")
def data():
    """A held-out record (3000 samples; v from 4 to 17 samples)."""
    return scheduled_delay_truth(3, 3000)


@pytest.fixture(scope="module")
def built(model, tmp_path_factory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("export_schedule")
    return {"model": build_model_fmu(model, d / "sched.fmu"),
            "monitor": build_monitor_fmu(model, FAULTS, d / "sched_monitor.fmu")}


@pytest.fixture(scope="module")
def model_slave(built, tmp_path_factory):
    st = FmuStepper(built["model"], tmp_path_factory.mktemp("slave"))
    yield st
    st.close()


def _faulted(model, u: np.ndarray, faults: dict[str, float]) -> np.ndarray:
    uf = u.copy()
    for c, ch in enumerate(model.input_channels):
        uf[:, c] = faults.get(f"gain_{ch}", 1.0) * (uf[:, c] - faults.get(f"bias_{ch}", 0.0))
    return uf


# ------------------------------------------------------------------ the model FMU

def test_config_h_evaluates_the_schedule(model, built):
    assert validate_fmu(str(built["model"])) == []
    assert validate_fmu(str(built["monitor"])) == []
    c = model.delay_schedule.coefficients[0]
    for key in ("model", "monitor"):
        with zipfile.ZipFile(built[key]) as z:
            config = z.read("sources/config.h").decode()
        assert "#define HAS_SCHEDULE 1" in config
        assert "static double eval_delay(const double *ue)" in config
        assert "f = (120.0 / ue[2]);" in config and f"v += ({c!r}) * f;" in config
        assert f"#define MAXD {model.delay_schedule.max_delay!r}" in config
    with zipfile.ZipFile(built["model"]) as z:
        config = z.read("sources/config.h").decode()
    assert "static const int SCHED[] = {\n    1, 0, 0, 1, 0, 0\n};" in config
    # the rings reach back to the farthest scheduled read: block + floor(v_max) + 1
    reach = model.delay_schedule.reach
    assert reach == int(np.floor(model.delay_schedule.max_delay)) + 1
    assert model.max_delay == max(d + (reach if j in model.scheduled_terms else 0)
                                  for j, d in enumerate(model.input_delays))
    assert f"#define RING {model.max_delay + 1}\n" in config


def test_noise_free_and_noisy_equal_the_python_model(model, model_slave, data):
    _, u = data
    y = model_slave.run(model.input_channels, u, model.output_names, params={"noise_enable": False})
    assert _rel(y, model.simulate(u)) < TOL
    y = model_slave.run(model.input_channels, u, model.output_names, params={"seed": 5})
    assert _rel(y, reference_simulation(model, u, seed=5)) < TOL


# gain_rpm = 0.5 doubles the delay (clipped at v_max); 8 brings it under one sample, where the
# scheduled read lands on the current sample
@pytest.mark.parametrize("faults", [{"gain_u1": 0.8}, {"gain_rpm": 0.5},
                                    {"gain_rpm": 8.0, "bias_u1": 0.2, "bias_y": 0.3},
                                    {"gain_u1": 1.1, "gain_rpm": 1.3, "bias_rpm": 50.0}])
def test_fault_inputs_move_the_delay_as_in_python(model, model_slave, data, faults):
    _, u = data
    names = list(model.input_channels) + list(faults)
    rows = np.column_stack([u, np.tile(list(faults.values()), (u.shape[0], 1))])
    y = model_slave.run(names, rows, model.output_names, params={"noise_enable": False})
    ref = reference_simulation(model, u, noise=False, faults=faults)
    assert _rel(y, ref) < TOL
    assert _rel(y, model.simulate(_faulted(model, u, faults)) + faults.get("bias_y", 0.0)) < TOL
    assert np.max(np.abs(ref - model.simulate(u))) > 0.05  # the fault changes the output
    y = model_slave.run(names, rows, model.output_names, params={"seed": 9})
    assert _rel(y, reference_simulation(model, u, seed=9, faults=faults)) < TOL


def test_scheduled_direct_feedthrough(model, data, tmp_path):
    """A scheduled term in A (delay block 0) with v < 1: y(k) reads z(k) and v(k) before
    doStep has put them in the rings."""
    A = np.zeros_like(model.A)
    A[0, 0], A[0, 3] = 0.4, -0.1  # u1, u1^2: both scheduled, block 0
    fed = dataclasses.replace(model, A=A)
    assert fed.input_delays[0] == 0 and fed.input_delays[3] == 0
    st = FmuStepper(build_model_fmu(fed, tmp_path / "fed.fmu"), tmp_path)
    try:
        _, u = data
        faults = {"gain_rpm": 8.0}
        assert np.min(fed.variable_delay(_faulted(fed, u, faults))) < 1.0
        rows = np.column_stack([u, np.full(u.shape[0], 8.0)])
        y = st.run([*fed.input_channels, "gain_rpm"], rows, fed.output_names,
                   params={"noise_enable": False})
        assert _rel(y, reference_simulation(fed, u, noise=False, faults=faults)) < TOL
        assert np.max(np.abs(y - dataclasses.replace(fed, A=model.A).simulate(
            _faulted(fed, u, faults)))) > 0.1
    finally:
        st.close()


def test_a_feature_that_is_not_finite_is_an_error(model, built, data, tmp_path):
    """gain_rpm = 0: 120/rpm is inf (Python: a DataError naming the feature); the FMU's doStep
    fails saying so."""
    _, u = data
    with pytest.raises(DataError, match="120/rpm"):
        reference_simulation(model, u[:50], noise=False, faults={"gain_rpm": 0.0})
    st = FmuStepper(built["model"], tmp_path)  # its own logger (FMPy's proxy is the last one's)
    s, vr = st.slave, st.vr
    s.reset()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.setReal([vr["gain_rpm"]], [0.0])
    s.exitInitializationMode()
    s.setReal([vr[c] for c in model.input_channels], list(u[0]))
    with pytest.raises(Exception, match="fmi2DoStep"):
        s.doStep(0.0, model.sample_time)
    assert any("delay schedule" in m for m in st.messages), st.messages
    st.close()


# ------------------------------------------------------------------ the monitor FMU

def test_monitor_fmu_equals_streaming_and_batch(model, built, data, tmp_path):
    y, u = data
    u = u.copy()
    u[1500:, 0] /= 0.8  # from the middle the record shows u1 / 0.8 (a gain fault on u1)
    st = FmuStepper(built["monitor"], tmp_path)
    try:
        outs = ["W_U", *[f"W_U[{f.name}]" for f in FAULTS]]
        got = st.run([*model.output_names, *model.input_channels], np.column_stack([y, u]),
                     outs, feedthrough=False)
    finally:
        st.close()
    stream = StreamingMonitor(model, FAULTS, engine="c").update_many(y, u)
    w = stream["W_U"]
    ok = np.isfinite(w)
    assert ok.sum() > 2900
    assert _rel(got[ok, 0], w[ok]) < TOL
    np.testing.assert_array_equal(np.nan_to_num(w), got[:, 0])  # the same kernel: same bits
    res = monitor(model, FAULTS, y, u)
    okb = np.isfinite(res.W_U)
    assert np.array_equal(okb, ok)
    assert _rel(got[okb, 0], res.W_U[okb]) < 1e-9
    okm = np.isfinite(res.W_marginal)
    assert _rel(got[:, 1:][okm], res.W_marginal[okm]) < 1e-9
    assert res.W_U[1499] < 5.0 and res.W_U[-1] > 100.0  # the fault is seen


def test_monitor_fmu_refuses_a_fault_on_a_schedule_channel(model, tmp_path):
    """A gain on rpm would move the delay (120/rpm): refused as StreamingMonitor refuses it."""
    with pytest.raises(ExportError, match="rpm"):
        build_monitor_fmu(model, [output_bias("y"), input_gain("rpm")], tmp_path / "m.fmu")
    assert list(tmp_path.iterdir()) == []


def test_expression_basis_still_refused_by_the_monitor_fmu(model, data, tmp_path):
    """Expression basis terms (and a schedule) export as a model FMU, not as a monitor FMU."""
    names = ["u1", "u2", "rpm", "u1^2", "u2^2", "log(rpm)"]
    expr = dataclasses.replace(model, basis=Basis.from_names(list(CH), names))
    assert expr.scheduled_terms == model.scheduled_terms
    with pytest.raises(ExportError, match="monomial"):
        build_monitor_fmu(expr, FAULTS, tmp_path / "mon.fmu")
    assert not (tmp_path / "mon.fmu").exists()
    st = FmuStepper(build_model_fmu(expr, tmp_path / "expr.fmu"), tmp_path)
    try:
        _, u = data
        y = st.run(expr.input_channels, u[:1000], expr.output_names,
                   params={"noise_enable": False})
        assert _rel(y, expr.simulate(u[:1000])) < TOL
    finally:
        st.close()


def test_monitor_fmu_feature_not_finite_is_an_error(model, built, data, tmp_path):
    """rpm = 0 in a row: v is NaN, the kernel's finiteness check fails the doStep (the
    streaming monitor raises there too)."""
    y, u = data
    st = FmuStepper(built["monitor"], tmp_path)
    try:
        s, vr = st.slave, st.vr
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        s.exitInitializationMode()
        s.setReal([vr[n] for n in (*model.output_names, *model.input_channels)],
                  [y[0, 0], u[0, 0], u[0, 1], 0.0])
        with pytest.raises(Exception, match="fmi2DoStep"):
            s.doStep(0.0, model.sample_time)
        assert any("delay schedule" in m for m in st.messages), st.messages
    finally:
        st.close()
    from monitoring import MonitoringError

    with pytest.raises(MonitoringError, match="120/rpm"):
        StreamingMonitor(model, FAULTS, engine="c").update(y[0], [u[0, 0], u[0, 1], 0.0])
