"""Each engine's own knobs as parameters (docs/design.md §5): one dataclass per engine, its fields
the keyword arguments of that engine's adapter, its defaults the adapter's (so a run at the
defaults is the run the adapter makes unasked). `--set engine.KEY=VALUE` sets them; the keys are
unique across engines, so a key names its engine: with `--engine all` it applies to the engine
that has it and the others run at their defaults, like a disturbance's key with `--scenario all`."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

from .parameters import override, param


def _choice(key: str, value: str, choices: tuple[str, ...]) -> None:
    if value not in choices:
        raise ValueError(f"engine.{key} must be one of {', '.join(choices)}, got {value!r}")


@dataclass(frozen=True)
class MujocoSettings:
    integrator: str = param("implicitfast", "", "MuJoCo's integrator: euler, implicitfast, implicit or rk4")
    cone: str = param("elliptic", "", "friction cone: pyramidal or elliptic")
    impratio: float = param(10.0, "", "friction's impedance over the normal force's (opt.impratio; > 1 stiffens friction against creep)")
    contact_timeconst: float = param(0.012, "s", "time constant of a foot contact (solref; MuJoCo raises it to 2 dt at least)")

    def __post_init__(self) -> None:
        _choice("integrator", self.integrator, ("euler", "implicitfast", "implicit", "rk4"))
        _choice("cone", self.cone, ("pyramidal", "elliptic"))


@dataclass(frozen=True)
class PybulletSettings:
    solver_iterations: int = param(50, "", "iterations of Bullet's sequential-impulse solver per step")
    contact_erp: float = param(0.08, "", "contact error reduction (contactERP): the share of a contact's penetration corrected per step")


@dataclass(frozen=True)
class DartSettings:
    lcp_solver: str = param("dantzig", "", "the contact LCP's solver: dantzig (pivoting, PGS where it fails) or pgs (projected Gauss-Seidel alone)")
    collision_detector: str = param("ode", "", "collision detector: ode, fcl, dart or bullet")

    def __post_init__(self) -> None:
        _choice("lcp_solver", self.lcp_solver, ("dantzig", "pgs"))
        _choice("collision_detector", self.collision_detector, ("ode", "fcl", "dart", "bullet"))


@dataclass(frozen=True)
class DrakeSettings:
    discrete_solver: str = param(
        "lagged", "", "discrete contact approximation: lagged (Drake's default, SAP-solved), sap, similar or tamsi"
    )
    contact_model: str = param("point", "", "point, or hydroelastic (compliant feet on rigid ground and boxes)")

    def __post_init__(self) -> None:
        _choice("discrete_solver", self.discrete_solver, ("lagged", "sap", "similar", "tamsi"))
        _choice("contact_model", self.contact_model, ("point", "hydroelastic"))


SETTINGS: dict[str, type] = {"mujoco": MujocoSettings, "pybullet": PybulletSettings, "dart": DartSettings, "drake": DrakeSettings}
PREFIX = "engine."


def owner(key: str) -> str:
    """The engine whose setting `key` is (ValueError for a key no engine has)."""
    for engine, settings in SETTINGS.items():
        if key in {f.name for f in dataclasses.fields(settings)}:
            return engine
    known = ", ".join(f"{PREFIX}{f.name} ({e})" for e, s in SETTINGS.items() for f in dataclasses.fields(s))
    raise ValueError(f"unknown engine setting {PREFIX}{key}; known: {known}")


def engine_settings(engine: str, assignments: dict[str, str], every_engine: bool = False) -> Any:
    """The settings of `engine` with the --set engine.KEY values that are its own. A key of
    another engine is an error for a run of one engine; with `every_engine` it is that engine's.
    None for an engine that has no settings dataclass (one registered without any)."""
    own = {}
    for key, text in assignments.items():
        if owner(key) == engine:
            own[key] = text
        elif not every_engine:
            raise ValueError(f"{PREFIX}{key} is a setting of {owner(key)}, not of {engine}")
    return override(SETTINGS[engine](), own) if engine in SETTINGS else None


def default_settings(engine: str) -> Any:
    return SETTINGS[engine]() if engine in SETTINGS else None


def adapter_arguments(settings: Any) -> dict[str, Any]:
    """The keyword arguments of the engine's adapter that `settings` are."""
    return dataclasses.asdict(settings) if settings is not None else {}


__all__ = ["adapter_arguments", "DartSettings", "DrakeSettings", "MujocoSettings", "PREFIX", "PybulletSettings", "SETTINGS", "default_settings", "engine_settings", "owner"]
