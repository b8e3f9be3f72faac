"""The layers look only down (docs/design.md §1), read off every module's imports: those at the top,
inside functions and under TYPE_CHECKING alike. No module imports one of a higher layer, and no
modules import each other, directly or around a loop."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
LAYERS = ("core_controller", "backends", "scenarios", "experiments", "reports", "commands")  # bottom to top
ENGINE_PACKAGES = ("mujoco", "pybullet", "dartpy", "pydrake")


def module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {module_name(p): p for layer in LAYERS for p in (ROOT / layer).rglob("*.py") if "build" not in p.parts}


def imported(name: str, path: Path) -> set[str]:
    """Every module `name` imports: first-party ones by module (`from pkg import mod` is pkg.mod),
    others by their top-level name."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module != "__future__":
            base = package.rsplit(".", node.level - 1)[0] if node.level else ""
            source = ".".join(part for part in (base, node.module) if part)
            found.update(f"{source}.{a.name}" if f"{source}.{a.name}" in MODULES else source for a in node.names)
    return found


GRAPH = {name: {m for m in imported(name, path) if m in MODULES and m != name} for name, path in MODULES.items()}


def layer(module: str) -> int:
    return LAYERS.index(module.partition(".")[0])


def upward_imports() -> list[str]:
    return sorted(f"{src} -> {dst}" for src, targets in GRAPH.items() for dst in targets if layer(dst) > layer(src))


def cycles() -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    found: list[list[str]] = []

    def visit(node: str) -> None:
        index[node] = low[node] = len(index)
        stack.append(node)
        for nxt in GRAPH[node]:
            if nxt not in index:
                visit(nxt)
                low[node] = min(low[node], low[nxt])
            elif nxt in stack:
                low[node] = min(low[node], index[nxt])
        if low[node] == index[node]:
            component = []
            while (top := stack.pop()) != node:
                component.append(top)
            if component:
                found.append(sorted([node, *component]))

    for node in sorted(GRAPH):
        if node not in index:
            visit(node)
    return found


def test_every_package_is_read():
    assert {m.partition(".")[0] for m in MODULES} == set(LAYERS)
    assert "core_controller.kernels" in MODULES and "commands.cli" in MODULES


def test_no_module_imports_a_higher_layer():
    assert upward_imports() == []


def test_no_import_cycles():
    assert cycles() == []


def test_controller_knows_nothing_about_terrain_or_engines():
    for name, path in MODULES.items():
        if layer(name) == 0:
            assert not {m.partition(".")[0] for m in imported(name, path)} & set(ENGINE_PACKAGES), name
            assert "obstacle" not in path.read_text().lower(), name
