"""Declarative schema for YAML files: field tables, strict validation with line numbers, docs.

A schema is a tree of :class:`Section` (a mapping with a fixed table of :class:`Field`) and
:class:`Choice` (a mapping whose ``kind`` key selects one of several sections).  Validation walks the
PyYAML *node* tree (``yaml.compose``), so every error names the file, the line and the dotted field
path and lists the allowed keys or values.  The same declarations generate the Markdown tables of
the README (:func:`markdown_tables`), so the documentation cannot drift from the code.

Extending: a colleague adds a top-level section by building a new root with
``root.with_fields(Field(name="monitoring", type="mapping", schema=Section(...)))``; unknown
top-level keys stay errors unless registered that way.
"""

from __future__ import annotations

import io
import math
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from typing import Any

import yaml
from yaml.constructor import SafeConstructor

from .errors import ScenarioError

__all__ = ["REQUIRED", "Field", "Section", "Choice", "Validated", "FieldCheckError", "compose",
           "validate", "markdown_tables"]


class FieldCheckError(ValueError):
    """Raised by a section factory for a cross-field check; names the offending key.

    The validator turns it into a :class:`ScenarioError` with that key's line.
    """

    def __init__(self, field_name: str, message: str) -> None:
        super().__init__(message)
        self.field_name = field_name


class _Required:
    """Sentinel for a field without a default."""

    def __repr__(self) -> str:
        return "REQUIRED"


REQUIRED: Any = _Required()

_SCALAR_TYPES = ("int", "float", "bool", "str")
_TYPES = _SCALAR_TYPES + ("mapping", "list", "float_list", "str_list", "range_map", "str_map",
                          "names")


@dataclass(frozen=True, slots=True, kw_only=True)
class Field:
    """One key of a section.

    Parameters
    ----------
    name : str
        The YAML key.
    type : {'int', 'float', 'bool', 'str', 'mapping', 'list', 'float_list', 'str_list', \
            'range_map', 'str_map', 'names'}
        ``float`` accepts YAML ints too; ``bool`` and ``int`` are never mixed.  ``mapping`` is
        validated by ``schema``; ``list`` is a list of mappings each validated by ``schema``;
        ``float_list`` is a list of numbers (each checked against the range); ``str_list`` a list
        of strings (each checked against ``choices`` / ``pattern``); ``range_map`` a mapping from
        names to ``[low, high]`` number pairs with ``low <= high`` (a dict of tuples);
        ``str_map`` a mapping from names to strings (a dict); ``names`` channel names, either
        one comma-separated string (``TPS, fpw``) or a list of strings (``[TPS, fpw]``), read
        as the comma-separated string (so both spell the same scenario).
    description : str
        One line for the README table.
    default : object, optional
        Value when the key is absent; ``REQUIRED`` (the default) makes the key mandatory, ``None``
        makes it optional without a value.
    minimum, maximum : float, optional
        Inclusive bounds unless ``exclusive_minimum`` / ``exclusive_maximum``.
    choices : tuple, optional
        The allowed values.
    schema : Section or Choice, optional
        For ``mapping`` and ``list`` fields.
    min_items, max_items : int
        Bounds on the length of a ``list`` / ``float_list``.
    pattern : str, optional
        For ``str`` fields: a regular expression the whole value must match.
    pattern_text : str
        What ``pattern`` allows, in words (the error message and the README's Allowed column);
        required with ``pattern``.
    """

    name: str
    type: str
    description: str
    default: Any = REQUIRED
    minimum: float | None = None
    maximum: float | None = None
    exclusive_minimum: bool = False
    exclusive_maximum: bool = False
    choices: tuple[Any, ...] | None = None
    schema: Section | Choice | None = None
    min_items: int = 0
    max_items: int | None = None
    pattern: str | None = None
    pattern_text: str = ""
    numbers_as_text: bool = False

    def __post_init__(self) -> None:
        if self.type not in _TYPES:
            raise ValueError(f"Field {self.name!r}: type must be one of {_TYPES}; got {self.type!r}")
        if self.type in ("mapping", "list") and self.schema is None:
            raise ValueError(f"Field {self.name!r}: a {self.type} field needs a schema")
        if self.pattern is not None:
            if self.type not in ("str", "str_list"):
                raise ValueError(f"Field {self.name!r}: pattern is for str fields; got type "
                                 f"{self.type!r}")
            if not self.pattern_text:
                raise ValueError(f"Field {self.name!r}: a pattern needs a pattern_text")
            re.compile(self.pattern)

    @property
    def required(self) -> bool:
        return self.default is REQUIRED

    def range_text(self) -> str:
        """The allowed values or range as text (for messages and the README)."""
        if self.choices is not None:
            return ", ".join(_fmt(c) for c in self.choices)
        if self.pattern is not None:
            return self.pattern_text
        parts = []
        if self.minimum is not None:
            parts.append(("> " if self.exclusive_minimum else ">= ") + _fmt(self.minimum))
        if self.maximum is not None:
            parts.append(("< " if self.exclusive_maximum else "<= ") + _fmt(self.maximum))
        return " and ".join(parts)


@dataclass(frozen=True, slots=True, kw_only=True)
class Section:
    """A mapping with a fixed table of fields.

    Parameters
    ----------
    name : str
        Title for the README (``scenario``, ``ecu``, ``fault afr_sensor_bias``).
    fields : tuple of Field
    description : str
    factory : callable, optional
        Called as ``factory(**values)`` on the validated values (e.g. a frozen dataclass).
    """

    name: str
    fields: tuple[Field, ...]
    description: str = ""
    factory: Callable[..., Any] | None = None

    def __post_init__(self) -> None:
        names = [f.name for f in self.fields]
        if len(set(names)) != len(names):
            raise ValueError(f"Section {self.name!r}: duplicate field names in {names}")

    def field_named(self, name: str) -> Field:
        for f in self.fields:
            if f.name == name:
                return f
        raise KeyError(name)

    def with_fields(self, *fields: Field) -> Section:
        """A new section with ``fields`` appended (how other packages register sections)."""
        return replace(self, fields=self.fields + tuple(fields))


@dataclass(frozen=True, slots=True, kw_only=True)
class Choice:
    """A mapping whose ``key`` entry (default ``kind``) selects the section for the rest.

    A plain string is accepted as shorthand for ``{kind: <string>}``, and a mapping without
    the key for the option ``implied_by`` names for one of its keys (``{fmu: PATH}`` for
    ``{kind: fmu, fmu: PATH}``).
    """

    name: str
    options: Mapping[str, Section]
    key: str = "kind"
    description: str = ""
    implied_by: Mapping[str, str] = field(default_factory=dict)


@dataclass(frozen=True, slots=True)
class Validated:
    """Result of :func:`validate`: the built value and a map from dotted field path to line."""

    value: Any
    lines: Mapping[str, int] = field(default_factory=dict)
    path: str | None = None
    files: Mapping[str, str] = field(default_factory=dict)

    def error(self, message: str, field_path: str) -> ScenarioError:
        """A :class:`ScenarioError` for ``field_path`` with its file and line (or the nearest
        parent's); the file is the one the key came from (``extends:`` merges several)."""
        probe = field_path
        while probe and probe not in self.lines:
            probe = probe.rpartition(".")[0] if "." in probe else ""
        return ScenarioError(message, path=self.files.get(probe, self.path),
                             line=self.lines.get(probe), field=field_path)


def compose(text: str, path: str | None) -> yaml.Node:
    """Parse ``text`` into a PyYAML node tree, turning syntax errors into :class:`ScenarioError`."""
    stream = io.StringIO(text)
    stream.name = path or "<string>"  # the marks of every node then name their file
    try:
        node = yaml.compose(stream, Loader=yaml.SafeLoader)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line = mark.line + 1 if mark is not None else None
        problem = exc.problem or str(exc)
        raise ScenarioError(f"malformed YAML: {problem}", path=path, line=line) from None
    except yaml.YAMLError as exc:
        raise ScenarioError(f"malformed YAML: {exc}", path=path) from None
    if node is None:
        raise ScenarioError("the file is empty", path=path, line=1)
    return node


def validate(node: yaml.Node, schema: Section, path: str | None) -> Validated:
    """Validate a node tree against ``schema`` and build the value.

    Parameters
    ----------
    node : yaml.Node
        From :func:`compose`.
    schema : Section
        The root section.
    path : str or None
        The file name for messages.

    Returns
    -------
    Validated

    Raises
    ------
    ScenarioError
        On the first unknown key, duplicate key, missing required key, wrong type or value out of
        range; the message names the file, the line and the field and lists what is allowed.
    """
    walker = _Walker(path)
    value = walker.section(node, schema, "")
    return Validated(value, walker.lines, path, walker.files)


class _Walker:
    def __init__(self, path: str | None) -> None:
        self.path = path
        self.lines: dict[str, int] = {}
        self.files: dict[str, str] = {}
        self._constructor = SafeConstructor()

    def file_of(self, node: yaml.Node | None) -> str | None:
        """The file a node was read from (see :func:`compose`), else the validated path."""
        name = getattr(getattr(node, "start_mark", None), "name", None)
        return name if isinstance(name, str) and not name.startswith("<") else self.path

    def mark(self, field_path: str, node: yaml.Node) -> None:
        self.lines[field_path] = node.start_mark.line + 1
        self.files[field_path] = self.file_of(node)

    def fail(self, message: str, node: yaml.Node | None, field_path: str) -> ScenarioError:
        line = node.start_mark.line + 1 if node is not None else None
        return ScenarioError(message, path=self.file_of(node), line=line,
                             field=field_path or None)

    def mapping_items(self, node: yaml.Node, field_path: str,
                      what: str) -> dict[str, tuple[yaml.Node, yaml.Node]]:
        if not isinstance(node, yaml.MappingNode):
            raise self.fail(f"expected a mapping ({what}); got {_describe(node)}", node, field_path)
        items: dict[str, tuple[yaml.Node, yaml.Node]] = {}
        for key_node, value_node in node.value:
            if not isinstance(key_node, yaml.ScalarNode):
                raise self.fail("keys must be plain names", key_node, field_path)
            key = key_node.value
            if key in items:
                raise self.fail(f"duplicate key '{key}'", key_node, _join(field_path, key))
            items[key] = (key_node, value_node)
        return items

    def section(self, node: yaml.Node, schema: Section, field_path: str) -> Any:
        items = self.mapping_items(node, field_path, f"section '{schema.name}'")
        if field_path not in self.lines:
            self.mark(field_path, node)
        allowed = [f.name for f in schema.fields]
        for key, (key_node, _) in items.items():
            if key not in allowed:
                where = f"section '{schema.name}'" if field_path else "the top level"
                raise self.fail(f"unknown key '{key}' in {where}; allowed keys: "
                                f"{', '.join(allowed)}", key_node, _join(field_path, key))
        values: dict[str, Any] = {}
        for f in schema.fields:
            sub = _join(field_path, f.name)
            if f.name not in items:
                if f.required:
                    raise self.fail(f"missing required key '{f.name}' in section "
                                    f"'{schema.name}'", node, sub)
                values[f.name] = f.default
                continue
            key_node, value_node = items[f.name]
            self.mark(sub, key_node)
            values[f.name] = self.value(value_node, f, sub)
        if schema.factory is None:
            return values
        try:
            return schema.factory(**values)
        except FieldCheckError as exc:
            key_node = items.get(exc.field_name, (node, None))[0]
            raise self.fail(str(exc), key_node, _join(field_path, exc.field_name)) from None

    def choice(self, node: yaml.Node, schema: Choice, field_path: str) -> Any:
        options = ", ".join(schema.options)
        if isinstance(node, yaml.ScalarNode) and node.tag.endswith(":str"):
            kind = node.value
            if kind not in schema.options:
                raise self.fail(f"unknown {schema.name} {schema.key} '{kind}'; allowed: {options}",
                                node, _join(field_path, schema.key))
            return self.section(yaml.MappingNode("tag:yaml.org,2002:map", [], node.start_mark,
                                                 node.end_mark),
                                schema.options[kind], field_path)
        items = self.mapping_items(node, field_path, f"{schema.name} with a '{schema.key}' key")
        if schema.key not in items:
            implied = sorted({schema.implied_by[k] for k in items if k in schema.implied_by})
            if len(implied) != 1:
                raise self.fail(f"missing key '{schema.key}' (one of: {options})", node,
                                _join(field_path, schema.key))
            return self.section(node, schema.options[implied[0]], field_path)
        key_node, kind_node = items[schema.key]
        kind = kind_node.value if isinstance(kind_node, yaml.ScalarNode) else None
        if kind not in schema.options:
            raise self.fail(f"unknown {schema.name} {schema.key} '{kind}'; allowed: {options}",
                            kind_node, _join(field_path, schema.key))
        self.mark(_join(field_path, schema.key), key_node)
        rest = yaml.MappingNode(node.tag, [(k, v) for k, v in node.value if k is not key_node],
                                node.start_mark, node.end_mark)
        return self.section(rest, schema.options[kind], field_path)

    def value(self, node: yaml.Node, f: Field, field_path: str) -> Any:
        if f.default is None and isinstance(node, yaml.ScalarNode) and \
                node.tag == "tag:yaml.org,2002:null":
            return None  # an optional key given as null: absent (removes an inherited value)
        if f.type == "mapping":
            return self.nested(node, f.schema, field_path)
        if f.type == "range_map":
            return self.range_map(node, f, field_path)
        if f.type == "str_map":
            return self.str_map(node, f, field_path)
        if f.type == "names":
            return self.names(node, f, field_path)
        if f.type in ("list", "float_list", "str_list"):
            if not isinstance(node, yaml.SequenceNode):
                raise self.fail(f"expected a list; got {_describe(node)}", node, field_path)
            n = len(node.value)
            if n < f.min_items or (f.max_items is not None and n > f.max_items):
                want = (f"exactly {f.min_items}" if f.max_items == f.min_items
                        else f"at least {f.min_items}" if f.max_items is None
                        else f"{f.min_items} to {f.max_items}")
                raise self.fail(f"needs {want} item(s); got {n}", node, field_path)
            out = []
            for i, item in enumerate(node.value):
                sub = f"{field_path}[{i}]"
                self.mark(sub, item)
                if f.type == "list":
                    out.append(self.nested(item, f.schema, sub))
                else:
                    out.append(self.scalar(item, f, sub, "float" if f.type == "float_list"
                                           else "str"))
            return tuple(out)
        return self.scalar(node, f, field_path, f.type)

    def range_map(self, node: yaml.Node, f: Field, field_path: str) -> dict[str, tuple]:
        items = self.mapping_items(node, field_path, "names to [low, high]")
        out = {}
        for key, (key_node, value_node) in items.items():
            sub = _join(field_path, key)
            self.mark(sub, key_node)
            if not isinstance(value_node, yaml.SequenceNode) or len(value_node.value) != 2:
                raise self.fail(f"expected [low, high]; got {_describe(value_node)}", value_node,
                                sub)
            lo, hi = (self.scalar(item, f, sub, "float") for item in value_node.value)
            if lo > hi:
                raise self.fail(f"expected low <= high; got [{lo:g}, {hi:g}]", value_node, sub)
            out[key] = (lo, hi)
        return out

    def str_map(self, node: yaml.Node, f: Field, field_path: str) -> dict[str, str]:
        items = self.mapping_items(node, field_path, "names to names")
        out = {}
        for key, (key_node, value_node) in items.items():
            sub = _join(field_path, key)
            self.mark(sub, key_node)
            out[key] = self.scalar(value_node, f, sub, "str")
        return out

    def names(self, node: yaml.Node, f: Field, field_path: str) -> str:
        """A ``names`` field: a comma-separated string, or a list of names joined into one."""
        if isinstance(node, yaml.ScalarNode):
            return self.scalar(node, f, field_path, "str")
        if not isinstance(node, yaml.SequenceNode):
            raise self.fail(f"expected comma-separated names or a list of names; got "
                            f"{_describe(node)}", node, field_path)
        if not node.value:
            raise self.fail("expected at least one name; got an empty list", node, field_path)
        out = []
        for i, item in enumerate(node.value):
            sub = f"{field_path}[{i}]"
            self.mark(sub, item)
            name = self.scalar(item, f, sub, "str")
            if "," in name or not name.strip():
                raise self.fail(f"expected one channel name; got {item.value!r}", item, sub)
            out.append(name.strip())
        return ",".join(out)

    def nested(self, node: yaml.Node, schema: Section | Choice | None, field_path: str) -> Any:
        if isinstance(schema, Choice):
            return self.choice(node, schema, field_path)
        assert schema is not None  # guaranteed by Field.__post_init__
        return self.section(node, schema, field_path)

    def scalar(self, node: yaml.Node, f: Field, field_path: str, type_: str) -> Any:
        if not isinstance(node, yaml.ScalarNode):
            raise self.fail(f"expected {type_}; got {_describe(node)}", node, field_path)
        raw = self._constructor.construct_object(node)
        if raw is None and f.default is None:
            return None
        if f.numbers_as_text and type_ == "str" and isinstance(raw, (int, float)) \
                and not isinstance(raw, bool):
            raw = node.value
        ok = {"int": isinstance(raw, int) and not isinstance(raw, bool),
              "float": isinstance(raw, (int, float)) and not isinstance(raw, bool),
              "bool": isinstance(raw, bool),
              "str": isinstance(raw, str)}[type_]
        if not ok:
            raise self.fail(f"expected {type_}; got {type(raw).__name__} {node.value!r}", node,
                            field_path)
        value: Any = float(raw) if type_ == "float" else raw
        if type_ == "float" and not math.isfinite(value):
            raise self.fail(f"must be a finite number; got {node.value!r}", node, field_path)
        if f.choices is not None and value not in f.choices:
            raise self.fail(f"invalid value {node.value!r}; allowed values: {f.range_text()}",
                            node, field_path)
        if f.pattern is not None and re.fullmatch(f.pattern, value) is None:
            raise self.fail(f"invalid value {node.value!r}: must be {f.pattern_text}", node,
                            field_path)
        if type_ in ("int", "float"):
            low_bad = f.minimum is not None and (value <= f.minimum if f.exclusive_minimum
                                                 else value < f.minimum)
            high_bad = f.maximum is not None and (value >= f.maximum if f.exclusive_maximum
                                                  else value > f.maximum)
            if low_bad or high_bad:
                raise self.fail(f"out of range: must be {f.range_text()}; got {node.value}",
                                node, field_path)
        return value


def _join(prefix: str, key: str) -> str:
    return f"{prefix}.{key}" if prefix else key


def _describe(node: yaml.Node) -> str:
    if isinstance(node, yaml.MappingNode):
        return "a mapping"
    if isinstance(node, yaml.SequenceNode):
        return "a list"
    return f"{node.value!r}"


def _fmt(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float) and value.is_integer() and abs(value) < 1e15:
        return str(int(value)) if abs(value) >= 1e4 else repr(value)
    if isinstance(value, tuple):
        return "[" + ", ".join(_fmt(v) for v in value) + "]"
    return str(value)


def markdown_tables(root: Section) -> str:
    """Markdown tables of ``root`` and every nested section, in declaration order.

    Returns
    -------
    str
        One ``#### title`` and a table per section; columns Field, Type, Allowed, Default,
        Description.
    """
    out: list[str] = []
    seen: set[int] = set()

    def emit(section: Section, title: str) -> None:
        if id(section) in seen:
            return
        seen.add(id(section))
        out.append(f"#### {title}\n")
        if section.description:
            out.append(section.description + "\n")
        out.append("| Field | Type | Allowed | Default | Description |")
        out.append("|---|---|---|---|---|")
        for f in section.fields:
            type_ = f.type if f.schema is None else f"{f.type} ({f.schema.name})"
            default = ("required" if f.required else "—" if f.default is None
                       else "section defaults" if f.type == "mapping" else _fmt(f.default))
            out.append(f"| `{f.name}` | {type_} | {f.range_text() or '—'} | {default} | "
                       f"{f.description} |")
        out.append("")
        for f in section.fields:
            if isinstance(f.schema, Section):
                emit(f.schema, f.schema.name)
            elif isinstance(f.schema, Choice) and id(f.schema) not in seen:
                seen.add(id(f.schema))
                kinds = ", ".join(f"`{k}`" for k in f.schema.options)
                out.append(f"#### {f.schema.name}\n")
                out.append(f"{f.schema.description} The `{f.schema.key}` key selects one of: "
                           f"{kinds}.\n".lstrip())
                for kind, option in f.schema.options.items():
                    emit(option, f"{f.schema.name} `{f.schema.key}: {kind}`")

    emit(root, root.name)
    return "\n".join(out).rstrip() + "\n"
