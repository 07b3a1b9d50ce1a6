"""A content-addressed cache of the suite's datasets, models and measurements.

Every entry's name is the SHA-256 of what produced it: for a dataset, the simulation fields of
its scenario (not its name, its text or its test sections), the two FMUs' SHA-256 and the package
version; for a model, the dataset's key and the identification options; for a measurement, the
keys of the data, the model and the NoFault data and the monitor options.  A rerun finds them, an
interrupted run resumes where it stopped, and a change to anything that matters makes a new key.

Writes are atomic (a temporary file in the entry's directory, then ``os.replace``), so two runs
sharing a cache never see half an entry: both may compute the same entry, and the last rename
wins with identical content.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from .. import __version__
from ..dataset import Dataset, atomic_write
from ..scenario import Scenario

__all__ = ["Cache", "simulation_fields", "digest"]


def digest(payload: Any) -> str:
    """SHA-256 of the canonical JSON of ``payload`` (sorted keys, no whitespace)."""
    text = json.dumps(payload, sort_keys=True, separators=(",", ":"), default=_plain)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def _plain(obj: Any) -> Any:
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        out = {f.name: getattr(obj, f.name) for f in dataclasses.fields(obj)}
        kind = getattr(type(obj), "kind", None)
        if isinstance(kind, str):
            out["kind"] = kind
        return out
    if isinstance(obj, (tuple, set, frozenset)):
        return list(obj)
    if isinstance(obj, Path):
        return str(obj)
    if hasattr(obj, "items"):
        return dict(obj.items())
    raise TypeError(f"cannot key {type(obj).__name__}")


def simulation_fields(scenario: Scenario) -> dict[str, Any]:
    """What a scenario's data depend on (everything but its name, text and test sections)."""
    return {"seed": scenario.seed, "sample_time": scenario.sample_time,
            "samples": scenario.samples, "profile": scenario.profile, "ecu": scenario.ecu,
            "engine": scenario.engine, "faults": scenario.faults,
            "injection": scenario.injection, "noise": scenario.noise}


#: Part of every cached model's key: raise it when what a model file holds changes (2: the
#: delay tests in ``info``), so that a cache made by an earlier version identifies afresh.
MODEL_FORMAT = 2


class Cache:
    """Datasets, models and measurements under ``root`` (``datasets/``, ``models/``,
    ``results/``), each named by its key.

    Parameters
    ----------
    root : Path
        Created on the first write.
    fmu_sha256 : mapping of str to str
        The two FMUs' digests (part of every dataset key).
    """

    def __init__(self, root: str | Path, fmu_sha256: dict[str, str]) -> None:
        self.root = Path(root)
        self.fmu_sha256 = dict(fmu_sha256)

    # ------------------------------------------------------------------ keys
    def dataset_key(self, scenario: Scenario) -> str:
        return digest({"what": "dataset", "simulation": simulation_fields(scenario),
                       "fmu": self.fmu_sha256, "version": __version__})

    def model_key(self, data_key: str, identify: Any) -> str:
        return digest({"what": "model", "data": data_key, "identify": identify,
                       "version": __version__, "format": MODEL_FORMAT})

    # --------------------------------------------------------------- entries
    def _path(self, kind: str, key: str, suffix: str) -> Path:
        return self.root / kind / f"{key}{suffix}"

    def has(self, kind: str, key: str) -> bool:
        """Whether an entry of ``kind`` (``datasets``, ``models``, ``results``) is stored."""
        suffix = {"datasets": ".npz", "models": ".json", "results": ".json",
                  "reports": ".json"}[kind]
        return self._path(kind, key, suffix).is_file()

    def dataset(self, key: str, make: Callable[[], Dataset]) -> tuple[Dataset, bool]:
        """The dataset under ``key``, made and stored when absent; and whether it was there."""
        p = self._path("datasets", key, ".npz")
        if p.is_file():
            try:
                with np.load(p, allow_pickle=False) as z:
                    ds = Dataset(channels=tuple(str(c) for c in z["channels"]),
                                 data=z["data"], metadata=json.loads(str(z["metadata"])))
                return ds, True
            except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile):
                pass  # a damaged entry (written by something else): make it again
        ds = make()

        def write(tmp: str) -> None:
            with open(tmp, "wb") as fh:
                np.savez(fh, data=ds.data, channels=np.array(ds.channels),
                         metadata=np.array(json.dumps(dict(ds.metadata), sort_keys=True)))

        atomic_write(p, write, what="the cache", make_parent=True)
        return ds, False

    def model(self, key: str, make: Callable[[], Any]) -> tuple[Any, bool]:
        """The innovations model under ``key``, identified and stored when absent."""
        from identification import IdentificationError, InnovationsModel

        p = self._path("models", key, ".json")
        if p.is_file():
            try:
                return InnovationsModel.load(p), True
            except IdentificationError:
                pass
        model = make()
        atomic_write(p, lambda tmp: model.save(tmp), what="the cache", make_parent=True)
        return model, False

    def result(self, key: str, make: Callable[[], dict], *, kind: str = "results"
               ) -> tuple[dict, bool]:
        """A JSON entry under ``key`` (a measurement; ``kind="reports"``: a report's content),
        computed and stored when absent."""
        p = self._path(kind, key, ".json")
        if p.is_file():
            try:
                return json.loads(p.read_text(encoding="utf-8")), True
            except (OSError, ValueError):
                pass
        text = json.dumps(make(), sort_keys=True, allow_nan=False)
        atomic_write(p, lambda tmp: Path(tmp).write_text(text, encoding="utf-8"),
                     what="the cache", make_parent=True)
        return json.loads(text), False  # as a later run reads it (tuples become lists)
