"""Each engine's own knobs (docs/design.md §5): one frozen dataclass per engine, which its adapter
takes whole, so that a default is written here only. Each field carries a unit and a meaning (the
metadata of `scenarios.parameters.param`, which `wbos-bench scenarios` lists); a bad choice is
refused on construction, before an engine is built."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

PREFIX = "engine."  # a setting's key in `--set` and in a run's name: engine.KEY


def _setting(default: Any, unit: str, help: str) -> Any:
    return dataclasses.field(default=default, metadata={"unit": unit, "help": help})


def _choice(key: str, value: str, choices: tuple[str, ...]) -> None:
    if value not in choices:
        raise ValueError(f"{PREFIX}{key} must be one of {', '.join(choices)}, got {value!r}")


@dataclass(frozen=True)
class MujocoSettings:
    integrator: str = _setting("implicitfast", "", "MuJoCo's integrator: euler, implicitfast, implicit or rk4")
    cone: str = _setting("elliptic", "", "friction cone: pyramidal or elliptic")
    impratio: float = _setting(10.0, "", "friction's impedance over the normal force's (opt.impratio; > 1 stiffens friction against creep)")
    contact_timeconst: float = _setting(0.012, "s", "time constant of a foot contact (solref; MuJoCo raises it to 2 dt at least)")

    def __post_init__(self) -> None:
        _choice("integrator", self.integrator, ("euler", "implicitfast", "implicit", "rk4"))
        _choice("cone", self.cone, ("pyramidal", "elliptic"))


@dataclass(frozen=True)
class PybulletSettings:
    solver_iterations: int = _setting(50, "", "iterations of Bullet's sequential-impulse solver per step")
    contact_erp: float = _setting(0.08, "", "contact error reduction (contactERP): the share of a contact's penetration corrected per step")


@dataclass(frozen=True)
class DartSettings:
    lcp_solver: str = _setting(
        "dantzig", "", "the contact LCP's solver: dantzig (pivoting, PGS where it fails) or pgs (projected Gauss-Seidel alone)"
    )
    collision_detector: str = _setting("ode", "", "collision detector: ode, fcl, dart or bullet")

    def __post_init__(self) -> None:
        _choice("lcp_solver", self.lcp_solver, ("dantzig", "pgs"))
        _choice("collision_detector", self.collision_detector, ("ode", "fcl", "dart", "bullet"))


@dataclass(frozen=True)
class DrakeSettings:
    discrete_solver: str = _setting(
        "lagged", "", "discrete contact approximation: lagged (Drake's default, SAP-solved), sap, similar or tamsi"
    )
    contact_model: str = _setting("point", "", "point, or hydroelastic (compliant feet on rigid ground and boxes)")

    def __post_init__(self) -> None:
        _choice("discrete_solver", self.discrete_solver, ("lagged", "sap", "similar", "tamsi"))
        _choice("contact_model", self.contact_model, ("point", "hydroelastic"))


@dataclass(frozen=True)
class ReferenceSettings:
    solver: str = _setting(
        "pgs+admm",
        "",
        "Pinocchio's constraint solvers, on the exact cone to the tolerance: pgs+admm (projected Gauss-Seidel, ADMM where it does "
        "not converge), pgs or admm alone",
    )
    tolerance: float = _setting(
        1e-10, "", "absolute tolerance of the contact problem: impulses [N*s], velocities [m/s, rad/s] and their complementarity"
    )
    # PGS first and briefly: where it does not converge in a few thousand iterations it cycles, and more do not help
    pgs_max_iterations: int = _setting(2000, "", "of PGS per solve; where PGS does not reach the tolerance, ADMM solves (pgs+admm)")
    admm_max_iterations: int = _setting(
        10000, "", "of ADMM per solve and proximal parameter; a solve that no solver brings to the tolerance stops the run"
    )

    def __post_init__(self) -> None:
        _choice("solver", self.solver, ("pgs+admm", "pgs", "admm"))


# By engine name (backends.ENGINES), without importing any engine.
SETTINGS: dict[str, type] = {
    "mujoco": MujocoSettings,
    "pybullet": PybulletSettings,
    "dart": DartSettings,
    "drake": DrakeSettings,
    "reference": ReferenceSettings,
}

__all__ = ["DartSettings", "DrakeSettings", "MujocoSettings", "PREFIX", "PybulletSettings", "ReferenceSettings", "SETTINGS"]
