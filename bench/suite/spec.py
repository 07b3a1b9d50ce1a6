"""What a scenario file says beyond the simulation: the whole virtual test.

Five top-level sections join the simulation's schema (:data:`bench.scenario.SCENARIO_SCHEMA`),
validated by the same strict walker (file:line:field errors) and documented in the README from
these declarations:

``baseline``
    where the monitoring model comes from: ``{scenario: nominal.yaml}`` (identified on that
    scenario's data), ``{model: model.json}``, ``{data: recording.mf4}`` (identified on a
    recording, which is also the fault-free data the thresholds calibrate on), or absent: this
    scenario with ``faults: []`` and the same seed (the paper's NoFault twin, §VI-VII).
``identify``
    the identification options, named and defaulted as on ``enginebench identify``.
``monitor``
    the fault parameters, the statistics, the start-up and the threshold rule (``{alpha: A}``,
    ``{value: H}`` or ``{h0_max_factor: K}``: K times each statistic's maximum on the baseline's
    fault-free data, the paper's rule).
``expect``
    the checks that make the scenario pass or fail.
``tags``
    labels for selecting scenarios (``--tags ci``).
``plant``
    what is simulated: ``engine`` (the built-in engine + ECU FMUs, the default), ``surrogate``
    (the baseline model itself, driven by the inputs of the baseline's engine run: the
    linear-Gaussian theory holds exactly) or ``{kind: fmu, fmu: PATH, map: {...}}`` (an engine
    FMU of one's own with the interface of fmus/INTERFACE.md, ``map`` renaming its variables).

``extends:`` and ``sweep:`` are structural and handled before validation (:mod:`bench.suite.load`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..scenario import NAME_PATTERN, NAME_PATTERN_TEXT, SCENARIO_SCHEMA
from ..schema import Choice, Field, FieldCheckError, Section

__all__ = ["PlantSpec", "PLANT_CHOICE", "Baseline", "DelayScheduleSpec", "IdentifySpec",
           "MonitorFaultSpec", "ThresholdRule", "MonitorSpec",
           "DetectWithin", "ChannelMean", "Expectations", "SUITE_SCHEMA", "SUITE_SECTIONS",
           "DEFAULT_INPUTS", "SCHEDULE_MAX_DELAY", "STRUCTURAL_KEYS"]

#: The seven inputs of Table I used for the afr model (as ``enginebench identify``).
DEFAULT_INPUTS = "TPS,VIgnition,fpw,maf,map,rpm,SA"
#: :data:`identification._schedule_fit.DEFAULT_SCHEDULE_MAX` (the default of ``max_delay`` of
#: ``identify.delay_schedule``), repeated so that loading a scenario does not import the
#: identification package; tests/bench/test_cli_delay_schedule.py checks the two agree.
SCHEDULE_MAX_DELAY = 60.0
#: Keys the loader consumes before validation.
STRUCTURAL_KEYS = ("extends", "sweep")
#: The statistics an expectation may judge (monitoring.STATISTICS; tested to agree).
STATISTIC_NAMES = ("cumulative", "window", "glr", "robust")


def _exactly_one(section: str, values: dict, names: tuple[str, ...]) -> str | None:
    given = [n for n in names if values.get(n) is not None]
    if len(given) > 1:
        raise FieldCheckError(given[1], f"give one of {', '.join(names)} in '{section}', "
                                        f"not {' and '.join(given)}")
    return given[0] if given else None


@dataclass(frozen=True, slots=True, kw_only=True)
class Baseline:
    """Where the monitoring model comes from (exactly one of the three, or the NoFault twin).

    ``data``: a recording (any file ``enginebench identify`` reads: enginebench's own, plain
    text, Parquet, MDF4 / MDF3), read with ``rename`` / ``time_column`` / ``sample_time`` as
    on the command line; the model is identified on it with the ``identify`` options and it is
    the fault-free data the threshold rule calibrates on.
    """

    scenario: str | None = None
    model: str | None = None
    data: str | None = None
    rename: dict | None = None
    time_column: str | None = None
    sample_time: float | None = None

    def __post_init__(self) -> None:
        _exactly_one("baseline", {"scenario": self.scenario, "model": self.model,
                                  "data": self.data}, ("scenario", "model", "data"))
        if self.scenario is None and self.model is None and self.data is None:
            raise FieldCheckError("scenario", "give scenario: FILE, model: FILE or data: FILE "
                                              "(or leave baseline out for the NoFault twin)")
        if self.data is None:
            for key in ("rename", "time_column", "sample_time"):
                if getattr(self, key) is not None:
                    raise FieldCheckError(key, f"'{key}' is how 'data' is read; it needs "
                                               "data: FILE")


BASELINE_SECTION = Section(
    name="baseline", factory=Baseline,
    description="Where the monitoring model comes from. Absent: this scenario with `faults: []` "
                "and the same seed (the NoFault twin, §VI-VII). Paths are relative to the file.",
    fields=(
        Field(name="scenario", type="str", default=None,
              description="identify the model on this scenario's data"),
        Field(name="model", type="str", default=None,
              description="a model file written by `enginebench identify` (NoFault data for the "
                          "threshold rule then come from the twin)"),
        Field(name="data", type="str", default=None,
              description="a fault-free recording (CSV, text, Parquet, MDF4/MDF3, as "
                          "`enginebench identify` reads it): the model is identified on it and "
                          "the threshold rule calibrates on it; its sample time must be the "
                          "scenario's"),
        Field(name="rename", type="str_map", default=None,
              description="{OLD: NEW} names of `data`'s channels, as `--rename OLD:NEW` (MDF: "
                          "OLD may be NAME@GROUP)"),
        Field(name="time_column", type="str", default=None,
              description="`data`'s time column, as `--time-column`"),
        Field(name="sample_time", type="float", default=None, minimum=0.0,
              exclusive_minimum=True,
              description="as `--sample-time`: of a recording without a time column; the grid "
                          "an MDF recording is resampled to"),
    ))


def _names(text: str) -> tuple[str, ...]:
    return tuple(s.strip() for s in text.split(","))


@dataclass(frozen=True, slots=True, kw_only=True)
class DelayScheduleSpec:
    """A scheduled delay block (``identify: {delay_schedule: ...}``, ``identify --delay-schedule``):
    the delay of ``inputs`` varies as ``v(t) = c_1 f_1 + ... + c_k f_k`` samples, clipped to
    ``[0, max_delay]``, with ``features`` ``f_k`` expressions over the input channels and the
    coefficients estimated (:mod:`identification._schedule`)."""

    inputs: str = "all"
    features: tuple[str, ...] = ()
    max_delay: float = SCHEDULE_MAX_DELAY

    def __post_init__(self) -> None:
        if self.inputs != "all":
            names = [s.strip() for s in self.inputs.split(",")]
            if any(not n for n in names) or len(set(names)) != len(names):
                raise FieldCheckError("inputs", f"expected 'all' or distinct input names "
                                                f"(comma-separated or a list); got "
                                                f"{self.inputs!r}")
        feats = [f.strip() for f in self.features]
        if any(not f for f in feats):
            raise FieldCheckError("features", "a feature is empty")
        if len(set(feats)) != len(feats):
            raise FieldCheckError("features", f"repeated feature in {feats}")

    @property
    def input_names(self) -> tuple[str, ...] | None:
        """The scheduled inputs, or ``None`` for every input (``all``)."""
        return None if self.inputs == "all" else _names(self.inputs)

    def mapping(self) -> dict:
        """What :func:`identification.identify` takes as ``delay_schedule``."""
        names = self.input_names
        return {"inputs": "all" if names is None else list(names),
                "features": [f.strip() for f in self.features], "max_delay": self.max_delay}


def check_delay_schedule(schedule: DelayScheduleSpec, input_names: tuple[str, ...]) -> None:
    """Check the schedule against the identification's inputs as :func:`identification.identify`
    will (the channels, the features' grammar), before anything runs.

    Raises
    ------
    FieldCheckError
        On ``delay_schedule``: an input that is not among ``input_names``, a malformed feature
        or one that reads another channel.
    """
    names = schedule.input_names
    if names is not None:
        unknown = [c for c in names if c not in input_names]
        if unknown:
            raise FieldCheckError("delay_schedule", f"inputs {unknown} are not among the "
                                                    f"identify inputs {list(input_names)}")
    # the identification package's own check (its grammar); imported only when a schedule is
    # given, so that loading other scenarios stays light
    from identification import IdentificationError
    from identification._schedule_fit import schedule_spec

    try:
        schedule_spec(schedule.mapping(), input_names)
    except IdentificationError as exc:
        raise FieldCheckError("delay_schedule", schedule_message(str(exc))) from None


def schedule_message(message: str) -> str:
    """The identification package's message about a schedule without its ``delay_schedule``
    prefix (the field path names it): ``"delay_schedule.features: feature 'a/': ..."`` ->
    ``"feature 'a/': ..."``, ``"delay_schedule.inputs: ..."`` -> ``"inputs: ..."``."""
    for prefix in ("delay_schedule.features: ", "delay_schedule.", "delay_schedule: ",
                   "delay schedule: "):
        if message.startswith(prefix):
            return message[len(prefix):]
    return message


@dataclass(frozen=True, slots=True, kw_only=True)
class IdentifySpec:
    """The options of :func:`identification.identify`, as on the ``identify`` command line."""

    output: str = "afr"
    inputs: str = DEFAULT_INPUTS
    basis: str = "quadratic"
    criterion: str = "aic"
    delays: str = "auto"
    max_order: int = 30
    past_lag: int | None = None
    alpha: float = 0.01
    refine: str = "auto"
    selection_budget: int | None = None
    focus: str = "prediction"
    terms: tuple[str, ...] = ()
    delay_schedule: DelayScheduleSpec | None = None

    @property
    def output_names(self) -> tuple[str, ...]:
        return tuple(s.strip() for s in self.output.split(","))

    @property
    def input_names(self) -> tuple[str, ...]:
        return tuple(s.strip() for s in self.inputs.split(","))

    def __post_init__(self) -> None:
        for key in ("output", "inputs"):
            names = [s.strip() for s in getattr(self, key).split(",")]
            if any(not n for n in names) or len(set(names)) != len(names):
                raise FieldCheckError(key, f"expected distinct channel names "
                                           f"(comma-separated or a list); got "
                                           f"{getattr(self, key)!r}")
        both = set(self.output_names) & set(self.input_names)
        if both:
            raise FieldCheckError("inputs", f"channel(s) {sorted(both)} given both as output "
                                            "and input")
        if self.delay_schedule is not None:
            check_delay_schedule(self.delay_schedule, self.input_names)


DELAY_SCHEDULE_SECTION = Section(
    name="identify delay_schedule", factory=DelayScheduleSpec,
    description="A scheduled delay block, as `enginebench identify --delay-schedule`: the delay "
                "of `inputs` varies as v(t) = c_1 f_1 + ... + c_k f_k samples (clipped to [0, "
                "`max_delay`]) with `features` f_k expressions over the input channels; the "
                "coefficients are estimated by maximum likelihood, with standard errors and an "
                "LR test against a constant delay. The model file is then version 2; the streaming "
                "monitor (C or Python) and `enginebench export` (the model and the monitor FMU) "
                "read it.",
    fields=(
        Field(name="inputs", type="names", default="all",
              description="the scheduled inputs, comma-separated or a list, or `all` (every "
                          "input of `identify.inputs`)"),
        Field(name="features", type="str_list", min_items=1,
              description="expressions over the inputs, e.g. `[120/rpm, 1/maf]` (the grammar "
                          "of `terms`)"),
        Field(name="max_delay", type="float", default=SCHEDULE_MAX_DELAY, minimum=0.0,
              exclusive_minimum=True, description="clip of v(t) [samples]"),
    ))


IDENTIFY_SECTION = Section(
    name="identify", factory=IdentifySpec,
    description="Identification of the baseline model, named and defaulted as on `enginebench "
                "identify`.",
    fields=(
        Field(name="output", type="names", default="afr", description="output channel(s), "
              "comma-separated or a list"),
        Field(name="inputs", type="names", default=DEFAULT_INPUTS,
              description="input channels, comma-separated or a list"),
        Field(name="basis", type="str", default="quadratic",
              choices=("linear", "quadratic", "cubic", "cross", "auto"),
              description="input basis"),
        Field(name="criterion", type="str", default="aic", choices=("aic", "bic"),
              description="order and selection criterion"),
        Field(name="delays", type="str", default="auto", choices=("auto", "none"),
              description="estimate delays by tests, or remove none"),
        Field(name="max_order", type="int", default=30, minimum=1, maximum=200,
              description="largest state order tried"),
        Field(name="past_lag", type="int", default=None, minimum=1, maximum=500,
              description="CVA past lag (absent: by AIC of ARX fits; with `focus: simulation` "
                          "and one output, that lag or a halving of it, by the simulation "
                          "criterion)"),
        Field(name="alpha", type="float", default=0.01, minimum=0.0, exclusive_minimum=True,
              maximum=0.5, description="level of the delay tests"),
        Field(name="refine", type="str", default="auto", choices=("auto", "pem", "none"),
              description="prediction-error refinement (one output)"),
        Field(name="selection_budget", type="int", default=None, minimum=1,
              description="most subset regressions of `basis: auto` (absent: the package's)"),
        Field(name="focus", type="str", default="prediction",
              choices=("prediction", "simulation"),
              description="G fitted for the one-step predictor (the monitor's) or on the "
                          "simulation error"),
        Field(name="terms", type="str_list", default=(),
              description="extra basis terms over the inputs, e.g. `[maf/fpw, log(maf)]` "
                          "(+ - * / ^ numbers, log, exp, sqrt)"),
        Field(name="delay_schedule", type="mapping", schema=DELAY_SCHEDULE_SECTION,
              default=None,
              description="a variable delay of some inputs, linear in features of the inputs "
                          "(absent: constant delays)"),
    ))


@dataclass(frozen=True, slots=True, kw_only=True)
class MonitorFaultSpec:
    """One fault parameter: ``NAME:KIND:CHANNEL`` of ``enginebench monitor --fault``."""

    name: str
    kind: str
    channel: str

    @property
    def text(self) -> str:
        return f"{self.name}:{self.kind}:{self.channel}"


MONITOR_FAULT_SECTION = Section(
    name="monitor fault", factory=MonitorFaultSpec,
    description="A fault parameter of the score statistic (Table II).",
    fields=(
        Field(name="name", type="str", pattern=NAME_PATTERN, pattern_text=NAME_PATTERN_TEXT,
              description="label (W_U[name], expectations)"),
        Field(name="kind", type="str", choices=("output_bias", "input_bias", "input_gain"),
              description="parameterisation"),
        Field(name="channel", type="str", description="the data channel it acts on"),
    ))


@dataclass(frozen=True, slots=True, kw_only=True)
class ThresholdRule:
    """The alarm threshold: the chi-square level, a value, or K x the NoFault maximum."""

    alpha: float | None = None
    value: float | None = None
    h0_max_factor: float | None = None

    def __post_init__(self) -> None:
        _exactly_one("monitor.threshold", {"alpha": self.alpha, "value": self.value,
                                           "h0_max_factor": self.h0_max_factor},
                     ("alpha", "value", "h0_max_factor"))

    @property
    def level(self) -> float:
        """The alpha of the chi-square levels (0.01 unless given)."""
        return 0.01 if self.alpha is None else self.alpha

    def describe(self) -> str:
        if self.value is not None:
            return f"value {self.value:g}"
        if self.h0_max_factor is not None:
            return f"{self.h0_max_factor:g} x NoFault maximum"
        return f"chi-square level at alpha {self.level:g}"


THRESHOLD_SECTION = Section(
    name="monitor threshold", factory=ThresholdRule,
    description="One of the three rules; absent: `{alpha: 0.01}`.",
    fields=(
        Field(name="alpha", type="float", default=None, minimum=0.0, exclusive_minimum=True,
              maximum=0.5, description="the chi-square level at this alpha"),
        Field(name="value", type="float", default=None, minimum=0.0, exclusive_minimum=True,
              description="this threshold for every statistic"),
        Field(name="h0_max_factor", type="float", default=None, minimum=0.0,
              exclusive_minimum=True, maximum=1000.0,
              description="K x each statistic's maximum on the baseline's fault-free data "
                          "(the paper's rule: 2 for the bias, 3 for the clog)"),
    ))


@dataclass(frozen=True, slots=True, kw_only=True)
class MonitorSpec:
    """The monitor's options (``enginebench monitor``)."""

    faults: tuple[MonitorFaultSpec, ...] = ()
    window: int | None = None
    glr_window: int | None = None
    glr_min_window: int = 1
    robust: bool = False
    information: str = "expected"
    start: str = "steady"
    burn_in: int | None = None
    threshold: ThresholdRule = ThresholdRule()

    def __post_init__(self) -> None:
        names = [f.name for f in self.faults]
        if len(set(names)) != len(names):
            raise FieldCheckError("faults", f"fault names must be distinct; got {names}")
        if self.glr_window is not None and self.glr_min_window > self.glr_window:
            raise FieldCheckError("glr_min_window", f"must be <= glr_window = {self.glr_window}; "
                                                    f"got {self.glr_min_window}")


MONITOR_SECTION = Section(
    name="monitor", factory=MonitorSpec,
    description="Score-statistic monitoring of the scenario's data with the baseline model.",
    fields=(
        Field(name="faults", type="list", schema=MONITOR_FAULT_SECTION, default=(),
              description="fault parameters (absent: one per scenario fault, by the bench's "
                          "table: afr_sensor_bias -> output_bias on afr, injector_clog -> "
                          "input_gain on fpw)"),
        Field(name="window", type="int", default=None, minimum=1,
              description="also the sliding-window statistic over N samples"),
        Field(name="glr_window", type="int", default=None, minimum=1,
              description="also the window-limited GLR over the onset (L)"),
        Field(name="glr_min_window", type="int", default=1, minimum=1,
              description="shortest GLR segment (m)"),
        Field(name="robust", type="bool", default=False,
              description="also the Huber-robust statistic"),
        Field(name="information", type="str", default="expected",
              choices=("expected", "observed"), description="information in W_U"),
        Field(name="start", type="str", default="steady", choices=("steady", "kalman"),
              description="steady-state predictor after a burn-in, or time-varying Kalman"),
        Field(name="burn_in", type="int", default=None, minimum=0,
              description="start-up samples discarded (absent: the predictor's start-up)"),
        Field(name="threshold", type="mapping", schema=THRESHOLD_SECTION, default=ThresholdRule(),
              description="the alarm threshold rule"),
    ))


@dataclass(frozen=True, slots=True, kw_only=True)
class DetectWithin:
    """A bound on the detection delay: samples, seconds, or F x the theoretical least N."""

    samples: int | None = None
    seconds: float | None = None
    theory_factor: float | None = None

    def __post_init__(self) -> None:
        which = _exactly_one("expect.detect_within", {
            "samples": self.samples, "seconds": self.seconds,
            "theory_factor": self.theory_factor}, ("samples", "seconds", "theory_factor"))
        if which is None:
            raise FieldCheckError("samples", "give samples, seconds or theory_factor")


DETECT_SECTION = Section(
    name="expect detect_within", factory=DetectWithin,
    description="The detection delay after the fault onset must be at most this.",
    fields=(
        Field(name="samples", type="int", default=None, minimum=0, description="samples"),
        Field(name="seconds", type="float", default=None, minimum=0.0, description="seconds"),
        Field(name="theory_factor", type="float", default=None, minimum=0.0,
              exclusive_minimum=True,
              description="F x the least N of the noncentral chi-square theory (eq. 20, power "
                          "0.9) at the threshold in use, from the baseline's information and "
                          "the fault's size"),
    ))


@dataclass(frozen=True, slots=True, kw_only=True)
class ChannelMean:
    """The mean of a simulated channel over a time window must lie in a range."""

    channel: str
    between: tuple[float, float]
    range: tuple[float, float]

    def __post_init__(self) -> None:
        for key in ("between", "range"):
            lo, hi = getattr(self, key)
            if lo > hi:
                raise FieldCheckError(key, f"expected [low, high] with low <= high; got "
                                           f"[{lo:g}, {hi:g}]")


CHANNEL_MEAN_SECTION = Section(
    name="expect channel_mean", factory=ChannelMean,
    description="A check on the simulated channels (trims, afr).",
    fields=(
        Field(name="channel", type="str", description="dataset channel"),
        Field(name="between", type="float_list", min_items=2, max_items=2, minimum=0.0,
              description="[t0, t1] in seconds"),
        Field(name="range", type="float_list", min_items=2, max_items=2,
              description="[low, high] of the mean"),
    ))


@dataclass(frozen=True, slots=True, kw_only=True)
class Expectations:
    """What must happen; every check present is evaluated and reported."""

    statistic: str = "cumulative"
    alarm: bool | None = None
    no_alarm_before: str | None = None
    detect_within: DetectWithin | None = None
    slope_ratio: tuple[float, float] | None = None
    isolated: tuple[str, ...] | None = None
    h0_max_below: float | None = None
    theta_hat: dict | None = None
    channel_mean: tuple[ChannelMean, ...] = ()
    order: tuple[float, float] | None = None
    delays: dict | None = None

    def __post_init__(self) -> None:
        if self.no_alarm_before is not None and self.no_alarm_before != "onset":
            try:
                t = float(self.no_alarm_before)
            except ValueError:
                raise FieldCheckError("no_alarm_before", f"expected 'onset' or a time in "
                                                         f"seconds; got {self.no_alarm_before!r}"
                                      ) from None
            if not (math.isfinite(t) and t >= 0):
                raise FieldCheckError("no_alarm_before", f"expected a time >= 0; got {t:g}")
        for key in ("slope_ratio", "order"):
            pair = getattr(self, key)
            if pair is not None and pair[0] > pair[1]:
                raise FieldCheckError(key, "expected [low, high] with low <= high")

    @property
    def names(self) -> tuple[str, ...]:
        """The checks present, in report order."""
        return tuple(n for n in ("alarm", "no_alarm_before", "detect_within", "slope_ratio",
                                 "isolated", "h0_max_below", "theta_hat", "channel_mean",
                                 "order", "delays")
                     if getattr(self, n) not in (None, ()))


EXPECT_SECTION = Section(
    name="expect", factory=Expectations,
    description="Checks that make the scenario pass or fail; each failure is reported with the "
                "measured and the expected value. The alarm checks judge `statistic` (the "
                "cumulative W_U by default) at its threshold in use.",
    fields=(
        Field(name="statistic", type="str", default="cumulative", choices=STATISTIC_NAMES,
              description="the statistic the alarm checks judge (window, glr and robust need "
                          "their monitor options)"),
        Field(name="alarm", type="bool", default=None,
              description="an alarm at or after the fault onset (no fault: anywhere) must "
                          "(true) or must not (false) happen"),
        Field(name="no_alarm_before", type="str", default=None, numbers_as_text=True,
              pattern=r"onset|[0-9.eE+]+", pattern_text="`onset` or a time in seconds",
              description="no alarm episode may start before this time"),
        Field(name="detect_within", type="mapping", schema=DETECT_SECTION, default=None,
              description="bound on the detection delay"),
        Field(name="slope_ratio", type="float_list", min_items=2, max_items=2, default=None,
              description="[low, high] of the measured W_U slope after the onset over delta_s"),
        Field(name="isolated", type="str_list", default=None,
              description="the faults whose nuisance-projected tests exceed their threshold at "
                          "the end: exactly these (§VIII)"),
        Field(name="h0_max_below", type="float", default=None, minimum=0.0,
              description="the maximum of W_U on the baseline's fault-free data must be below "
                          "this"),
        Field(name="theta_hat", type="range_map", default=None,
              description="{fault: [low, high]} of the one-step estimate theta0 + I^-1 U"),
        Field(name="channel_mean", type="list", schema=CHANNEL_MEAN_SECTION, default=(),
              description="means of simulated channels over time windows"),
        Field(name="order", type="float_list", min_items=2, max_items=2, default=None,
              minimum=0.0, description="[low, high] of the baseline model's state order (Fig. 1)"),
        Field(name="delays", type="range_map", default=None, minimum=0.0,
              description="{input: [low, high]} of the baseline's estimated input delays "
                          "[samples]"),
    ))

@dataclass(frozen=True, slots=True, kw_only=True)
class PlantSpec:
    """What the bench simulates (``plant:``): ``engine``, ``surrogate`` or ``fmu``.

    ``fmu`` is the engine FMU's path (relative to the scenario file), ``map`` renames its
    variables: ``{interface name: the FMU's name}`` (fmus/INTERFACE.md's names).
    """

    kind: str = "engine"
    fmu: str | None = None
    map: dict | None = None


def _plant(kind: str):  # a Choice option's factory
    def make(**values: object) -> PlantSpec:
        return PlantSpec(kind=kind, **values)  # type: ignore[arg-type]
    return make


PLANT_CHOICE = Choice(
    name="plant", options={
        "engine": Section(name="plant engine", factory=_plant("engine"), fields=(),
                          description="The built-in engine and ECU FMUs."),
        "surrogate": Section(
            name="plant surrogate", factory=_plant("surrogate"), fields=(),
            description="The baseline model simulated with Gaussian innovations of its "
                        "covariance, driven by the inputs recorded in the baseline's engine run "
                        "(the linear-Gaussian theory holds exactly)."),
        "fmu": Section(
            name="plant fmu", factory=_plant("fmu"), description="An engine FMU of one's own "
            "(FMI 2.0 co-simulation) with the ECU FMU in the loop.",
            fields=(Field(name="fmu", type="str", description="the engine FMU (.fmu), relative "
                          "to the scenario file"),
                    Field(name="map", type="str_map", default=None,
                          description="{interface name: FMU variable name} for the variables "
                                      "named otherwise than fmus/INTERFACE.md"))),
    }, implied_by={"fmu": "fmu"},
    description="`engine` (the default), `surrogate` or `{fmu: PATH, map: {...}}` (short for "
                "`{kind: fmu, ...}`).")

#: The sections a scenario file may have beyond the simulation's.
SUITE_SECTIONS: tuple[Field, ...] = (
    Field(name="baseline", type="mapping", schema=BASELINE_SECTION, default=None,
          description="where the monitoring model comes from (absent: the NoFault twin)"),
    Field(name="identify", type="mapping", schema=IDENTIFY_SECTION, default=IdentifySpec(),
          description="identification of the baseline model"),
    Field(name="monitor", type="mapping", schema=MONITOR_SECTION, default=MonitorSpec(),
          description="the monitor and its threshold rule"),
    Field(name="expect", type="mapping", schema=EXPECT_SECTION, default=None,
          description="checks that make the scenario pass or fail"),
    Field(name="tags", type="str_list", default=(), pattern=NAME_PATTERN,
          pattern_text=NAME_PATTERN_TEXT, description="labels for `--tags` and `pytest -m`"),
    Field(name="plant", type="mapping", schema=PLANT_CHOICE, default=PlantSpec(),
          description="what is simulated: `engine`, `surrogate` (the baseline model) or an "
                      "engine FMU of one's own"),
)

#: The whole scenario file: the simulation and the virtual test.
SUITE_SCHEMA: Section = SCENARIO_SCHEMA.with_fields(*SUITE_SECTIONS)
