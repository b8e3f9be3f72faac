"""One friction rule on every engine (docs/design.md §5): a foot's contact has exactly the Coulomb
coefficient of the surface it touches, whatever the engine's own rule for combining two bodies'
coefficients (MuJoCo: the larger, PyBullet: the product, DART: the smaller, Drake: 2ab/(a+b)).
Measured, not read from the adapter: the robot, its joints held stiff, slides sideways on its two
feet, and while they slide the engine's own contact forces must have |F_tangential| / F_normal at
the surface's coefficient: within 20 %, the margin MuJoCo's soft contact needs, as it slides
somewhat below it; the engines' own rules would give 1.0 (MuJoCo's larger of a foot's 1 and the
ground's 0.3) or the ground's 1.2 on the box."""

from __future__ import annotations

import numpy as np
import pytest

from backends import ENGINES, Box, World, backend_class
from backends.introspection import introspection
from core_controller.dynamics import BipedModel
from core_controller.robot import SIDES, BipedDescription, foot_link

SLIDE_SPEED = 1.0  # [m/s] of the whole robot at t = 0, along y (about x its two feet hold it up: it cannot pivot)
BOX_HEIGHT = 0.05  # [m]


def sliding_ratio(engine: str, world: World, lift: float) -> float:
    """|F_t| / F_n summed over both feet and the steps on which both slide faster than 0.2 m/s (later the robot rolls onto one foot)."""
    robot = BipedDescription()
    model = BipedModel(robot)
    q0 = model.standing_configuration(0.9)
    q0[2] += lift
    v0 = np.zeros(model.nv)
    v0[1] = SLIDE_SPEED  # the base is level: its frame is the world's
    backend = backend_class(engine)(robot, world, 0.001)
    feet = introspection(backend)  # the feet's speeds, from the engine's own model
    tangential = normal = 0.0
    try:
        backend.set_state(q0, v0)
        for step in range(100):
            q, v = backend.state()
            backend.step(-2000.0 * (q[7:] - q0[7:]) - 40.0 * v[6:])  # the legs held in their standing pose
            contacts = backend.contacts()
            speeds = [np.hypot(*feet.link_state(foot_link(side))[1][:2]) for side in SIDES]
            if step >= 5 and min(speeds) > 0.2 and all(contacts[side].in_contact for side in SIDES):
                tangential += sum(float(np.hypot(*contacts[side].force[:2])) for side in SIDES)
                normal += sum(contacts[side].normal_force for side in SIDES)
    finally:
        backend.close()
    assert normal > 0, f"{engine}: the feet never slid in contact"
    return tangential / normal


@pytest.mark.parametrize("engine", sorted(ENGINES))
def test_the_ground_pair_has_the_scenario_coefficient(engine):
    assert sliding_ratio(engine, World(ground_friction=0.3), 0.0) == pytest.approx(0.3, rel=0.2)


@pytest.mark.parametrize("engine", sorted(ENGINES))
def test_a_box_pair_has_the_box_coefficient_beside_a_rougher_ground(engine):
    """The feet on a box of friction 0.4 on ground of 1.2: not the ground's, nor any mix of the two."""
    box = Box(center=(0.0, 0.0, BOX_HEIGHT / 2), size=(3.0, 1.0, BOX_HEIGHT), friction=0.4)
    assert sliding_ratio(engine, World(boxes=(box,), ground_friction=1.2), BOX_HEIGHT) == pytest.approx(0.4, rel=0.2)
