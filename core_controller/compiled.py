"""The controller tick compiled (C++ in core_controller/kernel, module `wbos_kernel`), behind the same
`step` and `gait` as `WalkingController`, which is its specification: the tests hold the two to the
same torques tick by tick. The same `ControllerParams` drive it, copied over field by field."""

from __future__ import annotations

import dataclasses

import numpy as np

from .controller import ControllerParams, ControlOutput
from .dynamics import BipedModel
from .gait import GaitState
from .robot import ACTUATED_JOINTS, SIDES, foot_link

try:
    import wbos_kernel
except ImportError as error:
    raise ImportError(
        f"the compiled controller kernel (module wbos_kernel) is not built: {error}. Build it with `make venv` "
        "(it needs a C++17 compiler and CMake), or run with --set controller.kernel=python."
    ) from error

# Choices the Python side owns: which kernel, how often it runs, and the law (the compiled tick is
# WBOS only: kernels.as_run sends any other law to the Python controller).
LOOP_FIELDS = ("kernel", "rate", "law", "tsid")


def to_kernel_params(params: object, target: object) -> object:
    """Copy a parameters dataclass into its C++ twin by field name; a field the kernel lacks is an error."""
    for f in dataclasses.fields(params):
        if f.name in LOOP_FIELDS:
            continue
        value = getattr(params, f.name)
        if value is None:  # an optional number that is off: C++ has no None
            value = float("nan")
        elif dataclasses.is_dataclass(value):
            value = to_kernel_params(value, type(getattr(target, f.name))())
        if not hasattr(target, f.name):
            raise AttributeError(f"the compiled kernel has no parameter {type(params).__name__}.{f.name}: rebuild it (make venv)")
        setattr(target, f.name, value)
    return target


class CompiledController:
    unsolved_ticks = 0  # WBOS, the one law compiled, always has a solution

    def __init__(self, model: BipedModel, params: ControllerParams):
        self.model, self.params = model, params
        desc = model.description
        robot = wbos_kernel.RobotGeometry()
        robot.hip_width, robot.max_torque = desc.hip_width, desc.max_torque
        self._kernel = wbos_kernel.WalkingController(
            desc.to_urdf(), list(ACTUATED_JOINTS), [foot_link(side) for side in SIDES], "torso",
            to_kernel_params(params, wbos_kernel.ControllerParams()), robot,
        )
        self.gait = GaitState(stance=params.first_stance)  # the record of switches the runner reads
        buffer, at = self._kernel.outputs, wbos_kernel.OUTPUT_LAYOUT
        view = lambda name, n: buffer[at[name] : at[name] + n]  # noqa: E731
        self._feet = {"left": view("foot_left", 3), "right": view("foot_right", 3)}
        self._out = ControlOutput(
            tau=view("tau", 6), stance=params.first_stance, switched=False, target_xy=view("target_xy", 2),
            swing_ref=view("swing_ref", 3), swing_pos=view("swing_pos", 3), feet_pos=self._feet,
            com_pos=view("com_pos", 3), com_vel=view("com_vel", 3), com_acc_cmd=0.0, grf_model=view("grf_model", 3), fell=False,
        )
        self._buffer, self._acc_index, self._scale_index = buffer, at["com_acc_cmd"], at["task_scale"]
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
