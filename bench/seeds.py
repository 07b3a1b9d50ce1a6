"""Independent random streams of one scenario, all derived from its single integer seed.

Every excitation input and the FMU's sensor noise get their own stream from
``numpy.random.SeedSequence(seed).spawn(...)`` (fmus/MODEL.md §4.4: "separate seeds per input, and a
separate seed for sensor noise"), so changing one input's design never shifts another's sequence.
The order of :data:`STREAMS` is part of the data format: append new streams, never reorder.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["STREAMS", "Seeds", "derive_seeds"]

#: Names of the spawned child sequences, in spawn order.
STREAMS: tuple[str, ...] = ("TPS", "SA_offset", "fuel_multiplier", "VIgnition", "rpm_setpoint",
                            "block_order", "noise")


@dataclass(frozen=True, slots=True)
class Seeds:
    """The spawned seed sequences of one scenario seed.

    Attributes
    ----------
    seed : int
        The scenario seed.
    children : tuple of numpy.random.SeedSequence
        One per entry of :data:`STREAMS`.
    """

    seed: int
    children: tuple[np.random.SeedSequence, ...]

    def generator(self, stream: str) -> np.random.Generator:
        """A fresh generator for ``stream`` (same stream, same numbers on every call)."""
        return np.random.default_rng(self.children[STREAMS.index(stream)])

    @property
    def noise_seed(self) -> int:
        """The engine FMU's ``seed`` parameter: a non-negative int32 from the noise stream."""
        return int(self.children[STREAMS.index("noise")].generate_state(1, np.uint32)[0] >> 1)


def derive_seeds(seed: int) -> Seeds:
    """Spawn the streams of :data:`STREAMS` from ``seed``.

    Parameters
    ----------
    seed : int
        Non-negative scenario seed.

    Returns
    -------
    Seeds
    """
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be a non-negative int; got {seed!r}")
    return Seeds(int(seed), tuple(np.random.SeedSequence(int(seed)).spawn(len(STREAMS))))
