"""One replication of the validation Monte Carlo, self-contained so that any executor runs it.

A :class:`Job` is everything a replication needs, picklable (the scenario file and run index,
the baseline model as its dict, the plant, the surrogate's inputs, the fixed N); :func:`replicate`
makes the replication's NoFault and fault data on the plant with its own sensor-noise seed
(:func:`replication_noise_seed`), scores both with the fixed baseline model and returns the
numbers of :class:`bench.validate.ValidationResult` as a JSON-ready dict.  Each process keeps
the prepared run, model and open plant of the job it last ran (:data:`_PREPARED`): FMU instances
are made once per worker, not once per replication.
"""

from __future__ import annotations

import atexit
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

__all__ = ["Job", "replicate", "replication_noise_seed", "scored_index", "close_prepared"]


def replication_noise_seed(seed: int, replication: int) -> int:
    """The engine FMU's sensor-noise ``seed`` of replication ``r`` of a scenario with ``seed``.

    Replication ``r >= 1`` takes child ``r`` of the scenario's ``noise`` stream
    (:mod:`bench.seeds`), ``SeedSequence(entropy, spawn_key=noise_key + (r,))``: independent
    of every excitation stream (which stay the scenario's) and of the nominal noise (the
    scenario's own ``noise_seed``, on which the baseline model is identified), and the same
    number whoever computes it.

    Examples
    --------
    >>> replication_noise_seed(2026, 1) == replication_noise_seed(2026, 1)
    True
    """
    from ..seeds import STREAMS, derive_seeds

    if isinstance(replication, bool) or int(replication) != replication or replication < 1:
        raise ValueError(f"replication must be a positive int; got {replication!r}")
    noise = derive_seeds(seed).children[STREAMS.index("noise")]
    child = np.random.SeedSequence(noise.entropy, spawn_key=tuple(noise.spawn_key)
                                   + (int(replication),))
    return int(child.generate_state(1, np.uint32)[0] >> 1)


@dataclass(frozen=True, slots=True, kw_only=True)
class Job:
    """What every replication of one validation shares (picklable).

    Attributes
    ----------
    key : str
        Identifies the job in a worker's cache.
    source : str
        The scenario file; ``index`` its run (a sweep point).
    model : dict
        The baseline model (``InnovationsModel.to_dict``).
    plant : str
        ``engine``, ``surrogate`` or ``fmu``.
    inputs : Dataset or None
        The surrogate's inputs (the baseline's engine run).
    n_fixed : int
        The fixed N of the KS tests (samples since the onset, resp. since the first scored).
    least_n : int or None
        The theory's least N at the chi-square level (eq. 20).
    rule_factor : float
        K of the empirical rule (threshold K x the replication's NoFault maximum).
    surrogate_backend : str
        How the surrogate simulates the model (:data:`bench.validate.SURROGATE_BACKENDS`).
    """

    key: str
    source: str
    index: int
    model: dict
    plant: str
    inputs: Any
    n_fixed: int
    least_n: int | None
    rule_factor: float
    surrogate_backend: str = "model"


#: key -> (run, model, faults, plant, closer); one job per process at a time.
_PREPARED: dict[str, tuple[Any, ...]] = {}


def close_prepared() -> None:
    """Close the FMU instances this process holds (at exit, or when another job comes)."""
    while _PREPARED:
        _, entry = _PREPARED.popitem()
        if entry[-1] is not None:
            entry[-1]()


atexit.register(close_prepared)


def _prepare(job: Job) -> tuple[Any, ...]:
    entry = _PREPARED.get(job.key)
    if entry is not None:
        return entry
    close_prepared()
    from identification import InnovationsModel

    from ..suite.load import load_runs
    from ..suite.measure import monitor_faults
    from ._plant import EnginePlant, SurrogatePlant

    run = load_runs(job.source)[job.index]
    model = InnovationsModel.from_dict(job.model)
    faults = monitor_faults(run)
    if job.plant == "surrogate":
        from ._plant import surrogate_simulator

        workdir = None
        if job.surrogate_backend == "fmu":
            import tempfile

            workdir = tempfile.mkdtemp(prefix="enginebench-surrogate-")
        simulate, release = surrogate_simulator(model, job.surrogate_backend, workdir=workdir)
        plant: Any = SurrogatePlant(model, job.inputs, simulate)

        def closer() -> None:
            release()
            if workdir is not None:
                import shutil

                shutil.rmtree(workdir, ignore_errors=True)
    else:
        from ..suite.runner import Worker

        worker = Worker(out_dir=".", cache_dir=".")  # only its bench: nothing is written
        bench, _ = worker._open(run.scenario.sections.get("plant"), run.scenario.source)
        plant, closer = EnginePlant(bench), worker.close
    entry = (run, model, faults, plant, closer)
    _PREPARED[job.key] = entry
    return entry


def scored_index(n_used: np.ndarray, n: int) -> int | None:
    """The first index at which ``n`` samples have entered the sums, or None."""
    i = int(np.searchsorted(n_used, n))
    return i if i < n_used.size and n_used[i] == n else None


def onset_index(run: Any, res: Any) -> int | None:
    """The first scored sample of the fault (measure.py's convention): ``max(onset, first
    scored time)``; None without a fault."""
    faults = run.scenario.faults
    if not faults:
        return None
    onset = max(min(f.onset for f in faults), float(res.time[res.burn_in]))
    k = int(np.searchsorted(res.time, onset - 1e-9 * run.scenario.sample_time))
    return k if k < res.time.size else None


def _first_crossing(w: np.ndarray, k0: int, level: float) -> int | None:
    above = np.flatnonzero(w[k0:] > level)
    return None if above.size == 0 else int(above[0]) + 1  # fault samples up to the alarm


def _num(x: Any) -> float | None:
    return None if x is None or not np.isfinite(x) else float(x)


def exact_shift(model: Any, faults: tuple, nofault: Any, data: Any, run: Any, r0: Any,
                k0: int, i1: int) -> dict[str, float | None]:
    """The fault's exact effect on the score, from a fault record and its NoFault twin.

    With the same noise in both records, ``Delta e_t = e_t(fault) - e_t(NoFault)`` is the
    fault's deterministic effect on the whitened innovations, and where ``de_t`` does not
    depend on the noise (a linear-Gaussian plant: the surrogate) the score at the fault record's
    ``theta0`` is ``U = -sum de_t' (e0_t + Delta e_t)`` with ``e0_t ~ N(0, I)``: ``U ~ N(m,
    I_tot)``, ``m = -sum de_t' Delta e_t``, so ``W_U = U' I_tot^-1 U`` is *exactly*
    ``ncx2(d, m' I_tot^-1 m)`` (eqs. 6-11) -- whatever the fault does to the likelihood, where
    ``N delta_s`` (eq. 19) is its first-order expansion at ``theta0``.  Returns that
    noncentrality at sample ``i1`` (sums over the scored samples through ``i1``) and
    ``delta_exact``, the least-squares slope per sample of the exact path ``lambda(t) = m(t)'
    I(t)^-1 m(t)`` (``E W_U(t) = d + lambda(t)``) over the fault's samples ``k0..``, fitted as
    the measured slope of ``W_U`` is (``delta_s`` for a fault linear in theta with a constant
    information per sample); ``benchmarks/engine_monitoring_replication.py`` computes the same
    shift over a whole record.
    """
    from monitoring import FaultModel

    from ..suite.measure import _model_data, _slope

    fm = FaultModel(model, faults, burn_in=int(r0.burn_in))
    y0, u0 = _model_data(model, nofault, run, "replication's fault-free")
    y1, u1 = _model_data(model, data, run, "replication's")
    ev0, ev1 = fm.evaluate(y0, u0), fm.evaluate(y1, u1)
    used = ev1.used
    shift = -np.einsum("tap,tp->ta", ev1.de, ev1.e - ev0.e)  # (n, d) mean score per sample
    info = np.einsum("tap,tbp->tab", ev1.de, ev1.de)
    out: dict[str, float | None] = {"noncentrality": None, "delta": None}
    m = np.cumsum(np.where(used[:, None], shift, 0.0), axis=0)
    i_cum = np.cumsum(np.where(used[:, None, None], info, 0.0), axis=0)
    lam = np.full(used.size, np.nan)
    ok = used.copy()
    ok[:k0] = False
    try:
        sol = np.linalg.solve(i_cum[ok], m[ok][:, :, None])[:, :, 0]
    except np.linalg.LinAlgError:
        return out
    lam[ok] = np.einsum("ta,ta->t", m[ok], sol)
    if i1 < lam.size:
        out["noncentrality"] = _num(lam[i1])
    out["delta"] = _slope(lam, k0)
    return out


def replicate(job: Job, replication: int) -> dict[str, Any]:
    """The numbers of replication ``replication`` (>= 1) of ``job`` (see the module docstring)."""
    from threadpoolctl import threadpool_limits

    from ..suite.measure import _score, _slope
    from ..faults import apply_recorded

    run, model, faults, plant, _ = _prepare(job)
    seed = replication_noise_seed(run.scenario.seed, replication)
    scen = run.scenario
    with threadpool_limits(limits=1):  # the same sums whatever the executor: identical results
        nofault = plant.run(replace(scen, faults=()), noise_seed=seed)
        r0 = _score(model, faults, nofault, run, "replication's fault-free")
        out: dict[str, Any] = {"replication": int(replication), "noise_seed": seed}
        w0 = r0.W_U
        i0 = scored_index(r0.n_used, job.n_fixed)
        out["h0_fixed"] = None if i0 is None else _num(w0[i0])
        out["h0_max"] = _num(np.nanmax(w0))
        out["h0_alarm"] = bool(np.nanmax(w0) > r0.chi2_threshold)
        if not scen.faults:
            return out
        if scen.injection == "recorded" and job.plant != "surrogate":
            # the recorded fault is the NoFault record with the fault added (Bench.run does
            # the same after simulating): no second simulation
            data = type(nofault)(channels=nofault.channels,
                                 data=apply_recorded(scen.faults, nofault.channels,
                                                     nofault.data), metadata=nofault.metadata)
        else:
            data = plant.run(scen, noise_seed=seed)
        r1 = _score(model, faults, data, run, "replication's")
    w1 = r1.W_U
    k0 = onset_index(run, r1)
    if k0 is None:
        return out
    i1 = k0 + job.n_fixed - 1
    if replication == 1 and i1 < w1.size:
        # once: on the surrogate it is the same in every replication (de depends on the inputs
        # only, Delta e is deterministic); on the engine it is replication 1's
        with threadpool_limits(limits=1):
            out["exact"] = exact_shift(model, faults, nofault, data, run, r0, k0, i1)
    out["fault_fixed"] = _num(w1[i1]) if i1 < w1.size else None
    out["fault_fixed_n_total"] = int(r1.n_used[i1]) if i1 < w1.size else None
    if job.least_n is not None and k0 + job.least_n - 1 < w1.size:
        out["fault_at_least_n"] = _num(w1[k0 + job.least_n - 1])
    else:
        out["fault_at_least_n"] = None
    out["detection_samples"] = _first_crossing(w1, k0, r1.chi2_threshold)
    slope = _slope(w1, k0)
    out["slope"] = slope
    threshold = job.rule_factor * out["h0_max"] if out["h0_max"] is not None else None
    out["rule_threshold"] = threshold
    out["rule_detection_samples"] = (None if threshold is None
                                     else _first_crossing(w1, k0, threshold))
    out["rule_predicted_samples"] = (threshold / slope if threshold is not None and slope
                                     and slope > 0 else None)
    out["theta_hat"] = [_num(v) for v in r1.theta_hat.tolist()]
    return out
