"""The MJCF model: kinematics, naming, limits, stepping."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from skillsim import kinematics
from skillsim.device import (
    JOINTS,
    MOTORS,
    ORIGIN_SITE,
    TIP_SITE,
    Device,
    DeviceConfig,
    SimConfig,
    load_spec,
)
from skillsim.resources import model_path
from tests.conftest import random_valid_angles


@pytest.fixture()
def model() -> mujoco.MjModel:
    """The device model at the simulator's timestep (the robot file leaves it to the
    simulator)."""
    model = mujoco.MjModel.from_xml_path(str(model_path()))
    model.opt.timestep = SimConfig().sim_dt
    return model


def test_tip_site_matches_closed_form_kinematics(model):
    data = mujoco.MjData(model)
    device = Device(model, data, DeviceConfig(), np.random.default_rng(0))
    angles = random_valid_angles(np.random.default_rng(1), 300)
    errors = []
    for q in angles:
        device.set_joint_angles(q)
        errors.append(np.abs(device.tip_position() - kinematics.forward(q)).max())
        np.testing.assert_allclose(device.joint_angles(), q, atol=1e-12)
    assert max(errors) < 1e-6


def test_jacobian_matches_closed_form(model):
    data = mujoco.MjData(model)
    device = Device(model, data, DeviceConfig(), np.random.default_rng(0))
    for q in random_valid_angles(np.random.default_rng(2), 50):
        device.set_joint_angles(q)
        np.testing.assert_allclose(device.jacobian(), kinematics.jacobian(q), atol=1e-9)


def test_inverse_kinematics_round_trip():
    angles = random_valid_angles(np.random.default_rng(3), 200)
    tips = kinematics.forward(angles)
    # the elbow-down branch is the one the Phantom's limits allow for these poses
    back = kinematics.inverse(tips)
    ok = kinematics.within_limits(back)
    assert ok.mean() > 0.9
    np.testing.assert_allclose(kinematics.forward(back[ok]), tips[ok], atol=1e-9)


def test_everything_is_named(model):
    for kind, count in (
        ("body", model.nbody),
        ("joint", model.njnt),
        ("actuator", model.nu),
        ("site", model.nsite),
        ("geom", model.ngeom),
        ("tendon", model.ntendon),
    ):
        names = [getattr(model, kind)(i).name for i in range(count)]
        named = names[1:] if kind == "body" else names  # body 0 is MuJoCo's world
        assert all(named), f"unnamed {kind}"
    # the names the code reads resolve (MuJoCo raises KeyError on an unknown name)
    assert [model.joint(j).name for j in JOINTS] == list(JOINTS)
    assert [model.actuator(a).name for a in MOTORS] == list(MOTORS)
    assert [model.site(s).name for s in (TIP_SITE, ORIGIN_SITE)] == [TIP_SITE, ORIGIN_SITE]


def test_home_keyframe_puts_the_tip_at_the_workspace_centre(model):
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    mujoco.mj_forward(model, data)
    np.testing.assert_allclose(data.site(TIP_SITE).xpos, kinematics.WORKSPACE_CENTER, atol=1e-6)


def test_link_masses_and_drive_figures(model):
    # link masses 0.026, 0.026, 0.268, 0.215, 0.362 kg; the 0.215 kg drive link
    # rotates with q3 and is carried by the tendon armature, the others are bodies
    body_masses = sorted(m for m in model.body_mass[1:] if m > 0)  # the stylus is massless
    np.testing.assert_allclose(body_masses, [0.026146, 0.02622, 0.26784, 0.36159], atol=1e-6)
    rotor = 1.08e-6
    assert model.joint("yaw").armature[0] == pytest.approx(rotor * 13.3**2, rel=1e-3)
    assert model.joint("shoulder").armature[0] == pytest.approx(rotor * 11.2**2, rel=1e-3)
    assert model.tendon_armature[model.tendon("forearm_angle").id] > rotor * 11.2**2
    assert model.body_gravcomp[1:].min() == 1.0  # counterbalanced


def test_coupled_joint_limits_are_enforced(model):
    # q3 - q2 <= 55 deg and q2 - q3 <= 65 deg are the elbow's range
    lo, hi = np.degrees(model.jnt_range[model.joint("elbow").id])
    assert (lo, hi) == pytest.approx((-65.0, 55.0), abs=1e-6)
    lo3, hi3 = np.degrees(model.tendon_range[model.tendon("forearm_angle").id])
    assert (lo3, hi3) == pytest.approx((-29.0, 214.0), abs=1e-6)


def test_ten_seconds_under_random_torques_without_warnings(model):
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    rng = np.random.default_rng(4)
    limits = model.actuator_ctrlrange[:, 1]
    steps = round(10.0 / model.opt.timestep)
    for k in range(steps):
        if k % 50 == 0:
            data.ctrl[:] = rng.uniform(-limits, limits)
        mujoco.mj_step(model, data)
    assert np.isfinite(data.qpos).all()
    assert all(w.number == 0 for w in data.warning), [w.number for w in data.warning]
    # the limits held (soft constraints: a few degrees of penetration at most)
    q = np.array([data.qpos[0], data.qpos[1], data.qpos[1] + data.qpos[2]])
    assert kinematics.within_limits(q, margin=-np.radians(5))


def test_torque_limits_allow_exactly_the_peak_force_everywhere(model):
    # the largest lever arm of each motor over the workspace times 8.5 N fits its limit
    limits = model.actuator_ctrlrange[[model.actuator(a).id for a in MOTORS], 1]
    angles = random_valid_angles(np.random.default_rng(5), 5000)
    levers = np.array([np.linalg.norm(kinematics.jacobian(q), axis=0) for q in angles]).max(0)
    assert np.all(limits >= kinematics.PEAK_FORCE_N * levers)
    assert np.all(limits <= kinematics.PEAK_FORCE_N * levers * 1.02)


def test_spec_loads_and_compiles_with_the_hand_added():
    spec = load_spec()
    from skillsim.trainee import HAND_ACTUATORS, HandProfile, attach_hand

    attach_hand(spec, HandProfile(), TIP_SITE, ORIGIN_SITE)
    compiled = spec.compile()
    assert compiled.nu == len(MOTORS) + len(HAND_ACTUATORS)
    assert compiled.body("hand").mass[0] == pytest.approx(0.55)


def test_the_model_folder_has_menageries_files_and_both_models_load_and_step():
    folder = model_path().parent
    for name in ("phantom_premium.xml", "scene.xml", "README.md", "LICENSE", "CHANGELOG.md"):
        assert (folder / name).is_file(), name
    assert "MuJoCo 3.3 or newer" in " ".join((folder / "README.md").read_text().split())
    robot = mujoco.MjModel.from_xml_path(str(folder / "phantom_premium.xml"))
    scene = mujoco.MjModel.from_xml_path(str(folder / "scene.xml"))
    assert scene.nbody == robot.nbody and scene.njnt == robot.njnt  # the scene adds no body
    assert {"floor", "base_plate"} <= {scene.geom(g).name for g in range(scene.ngeom)}
    assert robot.opt.timestep == mujoco.MjOption().timestep  # the simulator sets its own
    assert set(robot.site_group) == {4}  # sites in group 4
    assert (robot.geom_matid[robot.geom_group == 2] >= 0).all()  # colours are materials
    for model in (robot, scene):
        data = mujoco.MjData(model)
        mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
        mujoco.mj_step(model, data, nstep=500)
        assert np.isfinite(data.qpos).all() and data.warning[0].number == 0
