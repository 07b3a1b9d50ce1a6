"""The scenario report (``enginebench run --report DIR``, :mod:`bench.report`): the HTML parses,
every figure is there for the scenarios that have its parts, nothing refers to the network, the
JSON holds the numbers the tables show, a warm rerun draws nothing, bad ``--report`` paths are
one-line errors before anything runs, and headless Chromium renders the figures.

The suite is short (the 300 s scenario of :mod:`short_scenario`): a clog with the paper's rule,
a two-point sweep of its size, the same clog on a baseline identified without delays removed
(a second criterion curve on the same data: the Fig. 1 group), and a fault-free run monitored
for both faults (the §VIII isolation figure).
"""

from __future__ import annotations

import base64
import html.parser
import json
import re
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

import pytest

from bench.cli import main
from bench.report.html import fmt
from bench.suite.load import discover, load_runs
from bench.suite.runner import SuiteResult, run_suite

from short_scenario import CLOG as CLOG_FAULT
from short_scenario import CLOG_CHECKS, SHORT

FILES = {
    "clog.yaml": f"name: clog\n{SHORT}{CLOG_FAULT}{CLOG_CHECKS}tags: [ci]\n",
    "clog_sizes.yaml": "extends: clog.yaml\nname: clog_sizes\nexpect: {alarm: true}\n"
                       "sweep:\n  faults[0].gamma: [0.7, 0.8]\n",
    "clog_no_delays.yaml": "extends: clog.yaml\nname: clog_no_delays\n"
                           "identify: {delays: none}\nexpect: {alarm: true}\n",
    "nofault.yaml": f"name: nofault\n{SHORT}faults: []\nmonitor:\n  threshold: {{value: 60}}\n"
                    "expect: {alarm: false}\n",
}
#: Figures every page has, and those of the parts some scenarios have.
EVERY_PAGE = {"criterion", "statistic-nofault", "gradient-outliers", "channels"}
WITH_FAULT = {"statistic-fault"}
SEVERAL_FAULTS = {"isolation"}


@dataclass(frozen=True)
class Report:
    dir: Path
    suite: SuiteResult
    json: dict

    def page(self, run_id: str) -> str:
        return (self.dir / f"{run_id}.html").read_text(encoding="utf-8")


class _Page(html.parser.HTMLParser):
    """Checks that every non-void element is closed in order; collects figures, links, the
    ``data-key`` cells of each table and the image sources."""

    VOID = {"meta", "img", "br", "hr", "link", "input", "col", "area", "base", "source", "wbr"}

    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.stack: list[str] = []
        self.figures: list[str] = []
        self.images: list[str] = []
        self.links: list[str] = []
        self.cells: dict[str, dict[str, str]] = {}  # table id -> data-key -> text
        self.rows: list[dict[str, str]] = []        # index rows: data-key -> text
        self._table: list[str] = []
        self._key: str | None = None
        self._text: list[str] = []

    def handle_starttag(self, tag: str, attrs: list) -> None:
        a = dict(attrs)
        if tag not in self.VOID:
            self.stack.append(tag)
        if tag == "table":
            self._table.append(a.get("id") or a.get("data-table") or "")
        if tag == "tr" and "data-run" in a:
            self.rows.append({"run_id": a["data-run"]})
        if tag == "figure":
            self.figures.append(a["data-figure"])
        if tag == "img":
            self.images.append(a["src"])
        if tag == "a":
            self.links.append(a["href"])
        if tag == "td" and "data-key" in a:
            self._key, self._text = a["data-key"], []

    def handle_endtag(self, tag: str) -> None:
        assert self.stack and self.stack[-1] == tag, f"</{tag}> closes {self.stack[-1:]}"
        self.stack.pop()
        if tag == "td" and self._key is not None:
            text = "".join(self._text)
            self.cells.setdefault(self._table[-1] if self._table else "", {})[self._key] = text
            if self.rows and self._table and self._table[-1] == "runs":
                self.rows[-1][self._key] = text
            self._key = None
        if tag == "table":
            self._table.pop()

    def handle_data(self, data: str) -> None:
        if self._key is not None:
            self._text.append(data)


def parse(text: str) -> _Page:
    p = _Page()
    p.feed(text)
    p.close()
    assert p.stack == [], f"unclosed elements {p.stack}"
    assert text.startswith("<!DOCTYPE html>")
    return p


@pytest.fixture(scope="module")
def report(tmp_path_factory: pytest.TempPathFactory) -> Report:
    from bench.report.write import write_report

    root = tmp_path_factory.mktemp("report")
    for name, text in FILES.items():
        (root / "suite").mkdir(exist_ok=True)
        (root / "suite" / name).write_text(text, encoding="utf-8")
    runs = [r for f in discover([root / "suite"]) for r in load_runs(f)]
    suite = run_suite(runs, out_dir=root / "out", cache_dir=root / "cache", jobs=1, report=True)
    write_report(suite.runs, runs, root / "report", suite=suite, cache_dir=root / "cache",
                 command="enginebench run suite --report report")
    data = json.loads((root / "report" / "report.json").read_text(encoding="utf-8"))
    return Report(dir=root / "report", suite=suite, json=data)


def test_every_page_parses_and_links_resolve(report: Report) -> None:
    index = parse((report.dir / "index.html").read_text(encoding="utf-8"))
    run_ids = [r.run_id for r in report.suite.runs]
    assert sorted(r["run_id"] for r in index.rows) == sorted(run_ids)
    for link in index.links:
        assert (report.dir / link).is_file(), link
    for run_id in run_ids:
        page = parse(report.page(run_id))
        assert "index.html" in page.links


def test_failures_come_first_in_the_index(report: Report) -> None:
    verdicts = [r["passed"] for r in report.json["index"]]
    assert verdicts == sorted(verdicts)  # False (failed) before True


def test_each_scenario_has_the_figures_of_its_parts(report: Report) -> None:
    for r in report.suite.runs:
        page = parse(report.page(r.run_id))
        want = set(EVERY_PAGE)
        if r.measurement["onset_time"] is not None:
            want |= WITH_FAULT
        if len(r.measurement["faults"]) > 1:
            want |= SEVERAL_FAULTS
        assert want <= set(page.figures), (r.name, page.figures)
        for src in page.images:
            assert src.startswith("data:image/png;base64,")
            assert base64.b64decode(src.split(",", 1)[1])[:8] == b"\x89PNG\r\n\x1a\n"
        if r.measurement["onset_time"] is None:
            assert not WITH_FAULT & set(page.figures)
    assert "isolation" in parse(report.page("nofault")).figures


def test_groups_across_scenarios(report: Report) -> None:
    """The sweep's detection delay against gamma, and the clog's two baselines (delays removed
    and not) as two criterion curves on one axis (Fig. 1)."""
    groups = {g["kind"]: g for g in report.json["groups"]}
    sweep = groups["sweep"]
    assert sweep["axis"] == "gamma" and [p["x"] for p in sweep["points"]] == [0.7, 0.8]
    assert all(p["delay_s"] is not None and p["least_s"] is not None for p in sweep["points"])
    labels = [c["label"] for c in groups["criterion"]["curves"]]
    assert any("delays removed" in x for x in labels)
    assert any("delays not removed" in x for x in labels)
    index = parse((report.dir / "index.html").read_text(encoding="utf-8"))
    assert {"sweep-detection", "criterion"} <= set(index.figures)


def test_nothing_refers_to_the_network(report: Report) -> None:
    for p in report.dir.iterdir():
        text = p.read_bytes()
        assert b"http://" not in text and b"https://" not in text, p.name
        if p.suffix == ".html":
            assert not re.search(rb"<(script|link)\b", text), p.name
            assert not re.search(rb"\bsrc=\"(?!data:)", text), p.name


def test_the_tables_show_the_numbers_of_the_json(report: Report) -> None:
    index = parse((report.dir / "index.html").read_text(encoding="utf-8"))
    by_id = {r["run_id"]: r for r in report.json["index"]}
    for row in index.rows:
        want = by_id[row["run_id"]]
        for key, text in row.items():
            if key in ("run_id", "verdict"):
                continue
            assert text == fmt(want[key]), (row["run_id"], key)
        assert row["verdict"] == want["verdict"]
    for run in report.json["runs"]:
        page = parse(report.page(run["run_id"]))
        numbers = page.cells["numbers"]
        assert numbers, run["run_id"]
        for key, text in numbers.items():
            assert text == fmt(run["numbers"][key]), (run["run_id"], key)
        info = page.cells["information_per_sample"]
        for key, text in info.items():
            i, j = map(int, re.findall(r"\d+", key))
            assert text == fmt(run["numbers"]["information_per_sample"][i][j])
        # and the measurement the suite judged: the JSON is the run's own numbers
        m = next(r.measurement for r in report.suite.runs if r.run_id == run["run_id"])
        assert run["numbers"]["delta_s"] == (m["theory"] or {}).get("delta_s")
        assert run["numbers"]["slope_ratio"] == m["slope_ratio"]
        assert run["numbers"]["h0_max"] == m["nofault_max"]


def test_identification_and_reproducibility_blocks(report: Report) -> None:
    run = next(r for r in report.json["runs"] if r["run_id"] == "clog")
    ident = run["identification"]
    assert ident["criterion_curve"] and ident["order"] >= 1 and ident["selected_terms"]
    tests = ident["delay_tests"]
    assert set(tests) == set(ident["delays"])
    for ch, seq in tests.items():
        assert all(0.0 <= t["pvalue"] <= 1.0 for t in seq if t["pvalue"] is not None)
    rep = run["reproducibility"]
    assert rep["seed"] == 3 and len(rep["fmu_sha256"]["engine"]) == 64
    assert rep["command"] == "enginebench run suite --report report"
    page = report.page("clog")
    assert "name: clog" in page and rep["fmu_sha256"]["engine"] in page
    no_delays = next(r for r in report.json["runs"] if r["run_id"] == "clog_no_delays")
    assert no_delays["identification"]["delay_tests"] is None  # delays given, not tested


def test_a_warm_rerun_draws_nothing(report: Report, tmp_path: Path,
                                    monkeypatch: pytest.MonkeyPatch) -> None:
    import bench.report.figures as figures

    def refuse(*args: object, **kwargs: object) -> None:
        raise AssertionError("a warm run drew a figure")

    for name in ("criterion_curves", "statistic_nofault", "statistic_fault", "gradient_outliers",
                 "isolation", "channels", "sweep_detection"):
        monkeypatch.setattr(figures, name, refuse)
    from bench.report.write import write_report

    cache = report.dir.parent / "cache"
    runs = [r for f in discover([report.dir.parent / "suite"]) for r in load_runs(f)]
    suite = run_suite(runs, out_dir=tmp_path / "out", cache_dir=cache, jobs=1, report=True)
    write_report(suite.runs, runs, tmp_path / "report", suite=suite, cache_dir=cache,
                 command="enginebench run suite --report report")
    elapsed = re.compile(r"; [0-9.]+ s</p>")  # the one thing that differs: this run's time
    for run_id in [r.run_id for r in suite.runs]:
        warm = (tmp_path / "report" / f"{run_id}.html").read_text(encoding="utf-8")
        assert elapsed.sub("", warm) == elapsed.sub("", report.page(run_id))


def test_cli_report_option(report: Report, tmp_path: Path,
                           capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "out"
    out.mkdir()
    (out / "cache").symlink_to(report.dir.parent / "cache", target_is_directory=True)
    status = main(["run", str(report.dir.parent / "suite" / "clog.yaml"), "--out", str(out),
                   "--report", str(tmp_path / "rep"), "--jobs", "1"])
    cap = capsys.readouterr()
    assert status == 0, cap.err
    assert f"report {tmp_path / 'rep' / 'index.html'}" in cap.out
    assert {p.name for p in (tmp_path / "rep").iterdir()} == {"index.html", "report.json",
                                                               "clog.html"}


def test_a_report_path_that_is_a_file_is_an_error_before_running(
        report: Report, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    blocker = tmp_path / "rep"
    blocker.write_text("not a directory")
    status = main(["run", str(report.dir.parent / "suite" / "clog.yaml"), "--out",
                   str(tmp_path / "out"), "--report", str(blocker)])
    cap = capsys.readouterr()
    assert status == 2
    lines = cap.err.strip().splitlines()
    assert len(lines) == 1 and str(blocker) in lines[0], cap.err
    assert cap.out == "" and blocker.read_text() == "not a directory"
    assert not (tmp_path / "out" / "clog").exists()  # nothing ran


def _chromium() -> str | None:
    for name in ("chromium", "chromium-browser", "google-chrome", "chrome"):
        found = shutil.which(name)
        if found:
            return found
    return None


@pytest.mark.skipif(_chromium() is None, reason="headless Chromium is not installed "
                    "(apt-get install chromium)")
def test_headless_chromium_renders_the_figures(report: Report, tmp_path: Path) -> None:
    """Screenshots of the index and of the clog page (README: 'A screenshot of the report'):
    the figures' lines are drawn (matplotlib's blue, #1f77b4, on the page)."""
    import numpy as np
    from matplotlib.image import imread

    for page in ("index.html", "clog.html"):
        shot = tmp_path / f"{page}.png"
        subprocess.run([_chromium(), "--headless", "--no-sandbox", "--disable-gpu",
                        "--hide-scrollbars", f"--screenshot={shot}", "--window-size=1200,2400",
                        (report.dir / page).as_uri()], check=True, capture_output=True,
                       timeout=120)
        img = imread(shot)[..., :3]
        assert img.shape[0] >= 2000 and img.shape[1] >= 1100
        blue = np.all(np.abs(img - np.array([0x1F, 0x77, 0xB4]) / 255) < 0.08, axis=-1)
        assert blue.sum() > 200, f"{page}: no figure drawn ({blue.sum()} blue pixels)"


@pytest.mark.slow
@pytest.mark.skipif(_chromium() is None, reason="headless Chromium is not installed "
                    "(apt-get install chromium)")
def test_headless_chromium_renders_the_clog_recorded_page(tmp_path: Path,
                                                          capsys: pytest.CaptureFixture[str]
                                                          ) -> None:
    """The issue's screenshots: the index and the paper's clog-recorded scenario page of
    ``enginebench run scenarios/paper/clog_recorded.yaml --report DIR``, rendered."""
    import numpy as np
    from matplotlib.image import imread

    scenario = Path(__file__).resolve().parents[2] / "scenarios" / "paper" / "clog_recorded.yaml"
    rep = tmp_path / "report"
    assert main(["run", str(scenario), "--out", str(tmp_path / "out"), "--report", str(rep),
                 "--jobs", "1"]) == 0, capsys.readouterr().err
    page = parse((rep / "clog_recorded.html").read_text(encoding="utf-8"))
    assert {"criterion", "statistic-nofault", "statistic-fault", "gradient-outliers",
            "channels"} <= set(page.figures)
    for name in ("index.html", "clog_recorded.html"):
        shot = tmp_path / f"{name}.png"
        subprocess.run([_chromium(), "--headless", "--no-sandbox", "--disable-gpu",
                        "--hide-scrollbars", f"--screenshot={shot}", "--window-size=1200,4000",
                        (rep / name).as_uri()], check=True, capture_output=True, timeout=120)
        img = imread(shot)[..., :3]
        # the index of one scenario has its table (the verdict in the PASS green, #0a7a2f);
        # the page its figures (matplotlib's blue, #1f77b4)
        colour = (0x0A, 0x7A, 0x2F) if name == "index.html" else (0x1F, 0x77, 0xB4)
        hits = np.all(np.abs(img - np.array(colour) / 255) < 0.08, axis=-1).sum()
        assert hits > (20 if name == "index.html" else 2000), f"{name}: {hits} pixels"
