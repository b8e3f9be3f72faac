"""Engine settings as parameters (docs/design.md §5): the dataclasses of `backends.settings`, set
with `--set engine.KEY=VALUE`. The keys are unique across engines, so a key names its engine: with
`--engine all` it applies to the engine that has it and the others run at their defaults, like a
disturbance's key with `--scenario all`."""

from __future__ import annotations

import dataclasses
from typing import Any

from backends.settings import PREFIX, SETTINGS

from .parameters import override


def owner(key: str) -> str:
    """The engine whose setting `key` is (ValueError for a key no engine has)."""
    for engine, settings in SETTINGS.items():
        if key in {f.name for f in dataclasses.fields(settings)}:
            return engine
    known = ", ".join(f"{PREFIX}{f.name} ({e})" for e, s in SETTINGS.items() for f in dataclasses.fields(s))
    raise ValueError(f"unknown engine setting {PREFIX}{key}; known: {known}")


def engine_settings(engine: str, assignments: dict[str, str], every_engine: bool = False) -> Any:
    """The settings of `engine` with the --set engine.KEY values that are its own. A key of
    another engine is an error for a run of one engine; with `every_engine` it is that engine's.
    None for an engine that has no settings dataclass (one registered without any)."""
    own = {}
    for key, text in assignments.items():
        if owner(key) == engine:
            own[key] = text
        elif not every_engine:
            raise ValueError(f"{PREFIX}{key} is a setting of {owner(key)}, not of {engine}")
    return override(SETTINGS[engine](), own) if engine in SETTINGS else None


def default_settings(engine: str) -> Any:
    return SETTINGS[engine]() if engine in SETTINGS else None


def adapter_arguments(settings: Any) -> dict[str, Any]:
    """The keyword arguments that give an engine's adapter `settings`: none for an engine that has
    no settings dataclass."""
    return {"settings": settings} if settings is not None else {}


__all__ = ["adapter_arguments", "PREFIX", "SETTINGS", "default_settings", "engine_settings", "owner"]
