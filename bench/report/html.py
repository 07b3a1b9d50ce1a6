"""The report's HTML: the suite index and one page per scenario, self-contained.

Every page is one file: the figures are PNG data URIs, the style sheet is inline, there is no
script, font or link to the network, so a page opens from ``file://`` anywhere and can be
mailed.  Every number shown is written by :func:`fmt` from the value in ``report.json``, and
every table cell that shows one carries ``data-key`` (its key in that JSON), so that a test can
hold the page and the JSON to the same numbers.
"""

from __future__ import annotations

import html
import json
import math
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

__all__ = ["fmt", "page", "figure_html", "index_page", "run_page", "dumps", "STYLE",
           "INDEX_COLUMNS", "NUMBER_ROWS"]

STYLE = """
body{font-family:system-ui,-apple-system,"Segoe UI",Roboto,Helvetica,Arial,sans-serif;
 margin:1.5em auto;max-width:1100px;padding:0 1em;color:#222;line-height:1.4}
h1{font-size:1.5em;margin-bottom:.2em} h2{font-size:1.2em;margin-top:1.8em;border-bottom:1px solid #ddd}
h3{font-size:1.05em;margin-bottom:.3em}
table{border-collapse:collapse;margin:.5em 0;font-size:.92em}
th,td{border:1px solid #ccc;padding:.25em .55em;text-align:left;vertical-align:top}
th{background:#f3f3f3} td.num{text-align:right;font-variant-numeric:tabular-nums}
.PASS{color:#0a7a2f;font-weight:600} .FAIL{color:#b00020;font-weight:700}
tr.failed td{background:#fff3f3}
figure{margin:1.2em 0} figure img{max-width:100%;border:1px solid #eee}
figcaption{font-size:.9em;color:#444;margin-top:.3em}
pre{background:#f7f7f7;border:1px solid #e3e3e3;padding:.6em;overflow-x:auto;font-size:.85em}
.muted{color:#666;font-size:.9em} code{font-size:.9em}
nav a{margin-right:1em}
"""


def fmt(value: Any) -> str:
    """A value as the report shows it: 4 significant digits, integers as they are, ``-`` for
    none, lists comma-separated; the same text for the same JSON value everywhere."""
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            return str(value)
        if value != 0 and (abs(value) >= 1e6 or abs(value) < 1e-3):
            return f"{value:.4g}"
        if float(value).is_integer() and abs(value) < 1e6:
            return f"{value:.0f}"
        return f"{value:.4g}"
    if isinstance(value, str):
        return value
    if isinstance(value, Mapping):
        return ", ".join(f"{k} {fmt(v)}" for k, v in value.items())
    if isinstance(value, Sequence):
        return ", ".join(fmt(v) for v in value) if value else "none"
    return str(value)


def _e(text: Any) -> str:
    return html.escape(str(text), quote=True)


def _cell(value: Any, key: str | None = None, *, num: bool | None = None) -> str:
    if num is None:
        num = isinstance(value, (int, float)) and not isinstance(value, bool)
    attrs = f' data-key="{_e(key)}"' if key else ""
    cls = ' class="num"' if num else ""
    return f"<td{cls}{attrs}>{_e(fmt(value))}</td>"


def page(title: str, body: str) -> str:
    """A whole self-contained HTML document: ``title``, the inline style sheet, ``body``."""
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>{_e(title)}</title><style>{STYLE}</style></head>\n<body>\n{body}\n"
            "</body></html>\n")


def figure_html(fig: Mapping[str, str]) -> str:
    """A figure (name, caption, base64 PNG) as ``<figure>`` with its image inline."""
    return (f'<figure id="fig-{_e(fig["name"])}" data-figure="{_e(fig["name"])}">'
            f'<img alt="{_e(fig["caption"])}" src="data:image/png;base64,{fig["png"]}">'
            f"<figcaption>{_e(fig['caption'])}</figcaption></figure>")


def _verdict(passed: bool) -> str:
    v = "PASS" if passed else "FAIL"
    return f'<span class="{v}">{v}</span>'


# ------------------------------------------------------------------------ the index
INDEX_COLUMNS = (("name", "Scenario"), ("verdict", "Verdict"),
                 ("alarm_delay_s", "Alarm after onset [s]"),
                 ("theory_delay_s", "Theory, least N [s]"),
                 ("false_alarms", "False alarms"), ("slope_ratio", "Slope / delta_s"),
                 ("isolated", "Isolated"), ("elapsed_s", "Elapsed [s]"))


def index_page(report: Mapping[str, Any]) -> str:
    """The suite's index: the summary, the runs table (failures first, each linking to its
    page) and the suite-level figures (sweeps, criterion curves on shared data)."""
    s = report["summary"]
    rows = []
    for r in report["index"]:
        cells = [f'<td><a href="{_e(r["page"])}">{_e(r["name"])}</a></td>',
                 f'<td data-key="verdict">{_verdict(r["passed"])}</td>']
        for key, _ in INDEX_COLUMNS[2:]:
            cells.append(_cell(r[key], key))
        cls = ' class="failed"' if not r["passed"] else ""
        rows.append(f'<tr{cls} data-run="{_e(r["run_id"])}">' + "".join(cells) + "</tr>")
    head = "".join(f"<th>{_e(t)}</th>" for _, t in INDEX_COLUMNS)
    groups = []
    for g in report["groups"]:
        members = ", ".join(f'<a href="{_e(p)}">{_e(n)}</a>' for n, p in g["members"])
        groups.append(f"<h3>{_e(g['title'])}</h3><p class=\"muted\">{members}</p>"
                      + "".join(figure_html(f) for f in g["figures"]))
    body = ["<h1>enginebench report</h1>",
            f'<p data-key="summary">{_e(s["text"])}</p>',
            f'<p class="muted">enginebench {_e(s["version"])}; command: <code>'
            f'{_e(s["command"] or "-")}</code>; every number is also in '
            '<a href="report.json">report.json</a>.</p>',
            "<h2>Scenarios</h2>",
            f'<table id="runs"><thead><tr>{head}</tr></thead><tbody>{"".join(rows)}'
            "</tbody></table>",
            '<p class="muted">Alarm: the first alarm of the statistic the scenario checks after the '
            "fault onset; theory: the least N at which W_U exceeds the threshold with "
            "probability 0.9 (eq. 20, noncentral chi-square with noncentrality N delta_s).</p>"]
    if groups:
        body.append("<h2>Across scenarios</h2>" + "".join(groups))
    return page("enginebench report", "\n".join(body))


# ----------------------------------------------------------------------- run pages
NUMBER_ROWS = (
    ("delta_s", "delta_s = dtheta' I_s dtheta per sample (eq. 19)"),
    ("dtheta", "dtheta (fault size in the monitor's parameters)"),
    ("slope", "measured slope of W_U after the onset [per sample]"),
    ("slope_ratio", "slope / delta_s"),
    ("onset_time", "fault onset (first scored sample) [s]"),
    ("detection_samples", "detection, measured [samples after the onset]"),
    ("theory_least_n", "detection, theory: least N at power 0.9 (eq. 20) [samples]"),
    ("theory_mean_path_n", "detection, theory: mean path delta_s N = threshold [samples]"),
    ("detection_time", "alarm time [s]"),
    ("false_alarms", "false alarms before the onset"),
    ("threshold_rule", "threshold rule"),
    ("thresholds", "thresholds in use"),
    ("chi2_threshold", "chi-square level"),
    ("h0_max", "H0 (fault-free) maximum of each statistic"),
    ("outliers_flagged", "per-sample gradient outliers flagged"),
    ("statistic", "W_U at the end"),
    ("projected_final", "nuisance-projected W at the end (§VIII)"),
    ("projected_levels", "their levels"),
    ("isolated", "isolated faults"),
    ("theta_hat", "one-step estimates theta_hat"),
)


def _matrix(names: Sequence[str], values: Sequence[Sequence[float]], key: str) -> str:
    head = "<th></th>" + "".join(f"<th>{_e(n)}</th>" for n in names)
    rows = []
    for i, (n, row) in enumerate(zip(names, values)):
        rows.append(f"<tr><th>{_e(n)}</th>" + "".join(
            _cell(v, f"{key}[{i}][{j}]") for j, v in enumerate(row)) + "</tr>")
    return f'<table data-table="{_e(key)}"><tr>{head}</tr>{"".join(rows)}</table>'


def _checks(checks: Iterable[Mapping[str, Any]]) -> str:
    rows = []
    for c in checks:
        cls = "" if c["passed"] else ' class="failed"'
        rows.append(f"<tr{cls}><td>{_e(c['name'])}</td><td>{_verdict(c['passed'])}</td>"
                    f"<td>{_e(c['measured'])}</td><td>{_e(c['expected'])}</td></tr>")
    if not rows:
        return '<p class="muted">No expectations: the run passes by definition.</p>'
    return ('<table id="checks"><tr><th>Expectation</th><th>Verdict</th><th>Measured</th>'
            f"<th>Expected</th></tr>{''.join(rows)}</table>")


def _identification(ident: Mapping[str, Any] | None) -> str:
    if not ident:
        return ""
    parts = ["<h2>Baseline identification</h2>",
             '<table id="identification">'
             f"<tr><th>state order</th>{_cell(ident['order'], 'identification.order')}</tr>"
             f"<tr><th>criterion</th>{_cell(ident.get('criterion'), 'identification.criterion')}</tr>"
             f"<tr><th>basis</th>{_cell(ident.get('basis'), 'identification.basis')}</tr>"
             f"<tr><th>past lag</th>{_cell(ident.get('past_lag'), 'identification.past_lag')}</tr>"
             f"<tr><th>outputs</th>{_cell(ident.get('outputs'), 'identification.outputs')}</tr>"
             f"<tr><th>inputs</th>{_cell(ident.get('inputs'), 'identification.inputs')}</tr>"
             "</table>"]
    tests = ident.get("delay_tests") or {}
    rows = []
    for ch, d in (ident.get("delays") or {}).items():
        seq = tests.get(ch) or []
        shown = " ; ".join(f"lag {t['lag']}: LR {fmt(t['statistic'])}, p {fmt(t['pvalue'])}"
                           for t in seq[-4:])
        more = f" ({len(seq)} tests; last 4 shown)" if len(seq) > 4 else ""
        rows.append(f"<tr><td>{_e(ch)}</td>{_cell(d, f'identification.delays.{ch}')}"
                    f"<td>{_e(shown or 'given, not tested')}{_e(more)}</td></tr>")
    if rows:
        alpha = ident.get("delay_alpha")
        parts.append("<h3>Delays (sequential LR tests, §II"
                     + (f", level {_e(fmt(alpha))}" if alpha is not None else "") + ")</h3>"
                     '<table id="delays"><tr><th>input</th><th>delay [samples]</th>'
                     f"<th>tests (lag: LR statistic, p-value)</th></tr>{''.join(rows)}</table>")
    terms = ident.get("selected_terms") or []
    if terms:
        parts.append(f"<h3>Selected basis terms ({len(terms)})</h3><p><code>"
                     + _e(", ".join(terms)) + "</code></p>")
    return "\n".join(parts)


def _reproducibility(rep: Mapping[str, Any], command: str | None) -> str:
    sha = rep.get("fmu_sha256") or {}
    rows = [("source file", rep.get("source")), ("seed", rep.get("seed")),
            ("noise seed", rep.get("noise_seed")),
            *[(f"FMU SHA-256 ({k})", v) for k, v in sha.items()],
            ("enginebench", rep.get("package_version")), ("command", command)]
    table = "".join(f"<tr><th>{_e(k)}</th><td><code>{_e(fmt(v))}</code></td></tr>"
                    for k, v in rows)
    return ("<h2>Reproducibility</h2>"
            f'<table id="reproducibility">{table}</table>'
            "<h3>The scenario as run (after extends and sweep)</h3>"
            f'<pre id="scenario-text">{_e(rep.get("scenario_text") or "")}</pre>')


def run_page(entry: Mapping[str, Any], content: Mapping[str, Any], command: str | None) -> str:
    """One scenario's page: verdict, expectations, the numbers, the figures, the baseline
    identification and the reproducibility block."""
    n = content["numbers"]
    failures = [c for c in entry["checks"] if not c["passed"]]
    body = ['<nav><a href="index.html">&larr; all scenarios</a></nav>',
            f"<h1>{_e(entry['name'])} {_verdict(entry['passed'])}</h1>",
            f'<p class="muted">{_e(entry["source"])}; tags: {_e(fmt(list(entry["tags"])))}; '
            f'{_e(fmt(entry["elapsed_s"]))} s</p>']
    if failures:
        body.append("<p class=\"FAIL\">" + "<br>".join(
            _e(f"{c['name']} FAILED: measured {c['measured']}; expected {c['expected']}")
            for c in failures) + "</p>")
    body.append("<h2>Expectations</h2>" + _checks(entry["checks"]))
    rows = "".join(f"<tr><th>{_e(label)}</th>{_cell(n.get(key), key)}</tr>"
                   for key, label in NUMBER_ROWS)
    body.append(f"<h2>Measurements</h2><p class=\"muted\">Faults monitored: "
                f"{_e(fmt(n['fault_descriptions']))}.</p><table id=\"numbers\">{rows}</table>")
    body.append("<h3>Fisher information per sample I_s (fault-free data)</h3>"
                + _matrix(n["faults"], n["information_per_sample"], "information_per_sample"))
    body.append("<h2>Figures</h2>" + "".join(figure_html(f) for f in content["figures"]))
    body.append(_identification(content.get("identification")))
    body.append(_reproducibility(content["reproducibility"], command))
    return page(f"{entry['name']} - enginebench", "\n".join(b for b in body if b))


def dumps(report: Mapping[str, Any]) -> str:
    """``report.json``'s text (no NaN: missing numbers are null)."""
    return json.dumps(report, indent=1, allow_nan=False)
