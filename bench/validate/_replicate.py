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
    closer = None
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
