"""A script of ``benchmarks/`` loaded as a module, for the tests of its helpers and its ``main``.

The scripts are not a package; each is loaded from its file under its own name, registered in
``sys.modules`` while in use (a dataclass looks its module up by name as it is built) and
removed again, so that no test leaves another's copy behind.
"""

from __future__ import annotations

import contextlib
import importlib.util
import sys
from collections.abc import Iterator
from pathlib import Path
from types import ModuleType

BENCHMARKS = Path(__file__).resolve().parents[2] / "benchmarks"


@contextlib.contextmanager
def benchmark_module(stem: str) -> Iterator[ModuleType]:
    """``benchmarks/<stem>.py`` as a module named ``stem`` for the duration of the block."""
    spec = importlib.util.spec_from_file_location(stem, BENCHMARKS / f"{stem}.py")
    if spec is None or spec.loader is None:
        raise FileNotFoundError(BENCHMARKS / f"{stem}.py")
    module = importlib.util.module_from_spec(spec)
    previous = sys.modules.get(stem)
    sys.modules[stem] = module
    try:
        spec.loader.exec_module(module)
        yield module
    finally:
        if previous is None:
            sys.modules.pop(stem, None)
        else:
            sys.modules[stem] = previous
