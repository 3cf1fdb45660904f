"""Guidance policies in the closed loop: Eq. 6-7 literally, the product's stable policy."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from skillsim.guidance import SkillGuidance, extrapolate, load_skillnet, median_of_last
from skillsim.policy import GUIDANCE, MAX_GUIDANCE_DAMPING, MAX_GUIDANCE_STIFFNESS, GuidanceConfig
from skillsim.session import Session, SimulationDiverged
from skillsim.trace import summary
from tests.conftest import MAX_FORCE_N, session_config

_MODEL = load_skillnet()
_SESSION = Session(session_config(duration=1.0))


def test_predictors():
    c = np.array([[0.0, 0, 0], [1, 2, 3], [2, 4, 9]])
    np.testing.assert_array_equal(extrapolate(c), [3, 6, 15])  # 2 C[t] - C[t-1]
    np.testing.assert_array_equal(median_of_last(c, 3), [1, 2, 3])


def test_every_policy_is_registered():
    assert {"none", "paper", "skill", "damping"} <= set(GUIDANCE)


def test_paper_policy_applies_eq7_after_a_full_window():
    trace = Session(session_config(hand="left", seed=4, duration=22.0, guidance="paper")).run()
    guided = np.isfinite(trace.novice_prob)
    assert not guided[:599].any() and guided[599:].all()  # waits for 600 samples
    assert np.all((trace.novice_prob[guided] >= 0) & (trace.novice_prob[guided] <= 1))
    assert np.abs(trace.device_force[:599]).max() == 0
    assert np.linalg.norm(trace.device_force[guided], axis=1).max() > 0


def test_paper_policy_at_high_gain_is_stopped_by_the_divergence_guard():
    config = session_config(
        hand="left", seed=0, duration=40.0, guidance="paper",
        guidance_config=GuidanceConfig(stiffness_n_m=(3500.0,) * 3),
    )  # fmt: skip
    with pytest.raises(SimulationDiverged, match="guidance 'paper'") as caught:
        Session(config).run()
    trace = caught.value.trace
    assert 600 <= len(trace.time) < config.n_samples
    assert np.isfinite(trace.measured).all() and trace.peak_force_n <= MAX_FORCE_N + 1e-9


@pytest.mark.parametrize("hand", ["left", "novice"])
def test_skill_policy_is_passive_at_the_largest_allowed_gains(hand):
    guidance = GuidanceConfig(
        skill_stiffness_n_m=(MAX_GUIDANCE_STIFFNESS,) * 3, damping_ns_m=MAX_GUIDANCE_DAMPING
    )
    config = session_config(
        hand=hand, seed=5, duration=20.0, guidance="skill", guidance_config=guidance
    )
    trace = Session(config).run()  # no divergence
    assert trace.peak_force_n <= MAX_FORCE_N + 1e-9
    assert np.isfinite(trace.novice_prob[60:]).all()
    # the energy the device fed in, net of what it took out, never exceeds the tank
    assert np.cumsum(trace.device_energy).max() <= guidance.energy_tank_j * 1.05 + 1e-4
    assert np.nanmax(trace.deviation) <= guidance.skill.max_deviation_m * (1 + 1e-9)


def test_same_seed_same_guided_trace():
    config = session_config(hand="left", seed=2, duration=6.0, guidance="skill")
    a, b = Session(config).run(), Session(config).run()
    np.testing.assert_array_equal(a.measured, b.measured)
    np.testing.assert_array_equal(a.device_force, b.device_force)


@pytest.mark.slow
def test_skill_policy_meets_its_goal_on_left_hand_squiggly():
    """The issue's goal, guided vs unguided with the same seeds (mean over seeds 2-5)."""
    tremor, rmse, force = [], [], []
    for seed in (2, 3, 4, 5):
        base = summary(Session(session_config(hand="left", seed=seed, duration=None)).run())
        guided = summary(
            Session(session_config(hand="left", seed=seed, duration=None, guidance="skill")).run()
        )
        tremor.append(guided["tremor_energy"] / base["tremor_energy"])
        rmse.append(guided["tracking_rmse_mm"] / base["tracking_rmse_mm"])
        force.append(guided["mean_force_n"])
    assert np.mean(tremor) <= 0.75
    assert np.mean(rmse) <= 1.10
    assert max(force) <= 1.4


@settings(max_examples=25, deadline=None)
@given(
    stiffness=st.floats(0.0, MAX_GUIDANCE_STIFFNESS),
    damping=st.floats(0.0, MAX_GUIDANCE_DAMPING),
    eps=st.floats(0.0, 1.0),
    seed=st.integers(0, 2**31 - 1),
)
def test_skill_servo_law_never_feeds_more_than_its_tank(stiffness, damping, eps, seed):
    guidance = GuidanceConfig(skill_stiffness_n_m=(stiffness,) * 3, damping_ns_m=damping)
    policy = SkillGuidance(guidance, model=_MODEL, mentor=np.zeros((600, 3)))
    policy.reset(_SESSION)
    policy.active, policy.novice_prob = True, eps
    rng = np.random.default_rng(seed)
    injected = 0.0
    for _ in range(500):  # random encoder readings and velocities, up to 1 m/s and 20 mm
        encoder, velocity = 0.02 * rng.standard_normal(3), rng.standard_normal(3)
        force = policy.servo_force(encoder, velocity, 0.0)
        assert np.isfinite(force).all()
        injected += float(force @ velocity) * policy.sim_dt
        assert injected <= guidance.energy_tank_j + 1e-12
        assert 0.0 <= policy.tank <= guidance.energy_tank_j + 1e-12
