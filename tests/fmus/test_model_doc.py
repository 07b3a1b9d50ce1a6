"""The model documentation, fmus/MODEL.md, is part of the repository and is what the code cites.

- No file of the repository mentions the old out-of-tree design note or an absolute path of a
  developer's machine (files as git sees them: tracked, plus untracked ones that are not ignored,
  i.e. what the next commit can contain).
- Every citation ``MODEL.md §X.Y`` (``MODEL.md section X.Y`` in the ASCII-only C sources) and every
  ``§X.Y`` inside MODEL.md points to a section heading of MODEL.md; every ``[Sn]`` cited points to
  an entry of its source list.
- Every model constant of the C code (object-like ``#define`` and ``static const double`` tables in
  the engine/ecu config.h, model.c and common/tables.h) and every FMU parameter of the two
  variables.h files is named in MODEL.md, on a line that also gives its value.
"""

from __future__ import annotations

import ast
import math
import operator
import re
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
DOC = ROOT / "fmus" / "MODEL.md"
# built by concatenation so that this file does not contain what it forbids
OLD_NOTE = "engine-model" + ".md"
MACHINE_PATH = re.compile(r"(?<![\w.~-])/(?:w" + r"ork|home|root)/")
CITATION = re.compile(r"MODEL\.md\s*(?:§\s*|sections?\s+)(\d+(?:\.\d+)*(?:\s*(?:,|-|–|and)\s*§?\s*\d+(?:\.\d+)*)*)")
SOURCE_CITATION = re.compile(r"MODEL\.md\s*\[(S\d+|P)\]")
NUMBER = re.compile(r"(?<![\w.])[-+]?\d+(?:\.\d+)?(?:[eE][-+]?\d+)?")
C_FILES = ["fmus/engine/config.h", "fmus/engine/model.c", "fmus/ecu/config.h", "fmus/ecu/model.c",
           "fmus/common/tables.h"]
VARIABLE_FILES = ["fmus/engine/variables.h", "fmus/ecu/variables.h"]
NOT_MODEL_CONSTANTS = {"MODEL_IDENTIFIER"}


def repo_files() -> list[Path]:
    git = shutil.which("git")
    if git is None:
        pytest.skip("git is not installed")
    r = subprocess.run([git, "ls-files", "-z", "--cached", "--others", "--exclude-standard"], cwd=ROOT,
                       capture_output=True)
    if r.returncode != 0:
        pytest.skip("not a git checkout")
    names = sorted({n for n in r.stdout.decode("utf-8", "surrogateescape").split("\0") if n})
    return [ROOT / n for n in names if (ROOT / n).is_file()]


def read_text(path: Path) -> str | None:
    data = path.read_bytes()
    if b"\0" in data:
        return None  # binary
    return data.decode("utf-8", errors="replace")


@pytest.fixture(scope="module")
def texts() -> dict[str, str]:
    out = {}
    for p in repo_files():
        t = read_text(p)
        if t is not None:
            out[p.relative_to(ROOT).as_posix()] = t
    return out


@pytest.fixture(scope="module")
def doc() -> str:
    assert DOC.is_file(), "fmus/MODEL.md is missing"
    return DOC.read_text(encoding="utf-8")


def sections(doc: str) -> set[str]:
    return {m.group(1) for m in re.finditer(r"^#{2,6}\s+(\d+(?:\.\d+)*)\.?\s", doc, re.M)}


def sources(doc: str) -> set[str]:
    return {m.group(1) for m in re.finditer(r"^- \[(S\d+|P)\]", doc, re.M)}


def test_doc_is_in_the_repository(texts):
    assert "fmus/MODEL.md" in texts


def test_no_old_note_and_no_machine_paths(texts):
    bad = []
    for name, text in texts.items():
        for i, line in enumerate(text.splitlines(), 1):
            if OLD_NOTE in line or MACHINE_PATH.search(line):
                bad.append(f"{name}:{i}: {line.strip()[:120]}")
    assert not bad, "cite fmus/MODEL.md and use repository-relative paths:\n" + "\n".join(bad)


def test_section_headings_cover_the_numbering(doc):
    have = sections(doc)
    # the top-level sections and the checks that the code and the tests cite by number
    want = {str(i) for i in range(9)} | {f"1.{i}" for i in range(1, 9)} | {f"2.{i}" for i in range(1, 6)}
    want |= {f"5.{i}" for i in range(1, 21)}
    assert want <= have, sorted(want - have)


def test_citations_point_to_existing_sections(texts, doc):
    have = sections(doc)
    bad = []
    for name, text in texts.items():
        cited = [(m.start(), m.group(1)) for m in CITATION.finditer(text)]
        if name == "fmus/MODEL.md":  # its own cross-references
            cited += [(m.start(), m.group(1)) for m in re.finditer(r"§\s*(\d+(?:\.\d+)*)", text)]
        for pos, group in cited:
            for number in re.findall(r"\d+(?:\.\d+)*", group):
                if number not in have:
                    bad.append(f"{name}:{text.count(chr(10), 0, pos) + 1}: §{number}")
    assert not bad, "no such section in fmus/MODEL.md:\n" + "\n".join(bad)


def test_source_citations_point_to_the_source_list(texts, doc):
    have = sources(doc)
    assert {f"S{i}" for i in range(1, 23)} <= have
    cited = set(re.findall(r"\[(S\d+|P)\]", doc))
    for text in texts.values():
        cited |= set(SOURCE_CITATION.findall(text))
    assert cited <= have, sorted(cited - have)


_OPS = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul, ast.Div: operator.truediv}


def _evaluate(expr: str) -> float | None:
    """Value of a C numeric constant expression made of literals and + - * / (), else None."""
    def ev(node):
        if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)):
            return float(node.value)
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
            v = ev(node.operand)
            return -v if isinstance(node.op, ast.USub) else v
        if isinstance(node, ast.BinOp) and type(node.op) in _OPS:
            return _OPS[type(node.op)](ev(node.left), ev(node.right))
        raise ValueError(expr)
    try:
        return ev(ast.parse(expr.strip(), mode="eval").body)
    except (SyntaxError, ValueError):
        return None


def model_constants() -> dict[str, list[float] | float | None]:
    """name -> value (float), values (list) or None (not a literal expression)."""
    out: dict[str, list[float] | float | None] = {}
    for f in C_FILES:
        text = re.sub(r"/\*.*?\*/", "", (ROOT / f).read_text(encoding="utf-8"), flags=re.S)
        for m in re.finditer(r"^[ \t]*#define[ \t]+(\w+)(?!\()[ \t]+(.+)$", text, re.M):
            name, value = m.group(1), m.group(2).strip()
            if name in NOT_MODEL_CONSTANTS or name == "VAR" or "##" in value:
                continue
            out[name] = _evaluate(value)
        for m in re.finditer(r"static\s+const\s+double\s+(\w+)\s*\[[^\]]*\]\s*=\s*\{([^}]*)\}", text):
            out[m.group(1)] = [float(x) for x in m.group(2).split(",") if x.strip()]
    return out


def fmu_parameters() -> dict[str, float | bool]:
    out: dict[str, float | bool] = {}
    for f in VARIABLE_FILES:
        for line in (ROOT / f).read_text(encoding="utf-8").splitlines():
            m = re.match(r"VAR\((\w+),\s*(\w+),\s*\d+,\s*(\w+),\s*\w+,\s*\w+,\s*([^,]+),", line)
            if m and m.group(3) == "parameter":
                start = float(m.group(4))
                out[m.group(2)] = bool(start) if m.group(1) == "Boolean" else start
    return out


def _numbers(line: str) -> list[float]:
    return [float(x) for x in NUMBER.findall(line)]


def _has(numbers: list[float], value: float) -> bool:
    return any(math.isclose(x, value, rel_tol=1e-9, abs_tol=1e-12) for x in numbers)


def _check(doc: str, name: str, value) -> str | None:
    lines = [ln for ln in doc.splitlines() if f"`{name}`" in ln]
    if not lines:
        return f"{name}: not named in fmus/MODEL.md (write it as `{name}`)"
    if value is None:
        return None
    for ln in lines:
        if isinstance(value, bool):
            if ("true" if value else "false") in ln.lower():
                return None
        elif isinstance(value, list):
            nums = _numbers(ln)
            if all(_has(nums, v) for v in value):
                return None
        elif _has(_numbers(ln), value):
            return None
    return f"{name}: no line of fmus/MODEL.md naming `{name}` gives its value {value}"


def test_every_model_constant_is_documented_with_its_value(doc):
    consts = model_constants()
    assert {"V_D", "K_INJ", "TH_CD", "K_EXH", "TAU_UEGO", "RT_M_ECU", "BOSCH_T", "CLT_F",
            "LTFT_RPM_EDGES"} <= set(consts)  # the parser sees the constants
    problems = [p for name, value in sorted(consts.items()) if (p := _check(doc, name, value))]
    assert not problems, "\n".join(problems)


def test_every_fmu_parameter_is_documented_with_its_start_value(doc):
    params = fmu_parameters()
    assert {"deadtime_scale", "injector_gain", "trim_limit", "closed_loop", "k_inj"} <= set(params)
    problems = [p for name, value in sorted(params.items()) if (p := _check(doc, name, value))]
    assert not problems, "\n".join(problems)
