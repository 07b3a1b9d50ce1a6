"""The engine and ECU FMUs (FMI 2.0 co-simulation, C) and their build.

``fmus`` knows nothing of the bench: it only builds and locates the two FMUs whose variables
are specified in ``fmus/INTERFACE.md``. The names below are loaded lazily from
:mod:`fmus.build` so that ``python -m fmus.build`` runs the module only once.

>>> from fmus import ensure_fmu
>>> ensure_fmu("engine").suffix
'.fmu'
"""

from __future__ import annotations

from typing import Any

__all__ = ["FMU_NAMES", "FmuBuildError", "ensure_fmu", "fmu_output_dir", "sha256_of"]


def __getattr__(name: str) -> Any:
    if name in __all__:
        from fmus import build

        return getattr(build, name)
    raise AttributeError(f"module 'fmus' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(__all__)
