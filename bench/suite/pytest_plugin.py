"""The scenario suite as a pytest suite: scenario files collected as test items.

Registered through the ``pytest11`` entry point ``enginebench``, the way Tavern collects YAML
tests: installing the package (``pip install -e .``) makes it active and ``-p no:enginebench``
turns it off; a checkout that is not installed loads it with ``-p bench.suite.pytest_plugin``
(not both: pytest refuses a plugin registered under two names)::

    pytest scenarios/                       # every scenario file under scenarios/
    pytest scenarios/bench/clog_midrun.yaml # one file
    pytest --scenarios scenarios/ -m ci     # the scenarios tagged ci
    pytest tests/ --scenarios scenarios/    # the unit tests and the scenarios

What is collected
    A ``*.yaml`` / ``*.yml`` file becomes a scenario only when asked for: named on the command
    line (``pytest scenarios/bench/clog_midrun.yaml``), under a directory named on the command line
    (``pytest scenarios/``), or under a path given with ``--scenarios PATH`` (repeatable).
    ``--scenarios`` adds its paths to those named; with none named it replaces the default
    ``testpaths`` (``pytest --scenarios scenarios/`` runs the scenarios only).  The unit-test
    tree (the ``testpaths`` directories, ``tests/``) never yields scenarios through a directory
    named on the command line, so ``pytest``, ``pytest tests/`` and ``pytest tests/bench/`` run
    exactly the unit tests even when YAML fixtures lie among them; a scenario there is run by
    naming its file or with ``--scenarios``.  The collection hook returns at the first look at
    a file's suffix, so the unit tests are not slowed.  ``pytest .`` names the whole
    repository, so it runs every scenario outside ``tests/`` too (``scenarios/``,
    ``bench/suites/``).

    Every YAML file found so is a scenario, as for ``enginebench run`` on the same directory:
    the two commands run the same set.  A file that is not one (a fragment used only through
    ``extends:``, with no ``name:``) is a collection error naming it, as it is an error for
    ``enginebench run``; keep fragments in a directory of their own, or pass ``--ignore``.
    (Skipping name-less files was rejected: a scenario whose ``name:`` was forgotten would
    vanish from the suite without a word.)

Items
    One item per run, that is per sweep point, named as in ``enginebench run``'s report
    (``clog``, ``clog[gamma=0.9]``), so ``-k`` and node ids (``file.yaml::clog[gamma=0.9]``)
    work.  Each of the scenario's ``tags`` becomes a marker, registered as it is collected (so
    ``--strict-markers`` accepts it): ``-m ci`` selects as ``--tags ci`` does.  A tag that would
    change how pytest runs the item (``skip``, ``xfail``, ...) or that pytest cannot make a
    marker of (a leading ``_``) is a collection error.

Failures and errors
    A failed item shows every failed check, measured against expected, then the run's report
    line, and no Python traceback; the short summary (``-ra``) carries the first failed check.
    An error the bench reports on one line (a baseline that cannot be identified) fails the item
    with that line.  A scenario file that does not load (``ScenarioError``: malformed YAML, an
    unknown key, a bad sweep, an expectation the scenario cannot have) is a collection error
    with its one ``file:line: field '...': ...`` message.  Duplicate scenario names among the
    selected items, an unwritable output directory and a bad ``$ENGINEBENCH_THREADS`` stop the
    session before anything runs, as they stop ``enginebench run``.

Outputs and cache
    The same as ``enginebench run --out DIR``: ``--scenario-out DIR`` (default
    ``enginebench-out``, relative to the current directory) gets ``DIR/<run_id>/`` per run,
    ``DIR/summary.json`` for the session and the content-addressed cache in ``DIR/cache``, so
    either command reuses what the other computed.  One :class:`~bench.suite.runner.Worker` per
    pytest session (one pair of FMU instances, reused by every item) is opened at the first
    scenario item and closed when the session ends; BLAS pools are limited as on the command
    line (``$ENGINEBENCH_THREADS``, else 1) while an item runs.

The plugin is a front end beside the command line and takes the CLI's defaults from it (the
output directory, the thread rule), so the two cannot drift.  Loading it imports the ``bench``
package (which this project's ``filterwarnings`` imports anyway) and nothing of the suite until
a scenario file is collected.
"""

from __future__ import annotations

import glob
import os
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest

__all__ = ["ScenarioFile", "ScenarioItem", "ScenarioFailure"]

_SUFFIXES = (".yaml", ".yml")
#: pytest's markers that change how an item runs: as tags they would silently skip or xfail it.
_RESERVED_MARKERS = frozenset({"skip", "skipif", "xfail", "parametrize", "usefixtures",
                               "filterwarnings", "tryfirst", "trylast"})


@dataclass(slots=True, kw_only=True)
class _State:
    """The plugin's per-session state (in ``config.stash``).

    ``always`` holds the files named and the ``--scenarios`` paths: every YAML file in them is
    collected; ``named_dirs`` the directories named on the command line: their YAML files are
    collected outside ``test_dirs`` (the ``testpaths`` directories).
    """

    always: tuple[Path, ...]
    named_dirs: tuple[Path, ...]
    test_dirs: tuple[Path, ...]
    out_dir: Path
    worker: Any = None
    results: list = field(default_factory=list)
    started: float | None = None
    tags: set[str] = field(default_factory=set)

    def wants(self, path: Path) -> bool:
        """Whether the YAML file at ``path`` (absolute) is to be collected as a scenario."""
        if _under(path, self.always):
            return True
        return _under(path, self.named_dirs) and not _under(path, self.test_dirs)


def _under(path: Path, roots: tuple[Path, ...]) -> bool:
    return any(path == r or r in path.parents for r in roots)


_STATE = pytest.StashKey[_State]()


class ScenarioFailure(Exception):
    """A scenario ran and at least one of its ``expect:`` checks failed."""

    def __init__(self, result: Any) -> None:
        super().__init__(result.name)
        self.result = result

    def report(self) -> str:
        """Every failed check (measured vs expected), then the run's report line."""
        r = self.result
        lines = [c.message for c in r.failures]
        lines.append(f"{len(r.failures)} of {len(r.checks)} check(s) failed; {r.line()}")
        if r.outputs.get("summary"):
            lines.append(f"outputs in {Path(r.outputs['summary']).parent}/")
        return "\n".join(lines)


# ---------------------------------------------------------------- options, configuration
def pytest_addoption(parser: pytest.Parser) -> None:
    group = parser.getgroup("enginebench", "enginebench scenario suite")
    group.addoption("--scenarios", action="append", default=[], metavar="PATH",
                    dest="enginebench_scenarios",
                    help="collect the scenario files (*.yaml) under PATH as tests (repeatable); "
                         "with no other path named, only these are collected")
    group.addoption("--scenario-out", default=None, metavar="DIR", dest="enginebench_out",
                    help="outputs and cache of the scenario items, as `enginebench run --out` "
                         "(default enginebench-out)")


def pytest_configure(config: pytest.Config) -> None:
    invocation = config.invocation_params.dir
    extra = list(config.getoption("enginebench_scenarios") or ())
    named = config.args_source == pytest.Config.ArgsSource.ARGS \
        and not config.getoption("pyargs")
    paths = [_arg_path(a, invocation) for a in config.args] if named else []
    if extra:
        # --scenarios names paths too: added to those named, or instead of testpaths.
        config.args = [*config.args, *extra] if named else extra
        config.args_source = pytest.Config.ArgsSource.ARGS
    test_dirs = [Path(os.path.abspath(g)) for t in config.getini("testpaths")
                 for g in glob.glob(os.path.join(config.rootpath, t), recursive=True)
                 if os.path.isdir(g)]
    from ..cmd_run import DEFAULT_OUT

    out = config.getoption("enginebench_out")
    config.stash[_STATE] = _State(
        always=(*(p for p in paths if p.suffix in _SUFFIXES),
                *(_arg_path(a, invocation) for a in extra)),
        named_dirs=tuple(p for p in paths if p.suffix not in _SUFFIXES),
        test_dirs=tuple(test_dirs),
        out_dir=invocation / (out if out is not None else DEFAULT_OUT))


def _arg_path(arg: str, invocation: Path) -> Path:
    """The path part of a command-line argument (``file.yaml::name`` -> ``file.yaml``)."""
    return Path(os.path.abspath(invocation / arg.split("::", 1)[0]))


def pytest_report_header(config: pytest.Config) -> str | None:
    state = config.stash.get(_STATE, None)
    if state is None or not (state.always or state.named_dirs):
        return None
    return f"enginebench: scenarios from the named paths; outputs and cache in {state.out_dir}"


# ---------------------------------------------------------------------------- collection
def pytest_collect_file(file_path: Path, parent: pytest.Collector) -> ScenarioFile | None:
    if file_path.suffix not in _SUFFIXES:  # the unit tests' files stop here
        return None
    state = parent.config.stash.get(_STATE, None)
    if state is None or not state.wants(Path(os.path.abspath(file_path))):
        return None
    return ScenarioFile.from_parent(parent, path=file_path)


class ScenarioFile(pytest.File):
    """A scenario file: one item per run (per sweep point)."""

    def collect(self) -> Iterator[ScenarioItem]:
        from .checks import check_applicable
        from .load import load_runs

        # paths as given on the command line, so messages read as enginebench run's
        runs = load_runs(_shown_path(self.path, self.config.invocation_params.dir))
        state = self.config.stash[_STATE]
        for run in runs:  # every input error before any item exists
            check_applicable(run)
            for tag in run.tags:
                if tag in _RESERVED_MARKERS or tag.startswith("_"):
                    why = ("is a pytest marker that changes how a test runs"
                           if tag in _RESERVED_MARKERS else "cannot be a pytest marker (a "
                                                            "leading '_')")
                    raise run.error(f"tag {tag!r} {why}; rename it", "tags")
        for run in runs:
            item = ScenarioItem.from_parent(self, name=run.name, run=run)
            for tag in run.tags:
                if tag not in state.tags:
                    state.tags.add(tag)
                    self.config.addinivalue_line("markers", f"{tag}: scenario tag (enginebench)")
                item.add_marker(tag)
            yield item

    def repr_failure(self, excinfo: pytest.ExceptionInfo[BaseException]) -> Any:
        from ..errors import BenchError

        if isinstance(excinfo.value, BenchError):
            return _one_line(excinfo.value)
        return super().repr_failure(excinfo)


def _shown_path(path: Path, invocation: Path) -> Path:
    return Path(os.path.relpath(path, invocation)) if path.is_relative_to(invocation) else path


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split())


class ScenarioItem(pytest.Item):
    """One run of a scenario file: simulate, identify the baseline, monitor, check."""

    def __init__(self, *, run: Any, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.run = run

    def runtest(self) -> None:
        state = self.config.stash[_STATE]
        if state.worker is None:
            from .runner import DEFAULT_CACHE, Worker

            state.worker = Worker(state.out_dir, state.out_dir / DEFAULT_CACHE)
            state.started = time.perf_counter()
        with _blas_limit():
            result = state.worker.execute(self.run)
        state.results.append(result)
        self.user_properties.append(("scenario", result.line()))
        if not result.passed:
            raise ScenarioFailure(result)

    def repr_failure(self, excinfo: pytest.ExceptionInfo[BaseException],
                     style: Any = None) -> Any:
        from fmus import FmuBuildError

        from ..errors import BenchError

        if isinstance(excinfo.value, ScenarioFailure):
            return excinfo.value.report()
        if isinstance(excinfo.value, (BenchError, FmuBuildError)):
            return f"{type(excinfo.value).__name__}: {_one_line(excinfo.value)}"
        return super().repr_failure(excinfo, style)  # a bug: the traceback helps

    def reportinfo(self) -> tuple[Path, int | None, str]:
        where = self.run.lines.get("name")
        line = where[1] - 1 if where is not None and Path(where[0]) == self.run.source else None
        return self.path, line, f"scenario {self.name}"


@contextmanager
def _blas_limit() -> Iterator[None]:
    """BLAS / OpenMP pools limited as ``enginebench`` limits them (:mod:`bench.threads`)."""
    from ..threads import thread_count, thread_limit

    with thread_limit(thread_count()):
        yield


# ----------------------------------------------------------------------- the session
def pytest_collection_finish(session: pytest.Session) -> None:
    items = [i for i in session.items if isinstance(i, ScenarioItem)]
    if not items or session.config.option.collectonly:
        return
    from ..dataset import check_writable
    from ..threads import thread_count
    from ..errors import BenchError, OutputError

    try:
        thread_count()  # a bad $ENGINEBENCH_THREADS: once, not on every item
    except BenchError as exc:
        raise pytest.UsageError(_one_line(exc)) from None
    seen: dict[str, str] = {}
    for item in items:
        other = seen.setdefault(item.run.run_id, str(item.run.source))
        if other != str(item.run.source):
            raise pytest.UsageError(f"two scenarios have the same name {item.run.run_id!r} "
                                    f"({other}, {item.run.source}): their outputs would "
                                    "collide; give each its own name")
    out = session.config.stash[_STATE].out_dir
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise pytest.UsageError(f"--scenario-out: {out}: cannot create the output directory: "
                                f"{exc.strerror or exc}") from None
    try:
        check_writable(out / "summary.json", OutputError)
    except OutputError as exc:
        raise pytest.UsageError(f"--scenario-out: {_one_line(exc)}") from None


def pytest_sessionfinish(session: pytest.Session) -> None:
    state = session.config.stash.get(_STATE, None)
    if state is None or state.worker is None:
        return
    worker, state.worker = state.worker, None
    worker.close()
    # an xdist worker holds only its share of the results: no partial summary
    if state.results and not hasattr(session.config, "workerinput"):
        from .runner import SuiteResult, _write_json

        suite = SuiteResult(runs=tuple(state.results),
                            elapsed=time.perf_counter() - (state.started or 0.0))
        _write_json(state.out_dir / "summary.json", suite.to_json_dict())
