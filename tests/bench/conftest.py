"""Fixtures of the bench tests: the two FMUs and one open bench shared by the whole session.

Sharing one :class:`bench.cosim.Bench` across tests is itself part of the contract under test:
instances are created once and reset between runs.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

from bench.cosim import Bench
from bench.scenario import Scenario, parse_scenario


@pytest.fixture(scope="session")
def fmu_paths() -> tuple[Path, Path]:
    import fmus

    return fmus.ensure_fmu("engine"), fmus.ensure_fmu("ecu")


@pytest.fixture(scope="session")
def bench(fmu_paths: tuple[Path, Path]) -> Iterator[Bench]:
    with Bench(*fmu_paths) as b:
        yield b


@pytest.fixture
def scenario() -> Callable[..., Scenario]:
    """``scenario(yaml_body, **top_level)``: a noise-free scenario from a YAML snippet."""

    def make(body: str, *, name: str = "t", duration: float = 40.0, noise: bool = False,
             seed: int = 1) -> Scenario:
        head = (f"name: {name}\nseed: {seed}\nduration: {duration}\n"
                f"noise: {'true' if noise else 'false'}\n")
        return parse_scenario(head + body, "<test>")

    return make
