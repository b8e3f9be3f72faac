"""The sweep kinds, each registered by the module that defines it (docs/design.md §6.2): the
registry imports every module of its package at its first lookup, so that a new kind is a new
module and nothing else."""

from __future__ import annotations

import importlib
import pkgutil
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from typing import Any, Protocol, TypeVar

from scenarios.config import RunConfig
from scenarios.definitions import Scenario

from .search import Search


class Entry(Protocol):
    @property
    def name(self) -> str: ...

    @property
    def order(self) -> int: ...


E = TypeVar("E", bound=Entry)


class Registry(Mapping[str, E]):
    """Entries by name, in their `order`, added by the modules of `package` where they are defined
    (`add`); the package's modules are imported when the registry is first read."""

    def __init__(self, package: str) -> None:
        self.package = package
        self._entries: dict[str, E] = {}
        self._loaded = False

    def add(self, entry: E) -> E:
        if entry.name in self._entries:
            raise ValueError(f"two entries named {entry.name!r} in {self.package}")
        self._entries[entry.name] = entry
        return entry

    def _load(self) -> dict[str, E]:
        if not self._loaded:
            for module in pkgutil.iter_modules(importlib.import_module(self.package).__path__):
                importlib.import_module(f"{self.package}.{module.name}")
            self._loaded = True
        return self._entries

    def __getitem__(self, name: str) -> E:
        return self._load()[name]

    def __iter__(self) -> Iterator[str]:
        entries = self._load()
        return iter(sorted(entries, key=lambda name: entries[name].order))

    def __len__(self) -> int:
        return len(self._load())


def no_check(dt: float | None, settings: dict[str, str]) -> None:
    """Any --dt and engine settings are the runs' own."""


@dataclass(frozen=True)
class SweepKind:
    name: str  # `wbos-bench sweep NAME`
    order: int  # its place in the command's list of kinds
    summary: str  # what it maps, in a phrase: the command's help
    prefix: str  # of the sweep id
    scenario: Scenario  # before --set
    params: Any  # the sweep's own parameters, --set sweep.KEY=VALUE: a dataclass with its LIMITS
    swept: tuple[str, ...]  # scenario keys the sweep sets itself, not to be --set
    searches: Callable[[RunConfig, Any], list[Search]]  # of one engine
    check: Callable[[float | None, dict[str, str]], None] = no_check  # ValueError for a --dt or engine settings it sets itself


KINDS: Registry[SweepKind] = Registry(__name__.rpartition(".")[0])


__all__ = ["KINDS", "Registry", "SweepKind"]
