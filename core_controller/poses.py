"""World poses of frames at many configurations, for what reads a whole run after it ended (the
recording's robot, the slip figure). The compiled kernel's `frame_poses` when it is built, the
faster; otherwise BipedModel.frame_poses, its specification, which gives the same numbers
(tests/test_kernel.py). Nothing in a run's loop depends on which one ran."""

from __future__ import annotations

import numpy as np

from .dynamics import BipedModel

try:
    import wbos_kernel
except ImportError:
    wbos_kernel = None


def frame_poses(model: BipedModel, frames: list[str], q_pin: np.ndarray) -> np.ndarray:
    """len(frames) x n x 4 x 4 homogeneous world poses of the named frames at the n configurations
    q_pin (n x nq, Pinocchio's order)."""
    if wbos_kernel is None:
        return model.frame_poses([model.model.getFrameId(name) for name in frames], q_pin)
    return wbos_kernel.frame_poses(model.description.to_urdf(), list(frames), np.ascontiguousarray(q_pin, dtype=float))
