"""Write a suite's report: ``DIR/index.html``, one ``DIR/<run_id>.html`` per scenario and
``DIR/report.json`` with every number the pages show.

The per-scenario content (figures and numbers) comes with each :class:`RunResult` from the
worker that ran it (:func:`bench.report.content.run_content`, cached); what spans scenarios is
made here:

- a sweep (several runs of one scenario file) whose points differ in a numeric field other
  than the seed gets the detection delay against that field, with the theoretical least N and
  mean path (eq. 20);
- runs whose baselines were identified from the same data with different settings (the
  paper's Fig. 1: a basis with and without the delays removed) get all their criterion curves
  on one axis.

Those figures are cached too (by the numbers they draw), so a warm run renders nothing.  Each
file is written to a temporary name and renamed; ``index.html`` last.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ..dataset import atomic_write, check_writable
from ..errors import OutputError
from ..suite.cache import Cache, digest
from .content import CONTENT_FORMAT, encode_figure
from .html import dumps, index_page, run_page

__all__ = ["REPORT_FILES", "check_report_dir", "write_report", "sweep_groups", "criterion_groups"]

#: The files every report has (besides one page per scenario).
REPORT_FILES = ("index.html", "report.json")

_LABEL = re.compile(r"([A-Za-z_][\w.\[\]]*)=((?:[^,\[\]]|\[[^\]]*\])*)")


def check_report_dir(path: Path) -> Path:
    """Create the report directory (and parents) and check that files can be written there:
    before any scenario runs, so that a bad ``--report`` costs nothing."""
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"{path}: cannot create the report directory: "
                          f"{exc.strerror or exc}") from None
    if not path.is_dir():
        raise OutputError(f"{path}: not a directory (--report needs a directory)")
    check_writable(path / "index.html", OutputError)
    return path


def _labels(name: str) -> dict[str, str]:
    """The sweep labels of a run name ``base[a=1,b=x]`` (empty for a plain run)."""
    if not name.endswith("]") or "[" not in name:
        return {}
    inner = name[name.index("[") + 1:-1]
    return {k: v for k, v in _LABEL.findall(inner)}


def _base_name(name: str) -> str:
    return name.split("[", 1)[0]


def _float(text: str) -> float | None:
    try:
        return float(text)
    except ValueError:
        return None


def _index_row(r: Any) -> dict[str, Any]:
    m = r.measurement
    a = m["alarms"][r.statistic]
    th = m.get("theory") or {}
    h = m["sample_time"]
    return {"name": r.name, "run_id": r.run_id, "page": f"{r.run_id}.html",
            "passed": r.passed, "verdict": "PASS" if r.passed else "FAIL",
            "statistic": r.statistic,
            "alarm_delay_s": a["delay_seconds"] if a["detected"] else None,
            "theory_delay_s": (None if th.get("least_n") is None or r.statistic != "cumulative"
                               else th["least_n"] * h),
            "false_alarms": a["false_alarms"],
            "slope_ratio": m.get("slope_ratio"), "isolated": list(m["isolated"]),
            "elapsed_s": round(float(r.elapsed), 2)}


def sweep_groups(results: Sequence[Any]) -> list[dict[str, Any]]:
    """Sweeps with a numeric field (not the seed) that varies and a fault onset: per point the
    field's value, the measured detection delay and the theory's (least N, mean path) [s]."""
    groups: dict[tuple[str, str], list[Any]] = {}
    for r in results:
        if _labels(r.name):
            groups.setdefault((r.source, _base_name(r.name)), []).append(r)
    out = []
    for (source, base), members in groups.items():
        if len(members) < 2:
            continue
        labels = [_labels(r.name) for r in members]
        axis = None
        for key in labels[0]:
            if key == "seed":
                continue
            values = [_float(lab.get(key, "")) for lab in labels]
            if all(v is not None for v in values) and len(set(values)) > 1:
                axis = key
                break
        if axis is None or all(r.measurement.get("onset_time") is None for r in members):
            continue
        points = []
        for r, lab in zip(members, labels):
            m = r.measurement
            th = m.get("theory") or {}
            a = m["alarms"]["cumulative"]
            h = m["sample_time"]
            points.append({"name": r.name, "page": f"{r.run_id}.html",
                           "x": _float(lab[axis]),
                           "delay_s": a["delay_seconds"] if a["detected"] else None,
                           "least_s": None if th.get("least_n") is None else th["least_n"] * h,
                           "mean_path_s": (None if th.get("mean_path_n") is None
                                           else th["mean_path_n"] * h)})
        points.sort(key=lambda p: p["x"])
        out.append({"kind": "sweep", "source": source, "name": base, "axis": axis,
                    "points": points})
    return out


def _curve_label(run: Any) -> str:
    spec = run.identify
    delays = spec.delays if isinstance(spec.delays, str) else "given"
    removed = {"auto": "delays removed", "none": "delays not removed"}.get(delays, "delays given")
    return f"{spec.basis}, {removed} ({spec.criterion})"


def criterion_groups(results: Sequence[Any], runs: Sequence[Any]) -> list[dict[str, Any]]:
    """Baselines identified from the same data with different settings (Fig. 1): per distinct
    model its label, criterion curve and chosen order."""
    by_data: dict[str, dict[str, dict[str, Any]]] = {}
    for r, run in zip(results, runs):
        keys = getattr(r, "keys", None) or {}
        ident = r.measurement.get("identification") or {}
        curve = ident.get("criterion_curve")
        if not curve or "nofault" not in keys or "model" not in keys:
            continue
        models = by_data.setdefault(keys["nofault"], {})
        entry = models.setdefault(keys["model"], {
            "label": _curve_label(run), "orders": [int(o) for o, _ in curve],
            "values": [float(v) for _, v in curve], "chosen": int(ident["order"]),
            "members": []})
        entry["members"].append((r.name, f"{r.run_id}.html"))
    out = []
    for data_key, models in by_data.items():
        if len(models) < 2:
            continue
        curves = sorted(models.values(), key=lambda c: c["label"])
        labels = [c["label"] for c in curves]
        if len(set(labels)) != len(labels):  # the same settings twice: tell them apart
            for c in curves:
                c["label"] = f"{c['label']}: {c['members'][0][0]}"
        out.append({"kind": "criterion", "data": data_key, "curves": curves})
    return out


def _render_groups(groups: list[dict[str, Any]], cache: Cache | None) -> list[dict[str, Any]]:
    """The groups' figures (cached by what they draw) and their index entries."""
    out = []
    for g in groups:
        key = digest({"what": "report-group", "group": g, "format": CONTENT_FORMAT})

        def make(g: dict[str, Any] = g) -> dict[str, Any]:
            from . import figures as F

            if g["kind"] == "sweep":
                nan = float("nan")
                fig = F.sweep_detection(
                    [p["x"] for p in g["points"]],
                    [nan if p["delay_s"] is None else p["delay_s"] for p in g["points"]],
                    theory_least=[nan if p["least_s"] is None else p["least_s"]
                                  for p in g["points"]],
                    theory_mean=[nan if p["mean_path_s"] is None else p["mean_path_s"]
                                 for p in g["points"]],
                    xlabel=g["axis"])
            else:
                fig = F.criterion_curves([(c["label"], c["orders"], c["values"], c["chosen"])
                                          for c in g["curves"]], yscale="symlog")
            return {"figures": [encode_figure(fig)]}

        figs = cache.result(key, make, kind="reports")[0] if cache is not None else make()
        if g["kind"] == "sweep":
            title = f"Sweep {g['name']}: detection delay against {g['axis']}"
            members = [(p["name"], p["page"]) for p in g["points"]]
        else:
            title = "Criterion curves of the baselines identified from the same data (Fig. 1)"
            members = [m for c in g["curves"] for m in c["members"]]
        out.append({**g, "title": title, "members": members, "figures": figs["figures"]})
    return out


def _write_text(path: Path, text: str) -> None:
    atomic_write(path, lambda tmp: Path(tmp).write_text(text, encoding="utf-8"),
                 what="the report")


def write_report(results: Sequence[Any], runs: Sequence[Any], report_dir: str | Path, *,
                 suite: Any, cache_dir: str | Path | None = None,
                 command: str | None = None) -> Path:
    """Write the report of a suite and return the index's path.

    Parameters
    ----------
    results : sequence of RunResult
        With their report content (run with ``report=True``).
    runs : sequence of Run
        The runs, in the order of ``results``.
    report_dir : path
    suite : SuiteResult
        For the summary line.
    cache_dir : path, optional
        Where the suite-level figures are cached (none: rendered every time).
    command : str, optional
        The command line, shown on every page.
    """
    from .. import __version__

    out = check_report_dir(Path(report_dir))
    cache = None if cache_dir is None else Cache(Path(cache_dir), {})
    index = [_index_row(r) for r in results]
    index.sort(key=lambda row: row["passed"])  # failures first, otherwise in the suite's order
    groups = _render_groups(sweep_groups(results) + criterion_groups(results, runs), cache)
    pages = []
    for r in results:
        content = r.report
        if content is None:
            raise OutputError(f"{r.name}: no report content (the run was made without "
                              "report=True)")
        entry = {"name": r.name, "run_id": r.run_id, "source": r.source, "tags": list(r.tags),
                 "passed": r.passed, "elapsed_s": round(float(r.elapsed), 2),
                 "checks": [c.to_json_dict() for c in r.checks]}
        pages.append((entry, content))
    report = {
        "format": CONTENT_FORMAT,
        "summary": {"text": suite.summary(), "passed": suite.passed, "n_runs": len(results),
                    "n_failed": suite.n_failed, "version": __version__, "command": command},
        "index": index,
        "groups": [{k: v for k, v in g.items() if k != "figures"}
                   | {"figures": [{"name": f["name"], "caption": f["caption"]}
                                  for f in g["figures"]]} for g in groups],
        "runs": [{**entry, "numbers": c["numbers"], "identification": c["identification"],
                  "reproducibility": {**c["reproducibility"], "command": command},
                  "figures": [{"name": f["name"], "caption": f["caption"]}
                              for f in c["figures"]]}
                 for entry, c in pages],
    }
    for entry, content in pages:
        _write_text(out / f"{entry['run_id']}.html", run_page(entry, content, command))
    _write_text(out / "report.json", dumps(report))
    page = index_page({**report, "groups": groups})
    _write_text(out / "index.html", page)
    return out / "index.html"
