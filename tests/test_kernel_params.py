"""The controller's parameters are declared once on each side, and the two sides agree: the same
fields (names and types) and the same defaults, in both directions and in every nested struct; the
copy into C++ carries every value over, and refuses a kernel whose fields differ."""

from __future__ import annotations

import dataclasses
import enum
import typing
from typing import Any

import pytest

import wbos_kernel  # built by `make venv`, which `make test` runs first: missing, these tests fail
from core_controller import compiled
from core_controller.compiled import KernelMismatch, mismatches, python_fields, to_kernel
from core_controller.controller import ControllerParams
from core_controller.gait import SwingParams
from core_controller.kernels import ControllerUnavailable, require_controller


def differences(python: Any, kernel: Any, path: str) -> list[str]:
    """Every field whose value differs between a parameters dataclass and its C++ twin, both ways,
    recursively; a field on one side only is a difference."""
    ours, theirs = python_fields(type(python)), kernel.FIELDS  # type: ignore[arg-type]  # a class is Hashable; mypy reads type[Any] as not
    found = [f"{path}.{name}: in C++ only" for name in theirs if name not in ours]
    for name in ours:
        if name not in theirs:
            found.append(f"{path}.{name}: in Python only")
            continue
        value, twin = getattr(python, name), getattr(kernel, name)
        if dataclasses.is_dataclass(value):
            found += differences(value, twin, f"{path}.{name}")
            continue
        if isinstance(twin, enum.Enum):
            twin = twin.name
        elif isinstance(value, tuple):
            twin = tuple(twin)
        if type(twin) is not type(value) or twin != value:
            found.append(f"{path}.{name}: {value!r} in Python, {twin!r} in C++")
    return found


def test_both_sides_declare_the_same_fields_and_types():
    assert mismatches(ControllerParams, wbos_kernel.ControllerParams) == ()


def test_both_sides_have_the_same_defaults():
    assert differences(ControllerParams(), wbos_kernel.ControllerParams(), "ControllerParams") == []


def changed(params: Any) -> Any:
    """`params` with every field the kernel mirrors set to another valid value."""
    hints = typing.get_type_hints(type(params))
    changes = {}
    for name in python_fields(type(params)):  # type: ignore[arg-type]  # as above
        value, hint = getattr(params, name), hints[name]
        if dataclasses.is_dataclass(value):
            changes[name] = changed(value)
        elif isinstance(value, bool):
            changes[name] = not value
        elif typing.get_origin(hint) is typing.Literal:
            changes[name] = next(choice for choice in typing.get_args(hint) if choice != value)
        elif isinstance(value, tuple):
            changes[name] = tuple(1.5 * x + 0.1 for x in value)
        else:
            changes[name] = 1.5 * value + 0.1
    return dataclasses.replace(params, **changes)


def test_the_copy_carries_every_field_over():
    params = changed(ControllerParams())
    assert differences(params, wbos_kernel.ControllerParams(), "ControllerParams")  # every field differs from the default
    assert differences(params, to_kernel(params), "ControllerParams") == []
    off = dataclasses.replace(params, wbos=dataclasses.replace(params.wbos, min_normal_force=None))
    assert to_kernel(off).wbos.min_normal_force is None


def test_a_field_on_one_side_only_or_of_another_type_is_found():
    extra = dataclasses.make_dataclass("SwingParams", [("lift_gain", float, 1.0)], bases=(SwingParams,), frozen=True)
    assert mismatches(extra, wbos_kernel.SwingParams) == ("SwingParams.lift_gain: in Python only (float)",)
    fields = dict(wbos_kernel.SwingParams.FIELDS)
    twin = type("SwingParams", (), {"FIELDS": {**fields, "lift_gain": "float"}})
    assert mismatches(SwingParams, twin) == ("SwingParams.lift_gain: in C++ only (float)",)
    twin = type("SwingParams", (), {"FIELDS": {**fields, "height": "tuple[float, float]"}})
    assert mismatches(SwingParams, twin) == ("SwingParams.height: float in Python, tuple[float, float] in C++",)


def test_a_kernel_of_other_sources_is_refused_before_anything_runs(tmp_path, capsys, monkeypatch):
    from commands.cli import main

    monkeypatch.setattr(compiled, "mismatches", lambda cls, kernel_cls: ("SwingParams.lift_gain: in C++ only (float)",))
    with pytest.raises(KernelMismatch, match="lift_gain: in C"):
        to_kernel(ControllerParams())
    with pytest.raises(ControllerUnavailable, match="make venv"):
        require_controller(ControllerParams())
    require_controller(ControllerParams(kernel="python"))  # the Python controller needs no kernel
    out = tmp_path / "out"
    assert main(["run", "--engine", "mujoco", "--scenario", "flat", "--duration", "1", "--out", str(out)]) == 2
    assert "lift_gain" in capsys.readouterr().err
    assert not out.exists()
