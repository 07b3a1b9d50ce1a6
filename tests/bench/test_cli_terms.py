"""Extra basis terms from the command line and scenario files (``identify --terms``,
``identify: {terms: [...]}``): the model carries them by name, a malformed one is a one-line
error naming it, exit 2, no model file."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from bench.cli import main
from bench.suite.load import load_runs

from cli_checks import assert_user_error


@pytest.fixture(scope="module")
def recording(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A plain CSV of y driven by the ratio a / b (first order, 10 ms)."""
    rng = np.random.default_rng(3)
    n = 3000
    a = 1.5 + 0.5 * rng.random(n)
    b = 1.0 + 0.5 * rng.random(n)
    y = np.zeros(n)
    for t in range(1, n):
        y[t] = 0.7 * y[t - 1] + 0.8 * a[t - 1] / b[t - 1]
    y += 0.01 * rng.standard_normal(n)
    path = tmp_path_factory.mktemp("terms") / "rec.csv"
    np.savetxt(path, np.column_stack([np.arange(n) * 0.01, a, b, y]), delimiter=",",
               header="time,a,b,y", comments="")
    return path


def test_identify_with_extra_terms(recording: Path, tmp_path: Path,
                                   capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "m.json"
    rc = main(["identify", str(recording), "-o", str(out), "--output", "y", "--inputs", "a,b",
               "--basis", "linear", "--terms", "a/b, log(a)", "--max-order", "4"])
    assert rc == 0, capsys.readouterr().err
    model = json.loads(out.read_text())
    assert {"expr": "a/b"} in model["basis"]["terms"] and {"expr": "log(a)"} in \
        model["basis"]["terms"]


@pytest.mark.parametrize("terms,why", [("a/", "'a/': the expression ends too early"),
                                       ("c/a", "'c/a': unknown channel 'c'"),
                                       ("a", "repeated: ['a']")])
def test_a_bad_term_is_a_one_line_error(recording: Path, tmp_path: Path,
                                        capsys: pytest.CaptureFixture[str], terms: str,
                                        why: str) -> None:
    out = tmp_path / "m.json"
    rc = main(["identify", str(recording), "-o", str(out), "--output", "y", "--inputs", "a,b",
               "--basis", "linear", "--terms", terms])
    assert_user_error(capsys, rc, why, str(recording))
    assert not out.exists()


def test_not_with_basis_auto(recording: Path, tmp_path: Path,
                             capsys: pytest.CaptureFixture[str]) -> None:
    rc = main(["identify", str(recording), "-o", str(tmp_path / "m.json"), "--output", "y",
               "--inputs", "a,b", "--basis", "auto", "--terms", "a/b"])
    assert_user_error(capsys, rc, "cannot be added to basis 'auto'")


def test_scenario_identify_terms(tmp_path: Path) -> None:
    p = tmp_path / "s.yaml"
    p.write_text("name: s\nduration: 3\nprofile: {kind: constant, operating_point: {rpm: 1500, "
                 "TPS: 8}}\nidentify: {terms: [maf/fpw, 'log(maf)']}\n", encoding="utf-8")
    (run,) = load_runs(p)
    assert run.identify.terms == ("maf/fpw", "log(maf)")


def test_a_suite_run_identifies_with_the_terms(tmp_path: Path,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    """The baseline of a virtual test gets the extra terms; a bad one names identify.terms."""
    from short_scenario import SHORT

    good = tmp_path / "good.yaml"
    good.write_text(f"name: good\n{SHORT}identify: {{basis: linear, terms: [maf/fpw]}}\n",
                    encoding="utf-8")
    rc = main(["run", str(good), "--out", str(tmp_path / "out"), "--jobs", "1"])
    assert rc == 0, capsys.readouterr().err
    model = json.loads((tmp_path / "out" / "good" / "model.json").read_text())
    assert {"expr": "maf/fpw"} in model["basis"]["terms"]
    bad = tmp_path / "bad.yaml"
    bad.write_text(f"name: bad\n{SHORT}identify: {{basis: linear, terms: ['maf/(fpw']}}\n",
                   encoding="utf-8")
    rc = main(["run", str(bad), "--out", str(tmp_path / "out"), "--jobs", "1"])
    line = assert_user_error(capsys, rc, "identify.terms", "'maf/(fpw'")
    assert "bad.yaml" in line
