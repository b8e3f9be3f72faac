from __future__ import annotations

import numpy as np
import pytest

from core_controller.dynamics import BipedModel
from core_controller.robot import ACTUATED_JOINTS, BipedDescription


@pytest.fixture(scope="session")
def robot() -> BipedDescription:
    return BipedDescription()


@pytest.fixture(scope="session")
def model(robot: BipedDescription) -> BipedModel:
    return BipedModel(robot)


def random_state(robot: BipedDescription, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A random state in backend conventions (joints in ACTUATED_JOINTS order), joints inside their limits."""
    q = np.zeros(7 + len(ACTUATED_JOINTS))
    q[:3] = rng.uniform(-1, 1, 3) + [0, 0, 1]
    quat = rng.normal(size=4)
    q[3:7] = quat / np.linalg.norm(quat)
    for i, name in enumerate(ACTUATED_JOINTS):
        lo, hi = robot.joint_range(name.split("_", 1)[1])
        q[7 + i] = rng.uniform(lo + 0.05, hi - 0.05)
    v = rng.normal(size=6 + len(ACTUATED_JOINTS))
    return q, v
