"""Contacts that an engine reports point by point (DART, Drake), summed per foot, and the passive
foot's torsional friction for engines without it: the Coulomb torque about the contact normal that
stops the foot's spin within one step, bounded by foot_torsional_friction x normal force."""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import NamedTuple

import numpy as np

from core_controller.robot import SIDES

from .base import FootContact


class Contact(NamedTuple):  # a tuple: a frozen dataclass costs microseconds to build
    """One contact of a foot in the last step."""

    side: str
    force: np.ndarray  # on the foot, world frame
    normal: np.ndarray  # unit, towards the foot
    point: np.ndarray
    load: float  # the force along the normal


def feet_contacts(contacts: Iterable[Contact]) -> dict[str, FootContact]:
    out: dict[str, FootContact] = {side: FootContact() for side in SIDES}
    for contact in contacts:
        foot = out[contact.side]
        foot.in_contact = True
        foot.normal_force += contact.load
        foot.force = foot.force + contact.force
        foot.point = contact.point.copy()
    return out


def spin_axes(contacts: list[Contact]) -> dict[str, tuple[float, np.ndarray]]:
    """Per foot pressed on the ground: its normal load and the unit axis of its contact normals.
    A foot whose normals cancel (wedged at a box edge) has no single axis and is left out."""
    loads: dict[str, tuple[float, np.ndarray]] = {}
    for contact in contacts:
        load, axis = loads.get(contact.side, (0.0, np.zeros(3)))
        loads[contact.side] = (load + contact.load, axis + contact.normal)
    axes = {}
    for side, (load, axis) in loads.items():
        length = math.sqrt(axis @ axis)
        if load > 0.0 and length >= 1e-9:
            axes[side] = (load, axis / length)
    return axes


def spin_stopping_torque(spin_rate: float, mobility: float, load: float, coefficient: float, dt: float) -> float | None:
    """The torque about the normal that stops a spin of `spin_rate` within `dt`, for a foot whose
    spin has inverse inertia `mobility`, bounded by coefficient x load; None when there is none to
    apply (no mobility, or a diverging state, which the runner reports)."""
    if not mobility > 1e-12:
        return None
    limit = coefficient * load
    torque = max(-limit, min(limit, -(1.0 / mobility) * spin_rate / dt))
    return torque if math.isfinite(torque) else None
