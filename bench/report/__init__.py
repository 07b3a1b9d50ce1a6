"""Scenario reports: the paper's figures for every run, as self-contained HTML pages and JSON.

:mod:`bench.report.figures` draws (matplotlib, Agg), :mod:`bench.report.content` gathers a run's
figures and numbers (in the suite's worker, cached), :mod:`bench.report.html` lays out the
pages and :mod:`bench.report.write` writes ``index.html``, the pages and ``report.json``.
"""
