"""Strict YAML -> dataclass loading.

Every field of the target dataclass must be present (unless it has a default), every key in
the file must be a field, and every value must have the field's type. Violations raise
:class:`~hybrid_vio.errors.ConfigError` naming the file and the dotted key. YAML is read with
PyYAML's safe loader (a config is data, never code), and a key given twice in one mapping is an
error naming both lines (PyYAML alone keeps the last, yaml-cpp the first).

Runtime configs are resolved by the C++ loader (``base:`` overlays, ``--set`` overrides, the
option tables' checks) and returned as the dataclasses of :mod:`hybrid_vio.config.schema`.
"""

from __future__ import annotations

import dataclasses
import math
import types
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Literal, TypeVar, Union, get_args, get_origin, get_type_hints

import yaml

from hybrid_vio.errors import ConfigError

T = TypeVar("T")


class _DuplicateKey(yaml.YAMLError):
    def __init__(self, key: Any, first_line: int, second_line: int) -> None:
        super().__init__(f"key '{key}' appears twice, on lines {first_line} and {second_line}")


class _StrictLoader(yaml.SafeLoader):
    """SafeLoader that refuses a key given twice in one mapping."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict:
        seen: dict[Any, int] = {}
        for key_node, _value in node.value:
            if key_node.tag == "tag:yaml.org,2002:merge":
                continue  # `<<:` merges may override on purpose
            key = self.construct_object(key_node, deep=True)
            line = key_node.start_mark.line + 1
            try:
                if key in seen:
                    raise _DuplicateKey(key, seen[key], line)
            except TypeError:
                continue  # unhashable: PyYAML's own construct_mapping says so
            seen[key] = line
        return super().construct_mapping(node, deep=deep)


def load_yaml(path: str | Path) -> Any:
    """Reads a YAML file safely; ConfigError if it is missing, malformed or has a duplicate key."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(f"{path}: config file not readable ({exc.strerror})") from None
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{path}: not UTF-8 text (byte {exc.start})") from None
    try:
        return yaml.load(text, Loader=_StrictLoader)  # noqa: S506 - a SafeLoader subclass
    except _DuplicateKey as exc:
        raise ConfigError(f"{path}: {exc}") from None
    except yaml.YAMLError as exc:
        raise ConfigError(f"{path}: not valid YAML: {exc}") from None


def load_runtime_config(path: str | Path | None, overrides: Sequence[str] = ()) -> Any:
    """Resolves a runtime config with the C++ loader (``base:`` chain, then each
    ``section.key=value`` of ``overrides``) into a :class:`~hybrid_vio.config.schema` RuntimeConfig.
    ``path`` None: the built-in defaults. ConfigError names the file and line (or the --set)."""
    from hybrid_vio.config import schema
    from hybrid_vio.runtime import native

    overrides = [str(o) for o in overrides]
    resolved = native.resolve_config("" if path is None else str(path), overrides)
    return schema.build(schema.runtime_classes()["RuntimeConfig"], resolved)


def load_config(path: str | Path, cls: type[T] | None = None, *, overrides: Sequence[str] = ()) -> T:
    """Loads ``path`` into dataclass ``cls``, validating every key (see module doc).

    ``cls`` None or RuntimeConfig: a runtime config, resolved by :func:`load_runtime_config`
    (``overrides`` apply there only)."""
    if cls is None or getattr(cls, "__module__", "") == "hybrid_vio.config.schema":
        if cls is not None and cls.__name__ != "RuntimeConfig":
            raise TypeError(f"{cls.__name__} is a section of RuntimeConfig: load the RuntimeConfig")
        return load_runtime_config(path, overrides)
    if overrides:
        raise TypeError("overrides apply to runtime configs only")
    data = load_yaml(path)
    return from_mapping(data, cls, source=str(path))


def from_mapping(data: Any, cls: type[T], source: str = "<mapping>", key_path: str = "") -> T:
    """Builds dataclass ``cls`` from a mapping; ``source`` names the file in errors."""
    if not isinstance(data, dict):
        where = f"key '{key_path}'" if key_path else "top level"
        raise ConfigError(f"{source}: {where} must be a mapping, got {type(data).__name__}")
    hints = get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    for key in data:
        if key not in fields:
            raise ConfigError(f"{source}: unknown key '{_join(key_path, str(key))}' (known: {', '.join(sorted(fields))})")
    kwargs = {}
    for name, field in fields.items():
        dotted = _join(key_path, name)
        if name not in data:
            if field.default is dataclasses.MISSING and field.default_factory is dataclasses.MISSING:
                raise ConfigError(f"{source}: missing key '{dotted}'")
            continue
        kwargs[name] = _convert(data[name], hints[name], source, dotted)
    obj = cls(**kwargs)
    validate = getattr(obj, "validate", None)
    if callable(validate):
        try:
            validate()
        except ValueError as exc:
            raise ConfigError(f"{source}: {_join(key_path, str(exc))}") from None
    return obj


def _join(prefix: str, key: str) -> str:
    return f"{prefix}.{key}" if prefix else key


def _convert(value: Any, hint: Any, source: str, key: str) -> Any:
    origin = get_origin(hint)
    if dataclasses.is_dataclass(hint):
        return from_mapping(value, hint, source, key)
    if origin in (Union, types.UnionType):
        options = get_args(hint)
        if value is None and type(None) in options:
            return None
        for option in options:
            if option is type(None):
                continue
            try:
                return _convert(value, option, source, key)
            except ConfigError:
                continue
        raise ConfigError(f"{source}: key '{key}' has value {value!r}, expected {hint}")
    if origin is Literal:
        if value not in get_args(hint):
            allowed = ", ".join(repr(a) for a in get_args(hint))
            raise ConfigError(f"{source}: key '{key}' has value {value!r}, expected one of {allowed}")
        return value
    if origin in (list, tuple):
        if not isinstance(value, list):
            raise ConfigError(f"{source}: key '{key}' has value {value!r}, expected a list")
        args = get_args(hint)
        if origin is tuple and args and args[-1] is not Ellipsis:
            if len(value) != len(args):
                raise ConfigError(f"{source}: key '{key}' needs {len(args)} items, got {len(value)}")
            return tuple(_convert(v, a, source, f"{key}[{i}]") for i, (v, a) in enumerate(zip(value, args)))
        item = args[0] if args else Any
        items = [_convert(v, item, source, f"{key}[{i}]") for i, v in enumerate(value)]
        return tuple(items) if origin is tuple else items
    if origin is dict:
        if not isinstance(value, dict):
            raise ConfigError(f"{source}: key '{key}' has value {value!r}, expected a mapping")
        k_t, v_t = get_args(hint) or (Any, Any)
        return {_convert(k, k_t, source, key): _convert(v, v_t, source, f"{key}.{k}") for k, v in value.items()}
    if hint is Any:
        return value
    if hint is dict:
        if not isinstance(value, dict):
            raise ConfigError(f"{source}: key '{key}' has value {value!r}, expected a mapping")
        return value
    if hint is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{source}: key '{key}' has value {value!r}, expected true or false")
        return value
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{source}: key '{key}' has value {value!r}, expected an integer")
        return value
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise ConfigError(f"{source}: key '{key}' has value {value!r}, expected a finite number")
        return float(value)
    if hint is str:
        if not isinstance(value, str):
            raise ConfigError(f"{source}: key '{key}' has value {value!r}, expected a string")
        return value
    raise ConfigError(f"{source}: key '{key}': unsupported field type {hint}")  # a schema bug


__all__ = ["load_yaml", "load_config", "load_runtime_config", "from_mapping"]
