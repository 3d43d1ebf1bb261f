"""The runtime config's Python view, built from the C++ option tables (never written by hand).

``hybrid_vio._runtime.config_table()`` lists every key of ``hvio::RuntimeOptions`` (dotted key,
type, range or choices, built-in default, doc; runtime_cpp/include/hvio/core/option_table.h).
From it this module builds frozen dataclasses, one per section (``RuntimeConfig.estimator`` is
an ``EstimatorConfig``, ``RuntimeConfig.frontend.klt`` a ``FrontendKltConfig``), whose fields
carry the row in ``dataclasses.field(...).metadata``. Values come from the C++ loader
(:func:`hybrid_vio.config.load_config`), so both languages see one resolved config.
"""

from __future__ import annotations

import dataclasses
import functools
from typing import Any, Literal

# Section path -> class name where the historical name differs from the generated one.
_CLASS_NAMES = {"": "RuntimeConfig", "imu": "ImuNoiseConfig"}
_TYPES = {"bool": bool, "int": int, "float": float, "str": str}


def config_table() -> list[dict[str, Any]]:
    """The C++ table's rows (key, type, allowed, min/max or choices, default, doc)."""
    from hybrid_vio.runtime import native

    return native.config_table()


def _class_name(section: str) -> str:
    if section in _CLASS_NAMES:
        return _CLASS_NAMES[section]
    return "".join(part.capitalize() for part in section.replace(".", "_").split("_")) + "Config"


def _field_type(row: dict[str, Any]) -> Any:
    if row["type"] == "choice":
        return Literal[tuple(row["choices"])]
    return _TYPES[row["type"]]


def _make_section(section: str, rows: list[dict[str, Any]], classes: dict[str, type]) -> type:
    depth = section.count(".") + 1 if section else 0
    fields: list[tuple[str, Any, Any]] = []
    children: list[str] = []
    for row in rows:
        parts = row["key"].split(".")
        if len(parts) == depth + 1:
            meta = {k: v for k, v in row.items() if k != "default"}
            fields.append((parts[-1], _field_type(row), dataclasses.field(default=row["default"], metadata=meta)))
        elif parts[depth] not in children:
            children.append(parts[depth])
    for child in children:
        sub = f"{section}.{child}" if section else child
        sub_rows = [r for r in rows if r["key"].startswith(sub + ".")]
        cls = _make_section(sub, sub_rows, classes)
        fields.append((child, cls, dataclasses.field(default_factory=cls)))
    cls = dataclasses.make_dataclass(_class_name(section), fields, frozen=True)
    cls.__module__ = __name__  # (make_dataclass takes module= only from Python 3.12)
    cls.__doc__ = f"Section '{section or '(top level)'}' of a runtime config (C++ RuntimeOptions table)."
    classes[_class_name(section)] = cls
    return cls


@functools.cache
def runtime_classes() -> dict[str, type]:
    """Class name -> generated dataclass, for every section of the runtime config."""
    classes: dict[str, type] = {}
    _make_section("", config_table(), classes)
    return classes


def build(cls: type, data: dict[str, Any]) -> Any:
    """A generated dataclass from the C++ loader's resolved mapping."""
    kwargs = {}
    for f in dataclasses.fields(cls):
        value = data[f.name]
        kwargs[f.name] = build(f.type, value) if dataclasses.is_dataclass(f.type) else value
    return cls(**kwargs)


def __getattr__(name: str) -> type:
    # Classes are generated on first use: importing hybrid_vio.config needs no C++ extension.
    classes = runtime_classes()
    if name in classes:
        return classes[name]
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
