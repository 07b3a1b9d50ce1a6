"""Scenario files as virtual tests: ``extends:`` inheritance, ``sweep:`` expansion, validation.

``extends: other.yaml`` (a path relative to the file) merges the other file under this one on the
YAML node tree: mappings are merged key by key (this file wins), lists and scalars are replaced,
and every node keeps the mark of the file it came from, so an error in an inherited key names
the parent file and its line.  A cycle is an error.  A mapping that states a choice is replaced
whole, not merged: the rules of which exactly one key is given (``baseline``,
``monitor.threshold``, ``expect.detect_within``) and a ``kind:`` mapping whose kind differs from
the parent's (``profile``), so that a child's ``threshold: {alpha: 0.05}`` overrides the
parent's ``{h0_max_factor: 2}`` instead of colliding with it.

``sweep:`` maps field paths (``seed``, ``faults[0].gamma``, ``monitor.threshold.h0_max_factor``)
to lists of values; the cartesian product gives one run per combination, named
``name[seed=1,gamma=0.9]`` (the last component of each path), in the order of the lists.  A path
into a list item that does not exist, or a list that is empty, is an error naming the sweep's
line; a key that the schema does not know fails validation at that line too.
"""

from __future__ import annotations

import copy
import itertools
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from ..errors import ScenarioError
from ..scenario import Scenario, scenario_from_node
from ..schema import compose
from .spec import STRUCTURAL_KEYS, SUITE_SCHEMA, Baseline, Expectations, IdentifySpec, MonitorSpec

__all__ = ["Run", "load_runs", "discover", "MAX_RUNS"]

#: A sweep that expands to more runs than this is an error (a typo, not a test plan).
MAX_RUNS = 10_000
#: Mappings whose keys are alternatives (exactly one given): ``extends`` replaces them whole.
_ONE_OF = frozenset({"baseline", "monitor.threshold", "expect.detect_within"})
_TOKEN = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)((?:\[\d+\])*)$")


@dataclass(frozen=True, slots=True, kw_only=True)
class Run:
    """One virtual test: a scenario file (one sweep point of it), validated.

    Attributes
    ----------
    name : str
        ``name`` or ``name[seed=1,gamma=0.9]`` for a sweep point (reports, ``-k``).
    run_id : str
        A file stem for outputs (``name`` or ``name_seed-1_gamma-0.9``).
    scenario : Scenario
        The simulation; its ``name`` is ``run_id``.
    source : Path
        The scenario file.
    baseline : Baseline or None
    identify : IdentifySpec
    monitor : MonitorSpec
    expect : Expectations or None
    tags : tuple of str
    lines : mapping of str to (str, int)
        The file and line of each key (dotted paths, list items as ``faults[0]``).
    """

    name: str
    run_id: str
    scenario: Scenario
    source: Path
    baseline: Baseline | None
    identify: IdentifySpec
    monitor: MonitorSpec
    expect: Expectations | None
    tags: tuple[str, ...]
    lines: Mapping[str, tuple[str, int]]

    def error(self, message: str, field: str) -> ScenarioError:
        """A one-line error at ``field`` (dotted), with the file and line it came from."""
        probe = field
        while probe and probe not in self.lines:
            probe = probe.rpartition(".")[0]
        path, line = self.lines.get(probe, (str(self.source), None))
        return ScenarioError(message, path=path, line=line, field=field)


def discover(paths: Sequence[str | Path]) -> list[Path]:
    """The scenario files named by ``paths``: files as given, directories searched for
    ``*.yaml`` / ``*.yml`` recursively (sorted); a missing path is an error."""
    out: list[Path] = []
    for p in map(Path, paths):
        if p.is_dir():
            found = sorted(q for q in p.rglob("*") if q.suffix in (".yaml", ".yml")
                           and q.is_file())
            if not found:
                raise ScenarioError("no scenario files (*.yaml) in this directory", path=str(p))
            out.extend(found)
        elif p.is_file():
            out.append(p)
        else:
            raise ScenarioError("no such scenario file or directory", path=str(p))
    seen: set[Path] = set()
    return [p for p in out if not (p.resolve() in seen or seen.add(p.resolve()))]


def load_runs(path: str | Path) -> tuple[Run, ...]:
    """Every run of one scenario file (one, or one per sweep point).

    Raises
    ------
    ScenarioError
        Naming the file, the line and the field: malformed YAML, a missing ``extends`` target or
        a cycle, a bad sweep, or anything the schema rejects.
    """
    p = Path(path)
    node = _merged(p, ())
    sweep = _pop(node, "sweep")
    _pop(node, "extends")
    points = _expand(sweep, p) if sweep is not None else [((), {})]
    runs = []
    for labels, subs in points:
        tree = copy.deepcopy(node) if subs else node
        for tokens, (value, key_node) in subs.items():
            _assign(tree, tokens, value, key_node, p)
        runs.append(_validate(tree, p, labels))
    names = [r.run_id for r in runs]
    if len(set(names)) != len(names):
        raise ScenarioError("the sweep gives two runs the same name; sweep distinct values",
                            path=str(p), line=_line(sweep), field="sweep")
    return tuple(runs)


def _read(p: Path) -> yaml.Node:
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ScenarioError("no such scenario file", path=str(p)) from None
    except (IsADirectoryError, UnicodeDecodeError, OSError) as exc:
        raise ScenarioError(f"cannot read the scenario file: {exc}", path=str(p)) from None
    node = compose(text, str(p))
    if not isinstance(node, yaml.MappingNode):
        raise ScenarioError("expected a mapping at the top level", path=str(p), line=1)
    return node


def _merged(p: Path, chain: tuple[Path, ...]) -> yaml.MappingNode:
    """``p``'s node tree with its ``extends`` chain merged under it."""
    node = _read(p)
    ext = _get(node, "extends")
    if ext is None:
        return node
    key_node, value_node = ext
    if not (isinstance(value_node, yaml.ScalarNode) and value_node.tag.endswith(":str")):
        raise ScenarioError("expected a file name (relative to this file)", path=str(p),
                            line=key_node.start_mark.line + 1, field="extends")
    parent = (p.parent / value_node.value)
    here = p.resolve()
    if parent.resolve() in (*chain, here):
        cycle = " -> ".join(str(c) for c in (*chain, here, parent.resolve()))
        raise ScenarioError(f"extends makes a cycle: {cycle}", path=str(p),
                            line=key_node.start_mark.line + 1, field="extends")
    if not parent.is_file():
        raise ScenarioError(f"extends: no such file {str(parent)!r}", path=str(p),
                            line=key_node.start_mark.line + 1, field="extends")
    base = _merged(parent, (*chain, here))
    _pop(base, "sweep")  # a parent's sweep is not inherited: the child is one test plan
    _pop(base, "extends")
    return _merge(base, node)


def _merge(base: yaml.MappingNode, top: yaml.MappingNode, path: str = "") -> yaml.MappingNode:
    """Mappings merged key by key (``top`` wins); lists, scalars and choices replaced."""
    items = list(base.value)
    index = {k.value: i for i, (k, _) in enumerate(items) if isinstance(k, yaml.ScalarNode)}
    for k, v in top.value:
        i = index.get(k.value) if isinstance(k, yaml.ScalarNode) else None
        if i is None:
            index[k.value] = len(items)
            items.append((k, v))
            continue
        old = items[i][1]
        sub = f"{path}.{k.value}" if path else str(k.value)
        if (isinstance(old, yaml.MappingNode) and isinstance(v, yaml.MappingNode)
                and sub not in _ONE_OF and _kind(v) in (None, _kind(old))):
            items[i] = (k, _merge(old, v, sub))
        else:
            items[i] = (k, v)
    return yaml.MappingNode(top.tag, items, top.start_mark, top.end_mark)


def _kind(node: yaml.MappingNode) -> str | None:
    """The ``kind:`` of a mapping (a profile or fault), None when it has none: a child that
    names no kind refines the parent's."""
    found = _get(node, "kind")
    return found[1].value if found is not None and isinstance(found[1], yaml.ScalarNode) \
        else None


def _get(node: yaml.MappingNode, key: str) -> tuple[yaml.Node, yaml.Node] | None:
    for k, v in node.value:
        if isinstance(k, yaml.ScalarNode) and k.value == key:
            return k, v
    return None


def _pop(node: yaml.MappingNode, key: str) -> tuple[yaml.Node, yaml.Node] | None:
    found = _get(node, key)
    if found is not None:
        node.value = [kv for kv in node.value if kv[0] is not found[0]]
    return found


def _line(item: tuple[yaml.Node, yaml.Node] | None) -> int | None:
    return None if item is None else item[0].start_mark.line + 1


def _parse_path(text: str, where: tuple[Path, int, str]) -> tuple[str | int, ...]:
    tokens: list[str | int] = []
    for part in text.split("."):
        m = _TOKEN.match(part)
        if m is None:
            raise ScenarioError(f"expected a field path like 'seed' or 'faults[0].gamma'; got "
                                f"{text!r}", path=str(where[0]), line=where[1], field=where[2])
        tokens.append(m.group(1))
        tokens.extend(int(i) for i in re.findall(r"\[(\d+)\]", m.group(2)))
    return tuple(tokens)


def _expand(sweep: tuple[yaml.Node, yaml.Node], p: Path) -> list[tuple[tuple[str, ...], dict]]:
    key_node, value_node = sweep
    line = key_node.start_mark.line + 1
    if not isinstance(value_node, yaml.MappingNode) or not value_node.value:
        raise ScenarioError("expected a mapping from field paths to lists of values",
                            path=str(p), line=line, field="sweep")
    axes = []
    for k, v in value_node.value:
        field = f"sweep.{k.value}"
        here = (p, k.start_mark.line + 1, field)
        tokens = _parse_path(str(k.value), here)
        if tokens[0] in STRUCTURAL_KEYS or tokens[0] == "name":
            raise ScenarioError(f"cannot sweep {tokens[0]!r}", path=str(p), line=here[1],
                                field=field)
        if not isinstance(v, yaml.SequenceNode):
            raise ScenarioError("expected a list of values", path=str(p), line=here[1],
                                field=field)
        if not v.value:
            raise ScenarioError("the list is empty: the sweep expands to nothing", path=str(p),
                                line=here[1], field=field)
        label = next(t for t in reversed(tokens) if isinstance(t, str))
        axes.append((tokens, label, k, v.value))
    labels = [a[1] for a in axes]
    if len(set(labels)) != len(labels):
        labels = [str(a[2].value) for a in axes]  # two paths end alike: label by the full path
    count = 1
    for a in axes:
        count *= len(a[3])
    if count > MAX_RUNS:
        raise ScenarioError(f"the sweep expands to {count} runs; at most {MAX_RUNS}",
                            path=str(p), line=line, field="sweep")
    out = []
    for combo in itertools.product(*(a[3] for a in axes)):
        subs = {a[0]: (value, a[2]) for a, value in zip(axes, combo)}
        names = tuple(f"{lab}={_scalar_text(value)}" for lab, value in zip(labels, combo))
        out.append((names, subs))
    return out


def _scalar_text(node: yaml.Node) -> str:
    if isinstance(node, yaml.ScalarNode):
        return node.value
    # a mapping or list value: its YAML, on one line (the emitter's options, not the dumper's)
    return " ".join(yaml.serialize(node, width=10_000).split())


def _assign(tree: yaml.MappingNode, tokens: tuple[str | int, ...], value: yaml.Node,
            key_node: yaml.Node, p: Path) -> None:
    """Set the field at ``tokens`` to ``value``; missing mapping keys are created (validation
    then names an unknown one at the sweep's line), missing list items are an error."""
    node: yaml.Node = tree
    done: list[str] = []
    for i, tok in enumerate(tokens):
        last = i == len(tokens) - 1
        where = ".".join(done) or "the top level"
        if isinstance(tok, int):
            if not isinstance(node, yaml.SequenceNode) or tok >= len(node.value):
                have = len(node.value) if isinstance(node, yaml.SequenceNode) else 0
                raise ScenarioError(f"no item [{tok}] in {where} ({have} item(s)) to sweep",
                                    path=str(p), line=key_node.start_mark.line + 1,
                                    field=f"sweep.{key_node.value}")
            if last:
                node.value[tok] = value
            else:
                node = node.value[tok]
            done[-1] = f"{done[-1]}[{tok}]" if done else f"[{tok}]"
            continue
        if not isinstance(node, yaml.MappingNode):
            raise ScenarioError(f"{where} is not a mapping: cannot sweep {key_node.value!r}",
                                path=str(p), line=key_node.start_mark.line + 1,
                                field=f"sweep.{key_node.value}")
        found = _get(node, tok)
        if found is None:
            new_key = yaml.ScalarNode("tag:yaml.org,2002:str", tok, key_node.start_mark,
                                      key_node.end_mark)
            child = value if last else yaml.MappingNode("tag:yaml.org,2002:map", [],
                                                        key_node.start_mark, key_node.end_mark)
            node.value.append((new_key, child))
            node = child
        elif last:
            node.value = [(k, value if k is found[0] else v) for k, v in node.value]
        else:
            node = found[1]
        done.append(tok)


def _validate(tree: yaml.MappingNode, p: Path, labels: tuple[str, ...]) -> Run:
    base = _get(tree, "name")
    base_name = base[1].value if base is not None and isinstance(base[1], yaml.ScalarNode) \
        else None
    run_id = base_name
    if labels and base_name is not None:
        stem = "_".join(re.sub(r"[^A-Za-z0-9._-]+", "-", lab.replace("=", "-")) for lab in labels)
        run_id = f"{base_name}_{stem}"[:64].rstrip("-_.")
        tree.value = [(k, yaml.ScalarNode("tag:yaml.org,2002:str", run_id, v.start_mark,
                                          v.end_mark) if k is base[0] else v)
                      for k, v in tree.value]
    text = yaml.serialize(tree) if labels or _has_parent(tree, p) else \
        p.read_text(encoding="utf-8")
    scen = scenario_from_node(tree, text, str(p), schema=SUITE_SCHEMA)
    sec = scen.sections
    name = scen.name if not labels else f"{base_name}[{','.join(labels)}]"
    return Run(name=name, run_id=scen.name, scenario=scen, source=p,
               baseline=sec.get("baseline"), identify=sec.get("identify") or IdentifySpec(),
               monitor=sec.get("monitor") or MonitorSpec(), expect=sec.get("expect"),
               tags=tuple(sec.get("tags") or ()), lines=_key_lines(tree, str(p)))


def _key_lines(tree: yaml.Node, default: str) -> dict[str, tuple[str, int]]:
    """Dotted key path -> (file, line) for every key of the tree."""
    out: dict[str, tuple[str, int]] = {}
    stack: list[tuple[str, yaml.Node]] = [("", tree)]
    while stack:
        prefix, n = stack.pop()
        if isinstance(n, yaml.MappingNode):
            for k, v in n.value:
                if isinstance(k, yaml.ScalarNode):
                    path = f"{prefix}.{k.value}" if prefix else str(k.value)
                    name = getattr(k.start_mark, "name", default)
                    out[path] = (name if not str(name).startswith("<") else default,
                                 k.start_mark.line + 1)
                    stack.append((path, v))
        elif isinstance(n, yaml.SequenceNode):
            for i, v in enumerate(n.value):
                path = f"{prefix}[{i}]"
                name = getattr(v.start_mark, "name", default)
                out[path] = (name if not str(name).startswith("<") else default,
                             v.start_mark.line + 1)
                stack.append((path, v))
    return out


def _has_parent(tree: yaml.Node, p: Path) -> bool:
    """Whether any node came from another file than ``p`` (an ``extends`` merge)."""
    stack: list[Any] = [tree]
    here = str(p)
    while stack:
        n = stack.pop()
        if getattr(n.start_mark, "name", here) != here:
            return True
        if isinstance(n, yaml.MappingNode):
            stack.extend(v for kv in n.value for v in kv)
        elif isinstance(n, yaml.SequenceNode):
            stack.extend(n.value)
    return False
