"""Scenario schema: strict validation with file/line/field messages, defaults, extension, README."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from bench.errors import ScenarioError
from bench.excitation import ConstantProfile, IdentificationProfile, StepsProfile
from bench.faults import AfrSensorBias, InjectorClog
from bench.readme import extract_section, render_section
from bench.scenario import (SCENARIO_SCHEMA, default_scenario, load_scenario, parse_scenario,
                            schema_markdown)
from bench.schema import Field, Section

ROOT = Path(__file__).resolve().parents[2]
GOOD = """\
name: ok
seed: 3
duration: 20
profile:
  kind: constant
  operating_point: {rpm: 2000, TPS: 12}
ecu: {closed_loop: true, trim_limit: 0.25}
faults:
  - {kind: afr_sensor_bias, size: 0.2, onset: 5.0}
  - {kind: injector_clog, gamma: 0.7, onset: 5.0, ramp: 0}
injection: recorded
noise: false
"""


def test_good_scenario_builds_frozen_dataclass() -> None:
    sc = parse_scenario(GOOD, "good.yaml")
    assert sc.samples == 2000 and sc.sample_time == 0.01 and sc.seed == 3
    assert isinstance(sc.profile, ConstantProfile) and sc.profile.operating_point.rpm == 2000.0
    assert sc.faults == (AfrSensorBias(size=0.2, onset=5.0), InjectorClog(gamma=0.7, onset=5.0))
    assert sc.injection == "recorded" and sc.noise is False and sc.text == GOOD
    with pytest.raises(AttributeError):
        sc.seed = 4  # type: ignore[misc]


# (case, yaml, expected line, expected field, words the message must contain)
BAD = [
    ("unknown top key", GOOD + "colour: red\n", 13, "colour",
     ["unknown key 'colour'", "allowed keys: name, seed"]),
    ("unknown nested key", GOOD.replace("trim_limit: 0.25", "trim_limt: 0.25"), 7,
     "ecu.trim_limt", ["unknown key 'trim_limt'", "trim_limit"]),
    ("wrong type", GOOD.replace("seed: 3", "seed: three"), 2, "seed", ["expected int"]),
    ("bool is not int", GOOD.replace("seed: 3", "seed: true"), 2, "seed", ["expected int"]),
    ("out of range", GOOD.replace("trim_limit: 0.25", "trim_limit: 1.5"), 7, "ecu.trim_limit",
     ["out of range", "<= 1"]),
    ("negative duration", GOOD.replace("duration: 20", "duration: -20"), 3, "duration",
     ["out of range", "> 0"]),
    ("unknown fault kind", GOOD.replace("kind: afr_sensor_bias", "kind: spark_plug"), 9,
     "faults[0].kind", ["unknown fault kind 'spark_plug'", "afr_sensor_bias, injector_clog"]),
    ("unknown profile kind", GOOD.replace("kind: constant", "kind: sine"), 5, "profile.kind",
     ["unknown profile kind 'sine'", "identification, constant, steps"]),
    ("bad choice", GOOD.replace("injection: recorded", "injection: later"), 11, "injection",
     ["allowed values: in_loop, recorded"]),
    ("missing required", GOOD.replace("name: ok\n", ""), 1, "name", ["missing required key"]),
    ("duplicate key", GOOD + "seed: 4\n", 13, "seed", ["duplicate key"]),
    ("duplicate fault", GOOD.replace("kind: injector_clog, gamma: 0.7",
                                     "kind: afr_sensor_bias, size: 0.1"), 10, "faults[1]",
     ["at most one fault of each kind"]),
    ("both lengths", GOOD + "samples: 100\n", 13, "samples", ["not both"]),
    ("not a multiple", GOOD.replace("duration: 20", "duration: 20.005"), 3, "duration",
     ["multiple of sample_time"]),
    ("fault size wrong type", GOOD.replace("size: 0.2", "size: big"), 9, "faults[0].size",
     ["expected float"]),
    ("negative onset", GOOD.replace("onset: 5.0, ramp", "onset: -1, ramp"), 10,
     "faults[1].onset", ["out of range"]),
    ("steps out of order", "name: s\nduration: 10\nprofile:\n  kind: steps\n  steps:\n"
     "    - {time: 0, rpm: 2000, TPS: 10}\n    - {time: 5, TPS: 12}\n    - {time: 3, TPS: 8}\n",
     5, "profile.steps", ["increase strictly"]),
    ("hold min > max", "name: s\nprofile:\n  kind: identification\n  tps_hold: [2.0, 0.5]\n", 4,
     "profile.tps_hold", ["min <= max"]),
    ("hold list length", "name: s\nprofile:\n  kind: identification\n  sa_hold: [1.0]\n", 4,
     "profile.sa_hold", ["exactly 2"]),
    ("constant needs length", "name: s\nprofile: {kind: constant, operating_point: "
     "{rpm: 900, TPS: 3}}\n", 2, "profile", ["needs duration or samples"]),
    ("too short identification", "name: s\nduration: 100\nprofile: identification\n", 2,
     "duration", ["needs at least"]),
    ("mapping expected", GOOD.replace("ecu: {closed_loop: true, trim_limit: 0.25}", "ecu: 3"), 7,
     "ecu", ["expected a mapping"]),
]


@pytest.mark.parametrize("case,text,line,field,words", BAD, ids=[b[0] for b in BAD])
def test_bad_input_names_file_line_field(case: str, text: str, line: int, field: str,
                                         words: list[str]) -> None:
    with pytest.raises(ScenarioError) as info:
        parse_scenario(text, "bad.yaml")
    err = info.value
    assert (err.path, err.line, err.field) == ("bad.yaml", line, field)
    message = str(err)
    assert message.startswith(f"bad.yaml:{line}: field '{field}': ")
    for w in words:
        assert w in message


def test_malformed_yaml_has_line() -> None:
    with pytest.raises(ScenarioError) as info:
        parse_scenario("name: a\nprofile: [identification\nseed: 1\n", "m.yaml")
    assert info.value.line is not None and info.value.line >= 2
    assert str(info.value).startswith(f"m.yaml:{info.value.line}: malformed YAML")


def test_empty_and_missing_files(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError, match="empty"):
        parse_scenario("", "e.yaml")
    with pytest.raises(ScenarioError, match="no such scenario file"):
        load_scenario(tmp_path / "absent.yaml")
    with pytest.raises(ScenarioError, match="expected a mapping"):
        parse_scenario("- a\n- b\n", "list.yaml")


def test_defaults_are_the_interface_defaults() -> None:
    sc = parse_scenario("name: d\nprofile: identification\n")
    assert sc.samples == 117_230 and sc.sample_time == 0.01 and sc.seed == 0
    assert sc.injection == "in_loop" and sc.noise is True and sc.faults == ()
    # the bench sets the two calibration keys of the issue; the rest stay the FMU's defaults
    assert sc.ecu.parameters() == {"closed_loop": True, "trim_limit": 0.25}
    assert sc.engine.parameters() == {"internal_step": 0.001}
    full = parse_scenario("name: d\nprofile: identification\necu: {kp: 0.3, ltft_enable: false, "
                          "air_observer: false}\nengine: {deadtime_scale: 1.0, p_amb: 95}\n")
    assert full.ecu.parameters() == {"closed_loop": True, "trim_limit": 0.25, "kp": 0.3,
                                     "ltft_enable": False, "air_observer": False}
    assert full.engine.parameters() == {"internal_step": 0.001, "deadtime_scale": 1.0,
                                        "p_amb": 95.0}
    assert isinstance(sc.profile, IdentificationProfile)


def test_steps_profile_and_shorthand() -> None:
    sc = parse_scenario("name: s\nsamples: 500\nprofile:\n  kind: steps\n  steps:\n"
                        "    - {time: 0, rpm: 2000, TPS: 10}\n    - {time: 2, fuel_multiplier: 1.2}\n")
    assert isinstance(sc.profile, StepsProfile) and len(sc.profile.steps) == 2
    assert sc.profile.steps[1].TPS is None and sc.profile.steps[1].fuel_multiplier == 1.2
    assert sc.duration == 5.0


def test_unknown_section_rejected_unless_registered() -> None:
    text = "name: x\nprofile: identification\nmonitoring:\n  window: 500\n"
    with pytest.raises(ScenarioError, match="unknown key 'monitoring'"):
        parse_scenario(text)
    monitoring = Section(name="monitoring", fields=(
        Field(name="window", type="int", minimum=1, description="window [samples]"),))
    schema = SCENARIO_SCHEMA.with_fields(Field(name="monitoring", type="mapping",
                                               schema=monitoring, default=None,
                                               description="monitoring settings"))
    sc = parse_scenario(text, schema=schema)
    assert sc.sections == {"monitoring": {"window": 500}}
    with pytest.raises(ScenarioError) as info:
        parse_scenario(text.replace("window: 500", "window: 0"), "m.yaml", schema=schema)
    assert (info.value.line, info.value.field) == (4, "monitoring.window")


# scenarios/paper/ and scenarios/bench/: files with `extends:` and test sections, read as the suite
# reads them (every run of a file; a sweep's runs are named `stem[...]`)
COMMITTED = sorted((ROOT / "scenarios").rglob("*.yaml"))


@pytest.mark.parametrize("path", COMMITTED, ids=lambda p: str(p.relative_to(ROOT / "scenarios")))
def test_committed_scenarios_load(path: Path) -> None:
    from bench.suite.load import load_runs

    runs = load_runs(path)
    assert all(r.name.partition("[")[0] == path.stem for r in runs)


def test_committed_scenario_set_is_complete() -> None:
    from bench.suite.load import load_runs

    loaded = {r.name: r.scenario for p in COMMITTED for r in load_runs(p)}
    kinds = {(tuple(sorted(f.kind for f in s.faults)), s.injection) for s in loaded.values()}
    for need in [((), "in_loop"), (("afr_sensor_bias",), "in_loop"),
                 (("injector_clog",), "in_loop"),
                 (("afr_sensor_bias", "injector_clog"), "in_loop"),
                 (("afr_sensor_bias",), "recorded"), (("injector_clog",), "recorded")]:
        assert need in kinds
    ident = [s for s in loaded.values() if isinstance(s.profile, IdentificationProfile)]
    assert {s.seed for s in ident} == {2026}  # same excitation, only the fault differs


def test_default_scenario_is_package_data() -> None:
    sc = default_scenario()
    assert sc.samples == 117_230 and isinstance(sc.profile, IdentificationProfile)
    assert any(f.kind == "injector_clog" for f in sc.faults) and sc.injection == "in_loop"
    pyproject = (ROOT / "pyproject.toml").read_text()
    assert re.search(r'bench = \[[^\]]*"default_scenario.yaml"', pyproject)


def test_readme_section_matches_declarations() -> None:
    section = extract_section((ROOT / "README.md").read_text(encoding="utf-8"))
    assert section == render_section(), "run: python -m bench.readme"
    for f in SCENARIO_SCHEMA.fields:
        assert f"| `{f.name}` |" in schema_markdown()


def test_documented_fmu_defaults_match_the_fmus(fmu_paths) -> None:
    """Each optional engine/ecu key documents the FMU default in brackets; it must be the start
    value in the FMU's modelDescription.xml (and the key must be an FMU parameter/input)."""
    from fmpy import read_model_description

    from bench.scenario import ECU_SECTION, ENGINE_SECTION

    for section, path in [(ENGINE_SECTION, fmu_paths[0]), (ECU_SECTION, fmu_paths[1])]:
        starts = {v.name: (v.causality, v.start)
                  for v in read_model_description(str(path)).modelVariables}
        for f in section.fields:
            causality, start = starts[f.name]
            assert causality in ("parameter", "input"), f.name
            if f.default is None:
                doc = re.search(r"\[([^\]]+)\]$", f.description)
                assert doc, f.name
                value = {"true": True, "false": False}.get(doc.group(1), None)
                if value is None:
                    assert float(doc.group(1)) == pytest.approx(float(start)), f.name
                else:
                    assert value == (start == "true"), f.name


def _numeric_fields():
    from bench.scenario import ECU_SECTION, ENGINE_SECTION, IDENTIFICATION_SECTION

    for prefix, section in [("ecu", ECU_SECTION), ("engine", ENGINE_SECTION),
                            ("profile", IDENTIFICATION_SECTION)]:
        for f in section.fields:
            if f.type in ("int", "float") and (f.minimum is not None or f.maximum is not None):
                yield prefix, f


@pytest.mark.parametrize("prefix,f", list(_numeric_fields()),
                         ids=lambda x: x if isinstance(x, str) else x.name)
def test_every_declared_bound_is_enforced(prefix: str, f: Field) -> None:
    """Meta-test over the declaration table: a value just outside each bound is rejected with
    the field's path and line; the type is enforced (a string is rejected)."""
    head = "name: b\n" + ("profile: identification\n" if prefix != "profile" else "")
    opener = "profile:\n  kind: identification\n" if prefix == "profile" else f"{prefix}:\n"

    def text(v: str) -> str:
        return head + opener + f"  {f.name}: {v}\n"

    line = 4  # the field's own line in both layouts
    bad = []
    if f.minimum is not None:
        bad.append(f.minimum - (0 if f.exclusive_minimum else 1))
    if f.maximum is not None:
        bad.append(f.maximum + (0 if f.exclusive_maximum else 1))
    for value in bad:
        shown = int(value) if f.type == "int" else float(value)
        with pytest.raises(ScenarioError) as info:
            parse_scenario(text(repr(shown)), "b.yaml")
        assert (info.value.line, info.value.field) == (line, f"{prefix}.{f.name}")
        assert "out of range" in str(info.value)
    with pytest.raises(ScenarioError, match=f"expected {f.type}"):
        parse_scenario(text("'12'"), "b.yaml")


def test_readme_generator_cli(tmp_path, monkeypatch, capsys) -> None:
    """``python -m bench.readme``: ``--help`` prints usage and writes no file (it once wrote the
    schema to a file named ``--help``); a missing README is exit 2 naming it, nothing written;
    an existing one gets the section between the markers, the rest kept."""
    from bench.readme import END, START, main

    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as exc:
        main(["--help"])
    assert exc.value.code == 0
    assert list(tmp_path.iterdir()) == []
    assert main(["nosuch.md"]) == 2
    assert "nosuch.md: no such file" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []
    readme = tmp_path / "R.md"
    readme.write_text(f"# Title\n\n{START}\nold\n{END}\n\nafter\n", encoding="utf-8")
    assert main([str(readme)]) == 0
    text = readme.read_text(encoding="utf-8")
    assert text.startswith("# Title\n") and text.endswith("\nafter\n")
    assert extract_section(text) == render_section()
    assert [p.name for p in tmp_path.iterdir()] == ["R.md"]
