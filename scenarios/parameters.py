"""Parameters as data: dataclass fields carry a unit and a meaning, and `--set key=value`
(dotted keys into nested dataclasses) overrides them with the field's own type."""

from __future__ import annotations

import dataclasses
import types
import typing
from collections.abc import Mapping
from typing import Any


def param(default: Any, unit: str, help: str) -> Any:
    """A dataclass field with a default, a unit and a one-line meaning."""
    return dataclasses.field(default=default, metadata={"unit": unit, "help": help})


def nested(factory: Any, help: str) -> Any:
    return dataclasses.field(default_factory=factory, metadata={"unit": "", "help": help})


def describe(obj: Any, prefix: str = "") -> list[dict[str, str]]:
    """Every leaf parameter of a dataclass instance: key, current value, unit, meaning."""
    rows = []
    hints = typing.get_type_hints(type(obj))
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        key = f"{prefix}{f.name}"
        if dataclasses.is_dataclass(value):
            rows += describe(value, key + ".")
        elif (optional := _optional_dataclass(hints[f.name])) and value is None:
            rows.append(
                {"key": key, "default": "off", "unit": "", "help": f.metadata.get("help", "") + "; set any of its keys to turn it on"}
            )
            rows += describe(optional(), key + ".")
        else:
            rows.append({"key": key, "default": _show(value), "unit": f.metadata.get("unit", ""), "help": f.metadata.get("help", "")})
    return rows


def flatten(tree: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """The leaves of nested mappings by dotted key: {"push": {"force": 1.0}} -> {"push.force": 1.0}."""
    leaves: dict[str, Any] = {}
    for key, value in tree.items():
        if isinstance(value, Mapping):
            leaves |= flatten(value, f"{prefix}{key}.")
        else:
            leaves[f"{prefix}{key}"] = value
    return leaves


def override(obj: Any, assignments: dict[str, str]) -> Any:
    """A copy of `obj` with dotted keys set from text, e.g. {"push.force": "3000"}."""
    grouped: dict[str, dict[str, str]] = {}
    direct: dict[str, str] = {}
    for key, text in assignments.items():
        head, _, rest = key.partition(".")
        (grouped.setdefault(head, {}).__setitem__(rest, text) if rest else direct.__setitem__(head, text))
    fields = {f.name: f for f in dataclasses.fields(obj)}
    hints = typing.get_type_hints(type(obj))
    changes: dict[str, Any] = {}
    for name in {*direct, *grouped}:
        if name not in fields:
            raise ValueError(f"unknown parameter {name!r} of {type(obj).__name__}; known: {', '.join(fields)}")
    for name, text in direct.items():
        changes[name] = _parse(text, hints[name], name)
    for name, sub in grouped.items():
        current = changes.get(name, getattr(obj, name))
        if current is None and (optional := _optional_dataclass(hints[name])):
            current = optional()
        if not dataclasses.is_dataclass(current):
            raise ValueError(f"parameter {name!r} has no sub-parameters ({', '.join(sub)})")
        changes[name] = override(current, {k: v for k, v in sub.items()})
    return dataclasses.replace(obj, **changes)


def _optional_dataclass(hint: Any) -> type | None:
    if isinstance(hint, types.UnionType) or typing.get_origin(hint) is typing.Union:
        for arg in typing.get_args(hint):
            if isinstance(arg, type) and dataclasses.is_dataclass(arg):
                return arg
    return None


def _optional_scalar(hint: Any) -> type | None:
    """X for `X | None` with X a plain value type."""
    if isinstance(hint, types.UnionType) or typing.get_origin(hint) is typing.Union:
        args = [a for a in typing.get_args(hint) if a is not type(None)]
        if len(args) == 1 and args[0] in (int, float, str, bool):
            return args[0]
    return None


def _parse(text: str, hint: Any, name: str) -> Any:
    optional = _optional_scalar(hint)
    if (_optional_dataclass(hint) or optional) and text.lower() in ("off", "none"):
        return None
    hint = optional or hint
    try:
        if hint is bool:
            if text.lower() not in ("true", "false", "1", "0", "yes", "no"):
                raise ValueError
            return text.lower() in ("true", "1", "yes")
        if hint is float:
            return _float(text)
        if hint in (int, str):
            return hint(text)
        if typing.get_origin(hint) is typing.Literal:  # a choice among strings
            if text not in typing.get_args(hint):
                raise ValueError
            return text
        if typing.get_origin(hint) is tuple:
            parts = [p for p in text.replace("(", "").replace(")", "").split(",") if p.strip()]
            element = typing.get_args(hint)[0]
            if dataclasses.is_dataclass(element):
                raise ValueError
            values = tuple(_float(p) if element is float else element(p) for p in parts)
            expected = [a for a in typing.get_args(hint) if a is not Ellipsis]
            if Ellipsis not in typing.get_args(hint) and len(values) != len(expected):
                raise ValueError
            return values
    except ValueError:
        raise ValueError(f"bad value {text!r} for {name!r} (expected {_type_name(hint)})") from None
    raise ValueError(f"parameter {name!r} cannot be set from the command line")


def _float(text: str) -> float:
    return float(text) + 0.0  # -0.0 becomes 0.0: one value, one run name


def _type_name(hint: Any) -> str:
    if typing.get_origin(hint) is typing.Literal:
        return "one of " + ", ".join(typing.get_args(hint))
    if typing.get_origin(hint) is tuple:
        args = [a for a in typing.get_args(hint) if a is not Ellipsis]
        return f"{len(args)} comma-separated {args[0].__name__} values"
    return getattr(hint, "__name__", str(hint))


def _show(value: Any) -> str:
    if isinstance(value, tuple):
        return ",".join(_show(v) for v in value)
    return str(value)


__all__ = ["param", "nested", "describe", "flatten", "override"]
