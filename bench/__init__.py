"""The virtual test bench: co-simulation of the engine and ECU FMUs, fault
injection, scenarios, the CLI and reports."""

from __future__ import annotations

from .errors import BenchError, BenchWarning, FmiStatusError, OutputError, ScenarioError

__version__ = "0.1.0"

__all__ = ["BenchError", "BenchWarning", "FmiStatusError", "OutputError", "ScenarioError",
           "__version__"]
