"""The suite's results as JUnit XML (the common ``testsuites/testsuite/testcase/failure`` form that
CI servers read): one ``testcase`` per run, classname the scenario file, a ``failure`` element per
failed run whose message names every failed expectation with both numbers."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

from ..dataset import atomic_write
from .runner import SuiteResult

__all__ = ["junit_xml", "write_junit"]


def junit_xml(suite: SuiteResult, *, name: str = "enginebench") -> str:
    """The XML text."""
    root = ET.Element("testsuites", name=name, tests=str(len(suite.runs)),
                      failures=str(suite.n_failed), errors="0",
                      time=f"{suite.elapsed:.3f}")
    ts = ET.SubElement(root, "testsuite", name=name, tests=str(len(suite.runs)),
                       failures=str(suite.n_failed), errors="0", skipped="0",
                       time=f"{suite.elapsed:.3f}")
    for r in suite.runs:
        tc = ET.SubElement(ts, "testcase", classname=Path(r.source).stem, name=r.name,
                           file=r.source, time=f"{r.elapsed:.3f}")
        if not r.passed:
            msgs = [c.message for c in r.failures]
            fail = ET.SubElement(tc, "failure", message="; ".join(msgs), type="expectation")
            fail.text = "\n".join(msgs)
        out = ET.SubElement(tc, "system-out")
        out.text = r.line() + "\n" + "\n".join(c.message for c in r.checks)
    ET.indent(root)
    return '<?xml version="1.0" encoding="utf-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def write_junit(suite: SuiteResult, path: str | Path) -> Path:
    """Write :func:`junit_xml` atomically to ``path``."""
    text = junit_xml(suite)
    return atomic_write(Path(path), lambda tmp: Path(tmp).write_text(text, encoding="utf-8"))
