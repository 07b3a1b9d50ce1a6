"""Run virtual tests: simulate, identify the baseline, monitor, check; a pool of local workers.

Per run (:class:`Worker.execute`): the scenario's dataset (cached by its simulation fields), the
baseline's model and fault-free data (the NoFault twin, another scenario, a model file, or a
recording: ``baseline: {data: PATH}``) and the scenario's data on its plant (``plant:``:
the built-in engine, a user's engine FMU, or the baseline model as a surrogate), the
measurements (:func:`bench.suite.measure.measure`, cached by the keys of everything they depend
on) and the checks (:func:`bench.suite.checks.evaluate`, always re-evaluated).  Outputs go to
``out/<run_id>/``: ``summary.json``, ``model.json`` and the data and scores (``.parquet`` when
pyarrow is installed, else ``.csv``), rewritten only when their key changed.

:func:`run_suite` runs the list in order in this process (``jobs=1``) or on a process pool; each
worker reuses one pair of FMU instances (:class:`bench.cosim.Bench`, closed when the worker
ends) and limits BLAS to one thread, and the results come back in the input order, so the
summary is the same for any ``jobs`` but the elapsed times and, where runs share a step (one
NoFault twin, one model, one measurement for two sets of checks), which of them found it in the
cache: in parallel both may compute it.
"""

from __future__ import annotations

import json
import math
import os
import pickle
import sys
import time
import traceback
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field, replace
from fnmatch import fnmatchcase
from pathlib import Path
from typing import Any

from .. import __version__
from ..dataset import Dataset, atomic_write, check_writable
from ..errors import BenchError, FmuBuildError, OutputError, ScenarioError
from .cache import Cache, digest
from .checks import Check, baseline_scenario, check_applicable, evaluate
from .load import Run, load_runs
from .measure import MEASUREMENT_FORMAT, check_fault_channels, measure, run_monitor

__all__ = ["RunResult", "SuiteResult", "Worker", "run_suite", "check_unique", "prepare_out", "select", "DEFAULT_CACHE"]

#: The cache's place under the output directory unless ``cache_dir`` says otherwise.
DEFAULT_CACHE = "cache"


@dataclass(frozen=True, slots=True, kw_only=True)
class RunResult:
    """The outcome of one run.

    Attributes
    ----------
    name, run_id : str
    source : str
    tags : tuple of str
    passed : bool
        Every check held (a run without ``expect:`` passes).
    checks : tuple of Check
    measurement : dict
        :func:`bench.suite.measure.measure`'s figures.
    elapsed : float
        Seconds in this run (0.0 when every step came from the cache is possible but rare).
    cached : dict of str to bool
        Which steps came from the cache (``data``, ``baseline``, ``model``, ``measurement``).
    outputs : dict of str to str
        The files written under the output directory.
    statistic : str
        The statistic the expectations judge (the report line's alarm).
    keys : dict of str to str
        The cache keys of the run's steps (``data``, ``nofault``, ``model``, ``measurement``):
        runs with equal keys share the step.
    report : dict or None
        The report's content of this run (:func:`bench.report.content.run_content`) when the
        suite was run with ``report=True``; not in :meth:`to_json_dict`.
    """

    name: str
    run_id: str
    source: str
    tags: tuple[str, ...]
    passed: bool
    checks: tuple[Check, ...]
    measurement: dict
    elapsed: float
    cached: dict
    outputs: dict
    statistic: str = "cumulative"
    keys: dict = field(default_factory=dict)
    report: dict | None = None

    @property
    def failures(self) -> tuple[Check, ...]:
        return tuple(c for c in self.checks if not c.passed)

    def line(self) -> str:
        """One report line: verdict, alarm vs theory, slope ratio, isolation, elapsed."""
        m = self.measurement
        a, th = m["alarms"][self.statistic], m["theory"]
        label = "" if self.statistic == "cumulative" else f"{self.statistic} "
        if m["onset_time"] is None:
            alarm = (f"no fault, {a['false_alarms']} false alarm(s)" if a["episodes"]
                     else "no fault, no alarm")
        elif a["detected"]:
            alarm = f"{label}alarm +{a['delay_seconds']:.3g} s"
            if th and th.get("least_n") is not None and not label:
                alarm += f" (theory +{th['least_n'] * m['sample_time']:.3g} s)"
        else:
            alarm = f"{label}not detected"
        if m["onset_time"] is not None and a["false_alarms"]:
            alarm += f", {a['false_alarms']} false alarm(s)"
        parts = [f"{'PASS' if self.passed else 'FAIL'}  {self.name}", alarm]
        if m["slope_ratio"] is not None:
            parts.append(f"slope/delta_s {m['slope_ratio']:.3g}")
        parts.append(f"isolated {m['isolated']}")
        parts.append(f"{self.elapsed:.1f} s")
        return "  ".join(parts)

    def to_json_dict(self) -> dict:
        return {"name": self.name, "run_id": self.run_id, "source": self.source,
                "tags": list(self.tags), "passed": self.passed,
                "checks": [c.to_json_dict() for c in self.checks],
                "measurement": self.measurement, "elapsed": self.elapsed,
                "cached": self.cached, "outputs": self.outputs, "statistic": self.statistic}


@dataclass(frozen=True, slots=True, kw_only=True)
class SuiteResult:
    """All runs of a suite, in the order given."""

    runs: tuple[RunResult, ...]
    elapsed: float

    @property
    def passed(self) -> bool:
        return all(r.passed for r in self.runs)

    @property
    def n_failed(self) -> int:
        return sum(not r.passed for r in self.runs)

    def summary(self) -> str:
        n = len(self.runs)
        return (f"{n - self.n_failed} passed, {self.n_failed} failed ({n} scenario(s), "
                f"{self.elapsed:.1f} s)")

    def to_json_dict(self) -> dict:
        return {"passed": self.passed, "n_runs": len(self.runs), "n_failed": self.n_failed,
                "elapsed": self.elapsed, "version": __version__,
                "runs": [r.to_json_dict() for r in self.runs]}


def select(runs: Sequence[Run], *, pattern: str | None = None,
           tags: Sequence[str] | None = None) -> list[Run]:
    """The runs whose name matches ``pattern`` (a substring, or a glob with ``*?[``) and that
    carry every tag in ``tags``.

    A substring is tried first: a sweep point's name ``clog[seed=1,gamma=0.9]``, copied from
    a report into ``-k``, would as a glob be a character class and match nothing."""
    out = []
    for r in runs:
        if pattern is not None:
            glob = any(ch in pattern for ch in "*?[")
            if not (pattern in r.name or (glob and fnmatchcase(r.name, pattern))):
                continue
        if tags and not set(tags) <= set(r.tags):
            continue
        out.append(r)
    return out


class Worker:
    """Runs :class:`Run`s with one open bench and one cache (one per process).

    Parameters
    ----------
    out_dir : Path
        Where each run's outputs go.
    cache_dir : Path
        The cache (shared by every worker; entries are written atomically).
    """

    def __init__(self, out_dir: Path, cache_dir: Path, *, progress: bool = False,
                 report: bool = False) -> None:
        self.progress = progress
        self.report = report
        self.out_dir = Path(out_dir)
        self.cache_dir = Path(cache_dir)
        self._bench: Any = None
        self._cache: Cache | None = None
        self._benches: dict[str, tuple[Any, Cache]] = {}

    # ---------------------------------------------------------- resources
    def _open(self, plant: Any = None, source: str | Path | None = None) -> tuple[Any, Cache]:
        """The open bench and the cache of ``plant`` (a scenario's ``plant:``; the built-in
        engine for ``None``, ``engine`` and ``surrogate``), opened on first use and kept."""
        from ..cosim import Bench

        key, engine_map = _plant_key(plant, source)
        if key not in self._benches:
            import fmus

            ecu = fmus.ensure_fmu("ecu")
            if key == "engine":
                engine = fmus.ensure_fmu("engine")
            else:
                from ..validate import check_engine_fmu

                engine = Path(key)
                check_engine_fmu(engine, engine_map)
            bench = Bench(engine, ecu, engine_map=engine_map)
            bench.__enter__()
            cache = Cache(self.cache_dir, {"engine": fmus.sha256_of(engine),
                                           "ecu": fmus.sha256_of(ecu),
                                           **({"engine_map": engine_map} if engine_map else {})})
            self._benches[key] = (bench, cache)
        bench, cache = self._benches[key]
        self._bench, self._cache = bench, cache
        return bench, cache

    def close(self) -> None:
        benches, self._benches = self._benches, {}
        self._bench = self._cache = None
        for bench, _ in benches.values():
            bench.__exit__(None, None, None)

    # --------------------------------------------------------------- steps
    def _dataset(self, scenario: Any) -> _LazyData:
        """The scenario's dataset, read from the cache (or simulated) only when asked for: a
        warm run whose measurement and outputs are cached never reads its data."""
        bench, cache = self._open(scenario.sections.get("plant"), scenario.source)
        key = cache.dataset_key(scenario)

        def load() -> tuple[Dataset, bool]:
            return cache.dataset(key, lambda: bench.run(scenario, command="enginebench run",
                                                        progress=self.progress))

        return _LazyData(key=key, present=cache.has("datasets", key), load=load)

    def _model(self, run: Run, data: _LazyData) -> tuple[Any, str, bool]:
        _, cache = self._open()
        key = cache.model_key(data.key, run.identify)
        model, hit = cache.model(key, lambda: _identify(run, data.get()))
        return model, key, hit

    def _baseline(self, run: Run) -> tuple[Any, _LazyData, dict[str, str], dict[str, bool]]:
        """The model, its fault-free data, their keys, and which came from the cache."""
        from identification import IdentificationError, InnovationsModel

        b = run.baseline
        if b is not None and b.data is not None:  # a recording: the model's and the NoFault data
            _, cache = self._open()
            data = _recording(run)
            mkey = cache.model_key(data.key, run.identify)
            model, hit = cache.model(mkey, lambda: _identify(run, data.get()))
            return model, data, {"nofault": data.key, "model": mkey}, {"model": hit}
        if b is not None and b.model is not None:
            path = (run.source.parent / b.model)
            try:
                model = InnovationsModel.load(path)
            except IdentificationError as exc:
                raise run.error(str(exc), "baseline.model") from None
            if not math.isclose(model.sample_time, run.scenario.sample_time, rel_tol=1e-9):
                raise run.error(f"the model's sample time is {model.sample_time:g} s; this "
                                f"scenario's is {run.scenario.sample_time:g} s",
                                "baseline.model")
            data = self._dataset(replace(run.scenario, faults=()))
            return model, data, {"nofault": data.key, "model": digest(model.to_dict())}, \
                {"model": True}
        data = self._dataset(baseline_scenario(run))
        model, mkey, mhit = self._model(run, data)
        return model, data, {"nofault": data.key, "model": mkey}, {"model": mhit}

    def execute(self, run: Run) -> RunResult:
        """Simulate, identify (or reuse), monitor, check, write the outputs."""
        t0 = time.perf_counter()
        check_applicable(run)
        _, cache = self._open()
        # the baseline first: a model that cannot monitor this scenario (a fault on a channel
        # it lacks) stops the run before the scenario's own simulation
        model, nofault, keys, hits = self._baseline(run)
        check_fault_channels(run, tuple(model.output_names), tuple(model.input_channels),
                             what="the baseline model")
        plant = run.scenario.sections.get("plant")
        if plant is not None and plant.kind == "surrogate":
            nofault, data = _surrogate_data(run, model, nofault, keys["model"])
            keys = {**keys, "nofault": nofault.key}
        else:
            data = self._dataset(run.scenario)
        mkey = digest({"what": "measurement", "data": data.key, **keys, "monitor": run.monitor,
                       "faults": run.scenario.faults, "version": __version__,
                       "format": MEASUREMENT_FORMAT})
        mon_box: list[Any] = []

        def monitored() -> Any:
            if not mon_box:
                mon_box.append(run_monitor(run, data.get(), model, nofault.get()))
            return mon_box[0]

        m, mhit = cache.result(mkey, lambda: measure(run, monitored(), model))
        checks = evaluate(run, m, data.get)
        outputs = self._write_outputs(run, data, model, mkey, m, monitored)
        content = None
        if self.report:
            from ..report.content import CONTENT_FORMAT, run_content

            ckey = digest({"what": "report", "measurement": mkey, "format": CONTENT_FORMAT})
            content, _ = cache.result(ckey, lambda: run_content(run, m, monitored(), data.get(),
                                                                model), kind="reports")
        return RunResult(name=run.name, run_id=run.run_id, source=str(run.source),
                         tags=run.tags, passed=all(c.passed for c in checks), checks=checks,
                         measurement=m, elapsed=time.perf_counter() - t0,
                         cached={"data": data.hit, "baseline": nofault.hit, **hits,
                                 "measurement": mhit}, outputs=outputs,
                         statistic=run.expect.statistic if run.expect else "cumulative",
                         keys={"data": data.key, **keys, "measurement": mkey}, report=content)

    def _write_outputs(self, run: Run, data: _LazyData, model: Any, mkey: str,
                       m: dict, monitored: Callable[[], Any]) -> dict[str, str]:
        dkey = data.key
        d = self.out_dir / run.run_id
        d.mkdir(parents=True, exist_ok=True)
        ext = _data_suffix()
        files = {"summary": d / "summary.json", "model": d / "model.json",
                 "data": d / f"data{ext}", "scores": d / f"scores{ext}"}
        previous = _read_json(files["summary"])
        old_keys = previous.get("keys", {}) if isinstance(previous, dict) else {}
        if old_keys.get("data") != dkey or not files["data"].is_file():
            data.get().write(files["data"])
        if old_keys.get("measurement") != mkey or not files["scores"].is_file():
            res = monitored().result
            cols = res.columns()
            import numpy as np

            Dataset(channels=tuple(cols), data=np.column_stack(list(cols.values())),
                    metadata={"scenario": run.name, "measurement_key": mkey}
                    ).write(files["scores"])
        model.save(files["model"])
        summary = {"name": run.name, "run_id": run.run_id, "source": str(run.source),
                   "keys": {"data": dkey, "measurement": mkey}, "measurement": m}
        _write_json(files["summary"], summary)
        return {k: str(v) for k, v in files.items()}


@dataclass(slots=True)
class _LazyData:
    """A cached dataset loaded on first :meth:`get`; ``hit`` says whether it came from the
    cache (as found when loaded; before that, whether its entry is there)."""

    key: str
    present: bool
    load: Callable[[], tuple[Dataset, bool]]
    value: Dataset | None = None
    loaded_hit: bool | None = None

    def get(self) -> Dataset:
        if self.value is None:
            self.value, self.loaded_hit = self.load()
        return self.value

    @property
    def hit(self) -> bool:
        return self.present if self.loaded_hit is None else self.loaded_hit


def _surrogate_data(run: Run, model: Any, engine_nofault: _LazyData,
                    model_key: str) -> tuple[_LazyData, _LazyData]:
    """``plant: surrogate``: the NoFault twin and the scenario simulated by the baseline model
    from the inputs of the baseline's engine run, with the scenario's noise seed (not cached:
    a simulation of the model takes a fraction of a second)."""
    from ..seeds import derive_seeds
    from ..validate import SurrogatePlant

    seed = derive_seeds(run.scenario.seed).noise_seed
    box: list[Any] = []

    def plant() -> Any:
        if not box:
            box.append(SurrogatePlant(model, engine_nofault.get()))
        return box[0]

    def lazy(scenario: Any) -> _LazyData:
        key = digest({"what": "surrogate", "model": model_key, "inputs": engine_nofault.key,
                      "faults": scenario.faults, "injection": scenario.injection,
                      "seed": seed, "version": __version__})
        return _LazyData(key=key, present=False,
                         load=lambda: (plant().run(scenario, noise_seed=seed), False))

    return lazy(replace(run.scenario, faults=())), lazy(run.scenario)


def _plant_key(plant: Any, source: str | Path | None) -> tuple[str, dict[str, str] | None]:
    """``('engine', None)`` for the built-in engine, else the user FMU's path and its map."""
    if plant is None or plant.kind != "fmu":
        return "engine", None
    base = Path(source).parent if source and not str(source).startswith("<") else Path(".")
    return str((base / plant.fmu).resolve()), dict(plant.map or {}) or None


def _identify(run: Run, data: Dataset) -> Any:
    """The baseline model: identification with the scenario's options (constant inputs out)."""
    import warnings

    from identification import IdentificationError, IdentificationWarning, identify

    from .spec import schedule_message

    spec = run.identify
    outputs, inputs = list(spec.output_names), list(spec.input_names)
    missing = [c for c in outputs + inputs if c not in data.channels]
    if missing:
        raise run.error(f"no channel(s) {missing} in the simulated data; channels: "
                        f"{', '.join(data.channels)}", "identify")
    held = data.constant_channels(inputs)
    inputs = [c for c in inputs if c not in held]
    if not inputs or data.constant_channels(outputs):
        raise run.error("the baseline's data do not vary (a constant operating point?): "
                        "nothing to identify", "identify")
    budget = {} if spec.selection_budget is None else {"selection_budget": spec.selection_budget}
    basis: Any = spec.basis
    if spec.terms:
        from identification import make_basis

        try:
            basis = make_basis(spec.basis, inputs, extra_terms=spec.terms)
        except IdentificationError as exc:
            raise run.error(str(exc), "identify.terms") from None
    schedule = {} if spec.delay_schedule is None else {
        "delay_schedule": spec.delay_schedule.mapping()}
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", IdentificationWarning)
            res = identify({c: data.column(c) for c in outputs + inputs}, output_names=outputs,
                           input_names=inputs, basis=basis, criterion=spec.criterion,
                           delays=spec.delays, max_order=spec.max_order,
                           past_lag=spec.past_lag, alpha=spec.alpha,
                           sample_time=run.scenario.sample_time, refine=spec.refine,
                           focus=spec.focus, **budget, **schedule)
    except IdentificationError as exc:
        if schedule and str(exc).startswith(("delay_schedule", "delay schedule")):
            # the schedule's own errors (checked at load against identify.inputs; here a
            # channel held constant over the data, or a feature that is not finite or constant)
            named = [c for c in held if f"'{c}'" in str(exc)]
            held_note = (f" (input(s) {named} are constant over the baseline's data and left "
                         "out)" if named else "")
            raise run.error(f"identifying the baseline: {schedule_message(str(exc))}"
                            f"{held_note}", "identify.delay_schedule") from None
        raise run.error(f"identifying the baseline: {exc}", "identify") from None
    return res.model


def _data_suffix() -> str:
    try:
        import pyarrow  # noqa: F401
    except ImportError:
        return ".csv"
    return ".parquet"


def _read_json(path: Path) -> Any:
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


def _write_json(path: Path, value: Any) -> None:
    text = json.dumps(value, indent=1, allow_nan=False)
    atomic_write(path, lambda tmp: Path(tmp).write_text(text, encoding="utf-8"))


# ------------------------------------------------------------------ the pool
_WORKER: Worker | None = None  # one per pool process, made by _init_worker


def _init_worker(out_dir: str, cache_dir: str, progress: bool, report: bool) -> None:
    global _WORKER
    from multiprocessing.util import Finalize

    from ..threads import THREAD_VARIABLES, thread_count

    # the pool process lives for the whole suite: the limit holds until it ends
    from threadpoolctl import threadpool_limits

    n = thread_count()
    os.environ.update({name: str(n) for name in THREAD_VARIABLES})
    threadpool_limits(limits=n)
    _WORKER = Worker(Path(out_dir), Path(cache_dir), progress=progress, report=report)
    # a pool process ends through os._exit, which skips atexit: without this its FMU
    # instances are never terminated nor freed and their extracted files stay in the
    # temporary directory
    Finalize(None, _close_worker, exitpriority=10)


def _close_worker() -> None:
    global _WORKER
    worker, _WORKER = _WORKER, None
    if worker is not None:
        worker.close()


# one Worker per (outputs, cache, options) in a dask worker process, kept between tasks so that
# its FMU instances are reused; closed by _close_dask_workers at the end of the suite
_DASK_WORKERS: dict[tuple[str, str, bool, bool], Worker] = {}


def _execute_on_dask(out_dir: str, cache_dir: str, progress: bool, report: bool, source: str,
                     index: int) -> RunResult:
    key = (out_dir, cache_dir, progress, report)
    worker = _DASK_WORKERS.get(key)
    if worker is None:
        from threadpoolctl import threadpool_limits

        from ..threads import THREAD_VARIABLES, thread_count

        n = thread_count()
        os.environ.update({name: str(n) for name in THREAD_VARIABLES})
        threadpool_limits(limits=n)
        worker = _DASK_WORKERS[key] = Worker(Path(out_dir), Path(cache_dir), progress=progress,
                                             report=report)
    return _raise_portable(lambda: worker.execute(load_runs(source)[index]))


def _close_dask_workers() -> int:
    workers = list(_DASK_WORKERS.values())
    _DASK_WORKERS.clear()
    for w in workers:
        w.close()
    return len(workers)


def _run_on_dask(runs: Sequence[Run], out: Path, cache: Path, jobs: int, scheduler: str | None,
                 progress: bool, report: bool, results: list, deliver: Callable[[], None]
                 ) -> None:
    """The runs as dask tasks (a LocalCluster on 127.0.0.1, or ``scheduler``), in input order.
    The workers must see the scenario files and the output directory at the same paths."""
    from ..distributed import connect

    client, cluster = connect(scheduler, jobs)
    try:
        futures = [client.submit(_execute_on_dask, str(out), str(cache), progress, report,
                                 str(r.source), _index_in_file(r), pure=False,
                                 key=f"enginebench-run-{i}-{r.run_id}")
                   for i, r in enumerate(runs)]
        try:
            for i, f in enumerate(futures):
                results[i] = f.result()  # the first error in input order propagates
                deliver()
        except BaseException:
            client.cancel(futures)
            raise
        finally:
            client.run(_close_dask_workers)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _execute_in_worker(source: str, index: int) -> RunResult:
    # a Run holds read-only mappings that do not pickle: the worker loads it again
    assert _WORKER is not None
    worker = _WORKER
    return _raise_portable(lambda: worker.execute(load_runs(source)[index]))


def _portable(exc: Exception) -> Exception:
    """``exc`` if it survives pickling (the way back from a pool process), else a plain
    :class:`BenchError` with its message (a user error) or a RuntimeError with its traceback.

    An exception whose ``__init__`` takes other arguments than its message and that does not
    say how to rebuild it (``__reduce__``, as FmiStatusError does) fails to unpickle in the
    parent, which then reports a broken pool instead of the error.  The result carries no
    chained exceptions: a pickler that keeps them (dask's, through tblib) would otherwise fail
    on the chain.  Raise it outside the ``except`` block (:func:`_raise_portable`).
    """
    text = "".join(traceback.format_exception(type(exc), exc, exc.__traceback__))
    exc.__cause__ = exc.__context__ = None
    exc.__suppress_context__ = False
    try:
        pickle.loads(pickle.dumps(exc))
        return exc
    except Exception:
        pass
    if isinstance(exc, (BenchError, FmuBuildError)):
        return BenchError(str(exc))
    return RuntimeError(f"{type(exc).__name__} in a worker process: {exc}\n{text}")


def _raise_portable(call: Callable[[], RunResult]) -> RunResult:
    """``call()``, with an exception raised as :func:`_portable` makes it, unchained."""
    try:
        return call()
    except Exception as exc:
        err = _portable(exc)
    raise err


def _index_in_file(run: Run) -> int:
    return [r.name for r in load_runs(run.source)].index(run.name)


def check_unique(runs: Sequence[Run]) -> None:
    """Raise :class:`ScenarioError` when two runs would write the same output directory."""
    ids = [r.run_id for r in runs]
    dup = sorted({i for i in ids if ids.count(i) > 1})
    if dup:
        where = sorted({str(r.source) for r in runs if r.run_id in dup})
        raise ScenarioError(f"two scenarios have the same name {dup} ({', '.join(where)}): "
                            "their outputs would collide; give each its own name")


def check_plants(runs: Sequence[Run]) -> None:
    """Check every user engine FMU that ``runs`` name (``plant: {fmu: PATH}``) before anything
    runs: a missing file, a model that is not FMI 2.0 co-simulation or a missing interface
    variable is one :class:`ScenarioError` at ``plant.fmu`` with the scenario file and line
    (the first failing run in the input order; each FMU is read once)."""
    from ..validate import check_engine_fmu

    seen: set[tuple[str, str]] = set()
    for r in runs:
        plant = r.scenario.sections.get("plant")
        key, engine_map = _plant_key(plant, r.scenario.source)
        if key == "engine" or (key, repr(engine_map)) in seen:
            continue
        seen.add((key, repr(engine_map)))
        try:
            check_engine_fmu(key, engine_map)
        except BenchError as exc:
            raise r.error(str(exc), "plant.fmu") from None


def prepare_out(out: Path) -> None:
    """Create the output directory (and its parents) and check that files can be made there."""
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"{out}: cannot create the output directory: "
                          f"{exc.strerror or exc}") from None
    check_writable(out / "summary.json", OutputError)


def run_suite(runs: Sequence[Run], *, out_dir: str | Path, cache_dir: str | Path | None = None,
              jobs: int = 1, on_result: Callable[[RunResult], None] | None = None,
              progress: bool = False, report: bool = False, executor: str = "local",
              scheduler: str | None = None) -> SuiteResult:
    """Run ``runs`` and return their results in the same order.

    Parameters
    ----------
    runs : sequence of Run
    out_dir : path
        Per-run outputs under ``out_dir/<run_id>/``.
    cache_dir : path, optional
        The cache (default ``out_dir/cache``).
    jobs : int
        Worker processes; 1 runs in this process.
    on_result : callable, optional
        Called with each result in the input order as soon as it and all before it are done
        (the report lines).
    progress : bool
        Each simulation's progress on stderr.
    report : bool
        Each result carries its report content (figures and numbers, cached):
        :func:`bench.report.write.write_report` writes the pages.
    executor : {'local', 'dask'}
        A local process pool (``jobs`` processes; 1: this process) or dask.distributed (a
        LocalCluster of ``jobs`` workers on 127.0.0.1, or ``scheduler``): the same results in
        the same order either way.
    scheduler : str, optional
        A dask scheduler address (``tcp://host:8786``).

    Raises
    ------
    BenchError
        A scenario the bench cannot run (a monitor fault on a channel the model lacks, an
        identification that fails): the first one in the input order.
    """
    if int(jobs) != jobs or jobs < 1:
        raise BenchError(f"jobs must be a positive integer; got {jobs!r}")
    out = Path(out_dir)
    cache = Path(cache_dir) if cache_dir is not None else out / DEFAULT_CACHE
    check_unique(runs)
    check_plants(runs)
    prepare_out(out)
    t0 = time.perf_counter()
    results: list[RunResult | None] = [None] * len(runs)
    shown = 0

    def deliver() -> None:
        nonlocal shown
        while shown < len(results) and results[shown] is not None:
            if on_result is not None:
                on_result(results[shown])  # type: ignore[arg-type]
            shown += 1

    if executor != "local" or scheduler is not None:
        from ..distributed import preflight

        preflight(executor, scheduler, jobs)
    if executor == "dask":
        _run_on_dask(runs, out, cache, jobs, scheduler, progress, report, results, deliver)
    elif jobs == 1 or len(runs) <= 1:
        worker = Worker(out, cache, progress=progress, report=report)
        try:
            for i, r in enumerate(runs):
                results[i] = worker.execute(r)
                deliver()
        finally:
            worker.close()
    else:
        pool = ProcessPoolExecutor(max_workers=min(jobs, len(runs)), initializer=_init_worker,
                                   initargs=(str(out), str(cache), progress, report))
        try:
            futures = [pool.submit(_execute_in_worker, str(r.source), _index_in_file(r))
                       for r in runs]
            for i, f in enumerate(futures):
                results[i] = f.result()  # the first error in input order propagates
                deliver()
        except BaseException:
            # the suite has failed: the runs still queued would only write outputs
            pool.shutdown(wait=True, cancel_futures=True)
            raise
        pool.shutdown(wait=True)
    done = [r for r in results if r is not None]
    suite = SuiteResult(runs=tuple(done), elapsed=time.perf_counter() - t0)
    _write_json(out / "summary.json", suite.to_json_dict())
    sys.stdout.flush()
    return suite


# ------------------------------------------------------- baseline: {data: FILE}
def _recording(run: Run) -> _LazyData:
    """The recording of ``baseline: {data: FILE}`` as the baseline's fault-free data.

    Its key is the SHA-256 of the file's bytes and how it is read (``rename``, ``time_column``,
    ``sample_time``, the channels the ``identify`` section needs, the scenario's sample time),
    so an edited recording makes a new model and new measurements.  The file is parsed only
    when asked for (a warm run whose model and measurement are cached only hashes it); then its
    sample time must be the scenario's, and a recording without a ``time`` channel gets one
    (``k * sample_time``).  Errors name ``baseline.data``.
    """
    from ..fmi import sha256

    b = run.baseline
    assert b is not None and b.data is not None
    path = run.source.parent / b.data
    try:
        content = sha256(path)
    except OSError as exc:
        raise run.error(f"cannot read the recording {str(path)!r}: {exc.strerror or exc}",
                        "baseline.data") from None
    need = list(dict.fromkeys(run.identify.output_names + run.identify.input_names))
    how = {"rename": dict(b.rename or {}), "time_column": b.time_column,
           "sample_time": b.sample_time, "channels": need}
    key = digest({"what": "recording", "sha256": content, "read": how,
                  "scenario_sample_time": run.scenario.sample_time, "version": __version__})
    return _LazyData(key=key, present=False, load=lambda: (_read_recording(run, path, need),
                                                           False))


def _read_recording(run: Run, path: Path, need: list[str]) -> Dataset:
    """The recording read and checked against the scenario (see :func:`_recording`)."""
    import numpy as np

    from .._cmdutil import SAMPLE_TIME_RTOL, check_time_steps
    from ..dataset import read_recording

    b = run.baseline
    assert b is not None

    def fail(message: str) -> ScenarioError:
        return run.error(message, "baseline.data")

    try:
        ds = read_recording(path, rename=dict(b.rename or {}), time_column=b.time_column,
                            sample_time=b.sample_time, channels=need)
    except OutputError as exc:  # RecordingError included
        raise fail(str(exc)) from None
    missing = [c for c in need if c not in ds.channels]
    if missing:
        raise fail(f"{path}: no channel(s) {missing} that the 'identify' section names; "
                   f"channels: {', '.join(ds.channels)} (baseline.rename maps a recording's "
                   "names: {OLD: NEW})")
    if ds.n_samples < 2:
        raise fail(f"{path}: {ds.n_samples} sample(s); nothing to identify")
    dt = check_time_steps(ds, path, fail)  # type: ignore[arg-type]
    recorded = ds.metadata.get("sample_time")
    if isinstance(recorded, (int, float)) and recorded > 0:
        dt = float(recorded)
    h = run.scenario.sample_time
    if dt is None or abs(dt - h) > SAMPLE_TIME_RTOL * h:
        found = "no recorded sample time" if dt is None else f"sample time {dt:.7g} s"
        raise fail(f"{path}: {found}, but this scenario's sample_time is {h:g} s (a model "
                   "predicts at its own sample time; baseline.sample_time resamples an MDF "
                   "recording)")
    if "time" not in ds.channels:
        ds = Dataset(channels=("time",) + ds.channels,
                     data=np.column_stack([np.arange(ds.n_samples) * dt, ds.data]),
                     metadata=ds.metadata)
    return ds
