"""``benchmarks/bench_cosim.py`` keeps running (a benchmark nothing runs rots).

Only that it runs and reports both figures on the default dataset: speed is the script's to print,
never a test's to judge (its timings depend on the machine and its load).
"""

from __future__ import annotations

import re

import pytest
from benchmark_scripts import benchmark_module


def test_benchmark_script_reports_both_timings(capsys: pytest.CaptureFixture[str]) -> None:
    with benchmark_module("bench_cosim") as module:
        module.main(["--repeat", "1"])
    out = capsys.readouterr().out
    a = re.search(r"\(a\) .*: (\d+) samples in ([\d.]+) s", out)
    b = re.search(r"\(b\) .*: +(\d+) points +in ([\d.]+) s", out)
    assert a and b and re.search(r"ratio \(a\)/\(b\) = [\d.]+", out), out
    assert int(a.group(1)) == int(b.group(1)) == 117_230
    assert float(a.group(2)) > 0 and float(b.group(2)) > 0
