"""Cross-engine validation, run before trusting a comparison: does each engine hold the same model
as Pinocchio, how fast do the engines drift apart open loop, and how alike do they walk."""

from __future__ import annotations

import dataclasses
import itertools
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import pinocchio as pin

from backends import EngineUnavailable, World, backend_class
from backends.introspection import introspection
from core_controller.dynamics import BipedModel
from core_controller.robot import ACTUATED_JOINTS, STANDARD_GRAVITY, BipedDescription
from scenarios.config import RunConfig
from scenarios.definitions import get_scenario
from scenarios.results import summary_or_problem
from scenarios.runner import failed_summary, simulate

REFERENCE = "pinocchio"  # ABA with semi-implicit Euler: the model's own trajectory


@dataclass(frozen=True)
class ValidationParams:
    configurations: int = 10  # random configurations for model agreement
    open_loop_duration: float = 1.0  # [s]
    dt: float = 0.001
    # Small, because the legs are light (the shank is 1.1 kg): the joints must stay inside their
    # limits, which the engines enforce and the reference does not.
    torque_amplitude: float = 0.3  # [N*m] of the open-loop torque sinusoids
    seed: int = 0
    closed_loop_duration: float = 20.0  # [s] of the flat scenario per engine


def random_configuration(robot: BipedDescription, rng: np.random.Generator, height: float = 1.0) -> np.ndarray:
    q = np.zeros(7 + len(ACTUATED_JOINTS))
    q[:3] = [*rng.uniform(-0.5, 0.5, 2), height]
    quat = rng.normal(size=4)
    q[3:7] = quat / np.linalg.norm(quat)
    for i, name in enumerate(ACTUATED_JOINTS):
        lo, hi = robot.actuated_joint_range(name)
        q[7 + i] = rng.uniform(lo + 0.05, hi - 0.05)
    return q


def model_agreement(engine: str, robot: BipedDescription, model: BipedModel, p: ValidationParams) -> dict[str, object]:
    """Largest relative disagreement with Pinocchio over random configurations, read through the engine's API."""
    backend = backend_class(engine)(robot, World(), p.dt)
    order = np.concatenate([np.arange(6), model.v_index])
    rng = np.random.default_rng(p.seed)
    errors = {"mass_matrix": 0.0, "gravity": 0.0, "com": 0.0}
    try:
        engine_model = introspection(backend)
        for _ in range(p.configurations):
            q = random_configuration(robot, rng)
            backend.set_state(q, np.zeros(model.nv))
            q_pin, _ = model.to_pinocchio(q, np.zeros(model.nv))
            M = model.mass_matrix(q_pin)[np.ix_(order, order)]
            g = model.gravity(q_pin)[order]
            errors["mass_matrix"] = max(errors["mass_matrix"], np.abs(engine_model.mass_matrix() - M).max() / np.abs(M).max())
            errors["gravity"] = max(errors["gravity"], np.abs(engine_model.gravity_torques() - g).max() / np.abs(g).max())
            errors["com"] = max(errors["com"], float(np.linalg.norm(engine_model.center_of_mass() - model.com(q_pin))))
        mass = engine_model.total_mass()
    finally:
        backend.close()
    return {
        "engine": engine,
        "total_mass": mass,
        "mass_error": mass - model.mass,
        "mass_matrix_rel_error": errors["mass_matrix"],
        "gravity_rel_error": errors["gravity"],
        "com_error_m": errors["com"],
    }


def torque_sequence(p: ValidationParams) -> np.ndarray:
    """The same smooth torques for every engine: one sinusoid per joint, seeded."""
    rng = np.random.default_rng(p.seed)
    n = int(round(p.open_loop_duration / p.dt))
    t = np.arange(n)[:, None] * p.dt
    frequency, phase = rng.uniform(1.0, 3.0, len(ACTUATED_JOINTS)), rng.uniform(0, 2 * np.pi, len(ACTUATED_JOINTS))
    return p.torque_amplitude * np.sin(2 * np.pi * frequency * t + phase)


def initial_state(model: BipedModel, p: ValidationParams) -> tuple[np.ndarray, np.ndarray]:
    """Joints mid-range, the body tumbling, high enough not to reach the ground within the window."""
    rng = np.random.default_rng(p.seed + 1)
    robot = model.description
    q = np.zeros(7 + len(ACTUATED_JOINTS))
    q[7:] = [np.mean(robot.actuated_joint_range(j)) for j in ACTUATED_JOINTS]
    q[2] = 2.0 + 0.5 * STANDARD_GRAVITY * p.open_loop_duration**2
    quat = rng.normal(size=4)
    q[3:7] = quat / np.linalg.norm(quat)
    v = np.concatenate([rng.normal(scale=0.2, size=6), rng.normal(scale=0.05, size=len(ACTUATED_JOINTS))])
    return q, v


def open_loop(engine: str, robot: BipedDescription, model: BipedModel, p: ValidationParams) -> tuple[np.ndarray, np.ndarray]:
    """States (in Pinocchio's order) along the torque sequence, no contact."""
    q, v = initial_state(model, p)
    torques = torque_sequence(p)
    qs, vs = [], []
    if engine == REFERENCE:
        q_pin, v_pin = model.to_pinocchio(q, v)
        tau = np.zeros(model.nv)
        for step_tau in torques:
            qs.append(q_pin.copy())
            vs.append(v_pin.copy())
            tau[model.v_index] = step_tau
            v_pin = v_pin + p.dt * pin.aba(model.model, model.data, q_pin, v_pin, tau)
            q_pin = pin.integrate(model.model, q_pin, v_pin * p.dt)
        return np.array(qs), np.array(vs)
    backend = backend_class(engine)(robot, World(), p.dt)
    try:
        backend.set_state(q, v)
        for step_tau in torques:
            state = model.to_pinocchio(*backend.state())
            qs.append(state[0])
            vs.append(state[1])
            backend.step(step_tau)
    finally:
        backend.close()
    return np.array(qs), np.array(vs)


def divergence(model: BipedModel, a: tuple[np.ndarray, np.ndarray], b: tuple[np.ndarray, np.ndarray]) -> dict[str, float]:
    """State error between two trajectories: |pin.difference(q_a, q_b)| and |v_a - v_b| over time."""
    q_err = np.array([np.linalg.norm(pin.difference(model.model, qa, qb)) for qa, qb in zip(a[0], b[0])])
    v_err = np.linalg.norm(a[1] - b[1], axis=1)
    return {
        "q_error_mean": float(q_err.mean()),
        "q_error_peak": float(q_err.max()),
        "q_error_final": float(q_err[-1]),
        "v_error_mean": float(v_err.mean()),
        "v_error_peak": float(v_err.max()),
        "v_error_final": float(v_err[-1]),
    }


CLOSED_LOOP_FIGURES = (
    "status",
    "fell",
    "fall_time",
    "steps",
    "step_frequency",
    "swing_time_mean",
    "swing_time_std",
    "com_z_min",
    "com_z_max",
    "com_z_band",
    "com_xy_max_excursion",
    "controller_us_median",
    "engine_step_us_median",
    "overhead_us_median",
    "real_time_factor",
)


def closed_loop(engine: str, p: ValidationParams, out: Path | None = None) -> dict[str, object]:
    """The flat scenario, same controller, this engine: how it walks. Taken from the flat run in
    `out` when there is one (the benchmark's own), else (or when its summary is not one, which is
    said) from a run of closed_loop_duration."""
    existing = out / "runs" / f"{engine}__flat" if out else None
    summary, problem = summary_or_problem(existing) if existing and (existing / "summary.json").exists() else (None, None)
    if problem:
        print(f"{problem}: a {p.closed_loop_duration:g} s flat run of {engine} instead")
    if summary is None:
        config = RunConfig(engine, dataclasses.replace(get_scenario("flat"), duration=p.closed_loop_duration), seed=p.seed, dt=p.dt)
        try:
            summary = simulate(config, progress=False).summary
        except Exception as error:
            summary = failed_summary(config, error)
    figures = {k: summary.get(k) for k in CLOSED_LOOP_FIGURES}
    return {"engine": engine, "duration": summary.get("duration"), **figures, "error": summary.get("error")}


def validate(engines: list[str], robot: BipedDescription, p: ValidationParams, out: Path | None = None) -> dict[str, pd.DataFrame]:
    model = BipedModel(robot)
    agreement, trajectories, unavailable = [], {REFERENCE: open_loop(REFERENCE, robot, model, p)}, {}
    for engine in engines:
        try:
            agreement.append(model_agreement(engine, robot, model, p))
            trajectories[engine] = open_loop(engine, robot, model, p)
        except EngineUnavailable as error:
            unavailable[engine] = str(error)
            agreement.append({"engine": engine, "error": str(error)})
    joints = trajectories[REFERENCE][0][:, model.q_index]
    lo, hi = np.array([robot.actuated_joint_range(j) for j in ACTUATED_JOINTS]).T
    inside_limits = bool(((joints > lo) & (joints < hi)).all())
    pairs = [
        {"a": a, "b": b, **divergence(model, trajectories[a], trajectories[b]), "reference_inside_joint_limits": inside_limits}
        for a, b in itertools.combinations(trajectories, 2)
    ]
    walking = [closed_loop(engine, p, out) for engine in engines if engine not in unavailable]
    return {
        "model_agreement": pd.DataFrame(agreement),
        "open_loop_divergence": pd.DataFrame(pairs),
        "closed_loop": pd.DataFrame(walking),
    }


__all__ = ["ValidationParams", "validate"]
