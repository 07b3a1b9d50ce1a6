"""Scenario files: the declared schema, strict loading, and the frozen :class:`Scenario`.

A scenario is one YAML file that says what the bench simulates: length and sample time, the
excitation profile, the ECU calibration, the faults and how they are injected.  The field tables
below (:data:`SCENARIO_SCHEMA`) are the single source of truth: the loader validates against them,
and the README's schema section is generated from them (:func:`schema_markdown`).

More top-level sections are declared by passing ``SCENARIO_SCHEMA.with_fields(Field(name=...,
type="mapping", schema=Section(...)))`` as ``schema`` to :func:`load_scenario`; their validated
values land in :attr:`Scenario.sections`.
"""

from __future__ import annotations

import types
from collections.abc import Mapping
from dataclasses import dataclass, field, fields as dc_fields, replace
from importlib import resources
from pathlib import Path
from typing import Any

from .errors import ScenarioError
from .excitation import (ConstantProfile, IdentificationProfile, OperatingPoint, Profile,
                         StepPoint, StepsProfile)
from .faults import INJECTION_MODES, AfrSensorBias, InjectorClog, ScheduledFault
from .schema import REQUIRED, Choice, Field, Section, compose, markdown_tables, validate

__all__ = ["scenario_from_node", "EcuSettings", "EngineSettings", "Scenario", "SCENARIO_SCHEMA", "load_scenario",
           "parse_scenario", "default_scenario", "schema_markdown", "DEFAULT_SCENARIO_NAME",
           "NAME_PATTERN"]

DEFAULT_SCENARIO_NAME = "default_scenario.yaml"


def _set_fields(settings: Any) -> dict[str, Any]:
    """``{field name: value}`` of a settings dataclass, leaving out the ``None`` (FMU default) ones."""
    return {f.name: getattr(settings, f.name) for f in dc_fields(settings)
            if getattr(settings, f.name) is not None}


@dataclass(frozen=True, slots=True, kw_only=True)
class EcuSettings:
    """ECU FMU parameters (fmus/INTERFACE.md); names are the FMU's.

    ``closed_loop`` and ``trim_limit`` are always set; ``None`` leaves the FMU's own default.
    """

    closed_loop: bool = True
    trim_limit: float = 0.25
    kp: float | None = None
    ki_scale: float | None = None
    ltft_tau: float | None = None
    ltft_enable: bool | None = None
    wallwet_comp: bool | None = None
    wallwet_X_factor: float | None = None
    afr_target: float | None = None
    k_inj: float | None = None
    air_observer: bool | None = None

    def parameters(self) -> dict[str, float | bool]:
        """``{FMU variable name: value}`` of the parameters to set (not ``None``)."""
        return _set_fields(self)


@dataclass(frozen=True, slots=True, kw_only=True)
class EngineSettings:
    """Engine FMU parameters and ambient inputs (fmus/INTERFACE.md); names are the FMU's.

    ``internal_step`` is always set (``sample_time`` must be a multiple); ``None`` leaves the
    FMU's own default.
    """

    internal_step: float = 0.001
    deadtime_scale: float | None = None
    wallwet_X: float | None = None
    wallwet_tau: float | None = None
    Tcool_start: float | None = None
    A_iac: float | None = None
    eta_scale: float | None = None
    afr_noise_std: float | None = None
    map_noise_std: float | None = None
    maf_noise_rel: float | None = None
    texh_noise_std: float | None = None
    p_amb: float | None = None
    T_amb: float | None = None

    def parameters(self) -> dict[str, float]:
        """``{FMU variable name: value}`` to set (``p_amb`` / ``T_amb`` are constant inputs)."""
        return _set_fields(self)


@dataclass(frozen=True, slots=True, kw_only=True)
class Scenario:
    """A validated scenario.

    Attributes
    ----------
    name : str
    seed : int
        Scenario seed; every random stream derives from it (:mod:`bench.seeds`).
    sample_time : float
        Communication step = sample time ``h`` [s].
    samples : int
        Number of recorded samples ``n_samples`` (t = 0, h, ..., (n_samples - 1) h).
    profile : IdentificationProfile, ConstantProfile or StepsProfile
    ecu : EcuSettings
    engine : EngineSettings
    faults : tuple of AfrSensorBias / InjectorClog
    injection : {'in_loop', 'recorded'}
    noise : bool
        Sensor noise in the engine FMU.
    text : str
        The source YAML (stored in dataset metadata).
    source : str
        File name, or ``<string>``.
    sections : Mapping[str, Any]
        Validated values of sections registered by other packages.
    """

    name: str
    seed: int
    sample_time: float
    samples: int
    profile: Profile
    ecu: EcuSettings
    engine: EngineSettings
    faults: tuple[ScheduledFault, ...]
    injection: str
    noise: bool
    text: str = ""
    source: str = "<string>"
    sections: Mapping[str, Any] = field(default_factory=lambda: types.MappingProxyType({}))

    @property
    def duration(self) -> float:
        """Recorded time span ``samples * sample_time`` [s]."""
        return self.samples * self.sample_time

    def with_seed(self, seed: int) -> Scenario:
        """The same scenario with another seed (``--seed``)."""
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            raise ScenarioError(f"seed must be a non-negative int; got {seed!r}", field="seed")
        return replace(self, seed=seed)


def _hold(name: str, default: tuple[float, float], what: str) -> Field:
    return Field(name=name, type="float_list", default=default, minimum=0.0, exclusive_minimum=True,
                 min_items=2, max_items=2, description=f"[min, max] hold time of the {what} "
                 "APRBS [s]")


_ID = IdentificationProfile()

IDENTIFICATION_SECTION = Section(
    name="profile identification", factory=IdentificationProfile,
    description="Warm idle, shuffled operating-point blocks with simultaneous independent "
                "multi-level APRBS, then idle with tip-ins (fmus/MODEL.md §4). The last idle "
                "segment takes whatever time is left.",
    fields=(
        Field(name="idle_time", type="float", default=_ID.idle_time, minimum=0.0,
              description="initial warm idle [s]"),
        Field(name="idle_rpm", type="float", default=_ID.idle_rpm, minimum=0.0,
              description="dyno speed at idle [rpm]"),
        Field(name="idle_map", type="float", default=_ID.idle_map, minimum=0.0,
              description="MAP target at idle [kPa] (sets the idle throttle)"),
        Field(name="rpm_grid", type="float_list", default=_ID.rpm_grid, minimum=0.0, min_items=1,
              description="operating-point speeds [rpm]"),
        Field(name="map_grid", type="float_list", default=_ID.map_grid, minimum=0.0, min_items=1,
              description="operating-point MAP targets [kPa]; base TPS from the calibrated table"),
        Field(name="block_time", type="float", default=_ID.block_time, minimum=0.0,
              exclusive_minimum=True, description="length of one operating-point block [s]"),
        Field(name="settle_time", type="float", default=_ID.settle_time, minimum=0.0,
              description="settle at the start of a block before the APRBS [s]"),
        Field(name="ramp_time", type="float", default=_ID.ramp_time, minimum=0.0,
              description="linear ramp to the new operating point, within the settle [s]"),
        Field(name="levels", type="int", default=_ID.levels, minimum=5, maximum=7,
              description="APRBS amplitude levels (multi-level, never binary)"),
        Field(name="tps_amplitude", type="float", default=_ID.tps_amplitude, minimum=0.0,
              maximum=20.0, description="TPS APRBS half-range [% abs]; levels cut at 0 % and "
              "re-spread evenly at low-load points"),
        _hold("tps_hold", _ID.tps_hold, "TPS"),
        Field(name="sa_amplitude", type="float", default=_ID.sa_amplitude, minimum=0.0,
              maximum=15.0, description="spark-offset APRBS half-range [deg]"),
        _hold("sa_hold", _ID.sa_hold, "spark-offset"),
        Field(name="fuel_amplitude", type="float", default=_ID.fuel_amplitude, minimum=0.0,
              maximum=0.3, description="fuel-multiplier APRBS half-range [-] (after the trims)"),
        _hold("fuel_hold", _ID.fuel_hold, "fuel-multiplier"),
        Field(name="vignition_levels", type="float_list", default=_ID.vignition_levels,
              minimum=6.0, maximum=18.0, min_items=2, description="VIgnition levels [V]"),
        _hold("vignition_hold", _ID.vignition_hold, "VIgnition"),
        Field(name="rpm_amplitude", type="float", default=_ID.rpm_amplitude, minimum=0.0,
              maximum=500.0, description="dyno-speed APRBS half-range [rpm]"),
        _hold("rpm_hold", _ID.rpm_hold, "dyno-speed"),
        Field(name="tipins", type="int", default=_ID.tipins, minimum=0, maximum=50,
              description="number of tip-in/tip-out events in the final idle"),
        Field(name="tipin_tps", type="float", default=_ID.tipin_tps, minimum=0.0, maximum=100.0,
              description="throttle at the top of a tip-in [%]"),
        Field(name="tipin_hold", type="float", default=_ID.tipin_hold, minimum=0.0,
              description="time at the top of a tip-in [s]"),
        Field(name="tipin_rise", type="float", default=_ID.tipin_rise, minimum=0.0,
              maximum=0.1, description="rise/fall time of a tip-in [s] (sharp: < 0.1 s)"),
    ))


def _input_fields(required: bool) -> tuple[Field, ...]:
    """Inputs of an operating point (``required``) or of a step (all optional, ``None`` = hold)."""

    def default(value: float) -> Any:
        return value if required else None

    return (
        Field(name="rpm", type="float", default=REQUIRED if required else None, minimum=0.0,
              maximum=7000.0, description="dyno speed set point [rpm]"),
        Field(name="TPS", type="float", default=REQUIRED if required else None, minimum=0.0,
              maximum=100.0, description="throttle [%]"),
        Field(name="VIgnition", type="float", default=default(13.6), minimum=6.0, maximum=18.0,
              description="battery/ignition voltage [V]"),
        Field(name="SA_offset", type="float", default=default(0.0), minimum=-30.0, maximum=30.0,
              description="spark offset added to the ECU base map [deg]"),
        Field(name="fuel_multiplier", type="float", default=default(1.0), minimum=0.0,
              exclusive_minimum=True, maximum=3.0,
              description="fuel multiplier applied after the ECU trims [-]"),
    )


OPERATING_POINT_SECTION = Section(name="operating_point", factory=OperatingPoint,
                                  fields=_input_fields(True),
                                  description="One steady operating point.")


def _step_point(**values: Any) -> StepPoint:
    return StepPoint(**values)


STEP_SECTION = Section(
    name="step", factory=_step_point,
    description="One set-point of a `steps` profile, in force from `time` until the next step; an "
                "absent input keeps its previous value (the first step needs `rpm` and `TPS`).",
    fields=(Field(name="time", type="float", minimum=0.0, description="start of the step [s]"),)
    + _input_fields(False))

PROFILE_CHOICE = Choice(
    name="profile",
    description="The excitation profile; `profile: identification` is short for "
                "`profile: {kind: identification}`.",
    options={
        "identification": IDENTIFICATION_SECTION,
        "constant": Section(name="profile constant", factory=ConstantProfile,
                            description="Hold one operating point.",
                            fields=(Field(name="operating_point", type="mapping",
                                          schema=OPERATING_POINT_SECTION,
                                          description="the held inputs"),)),
        "steps": Section(name="profile steps", factory=StepsProfile,
                         description="Piecewise-constant inputs.",
                         fields=(Field(name="steps", type="list", schema=STEP_SECTION,
                                       min_items=1, description="the timed set-points"),)),
    })


def _timing_fields() -> tuple[Field, ...]:
    return (
        Field(name="onset", type="float", default=0.0, minimum=0.0,
              description="start of the fault [s]; at most the last sample's time, "
                          "(samples - 1) x sample_time"),
        Field(name="ramp", type="float", default=0.0, minimum=0.0,
              description="linear ramp from nominal to full size [s]"),
        Field(name="duration", type="float", default=0.0, minimum=0.0,
              description="time at full size [s]; 0 = until the end"),
    )


FAULT_CHOICE = Choice(
    name="fault",
    description="A scheduled fault. Activity: 0 before `onset`, linear over `ramp`, full for "
                "`duration` (0 = until the end), nominal afterwards.",
    options={
        "afr_sensor_bias": Section(
            name="fault afr_sensor_bias", factory=AfrSensorBias,
            description="The UEGO reads afr_true + size.",
            fields=(Field(name="size", type="float", minimum=-5.0, maximum=5.0,
                          description="bias b [AFR]"),) + _timing_fields()),
        "injector_clog": Section(
            name="fault injector_clog", factory=InjectorClog,
            description="The injectors deliver gamma times the commanded fuel.",
            fields=(Field(name="gamma", type="float", minimum=0.0, exclusive_minimum=True,
                          maximum=2.0, description="injector gain γ [-] (clog: < 1)"),)
            + _timing_fields()),
    })

def _opt(name: str, type_: str, description: str, **bounds: Any) -> Field:
    """An optional FMU parameter: absent = the FMU's default (shown from INTERFACE.md)."""
    return Field(name=name, type=type_, default=None, description=description, **bounds)


ECU_SECTION = Section(
    name="ecu", factory=EcuSettings,
    description="ECU FMU parameters (fmus/INTERFACE.md). An absent optional key keeps the FMU's "
                "default, given in brackets.",
    fields=(
        Field(name="closed_loop", type="bool", default=True, description="lambda feedback on"),
        Field(name="trim_limit", type="float", default=0.25, minimum=0.0, maximum=1.0,
              description="bound on the total trim (1+stft)(1+ltft)-1, both signs"),
        _opt("kp", "float", "proportional gain of the STFT loop [0.25]", minimum=0.0,
             maximum=5.0),
        _opt("ki_scale", "float", "Ki(N) = ki_scale / (2 θ(N)) [1.0]", minimum=0.0,
             maximum=10.0),
        _opt("ltft_tau", "float", "LTFT learning time constant [s] [30]", minimum=0.0,
             exclusive_minimum=True),
        _opt("ltft_enable", "bool", "long-term trim learning on [true]"),
        _opt("wallwet_comp", "bool", "wall-wetting compensation on [true]"),
        _opt("wallwet_X_factor", "float", "ECU's X = factor x nominal plant X [0.75]",
             minimum=0.0, maximum=2.0),
        _opt("afr_target", "float", "closed-loop afr target [14.7]", minimum=8.0, maximum=20.0),
        _opt("k_inj", "float", "ECU injector calibration [g/s] [3.15]", minimum=0.0,
             exclusive_minimum=True, maximum=20.0),
        _opt("air_observer", "bool", "cylinder air from the ECU's maf-driven manifold observer "
             "[true]"),
    ))

ENGINE_SECTION = Section(
    name="engine", factory=EngineSettings,
    description="Engine FMU parameters and ambient conditions (fmus/INTERFACE.md). An absent "
                "optional key keeps the FMU's default, given in brackets.",
    fields=(
        Field(name="internal_step", type="float", default=0.001, minimum=1e-5, maximum=0.01,
              description="engine integration step [s]; sample_time must be a multiple"),
        _opt("deadtime_scale", "float", "plant injector dead time = scale x ECU table [1.1]",
             minimum=0.1, maximum=3.0),
        _opt("wallwet_X", "float", "scale of the plant's wall-wetting fraction X [1.0]",
             minimum=0.0, maximum=3.0),
        _opt("wallwet_tau", "float", "scale of the plant's film time constant τ [1.0]",
             minimum=0.0, maximum=3.0),
        _opt("Tcool_start", "float", "initial coolant temperature [°C] [90]", minimum=-40.0,
             maximum=130.0),
        _opt("A_iac", "float", "idle-air bypass area [mm²] [26]", minimum=0.0, maximum=500.0),
        _opt("eta_scale", "float", "indicated-efficiency scale [-] [1.112]", minimum=0.1,
             maximum=3.0),
        _opt("afr_noise_std", "float", "afr sensor noise s.d. [AFR] [0.03]", minimum=0.0),
        _opt("map_noise_std", "float", "MAP sensor noise s.d. [kPa] [0.3]", minimum=0.0),
        _opt("maf_noise_rel", "float", "relative MAF sensor noise s.d. [-] [0.005]",
             minimum=0.0),
        _opt("texh_noise_std", "float", "exhaust-temperature noise s.d. [K] [2.0]",
             minimum=0.0),
        _opt("p_amb", "float", "ambient pressure [kPa] [101.325]", minimum=50.0, maximum=110.0),
        _opt("T_amb", "float", "ambient temperature [°C] [25]", minimum=-40.0, maximum=50.0),
    ))

#: A scenario name is a file stem (``enginebench-out/<name>.csv``): no path separator, no
#: ``..``, no hidden file, no leading ``-`` that a shell command would read as an option.
NAME_PATTERN = r"[A-Za-z0-9_][A-Za-z0-9._-]{0,63}"
NAME_PATTERN_TEXT = "1 to 64 ASCII letters, digits, `_`, `-` or `.`, not starting with `.` or `-`"

SCENARIO_SCHEMA = Section(
    name="scenario",
    description="Top level of a scenario file. Give `duration` or `samples` (not both); the "
                "identification profile defaults to the paper's 117,230 samples.",
    fields=(
        Field(name="name", type="str", pattern=NAME_PATTERN, pattern_text=NAME_PATTERN_TEXT,
              description="scenario name: the stem of the default dataset file "
                          "`enginebench-out/<name>.csv`, so never a path"),
        Field(name="seed", type="int", default=0, minimum=0,
              description="seed of every random stream (excitation inputs, sensor noise)"),
        Field(name="duration", type="float", default=None, minimum=0.0, exclusive_minimum=True,
              maximum=50_000.0,
              description="recorded time [s]; samples = duration / sample_time"),
        Field(name="samples", type="int", default=None, minimum=1, maximum=5_000_000,
              description="number of recorded samples"),
        Field(name="sample_time", type="float", default=0.01, minimum=0.0, exclusive_minimum=True,
              maximum=1.0, description="sample = communication step [s]"),
        Field(name="profile", type="mapping", schema=PROFILE_CHOICE,
              description="excitation profile"),
        Field(name="ecu", type="mapping", schema=ECU_SECTION, default=EcuSettings(),
              description="ECU calibration"),
        Field(name="engine", type="mapping", schema=ENGINE_SECTION, default=EngineSettings(),
              description="engine parameters and ambient"),
        Field(name="faults", type="list", schema=FAULT_CHOICE, default=(),
              description="fault schedule (at most one of each kind)"),
        Field(name="injection", type="str", default="in_loop", choices=INJECTION_MODES,
              description="in_loop: the FMU faults, the ECU reacts; recorded: add the faults to "
                          "the fault-free record (paper §VI-VII)"),
        Field(name="noise", type="bool", default=True, description="sensor noise in the engine"),
    ))

_BENCH_KEYS = frozenset(f.name for f in SCENARIO_SCHEMA.fields)


def _is_multiple(value: float, step: float) -> bool:
    ratio = value / step
    return abs(ratio - round(ratio)) <= 1e-9 * max(1.0, abs(ratio))


def _build(values: Mapping[str, Any], text: str, source: str, v: Any) -> Scenario:
    h = values["sample_time"]
    engine: EngineSettings = values["engine"]
    profile = values["profile"]
    if not _is_multiple(h, engine.internal_step):
        raise v.error(f"must be a multiple of engine.internal_step = {engine.internal_step}; "
                      f"got {h}", "sample_time")
    if values["duration"] is not None and values["samples"] is not None:
        raise v.error("give duration or samples, not both", "samples")
    if values["duration"] is not None:
        if not _is_multiple(values["duration"], h):
            raise v.error(f"must be a multiple of sample_time = {h}; got {values['duration']}",
                          "duration")
        samples = int(round(values["duration"] / h))
        length_field = "duration"
    elif values["samples"] is not None:
        samples, length_field = values["samples"], "samples"
    elif profile.default_samples is not None:
        samples, length_field = profile.default_samples, "profile"
    else:
        raise v.error(f"the {profile.kind} profile needs duration or samples", "profile")
    cap = int(SCENARIO_SCHEMA.field_named("samples").maximum or 0)
    if samples > cap:
        raise v.error(f"at most {cap} samples; got {samples}", length_field)
    need = profile.minimum_time()
    if samples * h < need - 1e-9:
        raise v.error(f"the {profile.kind} profile needs at least {need:.6g} s; got "
                      f"{samples * h:.6g} s", length_field)
    faults = values["faults"]
    kinds = [f.kind for f in faults]
    for i, kind in enumerate(kinds):
        if kind in kinds[:i]:
            raise v.error(f"at most one fault of each kind; '{kind}' appears twice", f"faults[{i}]")
    # a fault starting after the last recorded sample (t = (samples - 1) h) never shows
    t_last = (samples - 1) * h
    for i, fault in enumerate(faults):
        if fault.onset > t_last + 1e-9 * max(1.0, t_last):
            raise v.error(f"the fault starts after the end of the run: onset must be <= "
                          f"{t_last:.6g} s, the last sample of the {samples * h:.6g} s run "
                          f"({samples} samples of {h:g} s from t = 0); got {fault.onset:g}",
                          f"faults[{i}].onset")
    sections = {k: val for k, val in values.items() if k not in _BENCH_KEYS}
    return Scenario(name=values["name"], seed=values["seed"], sample_time=h, samples=samples,
                    profile=profile, ecu=values["ecu"], engine=engine, faults=tuple(faults),
                    injection=values["injection"], noise=values["noise"], text=text,
                    source=source, sections=types.MappingProxyType(sections))


def parse_scenario(text: str, source: str = "<string>", *,
                   schema: Section = SCENARIO_SCHEMA) -> Scenario:
    """Validate scenario YAML ``text``.

    Parameters
    ----------
    text : str
        The YAML.
    source : str
        File name for messages.
    schema : Section
        :data:`SCENARIO_SCHEMA`, or an extension of it with more top-level sections.

    Returns
    -------
    Scenario

    Raises
    ------
    ScenarioError
        Naming ``source``, the line and the field, with the allowed keys or values.
    """
    return scenario_from_node(compose(text, source), text, source, schema=schema)


def scenario_from_node(node: Any, text: str, source: str, *,
                       schema: Section = SCENARIO_SCHEMA) -> Scenario:
    """Validate an already composed node tree (e.g. merged from several files by ``extends:``).

    Parameters
    ----------
    node : yaml.Node
        From :func:`bench.schema.compose`; each node's mark names the file it came from, and
        errors cite that file.
    text : str
        The YAML the scenario is recorded as (datasets carry it in their metadata).
    source : str
        File name for messages.
    schema : Section
    """
    v = validate(node, schema, source)
    if not isinstance(v.value, Mapping):
        raise ScenarioError("the root section must not have a factory", path=source)
    return _build(v.value, text, source, v)


def load_scenario(path: str | Path, *, schema: Section = SCENARIO_SCHEMA) -> Scenario:
    """Read and validate the scenario file ``path`` (see :func:`parse_scenario`)."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ScenarioError("no such scenario file", path=str(p)) from None
    except IsADirectoryError:
        raise ScenarioError("is a directory, not a scenario file", path=str(p)) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(f"cannot read the scenario file: {exc}", path=str(p)) from None
    return parse_scenario(text, str(p), schema=schema)


def default_scenario(*, schema: Section = SCENARIO_SCHEMA) -> Scenario:
    """The embedded default scenario (package data ``bench/default_scenario.yaml``)."""
    text = resources.files("bench").joinpath(DEFAULT_SCENARIO_NAME).read_text(encoding="utf-8")
    return parse_scenario(text, f"<embedded {DEFAULT_SCENARIO_NAME}>", schema=schema)


def schema_markdown(schema: Section = SCENARIO_SCHEMA) -> str:
    """The README tables of ``schema`` (written between the scenario-schema markers)."""
    return markdown_tables(schema)

