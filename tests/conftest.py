"""Suite-wide test settings.

BLAS threads: the CI machine (and a developer's) has 2 cores; OpenBLAS's
default thread pool oversubscribes them when pytest runs the many small
matrix products of the identification and monitoring code, which made the
identification tests about 7x slower.  numpy is already imported when this
file loads (pytest resolves the package warning classes named in
``filterwarnings`` first), so environment variables would come too late;
threadpoolctl limits the running pools instead, for the whole session.

Slow tests: the default ``pytest`` is the fast suite; tests marked ``slow``
(more than about 5 s each on the 2-core machine: the paper-sized datasets,
the ten-seed truth recoveries, the large Monte Carlo runs) are deselected
unless ``--runslow`` is given (``pytest --runslow`` runs everything) or a
``-m`` expression selects by marker (``pytest -m slow`` runs only them).

Shared test systems: ``tests/support/systems.py`` (the truth systems of the
identification oracles, the linear Gaussian models and Monte Carlo of the
monitoring oracles) is imported as ``systems`` from every test directory; with
``--import-mode=importlib`` nothing puts it on ``sys.path``, so this file does,
once.  Its folder, not ``tests/`` itself: ``tests/identification`` and the like
on ``sys.path`` would shadow the real packages as namespace packages.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest
from threadpoolctl import threadpool_limits

_BLAS_LIMIT = threadpool_limits(limits=1)

_SUPPORT = str(Path(__file__).resolve().parent / "support")
if _SUPPORT not in sys.path:
    sys.path.insert(0, _SUPPORT)


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption("--runslow", action="store_true", default=False,
                     help="also run the tests marked slow (deselected by default)")


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    if config.getoption("--runslow") or config.getoption("markexpr"):
        return
    slow = [item for item in items if item.get_closest_marker("slow") is not None]
    if slow:
        config.hook.pytest_deselected(items=slow)
        items[:] = [item for item in items if item.get_closest_marker("slow") is None]
