"""The controller tick compiled (C++ in core_controller/kernel, module `wbos_kernel`), behind the same
`step` and `gait` as `WalkingController`, which is its specification: the tests hold the two to the
same torques tick by tick. The same `ControllerParams` drive it, copied over by a walk over the
fields the kernel declares (each C++ struct's FIELDS), which refuses any difference between the two
sides' names and types."""

from __future__ import annotations

import dataclasses
import enum
import functools
import types
import typing
from typing import Any

import numpy as np

from .controller import OUTPUT_SLICES, ControllerParams, ControlOutput
from .dynamics import BipedModel
from .gait import GaitState
from .robot import SIDES, Side

try:
    import wbos_kernel
except ImportError as error:
    raise ImportError(
        f"the compiled controller kernel (module wbos_kernel) is not built: {error}. Build it with `make venv` "
        "(it needs a C++17 compiler and CMake), or run with --set controller.kernel=python."
    ) from error

# Choices the Python side owns: which kernel, how often it runs, and the law (the compiled tick is
# WBOS only: kernels.as_run sends any other law to the Python controller).
PYTHON_ONLY: dict[type, frozenset[str]] = {ControllerParams: frozenset({"kernel", "rate", "law", "tsid"})}


class KernelMismatch(ImportError):
    """The built kernel does not declare the parameters or the output layout core_controller does: it
    was built from other sources, or a field was declared on one side only (params.hpp and the
    dataclasses)."""


_LAYOUT = {name: at.start for name, at in OUTPUT_SLICES.items()} | {"size": max(at.stop for at in OUTPUT_SLICES.values())}
if dict(wbos_kernel.OUTPUT_LAYOUT) != _LAYOUT:  # the output views and a record's one copy of the buffer rely on it
    raise KernelMismatch(
        f"the compiled kernel's output layout {dict(wbos_kernel.OUTPUT_LAYOUT)} is not controller.OUTPUT_LAYOUT's "
        f"{_LAYOUT}: rebuild it with make venv"
    )


def annotation(hint: Any) -> str:
    """A dataclass field's type as the kernel's FIELDS write it (module.cpp `annotation`)."""
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if isinstance(hint, type) and dataclasses.is_dataclass(hint):
        return hint.__name__
    if origin is typing.Literal:
        return f"Literal[{', '.join(repr(a) for a in args)}]"
    if origin is tuple:
        return f"tuple[{', '.join(annotation(a) for a in args)}]"
    if (origin is types.UnionType or origin is typing.Union) and type(None) in args:
        return " | ".join([*(annotation(a) for a in args if a is not type(None)), "None"])
    return hint.__name__


@functools.cache
def python_fields(cls: type) -> dict[str, str]:
    """The fields of a parameters dataclass that the kernel mirrors, name -> annotation."""
    hints = typing.get_type_hints(cls)
    return {f.name: annotation(hints[f.name]) for f in dataclasses.fields(cls) if f.name not in PYTHON_ONLY.get(cls, ())}


@functools.cache
def mismatches(cls: type, kernel_cls: Any) -> tuple[str, ...]:
    """Every difference between a dataclass's fields and its C++ twin's, both ways and recursively."""
    python, kernel = python_fields(cls), dict(kernel_cls.FIELDS)
    name = cls.__name__
    found = [f"{name}.{f}: in Python only ({t})" for f, t in python.items() if f not in kernel]
    found += [f"{name}.{f}: in C++ only ({t})" for f, t in kernel.items() if f not in python]
    hints = typing.get_type_hints(cls)
    for f, t in python.items():
        if f not in kernel:
            continue
        if t != kernel[f]:
            found.append(f"{name}.{f}: {t} in Python, {kernel[f]} in C++")
        elif dataclasses.is_dataclass(hints[f]):
            found += mismatches(hints[f], getattr(wbos_kernel, t))
    return tuple(found)


def to_kernel(params: Any) -> Any:
    """The C++ twin of a parameters dataclass, field by declared field; a string choice becomes the
    kernel's enum here, once. Any difference between the two sides' fields is a KernelMismatch."""
    kernel_cls = getattr(wbos_kernel, type(params).__name__, None)
    if kernel_cls is None:
        raise KernelMismatch(f"the compiled kernel has no {type(params).__name__}: rebuild it (make venv)")
    found = mismatches(type(params), kernel_cls)  # type: ignore[arg-type]  # a class is Hashable; mypy reads type[Any] as not
    if found:
        raise KernelMismatch(
            "the compiled kernel's parameters differ from core_controller's (rebuild it with make venv, "
            "or declare the field on both sides): " + "; ".join(found)
        )
    target = kernel_cls()
    for name in kernel_cls.FIELDS:
        value, current = getattr(params, name), getattr(target, name)
        if dataclasses.is_dataclass(value):
            value = to_kernel(value)
        elif isinstance(current, enum.Enum):
            value = type(current)[value]
        setattr(target, name, value)
    return target


class KernelOutput(ControlOutput):
    """A ControlOutput over the kernel's output buffer: its arrays are views of it, and `flat` is it."""

    buffer: np.ndarray

    def flat(self) -> np.ndarray:
        return self.buffer


class CompiledController:
    unsolved_ticks = 0  # WBOS, the one law compiled, always has a solution

    def __init__(self, model: BipedModel, params: ControllerParams):
        self.model, self.params = model, params
        desc = model.description
        robot = wbos_kernel.RobotGeometry()
        robot.hip_width, robot.max_torque = desc.hip_width, desc.max_torque
        self._kernel = wbos_kernel.WalkingController(
            desc.to_urdf(),
            list(desc.joint_names),
            desc.foot_links(),
            desc.torso_link,
            to_kernel(params),
            robot,
        )
        self.gait = GaitState(stance=params.first_stance)  # the record of switches the runner reads
        buffer = self._kernel.outputs

        def view(name: str) -> np.ndarray:
            return buffer[OUTPUT_SLICES[name]]

        self._feet: dict[Side, np.ndarray] = {"left": view("foot_left"), "right": view("foot_right")}
        self._out = KernelOutput(
            tau=view("tau"),
            stance=params.first_stance,
            switched=False,
            target_xy=view("target_xy"),
            swing_ref=view("swing_ref"),
            swing_pos=view("swing_pos"),
            feet_pos=self._feet,
            com_pos=view("com_pos"),
            com_vel=view("com_vel"),
            com_acc_cmd=0.0,
            grf_model=view("grf_model"),
            fell=False,
        )
        self._out.buffer = buffer
        self._buffer, self._acc_index, self._scale_index = buffer, OUTPUT_SLICES["com_acc_cmd"].start, OUTPUT_SLICES["task_scale"].start
        self._started = False

    def step(self, t: float, q: np.ndarray, v: np.ndarray, contact: dict[str, bool]) -> ControlOutput:
        """One tick, as WalkingController.step. The returned arrays are views overwritten by the next tick."""
        stance, switched, fell = self._kernel.step(t, q, v, contact["left"], contact["right"])
        if not self._started:
            self.gait.start(t, self._feet[self.gait.swing])
            self._started = True
        if switched:
            self.gait.switch(t, self._feet)
        out = self._out
        out.stance, out.switched, out.fell = SIDES[stance], switched, fell
        out.com_acc_cmd, out.task_scale = float(self._buffer[self._acc_index]), float(self._buffer[self._scale_index])
        return out
