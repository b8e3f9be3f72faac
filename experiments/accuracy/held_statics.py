"""How the held block's weight splits between its feet while it slides (docs/design.md §9): the
statics of the robot under the hold (holding.py), both feet on rigid ground, in the frame that
decelerates with it at mu g.

In that frame the block is at rest under gravity plus the inertial force mu m g along the motion,
and each foot's force is its normal force N_i with the friction mu N_i against the motion. The
hold's stiffness K on its coordinates carries what the feet do not:

    K dq - sum_i J_i^T (e_z - mu u) N_i = -g(q)      (every row but the yaw's)
    e_z^T J_i dq = 0                                   (each foot stays on the ground)

J_i is the linear Jacobian of foot i's lowest point, g(q) the generalized gravity of the total
field. The base's horizontal translation and yaw are not held, so they drop out; the yaw's row
is the feet's spin friction's to hold (§2). Gravity's change with dq is left out against K. A
negative N_i is a foot the slide lifts: the block then slides on one foot, at the edge of a
lift-off, and only the hold's couple keeps it from tipping; that is no longer the contact's
answer."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from core_controller.dynamics import BipedModel
from core_controller.robot import SIDES, STANDARD_GRAVITY

from .holding import LEVEL_ROWS, UP, Hold

BASE_X, BASE_Y, BASE_YAW = 0, 1, 5  # in Pinocchio's v (the base's LOCAL frame: the heading frame when level)
UNHELD = (BASE_X, BASE_Y, BASE_YAW)  # free to slide and turn


def sliding_foot_loads(model: BipedModel, hold: Hold, q: np.ndarray, friction: float, motion: np.ndarray) -> np.ndarray:
    """Each foot's normal force (SIDES order) over the weight, for the block at `q` sliding along
    the horizontal unit vector `motion` on ground of coefficient `friction`."""
    g = STANDARD_GRAVITY
    q_pin, _ = model.to_pinocchio(q, np.zeros(model.nv))
    m = model.model.copy()
    data = m.createData()
    m.gravity.linear[:] = -g * UP + friction * g * motion  # the inertial force of the deceleration beside gravity
    gravity = pin.computeGeneralizedGravity(m, data, q_pin)
    pin.computeJointJacobians(m, data, q_pin)
    pin.updateFramePlacements(m, data)
    stiffness = np.zeros((model.nv, model.nv))
    held = [*LEVEL_ROWS, *model.v_index]
    stiffness[np.ix_(held, held)] = hold.stiffness
    lowest = -model.description.foot_radius * UP  # the sphere's point on the ground, from the foot frame
    feet = []
    for side in SIDES:
        jacobian = pin.getFrameJacobian(m, data, model.foot_frame[side], pin.LOCAL_WORLD_ALIGNED)
        feet.append(jacobian[:3] - pin.skew(lowest) @ jacobian[3:])
    force = UP - friction * motion
    balance = np.hstack([stiffness, -np.column_stack([foot.T @ force for foot in feet])])
    on_ground = np.hstack([np.vstack([foot[2] for foot in feet]), np.zeros((len(feet), len(feet)))])
    rows = [i for i in range(model.nv) if i != BASE_YAW]
    unknowns = [i for i in range(model.nv + len(feet)) if i not in UNHELD]
    system = np.vstack([balance[rows], on_ground])[:, unknowns]
    solution = np.linalg.lstsq(system, np.concatenate([-gravity[rows], np.zeros(len(feet))]), rcond=None)[0]
    return solution[-len(feet) :] / (model.mass * g)
