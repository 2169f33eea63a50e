"""Run configuration: nested dataclasses, a YAML file, and ``section.key=value`` overrides.

Every tunable lives in a dataclass with a docstring per field (the string literal under the
field), grouped by section (``sim``, ``map``, ``agent``, ...). A run resolves its config from
the defaults, then ``--config FILE.yaml``, then each ``--set section.key=value``, and stores
the resolved result with its outputs so that any number can be traced back to its settings.

A section says which values each setting may take in a class attribute ``BOUNDS`` (setting
name -> :class:`Bound`) and, for rules between settings, a ``check()`` method raising
:class:`SettingError`; :func:`check_settings` applies both to every section once the config
is resolved, so a turn of 0 degrees or a negative step limit is one line naming the key, not
a division by zero a hundred steps into a run.
"""

from __future__ import annotations

import ast
import dataclasses
import inspect
import json
import math
import textwrap
import types
import typing
from pathlib import Path
from typing import Any

import yaml


class ConfigError(ValueError):
    """A configuration file or override that cannot be applied; the message names the key."""


class SettingError(ValueError):
    """Raised by a section's ``check()``: setting ``key`` (its name in the section) breaks a
    rule stated by ``message`` ("must be below obstacle_max_height = 1.5, got 2.0")."""

    def __init__(self, key: str, message: str) -> None:
        super().__init__(f"{key} {message}")
        self.key, self.message = key, message


@dataclasses.dataclass(frozen=True)
class Bound:
    """The values a numeric setting may take: an interval, each end open or closed (a tuple
    setting must have every item inside)."""

    low: float = -math.inf
    high: float = math.inf
    low_open: bool = False
    high_open: bool = False

    def admits(self, value: float) -> bool:
        """Whether ``value`` lies inside (NaN never does)."""
        above = value > self.low if self.low_open else value >= self.low
        below = value < self.high if self.high_open else value <= self.high
        return bool(above and below)

    def __str__(self) -> str:
        if self.high == math.inf:
            return f"must be {'>' if self.low_open else '>='} {self.low:g}"
        return (f"must be in {'(' if self.low_open else '['}{self.low:g}, {self.high:g}"
                f"{')' if self.high_open else ']'}")


POSITIVE = Bound(0.0, low_open=True)
NON_NEGATIVE = Bound(0.0)
AT_LEAST_ONE = Bound(1.0)
PROBABILITY = Bound(0.0, 1.0)


def check_settings(config: Any, prefix: str = "") -> None:
    """Raise ConfigError naming the first setting of ``config`` (and of its nested sections)
    outside its section's ``BOUNDS`` or breaking its ``check()``; ``prefix`` is the section's
    dotted key ("agent.map.") for the message."""
    bounds = getattr(type(config), "BOUNDS", {})
    for f in dataclasses.fields(config):
        value = getattr(config, f.name)
        key = f"{prefix}{f.name}"
        if dataclasses.is_dataclass(value):
            check_settings(value, f"{key}.")
            continue
        bound = bounds.get(f.name)
        if bound is None:
            continue
        items = value if isinstance(value, (tuple, list)) else (value,)
        if not all(bound.admits(v) for v in items):
            raise ConfigError(f"config key {key!r} {bound}, got {value!r}")
    check = getattr(config, "check", None)
    if check is not None:
        try:
            check()
        except SettingError as exc:
            raise ConfigError(f"config key {prefix + exc.key!r} {exc.message}") from None


def _field_types(cls: type) -> dict[str, Any]:
    return typing.get_type_hints(cls)


def _coerce(value: Any, hint: Any, key: str) -> Any:
    """Convert a YAML/CLI value to the field's declared type, or raise ConfigError."""
    origin = typing.get_origin(hint)
    args = typing.get_args(hint)
    if origin in (typing.Union, types.UnionType):
        if value is None or (isinstance(value, str) and value.lower() in ("none", "null")):
            if type(None) in args:
                return None
        last_error: Exception | None = None
        for arg in args:
            if arg is type(None):
                continue
            try:
                return _coerce(value, arg, key)
            except ConfigError as exc:
                last_error = exc
        raise ConfigError(str(last_error))
    if hint is bool:
        if isinstance(value, bool):
            return value
        text = str(value).strip().lower()
        if text in ("true", "yes", "1", "on"):
            return True
        if text in ("false", "no", "0", "off"):
            return False
        raise ConfigError(f"config key {key!r} expects true/false, got {value!r}")
    if hint in (int, float, str):
        try:
            if hint is int and isinstance(value, float) and not value.is_integer():
                raise ValueError
            return hint(value)
        except (TypeError, ValueError):
            raise ConfigError(
                f"config key {key!r} expects {hint.__name__}, got {value!r}"
            ) from None
    if origin in (tuple, list):
        if isinstance(value, str):
            value = yaml.safe_load(value)
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"config key {key!r} expects a list, got {value!r}")
        inner = args[0] if args else Any
        items = [v if inner is Any else _coerce(v, inner, key) for v in value]
        return tuple(items) if origin is tuple else items
    return value


def apply_mapping(config: Any, data: dict, prefix: str = "") -> None:
    """Apply a nested dict (from YAML) onto a config dataclass in place."""
    if not isinstance(data, dict):
        where = f"config section {prefix.rstrip('.')!r}" if prefix else "a config"
        shown = repr(data) if len(repr(data)) <= 60 else f"{repr(data)[:57]}..."
        raise ConfigError(f"{where} must be a mapping of keys to values, got "
                          f"{type(data).__name__} {shown}")
    hints = _field_types(type(config))
    names = {f.name for f in dataclasses.fields(config)}
    for key, value in data.items():
        full = f"{prefix}{key}"
        if key not in names:
            valid = ", ".join(sorted(names))
            raise ConfigError(f"unknown config key {full!r}; valid keys here: {valid}")
        current = getattr(config, key)
        if dataclasses.is_dataclass(current):
            apply_mapping(current, value, prefix=f"{full}.")
        else:
            setattr(config, key, _coerce(value, hints[key], full))


def apply_override(config: Any, assignment: str) -> None:
    """Apply one ``section.key=value`` override (the value is parsed as YAML)."""
    if "=" not in assignment:
        raise ConfigError(f"override {assignment!r} must look like section.key=value")
    dotted, raw = assignment.split("=", 1)
    parts = dotted.strip().split(".")
    nested: dict = {}
    cursor = nested
    for part in parts[:-1]:
        cursor = cursor.setdefault(part, {})
    cursor[parts[-1]] = yaml.safe_load(raw) if raw.strip() else ""
    apply_mapping(config, nested)


def _yaml_problem(exc: Exception) -> str:
    """PyYAML's error in one line, at the file's own line and column: its message runs over
    several lines, quotes the text as ``<unicode string>`` and counts from 0."""
    mark = getattr(exc, "problem_mark", None)
    problem = getattr(exc, "problem", None)
    if mark is None or problem is None:
        return " ".join(str(exc).split())
    return f"{problem} (line {mark.line + 1}, column {mark.column + 1})"


def resolve(config: Any, path: str | Path | None = None, overrides: list[str] = ()) -> Any:
    """Defaults <- YAML file <- overrides, in that order, then :func:`check_settings`;
    returns the same object."""
    if path is not None:
        path = Path(path)
        if not path.exists():
            raise ConfigError(f"config file {path} does not exist")
        try:
            data = yaml.safe_load(path.read_text(encoding="utf-8")) or {}
        except (yaml.YAMLError, UnicodeDecodeError) as exc:
            raise ConfigError(f"config file {path} is not valid YAML: {_yaml_problem(exc)}"
                              ) from None
        if not isinstance(data, dict):
            raise ConfigError(f"config file {path} must be a mapping of sections (sim:, "
                              f"agent:, ...), got {type(data).__name__}")
        apply_mapping(config, data)
    for assignment in overrides:
        apply_override(config, assignment)
    check_settings(config)
    return config


def to_dict(config: Any) -> dict:
    """A JSON/YAML-ready copy of a config dataclass."""
    return json.loads(json.dumps(dataclasses.asdict(config), default=list))


def field_docs(cls: type) -> dict[str, str]:
    """The docstring written under each field of a dataclass, by field name."""
    try:
        source = textwrap.dedent(inspect.getsource(cls))
    except (OSError, TypeError):
        return {}
    tree = ast.parse(source)
    docs: dict[str, str] = {}
    body = tree.body[0].body if tree.body and isinstance(tree.body[0], ast.ClassDef) else []
    for node, following in zip(body, body[1:], strict=False):
        if (
            isinstance(node, ast.AnnAssign)
            and isinstance(node.target, ast.Name)
            and isinstance(following, ast.Expr)
            and isinstance(following.value, ast.Constant)
            and isinstance(following.value.value, str)
        ):
            docs[node.target.id] = " ".join(following.value.value.split())
    return docs


def describe(config: Any, prefix: str = "") -> list[tuple[str, Any, str]]:
    """(dotted key, current value, docstring) for every leaf field, for ``effinav config``;
    the docstring ends with the setting's bounds, where it has some."""
    rows = []
    docs = field_docs(type(config))
    bounds = getattr(type(config), "BOUNDS", {})
    for f in dataclasses.fields(config):
        value = getattr(config, f.name)
        key = f"{prefix}{f.name}"
        if dataclasses.is_dataclass(value):
            rows.extend(describe(value, prefix=f"{key}."))
        else:
            doc = docs.get(f.name, "")
            if f.name in bounds:
                doc = f"{doc} ({bounds[f.name]})".strip()
            rows.append((key, value, doc))
    return rows
