"""Device: force output through the motors, saturation, encoder."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from skillsim import kinematics
from skillsim.config import ConfigError, SkillsimError
from skillsim.device import Device, DeviceConfig, SimConfig, motor_torques
from skillsim.resources import model_path
from tests.conftest import MAX_FORCE_N, random_valid_angles


def make_device(**config) -> Device:
    model = mujoco.MjModel.from_xml_path(str(model_path()))
    model.opt.timestep = SimConfig().sim_dt
    return Device(model, mujoco.MjData(model), DeviceConfig(**config), np.random.default_rng(0))


def directions(rng: np.random.Generator, count: int) -> np.ndarray:
    v = rng.standard_normal((count, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def test_peak_force_is_reached_in_every_pose_and_direction():
    device = make_device()
    rng = np.random.default_rng(0)
    for q, u in zip(random_valid_angles(rng, 200), directions(rng, 200), strict=True):
        device.set_joint_angles(q)
        applied = device.apply_force(MAX_FORCE_N * u)
        np.testing.assert_allclose(applied, MAX_FORCE_N * u, atol=1e-9)
        mujoco.mj_forward(device.model, device.data)  # MuJoCo clamps to the motor ranges here
        np.testing.assert_allclose(device.applied_force(), MAX_FORCE_N * u, atol=1e-6)


@pytest.mark.parametrize("limit", [MAX_FORCE_N, 3.0])
def test_force_is_never_above_the_limit(limit):
    device = make_device(max_force_n=limit)
    rng = np.random.default_rng(1)
    for q, u in zip(random_valid_angles(rng, 200), directions(rng, 200), strict=True):
        device.set_joint_angles(q)
        applied = device.apply_force(rng.uniform(0, 500) * u)
        assert np.linalg.norm(applied) <= limit + 1e-9
        mujoco.mj_forward(device.model, device.data)
        assert np.linalg.norm(device.applied_force()) <= limit + 1e-6
        # saturation keeps the direction
        assert np.dot(applied, u) == pytest.approx(np.linalg.norm(applied))


def test_motor_torques_produce_the_commanded_tip_force():
    # virtual work: MuJoCo's generalised actuator force equals J_mj^T F
    device = make_device()
    m, d = device.model, device.data
    rng = np.random.default_rng(2)
    for q, u in zip(random_valid_angles(rng, 20), directions(rng, 20), strict=True):
        device.set_joint_angles(q)
        force = 5.0 * u
        device.apply_force(force)
        mujoco.mj_forward(m, d)
        jacp = np.zeros((3, m.nv))
        mujoco.mj_jacSite(m, d, jacp, None, m.site("tip").id)
        np.testing.assert_allclose(d.qfrc_actuator, jacp.T @ force, atol=1e-9)


def test_non_finite_force_is_refused():
    device = make_device()
    device.set_joint_angles(kinematics.inverse(kinematics.WORKSPACE_CENTER))
    with pytest.raises(FloatingPointError):
        device.apply_force(np.array([np.nan, 0, 0]))


def test_encoder_quantises_and_adds_noise():
    quiet = make_device(encoder_noise_m=0.0)
    quiet.place_tip(kinematics.WORKSPACE_CENTER + 1.2345e-5)
    reading = quiet.read_encoder()
    np.testing.assert_allclose(reading / 3e-5, np.round(reading / 3e-5), atol=1e-9)
    assert np.abs(reading - quiet.tip_position()).max() <= 1.5e-5 + 1e-12
    noisy = make_device(encoder_noise_m=1e-5)
    noisy.place_tip(kinematics.WORKSPACE_CENTER)
    samples = np.array([noisy.read_encoder() for _ in range(4000)])
    assert samples.std(axis=0) == pytest.approx([1e-5] * 3, rel=0.1)
    quantised = np.round(noisy.tip_position() / 3e-5) * 3e-5  # the noise adds no dither
    np.testing.assert_allclose(samples.mean(axis=0), quantised, atol=1e-6)


def test_place_tip_outside_the_workspace_is_refused():
    with pytest.raises(SkillsimError, match="outside the device workspace"):
        make_device().place_tip(np.array([0.0, 0.0, 0.5]))


@pytest.mark.parametrize(
    "field, value", [("max_force_n", 9.0), ("max_force_n", 0.0), ("encoder_noise_m", -1.0)]
)
def test_device_config_rejects_values_beyond_the_hardware(field, value):
    with pytest.raises(ConfigError, match=field):
        DeviceConfig(**{field: value})


def test_tip_velocity_is_the_time_derivative_of_the_tip_position():
    device = make_device()
    m, d = device.model, device.data
    device.place_tip(kinematics.WORKSPACE_CENTER)
    d.qvel[:] = [0.3, -0.2, 0.5]
    mujoco.mj_forward(m, d)
    velocity = device.tip_velocity()
    before = device.tip_position()
    dt = 1e-7
    mujoco.mj_integratePos(m, d.qpos, d.qvel, dt)
    mujoco.mj_kinematics(m, d)
    np.testing.assert_allclose((device.tip_position() - before) / dt, velocity, rtol=1e-5)


def test_the_servo_loops_torques_are_the_reference_j_transpose_f():
    """``motor_torques`` (the scalar servo's tau = J^T F) against ``apply_force``'s matrix
    product, in random poses and directions."""
    device = make_device()
    rng = np.random.default_rng(2)
    for q, u in zip(random_valid_angles(rng, 100), directions(rng, 100), strict=True):
        device.set_joint_angles(q)
        force = rng.uniform(0, 8) * u
        mujoco.mj_jacSite(device.model, device.data, device.jacp, None, device.tip_id)
        scalar = motor_torques(device.jacp.tolist(), device.joint_dofs, tuple(force.tolist()))
        device.apply_force(force)
        np.testing.assert_allclose(
            scalar, device.data.ctrl[device.motor_slice], rtol=1e-12, atol=1e-15
        )
