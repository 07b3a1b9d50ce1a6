"""Validating detection times against the chi-square theory (issue #10, parts 3-5).

:func:`validate` runs the seeded Monte Carlo of one scenario over sensor-noise seeds (the
excitation fixed, :func:`replication_noise_seed`) on its plant (:mod:`bench.validate._plant`:
the engine, the baseline model as a surrogate, or a user's engine FMU checked by
:func:`check_engine_fmu`) and compares ``W_U`` with ``chi2(d)`` / ``ncx2(d, N delta_s)``, the
false-alarm rate with alpha and the detection times with eq. 20; :func:`run_replications`
runs the replications here, on a process pool or on dask.distributed.
"""

from ._executors import EXECUTORS, run_replications
from ._plant import (ENGINE_INPUTS, ENGINE_OUTPUTS, ENGINE_PARAMETERS, SURROGATE_BACKENDS,
                     EnginePlant, Plant, SurrogatePlant, check_engine_fmu, surrogate_simulator)
from ._replicate import Job, replicate, replication_noise_seed
from ._validate import ValidationResult, validate

__all__ = ["EXECUTORS", "ENGINE_INPUTS", "ENGINE_OUTPUTS", "ENGINE_PARAMETERS", "EnginePlant",
           "Job", "Plant", "SURROGATE_BACKENDS", "SurrogatePlant", "ValidationResult", "check_engine_fmu",
           "replicate", "replication_noise_seed", "run_replications", "surrogate_simulator",
           "validate"]
