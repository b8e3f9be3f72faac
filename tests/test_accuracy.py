"""The accuracy measures against answers known without them: the integrator's order, Hooke's law,
the engine's own documented allowance, geometry (docs/design.md §9)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from core_controller.dynamics import BipedModel
from core_controller.robot import STANDARD_GRAVITY, BipedDescription, RobotDescription
from core_controller.robots import ROBOTS
from experiments.accuracy import AccuracyParams, fall_height
from experiments.accuracy.conservation import free_fall, free_flight, tumbling_state
from experiments.accuracy.divergence import divergence
from experiments.accuracy.drop import drop_and_rest
from experiments.accuracy.replay import first_difference, flat_series
from experiments.accuracy.stepping import REFERENCE, Case
from experiments.accuracy.windows import Walk, WindowParams, local_error, record_walk, refereed

PARAMS = AccuracyParams()
FLIGHT = PARAMS.flight(10.0)


@pytest.mark.parametrize("kind", ["free_flight", "free_fall"])
def test_pinocchio_integration_conserves_to_first_order(robot: BipedDescription, kind: str) -> None:
    """Semi-implicit Euler is first order: halving the step halves each drift."""
    measure = {
        "free_flight": lambda dt: free_flight(Case(REFERENCE, dt=dt), robot, FLIGHT, 2.0),
        "free_fall": lambda dt: free_fall(Case(REFERENCE, dt=dt), robot, PARAMS.flight(fall_height(PARAMS)), 2.0),
    }[kind]
    coarse, fine = measure(0.002), measure(0.001)
    assert coarse["valid"] and fine["valid"]
    drifts = [k for k in coarse if k.endswith("_drift")]
    assert drifts
    for key in drifts:
        assert 1e-9 < fine[key] < coarse[key]
        assert coarse[key] / fine[key] == pytest.approx(2.0, rel=0.1), key


def test_free_fall_energy_drift_is_that_of_a_falling_mass(robot: BipedDescription) -> None:
    """Under a uniform field the CoM falls as a point mass: semi-implicit Euler on its world-frame
    velocity (MuJoCo's) loses exactly m g^2 dt t / 2 of energy, RK4 none; the internal motion, as
    in zero gravity, adds little to either."""
    dt, duration = 0.001, 2.0
    p = PARAMS.flight(fall_height(PARAMS))
    q, v = tumbling_state(robot, p)
    model = BipedModel(robot)
    vz = model.com_state(q, v)[1][2] - STANDARD_GRAVITY * duration
    largest_kinetic = 0.5 * model.mass * vz**2  # the CoM's part, nearly all of it
    euler = free_fall(Case("mujoco", "integrator=euler", dt), robot, p, duration)
    assert euler["energy_drift"] == pytest.approx(0.5 * model.mass * STANDARD_GRAVITY**2 * dt * duration / largest_kinetic, rel=0.01)
    assert free_fall(Case("mujoco", "integrator=rk4", dt), robot, p, duration)["energy_drift"] < 1e-3 * euler["energy_drift"]


def test_tumbling_past_a_joint_limit_is_not_a_conservation_figure(robot: BipedDescription) -> None:
    fast = dataclasses.replace(FLIGHT, base_rotation=1.0, joint_rate=1.0)
    row = free_flight(Case("mujoco", dt=0.001), robot, fast, 2.0)
    assert not row["valid"] and "limit" in row["invalid_reasons"]


def rest_penetration(robot: RobotDescription, engine: str) -> float | None:
    """What an engine's contact should rest at, where it is known: Drake's point contact is a spring
    of 1e6 N/m per geometry in series with the ground's, each foot carrying half the weight; DART
    corrects penetration down to the adapter's contact_slop."""
    weight = BipedModel(robot).mass * STANDARD_GRAVITY
    return {"drake": (weight / 2) / 5e5, "dart": 1e-4}.get(engine)


def short_drop(robot: RobotDescription, engine: str, dt: float = 0.001) -> dict:
    return drop_and_rest(Case(engine, dt=dt), robot, dataclasses.replace(PARAMS.drop(), duration=1.2, rest_window=0.5))


@pytest.mark.parametrize("engine", ["mujoco", "pybullet", "dart", "drake"])
@pytest.mark.parametrize("robot_key", sorted(ROBOTS))
def test_dropped_robot_comes_to_rest(robot_key: str, engine: str) -> None:
    """On either robot: Bolt's weight is not over its feet's line, and held by its joints alone it
    would tip over within the drop."""
    robot = ROBOTS[robot_key]()
    row = short_drop(robot, engine)
    assert row["valid"], row["invalid_reasons"]
    assert row["rest_jitter"] < 1e-4  # [m/s]
    assert 0.0 < row["peak_penetration"] < 0.02
    assert row["rest_penetration"] <= row["peak_penetration"]
    if (known := rest_penetration(robot, engine)) is not None:
        assert row["rest_penetration"] == pytest.approx(known, rel=0.02)
    # the straight legs' weight, half on each foot, as each engine reports it
    assert row["rest_force_ratio"] == pytest.approx(1.0, abs=1e-3)
    assert row["rest_split_error"] < 1e-3


def test_the_drops_contact_sink_is_the_penetration_beyond_the_falls_own_overshoot(robot: BipedDescription) -> None:
    """The fall from 5 cm crosses the ground within one step, to the depth of semi-implicit Euler's
    free step: DART's contact acts from the next step on and holds that depth (sink 0); the rigid
    reference lands exactly on the ground within the crossing step (sink minus the overshoot);
    MuJoCo's soft contact yields millimetres beyond it."""
    dt, g = 0.001, STANDARD_GRAVITY
    k = next(k for k in range(1, 1000) if PARAMS.drop_height - g * dt**2 * k * (k + 1) / 2 < 0)
    overshoot = g * dt**2 * k * (k + 1) / 2 - PARAMS.drop_height
    dart, reference, mujoco = (short_drop(robot, engine, dt) for engine in ("dart", "reference", "mujoco"))
    for row in (dart, reference, mujoco):
        assert row["landing_overshoot"] == pytest.approx(overshoot, abs=1e-9)
    assert dart["peak_penetration"] == pytest.approx(overshoot, abs=1e-9) and abs(dart["contact_sink"]) < 1e-9
    assert reference["peak_penetration"] < 1e-9 and reference["contact_sink"] == pytest.approx(-overshoot, abs=1e-9)
    assert mujoco["contact_sink"] > 1e-3


def test_a_drop_that_never_lands_is_invalid(robot: BipedDescription) -> None:
    row = drop_and_rest(Case("mujoco", dt=0.001), robot, dataclasses.replace(PARAMS.drop(), height=20.0, duration=0.5, rest_window=0.1))
    assert not row["valid"] and "never reached the ground" in row["invalid_reasons"]


def flight_walk(robot: BipedDescription) -> Walk:
    """A 'walk' of one airborne state, tumbling fast, and zero torques: windows without contact."""
    q, v = tumbling_state(robot, dataclasses.replace(FLIGHT, base_rotation=2.0, joint_rate=1.0))
    ticks = 200
    return Walk(
        "mujoco",
        np.tile(q, (ticks, 1)),
        np.tile(v, (ticks, 1)),
        np.zeros((ticks, 6)),
        0.001,
        {"at_touchdown": [0], "mid_swing": [0], "before_touchdown": [0]},
        0.001 * np.arange(ticks),
        np.zeros((ticks, 3)),
        np.zeros(0),
        np.zeros(0),
    )


@pytest.mark.parametrize(("setting", "order"), [("default", 1), ("integrator=rk4", 4)])
def test_local_error_converges_at_the_integrators_order(robot: BipedDescription, setting: str, order: int) -> None:
    walk, windows = flight_walk(robot), WindowParams(duration=0.1, refinement=16, sample_period=0.001)
    coarse = local_error(Case("mujoco", setting, 0.002), robot, walk, windows)["local_error_mean"]
    fine = local_error(Case("mujoco", setting, 0.001), robot, walk, windows)["local_error_mean"]
    # the reference's own error, (1/16)^order of the step's, shifts the ratio a little at order 1
    assert coarse / fine == pytest.approx(2.0**order, rel=0.15)


def test_local_error_of_a_walk_in_contact_is_first_order(robot: BipedDescription) -> None:
    walk = record_walk("mujoco", duration=3.0, settle=2.0, per_kind=1)
    windows = WindowParams(duration=0.05, refinement=16, sample_period=0.001)
    coarse, fine = (local_error(Case("mujoco", dt=dt), robot, walk, windows) for dt in (0.002, 0.001))
    assert coarse["valid"] and fine["valid"]
    assert coarse["local_error_mean"] / fine["local_error_mean"] == pytest.approx(2.0, rel=0.25)


def test_first_difference_names_the_tick() -> None:
    series = flat_series("mujoco", 0.2)
    changed = series.copy()
    changed.loc[37, "com_z"] = np.nextafter(changed.loc[37, "com_z"], np.inf)  # one bit
    assert first_difference(series, series.copy()) is None
    assert first_difference(series, changed) == 37
    assert first_difference(series, series.iloc[:100]) == 100


def test_the_model_error_is_the_windows_against_the_reference(robot: BipedDescription) -> None:
    """Without contact the reference and MuJoCo's Euler integrate the same model the same way, so
    MuJoCo's model error at dt is its integration error against a step of dt / 4 (the referee's),
    about 3/4 of that against dt / 16; the reference against itself at the referee's step is 0."""
    windows = WindowParams(duration=0.1, refinement=16, sample_period=0.001)
    walk = refereed(flight_walk(robot), robot, 0.00025, windows)
    assert len(walk.referee) == 3 and walk.referee_dt == 0.00025
    mujoco = local_error(Case("mujoco", "integrator=euler", 0.001), robot, walk, windows)
    assert 0.6 < mujoco["model_error_mean"] / mujoco["local_error_mean"] < 0.9
    same = local_error(Case("reference", dt=0.00025), robot, walk, windows)
    assert same["model_error_max"] == 0.0


def synthetic_walk(engine: str, com_x: np.ndarray, touchdowns: list[float], peaks: list[float]) -> Walk:
    ticks = len(com_x)
    com = np.zeros((ticks, 3))
    com[:, 0] = com_x
    q, v = np.zeros((ticks, 13)), np.zeros((ticks, 12))
    return Walk(engine, q, v, np.zeros((ticks, 6)), 0.001, {}, 0.001 * np.arange(ticks), com, np.array(touchdowns), np.array(peaks))


def test_divergence_says_when_each_measure_leaves_its_band() -> None:
    t = 0.001 * np.arange(3000)
    reference = synthetic_walk("reference", 0.1 * t, [0.5, 1.0, 1.5, 2.0], [400.0, 400.0, 400.0, 400.0])
    walk = synthetic_walk("mujoco", 0.1 * t + 0.005 * t**2, [0.5, 1.004, 1.52, 2.0, 2.5], [410.0, 390.0, 290.0, 400.0, 400.0])
    row = divergence(walk, reference)
    assert row["com_divergence_1s"] == pytest.approx(0.005)
    assert row["com_leaves_band"] == pytest.approx(math.sqrt(2.0), abs=0.002)  # 0.005 t^2 = 1 cm
    assert row["steps_compared"] == 4
    assert row["step_leaves_band"] == 1.5 and row["step_time_offset_max"] == pytest.approx(0.02)
    assert row["landing_peak_leaves_band"] == 1.5 and row["landing_peak_ratio_median"] == pytest.approx(0.9875)
    assert math.isnan(divergence(reference, reference)["com_leaves_band"])


def test_the_robot_key_reaches_every_measure() -> None:
    """--robot bolt: the walks and replays are Bolt's flat scenario under Bolt's controller
    profile, the open-loop cases Bolt's model; an unknown key is refused before anything runs."""
    from core_controller.bolt import BoltDescription
    from core_controller.profile import controller_params
    from experiments.accuracy import robot_of
    from experiments.accuracy.stepping import flat_config

    config = flat_config("pybullet", "bolt", 1.0)
    assert isinstance(config.robot, BoltDescription) and config.controller == controller_params(BoltDescription)
    assert config.scenario.duration == 1.0 and not config.recording
    assert isinstance(robot_of(AccuracyParams(robot="bolt")), BoltDescription)
    with pytest.raises(ValueError, match="unknown robot"):
        AccuracyParams(robot="nope")


@pytest.mark.parametrize(
    ("engine", "contact_only", "contact_free"),
    [
        ("mujoco", "cone=pyramidal", "integrator=rk4"),
        ("pybullet", "contact_erp=0.8", None),
        ("dart", "lcp_solver=pgs", None),
        ("drake", "contact_model=hydroelastic", "discrete_solver=tamsi"),
    ],
)
def test_a_setting_of_contact_alone_conserves_as_the_defaults_do(
    robot: BipedDescription, engine: str, contact_only: str, contact_free: str | None
) -> None:
    """Why the conservation rows skip the settings outside CONTACT_FREE_SETTINGS: bit for bit the
    defaults' drifts; a setting inside changes them."""
    from experiments.accuracy import CONTACT_FREE_SETTINGS, conservation_cases

    def drifts(setting: str) -> dict[str, float]:
        row = free_flight(Case(engine, setting, 0.002), robot, FLIGHT, 0.2)
        return {k: v for k, v in row.items() if k.endswith("_drift")}

    assert drifts(contact_only) == drifts("default")
    assert contact_only.partition("=")[0] not in CONTACT_FREE_SETTINGS.get(engine, ())
    if contact_free is not None:
        assert drifts(contact_free) != drifts("default")
        assert Case(engine, contact_free, 0.002) in conservation_cases([engine], dataclasses.replace(PARAMS, steps=(0.002,)))
    assert Case(engine, contact_only, 0.002) not in conservation_cases([engine], dataclasses.replace(PARAMS, steps=(0.002,)))
