"""The virtual test bench: co-simulation of the engine and ECU FMUs, fault
injection, scenarios, the CLI and reports."""

from __future__ import annotations

from .errors import BenchError, BenchWarning, FmiStatusError, OutputError, ScenarioError

__version__ = "0.1.0"

from .cosim import CHANNELS, Bench, simulate  # noqa: E402  (cosim reads __version__)
from .dataset import Dataset, read_dataset  # noqa: E402
from .scenario import Scenario, default_scenario, load_scenario, parse_scenario  # noqa: E402

__all__ = ["BenchError", "BenchWarning", "FmiStatusError", "OutputError", "ScenarioError",
           "__version__", "Bench", "simulate", "CHANNELS", "Dataset", "read_dataset", "Scenario",
           "load_scenario", "parse_scenario", "default_scenario"]
