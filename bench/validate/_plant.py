"""The plants a scenario can run on (``plant:``): the engine, the baseline model, a user's FMU.

A plant makes a scenario's data for a given sensor-noise seed, the excitation being the
scenario's own (:func:`bench.seeds.derive_seeds`): :class:`EnginePlant` co-simulates the engine
FMU (the built-in one or a user's, checked by :func:`check_engine_fmu`) with the ECU;
:class:`SurrogatePlant` simulates the baseline model itself (innovations drawn from ``N(0, R)``)
driven by the inputs recorded in the baseline's engine run, so that the model is the truth and
the linear-Gaussian theory of the monitor (eqs. 11-20) holds exactly.

The surrogate goes through :func:`surrogate_simulator`, the one place that turns a model into
a simulator: the model's own :meth:`identification.InnovationsModel.simulate` (``model``, the
default: exact and the fastest) or the model as an FMU from ``bench.export.build_model_fmu``
(``fmu``), co-simulated like any FMU.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from ..dataset import Dataset
from ..errors import BenchError
from ..faults import MONITORED_AS
from ..scenario import Scenario

__all__ = ["Plant", "EnginePlant", "SurrogatePlant", "check_engine_fmu", "surrogate_simulator",
           "SURROGATE_BACKENDS",
           "ENGINE_INPUTS", "ENGINE_OUTPUTS", "ENGINE_PARAMETERS"]

#: The engine interface the bench drives (fmus/INTERFACE.md).
ENGINE_INPUTS: tuple[str, ...] = ("TPS", "rpm_setpoint", "VIgnition", "fpw", "SA")
ENGINE_OUTPUTS: tuple[str, ...] = ("maf", "rpm", "map", "afr", "Tcool", "torque", "Texh",
                                   "afr_true", "injector_gain_active", "afr_sensor_bias_active")
#: Parameters the bench sets on every run (the scenario's optional engine settings are checked
#: when given).
ENGINE_PARAMETERS: tuple[str, ...] = ("seed", "noise_enable", "rpm_start", "internal_step",
                                      "afr_sensor_bias", "bias_onset", "bias_ramp",
                                      "bias_duration", "injector_gain", "clog_onset",
                                      "clog_ramp", "clog_duration")


class Plant(Protocol):
    """Makes a scenario's data for one sensor-noise seed (the excitation is the scenario's)."""

    def run(self, scenario: Scenario, *, noise_seed: int) -> Dataset:
        """The scenario's dataset with sensor-noise seed ``noise_seed``."""
        ...


def check_engine_fmu(path: str | Path, mapping: Mapping[str, str] | None = None) -> None:
    """Check that ``path`` is an FMI 2.0 co-simulation FMU with the engine interface.

    Parameters
    ----------
    path : path
        The ``.fmu`` file.
    mapping : mapping of str to str, optional
        ``{interface name: FMU variable name}``.

    Raises
    ------
    BenchError
        One line naming the file and what is missing or wrong (not an FMU, not FMI 2.0, no
        co-simulation, each missing variable with the name it was looked up by).
    """
    from fmpy import read_model_description

    path, mapping = Path(path), dict(mapping or {})
    if not path.is_file():
        raise BenchError(f"{path}: no such FMU")
    version = _fmi_version(path)
    if version is not None and version != "2.0":
        raise BenchError(f"{path}: FMI {version}; the bench drives FMI 2.0 co-simulation FMUs")
    try:
        md = read_model_description(str(path), validate=False)
    except Exception as exc:  # fmpy raises bare Exceptions for a bad archive or XML
        raise BenchError(f"{path}: not an FMU ({type(exc).__name__}: {exc})") from None
    if md.fmiVersion != "2.0":
        raise BenchError(f"{path}: FMI {md.fmiVersion}; the bench drives FMI 2.0 co-simulation "
                         "FMUs")
    if md.coSimulation is None:
        raise BenchError(f"{path}: a model-exchange FMU; the bench needs co-simulation")
    unknown = sorted(k for k in mapping if k not in ENGINE_INPUTS + ENGINE_OUTPUTS
                     + ENGINE_PARAMETERS + ("p_amb", "T_amb", "deadtime_scale", "wallwet_X",
                                            "wallwet_tau", "Tcool_start", "A_iac", "eta_scale",
                                            "afr_noise_std", "map_noise_std", "maf_noise_rel",
                                            "texh_noise_std"))
    if unknown:
        raise BenchError(f"{path}: plant.map names {unknown}, not in the engine interface "
                         "(fmus/INTERFACE.md)")
    have = {v.name: v for v in md.modelVariables}
    missing, wrong = [], []
    for names, causality in ((ENGINE_INPUTS, "input"), (ENGINE_OUTPUTS, "output"),
                             (ENGINE_PARAMETERS, "parameter")):
        for name in names:
            fmu_name = mapping.get(name, name)
            var = have.get(fmu_name)
            label = name if fmu_name == name else f"{name} (as {fmu_name!r})"
            if var is None:
                missing.append(f"{causality} {label}")
            elif causality != "parameter" and var.causality != causality:
                wrong.append(f"{label} is {var.causality}, not {causality}")
    if missing or wrong:
        what = "; ".join(filter(None, ["missing " + ", ".join(missing) if missing else "",
                                       "; ".join(wrong)]))
        raise BenchError(f"{path}: not the engine interface of fmus/INTERFACE.md: {what} "
                         "(plant.map: {interface name: FMU name})")


def _fmi_version(path: Path) -> str | None:
    """The ``fmiVersion`` attribute of the archive's modelDescription.xml (read before FMPy,
    whose FMI 2.0 reader fails on other versions' XML), or None when it cannot be read."""
    import xml.etree.ElementTree as ET
    import zipfile

    try:
        with zipfile.ZipFile(path) as z:
            return ET.fromstring(z.read("modelDescription.xml")).get("fmiVersion")
    except (OSError, KeyError, zipfile.BadZipFile, ET.ParseError):
        return None


@dataclass(slots=True)
class EnginePlant:
    """An open :class:`bench.cosim.Bench` (the engine FMU and the ECU), reused across runs."""

    bench: Any

    def run(self, scenario: Scenario, *, noise_seed: int) -> Dataset:
        return self.bench.run(scenario, command="enginebench validate", noise_seed=noise_seed)


#: How the surrogate simulates the model: ``model`` (``InnovationsModel.simulate``, numpy
#: innovations) or ``fmu`` (the model as an FMU, ``bench.export.build_model_fmu``, its own
#: innovation generator).
SURROGATE_BACKENDS: tuple[str, ...] = ("model", "fmu")


def surrogate_simulator(model: Any, backend: str = "model", *, workdir: str | Path | None = None
                        ) -> tuple[Callable[[np.ndarray, int], np.ndarray], Callable[[], None]]:
    """``simulate(u, seed) -> y`` of the baseline model with innovations of seed ``seed``, and
    the function that releases what it holds.

    Parameters
    ----------
    model : InnovationsModel
    backend : {'model', 'fmu'}
        ``model``: ``model.simulate(u, rng=seed, noise=True)``.  ``fmu``: the model exported
        by ``bench.export.build_model_fmu`` into ``workdir`` and co-simulated ("set u(k), get
        y(k), doStep"; FMU parameter ``seed``) -- the same system, another noise generator.
    workdir : path, optional
        Where the ``fmu`` backend writes the FMU (required for it).
    """
    if backend not in SURROGATE_BACKENDS:
        raise BenchError(f"surrogate backend must be one of {', '.join(SURROGATE_BACKENDS)}; "
                         f"got {backend!r}")
    if backend == "model":
        def simulate(u: np.ndarray, seed: int) -> np.ndarray:
            return model.simulate(u, rng=int(seed), noise=True)

        return simulate, lambda: None
    return _fmu_simulator(model, Path(workdir) if workdir is not None else Path("."))


def _fmu_simulator(model: Any, workdir: Path) -> tuple[Callable[[np.ndarray, int], np.ndarray],
                                                         Callable[[], None]]:
    import ctypes

    try:
        from ..export import build_model_fmu
    except ImportError:
        raise BenchError("the fmu surrogate needs bench.export (the model as an FMU)") from None
    from ..fmi import FMI2_WARNING, Slave

    path = build_model_fmu(model, workdir / "surrogate_model.fmu", identifier="surrogate_model")
    slave = Slave(path, "surrogate")
    slave.open()
    ins = slave.vr_array(tuple(model.input_channels))
    outs = slave.vr_array(tuple(model.output_names))
    m, p, ts = len(model.input_channels), len(model.output_names), float(model.sample_time)

    def simulate(u: np.ndarray, seed: int) -> np.ndarray:
        u = np.ascontiguousarray(u, dtype=float)
        n = u.shape[0]
        y = np.empty((n, p))
        slave.setup(0.0, (n - 1) * ts)
        slave.set_values({"seed": int(seed), "noise_enable": True}, 0.0)
        slave.enter_initialization(0.0)
        slave.exit_initialization(0.0)
        raw = slave.raw()
        c, set_real, get_real, do_step = raw.component, raw.set_real, raw.get_real, raw.do_step
        a_in, a_out = ctypes.addressof(ins), ctypes.addressof(outs)
        ub, yb, ur, yr = u.ctypes.data, y.ctypes.data, u.strides[0], y.strides[0]
        for k in range(n):
            t = k * ts
            s = set_real(c, a_in, m, ub + k * ur)
            if s > FMI2_WARNING:
                slave.check(s, "fmi2SetReal", t)
            s = get_real(c, a_out, p, yb + k * yr)
            if s > FMI2_WARNING:
                slave.check(s, "fmi2GetReal", t)
            s = do_step(c, t, ts, 1)
            if s > FMI2_WARNING:
                slave.check(s, "fmi2DoStep", t)
        slave.terminate(n * ts)
        return y

    return simulate, slave.close


@dataclass(slots=True)
class SurrogatePlant:
    """The baseline model as the plant, driven by the inputs of the baseline's engine run.

    Parameters
    ----------
    model : InnovationsModel
    inputs : Dataset
        The baseline's engine run: ``time`` and the model's input channels are taken from it,
        the same in every run (the excitation).
    simulate : callable, optional
        ``simulate(u, seed) -> y`` (:func:`surrogate_simulator`; default its ``model`` backend).

    Notes
    -----
    The scenario's faults act as the monitor parameterises them (bench.faults.MONITORED_AS):
    an afr sensor bias adds ``b(t)`` to the recorded afr; an injector clog makes the model see
    ``gamma(t) fpw`` while ``fpw`` is recorded unchanged (the ECU does not react: there is no
    loop), so ``in_loop`` and ``recorded`` injection give the same data.
    """

    model: Any
    inputs: Dataset
    simulate: Callable[[np.ndarray, int], np.ndarray] | None = None
    _last: tuple[int, np.ndarray] | None = None  # (seed, y) of the last input-fault-free run

    def run(self, scenario: Scenario, *, noise_seed: int) -> Dataset:
        model = self.model
        if scenario.samples != self.inputs.n_samples:
            raise BenchError(f"the surrogate plant replays the baseline run's "
                             f"{self.inputs.n_samples} samples; the scenario has "
                             f"{scenario.samples}")
        t = self.inputs.column("time")
        channels = list(model.input_channels)
        u = np.column_stack([self.inputs.column(c) for c in channels])
        seen = u.copy()
        outputs = list(model.output_names)
        offsets = np.zeros((u.shape[0], len(outputs)))
        for f in scenario.faults:
            how = MONITORED_AS[f.kind]
            value = f.active(t)
            if how.kind == "output_bias":
                if how.channel in outputs:
                    offsets[:, outputs.index(how.channel)] += value
            elif how.channel in channels:
                j = channels.index(how.channel)
                seen[:, j] = seen[:, j] * value if how.kind == "input_gain" else seen[:, j] + value
        clean = not any(MONITORED_AS[f.kind].kind != "output_bias" for f in scenario.faults)
        if clean and self._last is not None and self._last[0] == int(noise_seed):
            y = self._last[1]  # the NoFault twin's run: an output bias only adds to it
        else:
            if self.simulate is None:
                self.simulate = surrogate_simulator(model)[0]
            y = self.simulate(seen, noise_seed)
            if clean:
                self._last = (int(noise_seed), y)
        y = y + offsets
        names = ("time", *outputs, *channels)
        return Dataset(channels=names, data=np.column_stack([t, y, u]),
                       metadata={"scenario_name": scenario.name, "plant": "surrogate",
                                 "noise_seed": int(noise_seed),
                                 "sample_time": scenario.sample_time,
                                 "samples": scenario.samples})
