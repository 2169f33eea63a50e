"""Run configuration: nested dataclasses, a YAML file, and ``section.key=value`` overrides.

Every tunable lives in a dataclass with a docstring per field (the string literal under the
field), grouped by section (``sim``, ``map``, ``agent``, ...). A run resolves its config from
the defaults, then ``--config FILE.yaml``, then each ``--set section.key=value``, and stores
the resolved result with its outputs so that any number can be traced back to its settings.
"""

from __future__ import annotations

import ast
import dataclasses
import inspect
import json
import textwrap
import types
import typing
from pathlib import Path
from typing import Any

import yaml


class ConfigError(ValueError):
    """A configuration file or override that cannot be applied; the message names the key."""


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
        raise ConfigError(f"config section {prefix or '<root>'!r} must be a mapping, got {data!r}")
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


def resolve(config: Any, path: str | Path | None = None, overrides: list[str] = ()) -> Any:
    """Defaults <- YAML file <- overrides, in that order; returns the same object."""
    if path is not None:
        path = Path(path)
        if not path.exists():
            raise ConfigError(f"config file {path} does not exist")
        try:
            data = yaml.safe_load(path.read_text()) or {}
        except yaml.YAMLError as exc:
            raise ConfigError(f"config file {path} is not valid YAML: {exc}") from None
        apply_mapping(config, data)
    for assignment in overrides:
        apply_override(config, assignment)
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
    """(dotted key, current value, docstring) for every leaf field, for ``effinav config``."""
    rows = []
    docs = field_docs(type(config))
    for f in dataclasses.fields(config):
        value = getattr(config, f.name)
        key = f"{prefix}{f.name}"
        if dataclasses.is_dataclass(value):
            rows.extend(describe(value, prefix=f"{key}."))
        else:
            rows.append((key, value, docs.get(f.name, "")))
    return rows
