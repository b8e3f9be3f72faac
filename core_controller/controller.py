"""The walking controller: state -> tasks and planner -> WBOS torques. Knows no engine."""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field

import numpy as np

from .dynamics import BipedModel, Kinematics
from .fall import FallCriterion
from .gait import GaitState, SwingParams, swing_reference
from .planner import PlannerParams, StrideVelocity, foot_target, reach_origin
from .robot import SIDES, Side
from .tasks import ComHeightTask, FootPositionTask, Gains, Reference, TaskStack, TorsoTiltTask, heading
from .tsid_law import TsidLaw, TsidParams
from .wbos import WbosParams, contact_force, guarded_torques, project_contact

SIDE_SIGN = {"left": 1.0, "right": -1.0}
KERNELS = ("compiled", "python")
# "wbos": the paper's law (wbos.py); "tsid": the QP inverse-dynamics baseline (tsid_law.py), Python only.
LAWS = ("wbos", "tsid")


@dataclass(frozen=True)
class ControllerParams:
    com_height: float = 0.9  # [m] desired z_CoM
    com_gains: Gains = Gains(1600.0, 80.0)  # stiffer, for the paper's z band (docs/design.md §3)
    posture_gains: Gains = Gains(400.0, 40.0)
    swing_gains: Gains = Gains(400.0, 40.0)  # stiffer makes the stance force pull (docs/design.md §3)
    swing: SwingParams = field(default_factory=SwingParams)
    planner: PlannerParams = field(default_factory=PlannerParams)
    fall: FallCriterion = field(default_factory=FallCriterion)
    first_stance: Side = "right"
    # "compiled": the C++ tick (core_controller/kernel); "python": this module, its specification.
    kernel: str = "compiled"
    rate: float = 1000.0  # [Hz] control rate; the engine step must divide its period
    # The torque law: "tsid" runs in the Python controller whatever `kernel` says (the compiled tick
    # is WBOS only); the run's params then record kernel=python (docs/design.md §3.1).
    law: str = "wbos"
    wbos: WbosParams = field(default_factory=WbosParams)
    tsid: TsidParams = field(default_factory=TsidParams)

    def __post_init__(self) -> None:
        if self.com_height <= 0:
            raise ValueError(f"com_height must be > 0, got {self.com_height}")
        if self.kernel not in KERNELS:
            raise ValueError(f"kernel must be one of {KERNELS}, got {self.kernel!r}")
        if self.law not in LAWS:
            raise ValueError(f"law must be one of {LAWS}, got {self.law!r}")
        if not (self.rate > 0 and math.isfinite(self.rate)):
            raise ValueError(f"rate must be a finite number of Hz > 0, got {self.rate}")
        if self.first_stance not in SIDES:
            raise ValueError(f"first_stance must be one of {SIDES}, got {self.first_stance!r}")


# The outputs of a tick as one vector (`ControlOutput.flat`), the compiled kernel's buffer: name, size.
OUTPUT_LAYOUT: tuple[tuple[str, int], ...] = (
    ("tau", 6),
    ("target_xy", 2),
    ("swing_ref", 3),
    ("swing_pos", 3),
    ("foot_left", 3),
    ("foot_right", 3),
    ("com_pos", 3),
    ("com_vel", 3),
    ("com_acc_cmd", 1),
    ("grf_model", 3),
    ("task_scale", 1),
)


def places(sizes: Iterable[tuple[str, int]]) -> dict[str, slice]:
    """Each named piece's place in the vector the pieces make, one after the other."""
    found, start = {}, 0
    for name, size in sizes:
        found[name], start = slice(start, start + size), start + size
    return found


OUTPUT_SLICES = places(OUTPUT_LAYOUT)


@dataclass
class ControlOutput:
    """One tick's torques and what the controller saw and planned. The position and velocity arrays
    are views into the model's buffers: copy them to keep them past the next step."""

    tau: np.ndarray  # in ACTUATED_JOINTS order
    stance: Side
    switched: bool
    target_xy: np.ndarray
    swing_ref: np.ndarray
    swing_pos: np.ndarray
    feet_pos: dict[Side, np.ndarray]
    com_pos: np.ndarray
    com_vel: np.ndarray
    com_acc_cmd: float
    grf_model: np.ndarray  # eq. (13): force of the ground on the stance foot implied by tau
    fell: bool
    task_scale: float = 1.0  # s of the unilateral guard: the tasks ran at s u (1: untouched)

    def flat(self) -> np.ndarray:
        """The outputs as one vector in OUTPUT_LAYOUT's order: what a record copies in one go."""
        feet = self.feet_pos
        return np.concatenate(
            (self.tau, self.target_xy, self.swing_ref, self.swing_pos, feet["left"], feet["right"], self.com_pos, self.com_vel)
            + ((self.com_acc_cmd,), self.grf_model, (self.task_scale,))
        )


class WalkingController:
    def __init__(self, model: BipedModel, params: ControllerParams):
        self.model, self.params = model, params
        self.com_task = ComHeightTask(params.com_gains)
        self.tilt_task = TorsoTiltTask(params.posture_gains)
        self.foot_tasks = {side: FootPositionTask(params.swing_gains, side) for side in SIDES}
        self.gait = GaitState(stance=params.first_stance)
        self._com_ref = Reference(np.array([params.com_height]), np.zeros(1), np.zeros(1))
        self._tilt_ref = Reference(np.zeros(2), np.zeros(2), np.zeros(2))
        dims = (self.com_task.dim, self.tilt_task.dim, FootPositionTask.dim)
        self._stack = TaskStack.zeros(sum(dims), model.nv)
        self._tsid = (
            TsidLaw(
                model,
                params.tsid,
                params.com_gains,
                params.posture_gains,
                params.swing_gains,
                params.com_height,
                model.description.max_torque,
            )
            if params.law == "tsid"
            else None
        )
        self._com_zdd = 0.0
        self.stride_velocity = StrideVelocity()
        self._walk_velocity = np.asarray(params.planner.commanded_velocity, float)
        self._started = False

    @property
    def unsolved_ticks(self) -> int:
        """Ticks whose law found no solution (TSID's QP; WBOS always has one)."""
        return 0 if self._tsid is None else self._tsid.unsolved

    def tasks(self, kin: Kinematics, swing: Side, swing_ref: Reference) -> TaskStack:
        """[z_CoM, torso pitch, roll, swing foot x, y, z] at this state: J, Jdot*v and u (overwritten by the next call)."""
        return self._stack.fill(
            kin, ((self.com_task, self._com_ref), (self.tilt_task, self._tilt_ref), (self.foot_tasks[swing], swing_ref))
        )

    def step(self, t: float, q: np.ndarray, v: np.ndarray, contact: dict[str, bool]) -> ControlOutput:
        """One tick. q, v in Pinocchio's conventions, joints in ACTUATED_JOINTS order."""
        p = self.params
        q_pin, v_pin = self.model.to_pinocchio(q, v)
        kin = self.model.kinematics(q_pin, v_pin)
        feet_pos = {side: kin.feet[side].pos for side in SIDES}
        if not self._started:
            self.gait.start(t, feet_pos[self.gait.swing])
            self._home_xy, self._start_time = kin.com.pos[:2].copy(), t
            self._started = True
        switched = self.gait.update(t, contact[self.gait.swing], feet_pos, p.swing)
        stance, swing = self.gait.stance, self.gait.swing

        com = kin.com
        if switched:
            self.stride_velocity.touchdown(t, com.pos[:2])
        home = self._home_xy + (t - self._start_time) * self._walk_velocity  # moves when walking
        origin = reach_origin(kin.torso_position, kin.torso_rotation, SIDE_SIGN[swing], self.model.description.hip_width, p.planner)
        target = foot_target(
            com.pos[:2],
            com.vel[:2],
            self.stride_velocity.value,
            home,
            com.pos[2],
            self._com_zdd,
            SIDE_SIGN[swing],
            heading(kin.torso_rotation),
            origin,
            feet_pos[stance],
            p.planner,
        )
        swing_ref = swing_reference(t - self.gait.liftoff_time, self.gait.liftoff_pos, target, p.swing)

        tasks = self.tasks(kin, swing, swing_ref)
        self._com_zdd = float(tasks.u[0])

        stance_foot = kin.feet[stance]
        if self._tsid is None:
            limit = self.model.description.max_torque
            c = project_contact(kin.A_inv, stance_foot.J)
            tau, scale = guarded_torques(
                c, kin.nle, stance_foot.dJv, tasks.J, tasks.dJv, tasks.u, self.model.n_actuated, p.wbos.min_normal_force
            )
            np.minimum(np.maximum(tau, -limit, out=tau), limit, out=tau)  # in place: np.clip's wrapper costs more than the clamp
            grf = contact_force(c, kin.nle, stance_foot.dJv, tau)
        else:  # torques inside the limits by a constraint, the force TSID's (eq. 13 of the torques)
            tau, grf = self._tsid.solve(t, q_pin, v_pin, kin, stance, swing, swing_ref)
            scale = 1.0
        return ControlOutput(
            tau=self.model.torques_to_joint_order(tau),
            stance=stance,
            switched=switched,
            target_xy=target,
            swing_ref=swing_ref.pos,
            swing_pos=feet_pos[swing],
            feet_pos=feet_pos,
            com_pos=com.pos,
            com_vel=com.vel,
            com_acc_cmd=self._com_zdd,
            grf_model=grf,
            fell=p.fall.has_fallen(com.pos[2], kin.torso_rotation),
            task_scale=scale,
        )
