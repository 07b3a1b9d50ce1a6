"""Scheduled delay blocks (identification/_schedule.py, _schedule_fit.py): an input's delay as a
function of scheduling channels, ``v(t) = clip(sum_k c_k f_k(u(t)), 0, v_max)`` samples.

Checked here: :func:`fractional_delay` against an ``np.interp`` oracle; the acceptance test
(the schedule's coefficients recovered on a truth system with a known schedule, within their
standard errors over seeds, one and two features, and the likelihood-ratio test against a
constant delay on a scheduled and on a constant-delay truth); ``identify(...,
delay_schedule=...)`` end to end (coefficient, order, held-out innovation variance); the model
file (version 2 with a schedule, version 1 without, the mismatches refused naming the file);
``model_inputs`` and ``max_delay`` of a scheduled model against a hand loop; the one-line
errors of a bad schedule.
"""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from identification import (Basis, DataError, DelaySchedule, IdentificationError,
                            InnovationsModel, ModelFileError, identify)
from identification._expression import parse_expression
from identification._schedule import fractional_delay
from identification._schedule_fit import ScheduleSpec, estimate_schedule, schedule_spec
from systems import scheduled_delay_truth

CH = ("u1", "u2", "rpm")
C_TRUE = 100.0           # samples per unit of 120/rpm: v from 4 (3000 rpm) to 17 (700 rpm)
NOISE_SD = 0.3           # e in the truth; the innovation variance is NOISE_SD**2 = 0.09
SCHEDULE = {"inputs": ["u1"], "features": ["120/rpm"], "max_delay": 40}
SPEC = ScheduleSpec(inputs=("u1",), features=("120/rpm",), max_delay=40)


# ------------------------------------------------------------------ truth system
def truth(seed: int, n: int = 20000, *, c: float = C_TRUE, c_maf: float | None = None):
    """:func:`systems.scheduled_delay_truth` (``y`` (n, 1); ``u1, u2, rpm[, maf]``)."""
    return scheduled_delay_truth(seed, n, c=c, c_maf=c_maf, noise_sd=NOISE_SD)


# ------------------------------------------------------------ fractional delay
def _oracle(z: np.ndarray, block: int, v: np.ndarray) -> np.ndarray:
    """``z`` at the position ``s - v(s)``, ``s = t - block``, by ``np.interp`` over the samples
    with ``z = 0`` before the start; zero where ``s < 0``."""
    n = z.shape[0]
    pad = int(np.ceil(v.max())) + 2
    grid = np.arange(-pad, n, dtype=float)
    zp = np.r_[np.zeros(pad), z]
    out = np.zeros(n)
    s = np.arange(n) - block
    ok = s >= 0
    out[ok] = np.interp(s[ok] - v[s[ok]], grid, zp)
    return out


@pytest.mark.parametrize("block", [0, 3])
@pytest.mark.parametrize("seed", [1, 2])
def test_fractional_delay_equals_interpolation_oracle(block: int, seed: int) -> None:
    """Random ``z`` and ``v`` in [0, 7] (a quarter of them whole samples, some 0): equals
    ``np.interp`` at ``s - v(s)`` (zero before the start), to rounding."""
    rng = np.random.default_rng(seed)
    n = 300
    z = rng.standard_normal(n)
    v = rng.uniform(0.0, 7.0, n)
    whole = rng.random(n) < 0.25
    v[whole] = np.floor(v[whole])
    v[:5] = [0.0, 0.5, 1.0, 2.5, 0.25]  # reads before the start, at and across sample 0
    got = fractional_delay(z, block, v)
    # the oracle interpolates at the rounded position s - v(s) (s up to 300: ~1e-13)
    np.testing.assert_allclose(got, _oracle(z, block, v), rtol=0, atol=1e-12)
    assert np.all(got[:block] == 0.0)


def test_fractional_delay_of_zero_delay_is_the_block_shift() -> None:
    """``v = 0``: the plain delay block, ``z(t - block)``, exactly."""
    z = np.random.default_rng(3).standard_normal(50)
    np.testing.assert_array_equal(fractional_delay(z, 0, np.zeros(50)), z)
    np.testing.assert_array_equal(fractional_delay(z, 4, np.zeros(50)), np.r_[np.zeros(4), z[:-4]])
    assert np.all(fractional_delay(z, 60, np.zeros(50)) == 0.0)  # block past the end


def test_fractional_delay_of_a_3d_array_is_per_slice() -> None:
    """A term's derivatives ``(n, d, k)``: every trailing slice equals the 1-D result (the
    operator is linear in ``z`` and the same for every slice)."""
    rng = np.random.default_rng(4)
    n = 200
    z = rng.standard_normal((n, 2, 3))
    v = rng.uniform(0.0, 5.0, n)
    for block in (0, 3):
        got = fractional_delay(z, block, v)
        assert got.shape == z.shape
        for a in range(2):
            for k in range(3):
                np.testing.assert_array_equal(got[:, a, k], fractional_delay(z[:, a, k], block, v))
                np.testing.assert_allclose(got[:, a, k], _oracle(z[:, a, k], block, v),
                                           rtol=0, atol=1e-12)


# ------------------------------------------------------------ acceptance test
def test_schedule_recovered_within_its_standard_errors_over_seeds() -> None:
    """The acceptance test.  Ten seeds of the truth (n = 20000, c = 100): every z-score
    ``(c_hat - c) / se`` within 4, their mean within 3 standard errors of 0
    (``|mean| < 3 / sqrt(10)``), their spread that of N(0, 1) loosely (0.4 < sd < 1.8; the
    sd of ten N(0, 1) draws is in that range with probability > 0.99); the LR test against a
    constant delay rejects it (p < 1e-6), and the delay range spans the truth's."""
    z, p = [], []
    for seed in range(10):
        y, u = truth(seed)
        est = estimate_schedule(y, u, CH, SPEC)
        (c_hat,), (se,) = est.schedule.coefficients, est.standard_errors
        assert 0.0 < se < 1.0  # about 0.03 at n = 20000
        z.append((c_hat - C_TRUE) / se)
        p.append(est.lr_pvalue)
        assert est.lr_df == 1
        v_true = C_TRUE * 120.0 / u[:, 2]
        np.testing.assert_allclose(est.delay_range, (v_true.min(), v_true.max()), rtol=0.01)
        assert est.schedule.max_delay == min(40.0, math.ceil(1.5 * est.delay_range[1]))
    z = np.array(z)
    assert np.all(np.abs(z) < 4.0), z
    assert abs(z.mean()) < 3.0 / math.sqrt(z.size), z
    assert 0.4 < z.std(ddof=1) < 1.8, z
    assert max(p) < 1e-6, p


def test_two_feature_schedule_recovered_within_its_standard_errors() -> None:
    """``v = 60 * 120/rpm + 100/maf`` (maf a smooth level of its own): over five seeds
    (n = 12000) both coefficients within 4 standard errors; the LR test (df 2) rejects the
    constant delay."""
    names = CH + ("maf",)
    spec = ScheduleSpec(inputs=("u1",), features=("120/rpm", "1/maf"), max_delay=40)
    truth_c = np.array([60.0, 100.0])
    for seed in range(5):
        y, u = truth(seed, n=12000, c=truth_c[0], c_maf=truth_c[1])
        assert abs(np.corrcoef(120.0 / u[:, 2], 1.0 / u[:, 3])[0, 1]) < 0.9
        est = estimate_schedule(y, u, names, spec)
        z = (np.array(est.schedule.coefficients) - truth_c) / est.standard_errors
        assert np.all(np.abs(z) < 4.0), (seed, est.schedule.coefficients, est.standard_errors)
        assert est.lr_df == 2 and est.lr_pvalue < 1e-6
        assert est.covariance.shape == (2, 2)
        assert np.allclose(est.covariance, est.covariance.T)


def test_lr_test_on_a_constant_delay_truth() -> None:
    """Truth with a constant delay (c = 0: ``x1(t) = u1(t - 1)``): the LR test of the schedule
    against a constant delay is not significant in most seeds.

    ``c = 0`` sits on the boundary of the schedule's parameter space: ``120/rpm > 0``, so every
    ``c < 0`` clips to ``v = 0`` and gives the same likelihood as ``c = 0``; the estimate is
    ``c_hat >= 0`` and, asymptotically, ``LR ~ 0.5 chi2(0) + 0.5 chi2(1)`` (Self & Liang 1987),
    which the reported p-value uses (half the ``chi2(1)`` tail).  Measured with the first optimiser (5d53aa5, Nelder-Mead
    ``xatol = 1e-4 top``) over 130 null seeds (n = 20000): the slope of ``l`` at ``c = 0``
    positive in 15 of 30, as the mixture says; ``c_hat = 0`` exactly (LR = 0) in 71 % (it
    also stopped at 0 in 5 of 30 seeds whose maximum is interior but tiny, LR < 0.14); mean
    LR 0.36 (the mixture's 0.5); p < 0.01 in none, p < 0.05 in 2 (1.5 %).  With a delay of 3
    samples instead, one seed of 130 gave p < 0.01 (LR 14.1 at c = 0.19: a genuine, smooth
    maximum).  With ``xatol = 1e-3 top`` (f5449b5) the optimiser stopped at ``c = 0`` in all
    ten seeds here (LR = 0, p = 1) though 8 have an interior maximum (up to LR 3.0): see
    :func:`test_lr_statistic_is_the_profile_maximum`.
    So over ten seeds: p < 0.01 at most twice (P(>= 3 of 10) < 1e-3 at a per-seed rate of
    1-2 %); ``c_hat = 0`` exactly in at least one (the boundary: a regular chi2(1) problem
    would never give LR = 0 exactly; P(none of 10) = 0.001 at the mixture's one half; the
    first optimiser gave 2 of these ten, so a count of three, which holds in 0.945 of tens at
    one half, is too tight to assert); every ``c_hat`` small.
    """
    pvals, at_zero, c_hat = [], 0, []
    for seed in range(10):
        y, u = truth(seed, c=0.0)
        est = estimate_schedule(y, u, CH, SPEC)
        pvals.append(est.lr_pvalue)
        at_zero += est.lr_statistic == 0.0
        c_hat.append(est.schedule.coefficients[0])
        assert est.lr_statistic >= 0.0 and 0.0 <= est.lr_pvalue <= 1.0
    pvals = np.array(pvals)
    assert np.sum(pvals < 0.01) <= 2, pvals
    assert at_zero >= 1, pvals
    assert np.all(np.abs(c_hat) < 1.0), c_hat  # v < 0.2 samples at any rpm


def _narx_m2l(y: np.ndarray, u: np.ndarray, c: float, na: int = 8, window: int = 8,
              v_max: float = 40.0) -> float:
    """An independent ``-2 l(c)`` of the schedule's NARX (the module docstring of
    ``_schedule_fit``): rows ``t >= t0 = max(na, W + 1 + floor(v_max) + 1)``, regressors a
    constant, ``y`` lags ``1..na``, ``u2`` and ``rpm`` lags ``1..W`` and ``u1(s - v(s))`` at
    ``s = t - 1..W`` (``v = clip(c 120/rpm, 0, v_max)``), by ``lstsq``; ``rows ln(e'e / rows)``.
    (Standardising the channels does not change the fit: there is a constant.)"""
    n = y.shape[0]
    t0 = max(na, window + 1 + math.floor(v_max) + 1)
    x1 = fractional_delay(u[:, 0], 0, np.clip(c * 120.0 / u[:, 2], 0.0, v_max))
    cols = [np.ones(n - t0)] + [y[t0 - i:n - i, 0] for i in range(1, na + 1)]
    for ch in (u[:, 1], u[:, 2], x1):
        cols += [ch[t0 - k:n - k] for k in range(1, window + 1)]
    x = np.column_stack(cols)
    e = y[t0:, 0] - x @ np.linalg.lstsq(x, y[t0:, 0], rcond=None)[0]
    return (n - t0) * math.log(e @ e / (n - t0))


@pytest.mark.parametrize("seed", [0, 5, 6])
def test_lr_statistic_is_the_profile_maximum(seed: int) -> None:
    """On the constant-delay truth, the reported ``loglik`` is the independent NARX's at
    ``c_hat`` (to 1e-6), the LR statistic is ``-2 l(0) + 2 l(c_hat)`` of it, and no ``c`` of a
    fine grid over [0, 0.3] (v below 0.06 samples) beats ``c_hat`` by more than 0.25 in
    ``-2 l`` (12 times the simplex's ``fatol`` of 0.02; with ``xatol = 1e-4 top`` the optimiser missed by
    at most 0.14 over 30 null seeds; with ``1e-3 top`` it stopped at 0 on these seeds).  These seeds have an
    interior maximum of LR 2.0, 1.5 and 3.0 (at c = 0.07, 0.06, 0.10): an LR reported as 0
    there is a p-value of 1 instead of 0.16, 0.23, 0.08."""
    y, u = truth(seed, c=0.0)
    est = estimate_schedule(y, u, CH, SPEC)
    (c_hat,) = est.schedule.coefficients
    f_hat, f0 = _narx_m2l(y, u, c_hat), _narx_m2l(y, u, 0.0)
    assert est.loglik == pytest.approx(-0.5 * f_hat, abs=1e-6)
    assert est.lr_statistic == pytest.approx(max(f0 - f_hat, 0.0), abs=1e-6)
    best = max(f0 - _narx_m2l(y, u, c) for c in np.linspace(0.0, 0.3, 31))
    assert best <= est.lr_statistic + 0.25, (best, est.lr_statistic, c_hat)


# ------------------------------------------------------------ identify end to end
@pytest.fixture(scope="module")
def identified():
    """``identify`` on truth seed 0 with the schedule and without (fixed delays); seed 5 held
    out."""
    y, u = truth(0)
    kw = dict(output_names=["y"], input_names=list(CH), basis="linear")
    sched = identify(y, u, delay_schedule=SCHEDULE, **kw)
    fixed = identify(y, u, **kw)
    return sched, fixed, truth(5)


def test_identify_with_schedule_recovers_the_truth(identified) -> None:
    """The model's schedule coefficient within 4 standard errors of c = 100; the schedule
    reads u1 only; the order (2 for the truth) is smaller than the fixed-delay model's, which
    needs states to smear the moving delay; held-out innovation variance within 10 % of
    the noise variance 0.09 and below the fixed-delay model's."""
    sched, fixed, (yv, uv) = identified
    m = sched.model
    sch = m.delay_schedule
    assert sch is not None and sch.inputs == ("u1",)
    assert [f.name for f in sch.features] == ["120/rpm"]
    info = m.info["delay_schedule"]
    (c_hat,), (se,) = sch.coefficients, info["standard_errors"]
    assert abs(c_hat - C_TRUE) < 4 * se, (c_hat, se)
    assert info["coefficients"] == [c_hat]
    assert info["lr_pvalue"] < 1e-6
    assert sched.schedule is not None and sched.schedule.schedule is sch
    assert [m.basis.names[j] for j in m.scheduled_terms] == ["u1"]
    assert fixed.model.delay_schedule is None
    assert sched.order < fixed.order, (sched.order, fixed.order)
    burn = 200
    var_s = float(m.innovations(yv, uv)[burn:].var())
    var_f = float(fixed.model.innovations(yv, uv)[burn:].var())
    assert abs(var_s - NOISE_SD ** 2) < 0.1 * NOISE_SD ** 2, var_s
    assert var_s < var_f, (var_s, var_f)


def test_identify_constant_feature_is_a_data_error() -> None:
    """A feature constant over the data (``rpm/rpm``) is a DataError naming it (a constant
    delay is the delay tests' business)."""
    y, u = truth(1, n=3000)
    with pytest.raises(DataError, match=r"rpm/rpm.*constant"):
        identify(y, u, output_names=["y"], input_names=list(CH),
                 delay_schedule={"inputs": ["u1"], "features": ["rpm/rpm"]})


# ------------------------------------------------------------ model file
def test_scheduled_model_round_trip(identified, tmp_path) -> None:
    """Save/load: the file is version 2 with a 'delay_schedule' field; the loaded model's
    schedule and innovations equal the original's exactly."""
    sched, _, (yv, uv) = identified
    m = sched.model
    path = m.save(tmp_path / "m.json")
    data = json.loads(path.read_text())
    assert data["version"] == 2
    assert data["delay_schedule"] == m.delay_schedule.to_dict()
    m2 = InnovationsModel.load(path)
    assert m2.delay_schedule == m.delay_schedule
    assert m2.max_delay == m.max_delay
    np.testing.assert_array_equal(m2.innovations(yv, uv), m.innovations(yv, uv))


@pytest.mark.parametrize("version,with_schedule", [(1, True), (2, False)])
def test_version_and_schedule_mismatch_is_refused(identified, tmp_path, version,
                                                   with_schedule) -> None:
    """A version-1 file with a 'delay_schedule' (a version-1 reader would run it with constant
    delays) or a version-2 file without one is a ModelFileError naming the file."""
    m = identified[0].model
    data = m.to_dict()
    data["version"] = version
    if not with_schedule:
        del data["delay_schedule"]
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data))
    with pytest.raises(ModelFileError) as exc:
        InnovationsModel.load(path)
    assert str(path) in str(exc.value)
    assert "\n" not in str(exc.value)


def test_model_without_schedule_writes_version_1(identified, tmp_path) -> None:
    """The fixed-delay model (and the scheduled one with its schedule dropped) write version 1
    without a 'delay_schedule' field, as before the feature."""
    sched, fixed, _ = identified
    for m in (fixed.model, dataclasses.replace(sched.model, delay_schedule=None)):
        data = json.loads(m.save(tmp_path / "v1.json").read_text())
        assert data["version"] == 1 and "delay_schedule" not in data
        assert InnovationsModel.load(tmp_path / "v1.json").delay_schedule is None


# ------------------------------------------------------------ model inputs
def _hand_model(blocks: tuple[int, ...], v_max: float) -> InnovationsModel:
    """Terms ``u1, u2, rpm, u1*u2`` with fixed blocks ``blocks``; ``u1`` scheduled on the
    features ``rpm`` and ``1/rpm``: ``v = -0.004 rpm + 9000/rpm`` (10.1 samples at 700 rpm,
    0 at 1500, negative above: clipped to 0) clipped at ``v_max``."""
    basis = Basis.from_names(CH, ["u1", "u2", "rpm", "u1*u2"])
    rng = np.random.default_rng(11)
    n, m = 2, 4
    sch = DelaySchedule(inputs=("u1",),
                        features=(parse_expression("rpm", CH), parse_expression("1/rpm", CH)),
                        coefficients=(-0.004, 9000.0), max_delay=v_max)
    return InnovationsModel(
        Phi=np.array([[0.5, 0.1], [0.0, 0.3]]), G=rng.standard_normal((n, m)),
        H=np.array([[1.0, 0.5]]), A=np.zeros((1, m)), K=np.array([[0.2], [0.1]]),
        R=np.array([[0.09]]), output_names=("y",), basis=basis, input_delays=blocks,
        term_offset=np.array([0.1, -0.2, 1500.0, 0.05]),
        term_scale=np.array([1.1, 0.9, 600.0, 1.3]), output_offset=np.array([0.3]),
        delay_schedule=sch)


def test_model_inputs_equal_a_hand_loop() -> None:
    """Per sample and term: ``s = t - d_j``; an unscheduled term reads ``z_j(s)``; a scheduled
    one (``u1``, ``u1*u2``) ``v = clip(c' f(u(s)), 0, v_max)``, ``i = floor(v)``, ``f = v - i``
    and ``(1 - f) z_j(s - i) + f z_j(s - i - 1)``; zero before the start
    (``z_j = (term_j - offset_j) / scale_j``).  Both clips are reached (``v_max = 8.5``)."""
    v_max = 8.5
    model = _hand_model((3, 2, 0, 1), v_max)
    assert model.scheduled_terms == (0, 3)
    rng = np.random.default_rng(12)
    n = 400
    u = np.column_stack([rng.standard_normal(n), rng.standard_normal(n),
                         rng.uniform(700.0, 3000.0, n)])
    raw = np.column_stack([u[:, 0], u[:, 1], u[:, 2], u[:, 0] * u[:, 1]])
    z = (raw - model.term_offset) / model.term_scale
    c1, c2 = model.delay_schedule.coefficients
    want = np.zeros((n, 4))
    clipped = [0, 0]
    for t in range(n):
        for j, d in enumerate(model.input_delays):
            s = t - d
            if s < 0:
                continue
            if j not in (0, 3):
                want[t, j] = z[s, j]
                continue
            v = c1 * u[s, 2] + c2 / u[s, 2]
            clipped[0] += v < 0.0
            clipped[1] += v > v_max
            v = min(max(v, 0.0), v_max)
            i = math.floor(v)
            f = v - i
            for pos, wt in ((s - i, 1.0 - f), (s - i - 1, f)):
                if pos >= 0:
                    want[t, j] += wt * z[pos, j]
    assert min(clipped) > 0, clipped  # both clips exercised
    got = model.model_inputs(u)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-13)
    # delay() of the terms gives the same
    np.testing.assert_allclose(model.delay(z, u=u), want, rtol=0, atol=1e-13)


def test_max_delay_counts_the_schedule_reach() -> None:
    """``max_delay = max_j (d_j + (floor(v_max) + 1 if j is scheduled))``: the scheduled terms'
    blocks plus the reach, unless an unscheduled block is longer."""
    assert _hand_model((3, 2, 0, 1), 12.5).max_delay == 3 + 12 + 1
    assert _hand_model((0, 2, 0, 5), 12.0).max_delay == 5 + 12 + 1
    assert _hand_model((1, 30, 0, 1), 12.5).max_delay == 30
    assert _hand_model((0, 0, 0, 0), 0.5).max_delay == 1


def test_identified_max_delay(identified) -> None:
    """On the identified model: the scheduled u1 block plus floor(v_max) + 1, or rpm's block."""
    m = identified[0].model
    sch = m.delay_schedule
    d = dict(zip(m.basis.names, m.input_delays))
    assert m.max_delay == max(d["u1"] + math.floor(sch.max_delay) + 1, d["u2"], d["rpm"])


def test_delay_of_a_scheduled_model_needs_u() -> None:
    """``delay()`` of the scheduled terms without the raw channels is a DataError; the
    unscheduled terms alone need none."""
    model = _hand_model((3, 2, 0, 1), 12.5)
    z = np.random.default_rng(13).standard_normal((50, 4))
    with pytest.raises(DataError, match="delay schedule"):
        model.delay(z)
    w = model.delay(z[:, [1, 2]], [1, 2])
    np.testing.assert_array_equal(w[2:, 0], z[:-2, 1])
    np.testing.assert_array_equal(w[:, 1], z[:, 2])


# ------------------------------------------------------------ errors
@pytest.mark.parametrize("feature,what", [
    ("120/(rpm", "expected ')'"),
    ("foo(rpm)", "unknown function 'foo'"),
    ("120/nochannel", "unknown channel 'nochannel'"),
])
def test_malformed_feature_is_a_one_line_error(feature: str, what: str) -> None:
    """A malformed feature expression: one line naming the field 'delay_schedule.features'
    and the term; identify raises it before reading the data."""
    value = {"inputs": ["u1"], "features": ["120/rpm", feature]}
    with pytest.raises(IdentificationError) as exc:
        schedule_spec(value, CH)
    msg = str(exc.value)
    assert "\n" not in msg
    assert msg.startswith("delay_schedule.features")
    assert f"'{feature}'" in msg and what in msg
    with pytest.raises(IdentificationError, match="delay_schedule.features"):
        identify(np.zeros((10, 1)), np.zeros((10, 3)), output_names=["y"],
                 input_names=list(CH), delay_schedule=value)


def test_unknown_input_and_empty_features_are_one_line_errors() -> None:
    """An unknown scheduled input names 'delay_schedule.inputs' and the input; an empty list
    of features names 'delay_schedule.features'."""
    with pytest.raises(IdentificationError) as exc:
        schedule_spec({"inputs": ["u1", "fpw"], "features": ["120/rpm"]}, CH)
    msg = str(exc.value)
    assert "\n" not in msg and "delay_schedule.inputs" in msg and "'fpw'" in msg
    for empty in ([], (), None):
        with pytest.raises(IdentificationError) as exc:
            schedule_spec({"inputs": ["u1"], "features": empty}, CH)
        msg = str(exc.value)
        assert "\n" not in msg and "delay_schedule.features" in msg


def test_schedule_spec_accepts_a_mapping_and_all() -> None:
    """``"inputs": "all"`` schedules every input; one feature may be given as a string; the
    default clip is 60 samples; None is no schedule."""
    spec = schedule_spec({"inputs": "all", "features": "120/rpm"}, CH)
    assert spec == ScheduleSpec(inputs=CH, features=("120/rpm",), max_delay=60.0)
    assert schedule_spec(None, CH) is None
