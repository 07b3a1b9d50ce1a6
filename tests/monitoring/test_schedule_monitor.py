"""Monitoring a model with a scheduled delay block (identification/_schedule.py): the score and
information go through the fractional delay (a fault on the scheduled input ``u1``: the chain
rule through ``w(t) = z(s - v(s))``), the streaming engines (C and Python) equal the batch
monitor, both FMU exports take the schedule, and a fault on a channel the schedule's features
read (it would move the delay itself) is refused naming the fault and the channel.
"""

from __future__ import annotations

import shutil

import numpy as np
import pytest

from monitoring import (MonitoringError, StreamingMonitor, input_bias, input_gain, monitor,
                        output_bias)
from monitoring._score import FaultModel
from systems import scheduled_delay_model, scheduled_delay_truth

FAULTS = (output_bias("y"), input_gain("u1"), input_bias("u2"))


@pytest.fixture(scope="module")
def model():
    """Identified (basis "quadratic") on 20000 samples with the schedule on u1."""
    return scheduled_delay_model()


@pytest.fixture(scope="module")
def data():
    """A held-out record of 3000 samples."""
    return scheduled_delay_truth(3, 3000)


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b) / np.maximum(1e-300, np.abs(b))))


def test_loglike_is_that_of_the_model_innovations(model, data) -> None:
    """``FaultModel.loglike`` at the null is the Gaussian log-likelihood of
    ``model.innovations`` (which read the scheduled terms) after the burn-in."""
    y, u = data
    fm = FaultModel(model, FAULTS)
    nu = model.innovations(y, u)[fm.burn_in:, 0]
    r = model.R[0, 0]
    want = -0.5 * np.sum(np.log(2 * np.pi * r) + nu ** 2 / r)
    assert fm.loglike(y, u) == pytest.approx(want, rel=1e-12)


def test_score_equals_finite_differences_of_the_loglike(model, data) -> None:
    """``U = dl/dtheta`` at the null for an output bias, a gain on the scheduled input u1 (the
    chain rule through the fractional delay) and a bias on the unscheduled u2: equal to central
    differences of ``loglike`` (step 1e-5; the truncation error is ~h^2 l''' ~ 1e-8 of U),
    relative 1e-6."""
    y, u = data
    fm = FaultModel(model, FAULTS)
    th0 = fm.theta0
    U = fm.score(y, u)
    h = 1e-5
    for a in range(fm.n_params):
        e = np.zeros(fm.n_params)
        e[a] = h
        fd = (fm.loglike(y, u, th0 + e) - fm.loglike(y, u, th0 - e)) / (2 * h)
        assert U[a] == pytest.approx(fd, rel=1e-6, abs=1e-6 * np.abs(U).max()), (a, U, fd)
    assert abs(U[1]) > 1.0  # the gain on u1 has a score to check (not zero by accident)


def test_observed_information_equals_finite_differences_of_the_score(model, data) -> None:
    """``J = -d2 l / dtheta dtheta'`` (kind "observed", second derivatives through the fractional
    delay) equals minus central differences of the score, relative 1e-6 of ``|J|``; the
    expected information is its first part and is symmetric positive definite."""
    y, u = data
    fm = FaultModel(model, FAULTS)
    th0 = fm.theta0
    J = fm.information(y, u, kind="observed")
    h = 1e-5
    fd = np.empty_like(J)
    for a in range(fm.n_params):
        e = np.zeros(fm.n_params)
        e[a] = h
        fd[:, a] = -(fm.score(y, u, th0 + e) - fm.score(y, u, th0 - e)) / (2 * h)
    np.testing.assert_allclose(J, fd, rtol=0, atol=1e-6 * np.abs(J).max())
    np.testing.assert_allclose(J, J.T, rtol=1e-10)
    info = fm.information(y, u)
    assert np.all(np.linalg.eigvalsh(info) > 0)


@pytest.mark.parametrize("engine", ["c", "python"])
def test_streaming_engine_equals_batch(model, data, engine: str) -> None:
    """``StreamingMonitor`` (each engine; 'auto' picks the C kernel, which reads the schedule's
    ``v(t)`` appended to each input row) gives the batch monitor's ``W_U`` to 1e-9 relative
    where finite, NaN at the same samples; the score and information at the end too; one
    sample at a time through update() gives update_many's numbers."""
    y, u = data
    faults = list(FAULTS[:2])
    res = monitor(model, faults, y, u)
    assert StreamingMonitor(model, faults).engine == "c"
    sm = StreamingMonitor(model, faults, engine=engine, burn_in=res.burn_in)
    out = sm.update_many(y, u)
    w_b, w_s = res.W_U, out["W_U"]
    assert np.array_equal(np.isfinite(w_b), np.isfinite(w_s))
    ok = np.isfinite(w_b)
    assert ok.sum() > 2500
    assert np.max(np.abs(w_s[ok] - w_b[ok]) / np.maximum(1.0, np.abs(w_b[ok]))) < 1e-9
    np.testing.assert_allclose(sm.U, res.U[-1], rtol=1e-9, atol=1e-9 * np.abs(res.U[-1]).max())
    np.testing.assert_allclose(sm.information, res.information[-1], rtol=1e-9)
    sm1 = StreamingMonitor(model, faults, engine=engine, burn_in=res.burn_in)
    w1 = np.array([sm1.update(y[t], u[t]) for t in range(400)])
    ok1 = np.isfinite(w1)
    np.testing.assert_array_equal(ok1, np.isfinite(w_s[:400]))
    np.testing.assert_allclose(w1[ok1], w_s[:400][ok1], rtol=1e-12)


def test_c_and_python_engines_agree(model, data) -> None:
    """The C kernel's scheduled reads are the Python engine's: innovations equal to 1e-12."""
    y, u = data
    faults = list(FAULTS[:2])
    c = StreamingMonitor(model, faults, engine="c").update_many(y, u)
    py = StreamingMonitor(model, faults, engine="python").update_many(y, u)
    np.testing.assert_allclose(c["nu"], py["nu"], rtol=0, atol=1e-12 * np.abs(py["nu"]).max())
    np.testing.assert_allclose(c["score"], py["score"], rtol=1e-9,
                               atol=1e-12 * np.abs(py["score"]).max())


def test_streaming_c_engine_names_a_feature_that_is_not_finite(model, data) -> None:
    """``rpm = 0`` makes ``120/rpm`` infinite: a MonitoringError naming the feature, from the C
    engine's update and update_many."""
    y, u = data
    bad = u[:5].copy()
    bad[3, list(model.input_channels).index("rpm")] = 0.0
    sm = StreamingMonitor(model, [output_bias("y")], engine="c")
    with pytest.raises(MonitoringError, match="120/rpm"):
        sm.update_many(y[:5], bad)
    sm = StreamingMonitor(model, [output_bias("y")], engine="c")
    for t in range(3):
        sm.update(y[t], bad[t])
    with pytest.raises(MonitoringError, match="120/rpm"):
        sm.update(y[3], bad[3])


@pytest.mark.parametrize("fault", [input_gain("rpm"), input_bias("rpm", name="rpm_offset")])
def test_fault_on_a_schedule_channel_is_refused(model, data, fault) -> None:
    """A fault on rpm (read by the feature 120/rpm: it would move the delay, which the score
    does not differentiate) is a MonitoringError naming the fault and the channel, from
    monitor(), StreamingMonitor (either engine) and FaultModel; alongside an allowed fault
    too."""
    y, u = data

    def check(exc: pytest.ExceptionInfo) -> None:
        msg = str(exc.value)
        assert f"'{fault.name}'" in msg and "'rpm'" in msg and "schedule" in msg, msg

    for faults in ([fault], [output_bias("y"), fault]):
        with pytest.raises(MonitoringError) as exc:
            monitor(model, faults, y, u)
        check(exc)
        for engine in ("auto", "python", "c"):
            with pytest.raises(MonitoringError) as exc:
                StreamingMonitor(model, faults, engine=engine)
            check(exc)
        with pytest.raises(MonitoringError) as exc:
            FaultModel(model, faults)
        check(exc)


@pytest.mark.skipif(shutil.which("gcc") is None, reason="the FMUs are compiled with gcc")
def test_fmu_export_accepts_a_scheduled_model(model, tmp_path) -> None:
    """``build_model_fmu`` and ``build_monitor_fmu`` of a scheduled model: both FMUs are
    written, their C evaluating the schedule (the numbers: tests/bench/test_export_schedule.py)."""
    import zipfile

    from bench.export import build_model_fmu, build_monitor_fmu

    written = [build_model_fmu(model, tmp_path / "m.fmu"),
               build_monitor_fmu(model, [output_bias("y")], tmp_path / "mon.fmu")]
    for fmu in written:
        with zipfile.ZipFile(fmu) as z:
            assert "#define HAS_SCHEDULE 1" in z.read("sources/config.h").decode()

