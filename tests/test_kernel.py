"""The compiled controller tick against its specification, the Python controller: the same WBOS
law (the KKT identity), and the same torques and switches tick by tick in a closed loop."""

from __future__ import annotations

import dataclasses
import importlib
import sys

import numpy as np
import pytest

import wbos_kernel  # built by `make venv`, which `make test` runs first: missing, these tests fail
from backends import ENGINES, World, backend_class
from core_controller.compiled import CompiledController
from core_controller.controller import ControllerParams, ControlOutput, WalkingController
from core_controller.dynamics import BipedModel
from core_controller.kernels import make_controller
from core_controller.profile import controller_params, scale
from core_controller.robot import SIDES
from core_controller.robots import ROBOTS
from core_controller.wbos import WbosParams

from .conftest import random_state
from .test_wbos import N_ACTUATED, constrained_dynamics, states, walking_tasks


@pytest.mark.parametrize("stance", SIDES)
def test_compiled_wbos_makes_the_tasks_accelerate_as_commanded(model, stance):
    swing = "right" if stance == "left" else "left"
    for _q, _v, kin, M, rng in states(model, 20, seed=11):
        J, dJv = walking_tasks(kin, swing)
        u = rng.normal(scale=5.0, size=N_ACTUATED)
        foot = kin.feet[stance]
        tau = wbos_kernel.wbos_torques(kin.A_inv, kin.nle, foot.J, foot.dJv, J, dJv, u)
        qdd, f = constrained_dynamics(M, kin.nle, foot.J, foot.dJv, tau)
        np.testing.assert_allclose(J @ qdd + dJv, u, atol=1e-8)
        np.testing.assert_allclose(foot.J @ qdd + foot.dJv, 0.0, atol=1e-8)
        np.testing.assert_allclose(wbos_kernel.contact_force(kin.A_inv, kin.nle, foot.J, foot.dJv, tau), f, rtol=1e-8, atol=1e-8)


def assert_same_tick(python, compiled) -> None:
    assert (compiled.stance, compiled.switched, compiled.fell) == (python.stance, python.switched, python.fell)
    for name in ("tau", "target_xy", "swing_ref", "swing_pos", "com_pos", "com_vel", "grf_model"):
        expected = np.asarray(getattr(python, name))
        np.testing.assert_allclose(getattr(compiled, name), expected, rtol=1e-9, atol=1e-9 * max(1.0, np.abs(expected).max()), err_msg=name)
    for side in SIDES:
        np.testing.assert_allclose(compiled.feet_pos[side], python.feet_pos[side], rtol=1e-9, atol=1e-12)
    assert compiled.com_acc_cmd == pytest.approx(python.com_acc_cmd, rel=1e-9, abs=1e-9)
    assert compiled.task_scale == pytest.approx(python.task_scale, rel=1e-9, abs=1e-12)
    assert np.array_equal(compiled.flat(), ControlOutput.flat(compiled))  # the kernel's buffer is its outputs in OUTPUT_LAYOUT


@pytest.mark.parametrize("floor", [250.0, 300.0, None])  # the guard slows the tasks, stops them (the weight is 285 N), is off
@pytest.mark.parametrize("profile", ["paper", "smooth"])
def test_both_kernels_agree_on_random_states_with_every_option(model, profile, floor):
    """Options off by default (velocity bias, walking, hip-centred reach, swing feed-forward, the smooth swing) take other
    branches; a floor of the unilateral guard near the robot's weight acts on most of these ticks."""
    planner = dataclasses.replace(
        ControllerParams().planner, velocity_gain=0.2, desired_velocity=(0.3, -0.1), commanded_velocity=(0.25, -0.05), reach_origin="hip"
    )
    swing = dataclasses.replace(
        ControllerParams().swing,
        velocity_feedforward=True,
        touchdown_depth=0.2,
        step_down_speed=0.3,
        step_down_after=0.06,
        step_delay=0.02,
        profile=profile,
    )
    params = ControllerParams(planner=planner, swing=swing, first_stance="left", wbos=WbosParams(min_normal_force=floor))
    python, compiled = WalkingController(model, params), CompiledController(model, params)
    rng = np.random.default_rng(12)
    scales = []
    for i in range(300):
        q, v = random_state(model.description, rng)
        contact: dict[str, bool] = {side: bool(rng.integers(2)) for side in SIDES}
        out = compiled.step(0.01 * i, q, v, contact)
        assert_same_tick(python.step(0.01 * i, q, v, contact), out)
        scales.append(out.task_scale)
    assert len(compiled.gait.swing_durations) > 10
    if floor is None:
        assert set(scales) == {1.0}
    else:
        assert sum(s < 1 for s in scales) > 10 and sum(s == 1 for s in scales) > 10
    assert compiled.gait.swing_durations == python.gait.swing_durations


@pytest.mark.slow
@pytest.mark.parametrize("robot", sorted(ROBOTS))
@pytest.mark.parametrize("engine", sorted(ENGINES))
def test_both_kernels_give_the_same_ticks_in_a_closed_loop(engine, robot):
    """The compiled kernel drives the engine for 2 s, the robot's profile its controller; the Python
    one sees every same state beside it."""
    kind = ROBOTS[robot]
    model, params = BipedModel(kind()), controller_params(kind)
    python, compiled = WalkingController(model, params), CompiledController(model, params)
    backend = backend_class(engine)(model.description, World(), 0.001)
    q, v = model.standing_configuration(params.com_height), np.zeros(model.nv)
    v[1] = 0.1 * scale(model.description).speed  # a sway, so that both feet step
    backend.set_state(q, v)
    switches = 0
    for k in range(2000):
        q, v = backend.state()
        contacts = backend.contacts()
        contact: dict[str, bool] = {side: contacts[side].in_contact for side in SIDES}
        expected, out = python.step(k * 0.001, q, v, contact), compiled.step(k * 0.001, q, v, contact)
        assert_same_tick(expected, out)
        assert not out.fell
        switches += out.switched
        backend.step(out.tau)
    backend.close()
    assert switches > 5  # it stepped
    assert compiled.gait.swing_durations == python.gait.swing_durations


def test_the_kernel_selects_the_controller(model):
    assert isinstance(make_controller(model, ControllerParams(kernel="python")), WalkingController)
    assert isinstance(make_controller(model, ControllerParams(kernel="compiled")), CompiledController)
    with pytest.raises(ValueError, match="kernel must be one of"):
        ControllerParams(kernel="fortran")


def test_a_kernel_built_with_another_output_layout_is_refused(monkeypatch):
    at = wbos_kernel.OUTPUT_LAYOUT
    monkeypatch.setattr(wbos_kernel, "OUTPUT_LAYOUT", dict(at) | {"com_pos": at["com_vel"], "com_vel": at["com_pos"]})
    monkeypatch.delitem(sys.modules, "core_controller.compiled")
    with pytest.raises(ImportError, match="output layout"):  # compiled.KernelMismatch, of the module as imported here
        importlib.import_module("core_controller.compiled")


def test_a_missing_kernel_says_how_to_build_it(monkeypatch):
    monkeypatch.setitem(sys.modules, "wbos_kernel", None)  # import of it fails
    monkeypatch.delitem(sys.modules, "core_controller.compiled")
    with pytest.raises(ImportError, match="make venv"):
        importlib.import_module("core_controller.compiled")


def test_a_run_asking_for_a_missing_kernel_stops_before_writing(tmp_path, capsys, monkeypatch):
    from commands.cli import main

    monkeypatch.setitem(sys.modules, "wbos_kernel", None)
    monkeypatch.delitem(sys.modules, "core_controller.compiled")
    out = tmp_path / "out"
    assert main(["run", "--engine", "mujoco", "--scenario", "flat", "--duration", "1", "--out", str(out)]) == 2
    assert "make venv" in capsys.readouterr().err
    assert not out.exists()


def test_compiled_frame_poses_are_the_python_ones(model):
    """The recording's robot and the slip figure pose frames at every recorded tick with the compiled
    batch; BipedModel.frame_poses is its specification."""
    from core_controller import poses

    rng = np.random.default_rng(5)
    q = np.array([random_state(model.description, rng)[0] for _ in range(50)])
    q[:, :3] += rng.normal(scale=2.0, size=(50, 3))  # anywhere in the world
    links = list(model.description.links())
    q_pin = model.configurations(q)
    expected = model.frame_poses([model.model.getFrameId(name) for name in links], q_pin)
    assert poses.wbos_kernel is wbos_kernel  # type: ignore[attr-defined]  # the compiled one is what runs read
    np.testing.assert_allclose(poses.frame_poses(model, links, q_pin), expected, rtol=0, atol=1e-12)
    assert poses.frame_poses(model, links, q_pin[:0]).shape == (len(links), 0, 4, 4)
    with pytest.raises(ValueError, match="13 values"):
        wbos_kernel.frame_poses(model.description.to_urdf(), links, q_pin[:, :7])
    with pytest.raises(ValueError, match="no frame"):
        wbos_kernel.frame_poses(model.description.to_urdf(), ["tail"], q_pin)
