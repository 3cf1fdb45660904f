"""The learning trainee: the internal model, the two-state update, forgetting, variability."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from skillsim.learning import (
    TWO_STATE,
    Learner,
    LearnerConfig,
    active_share,
    experienced_error,
    starting_hand,
)
from skillsim.scenario import load
from skillsim.session import Session, SessionConfig
from skillsim.trainee import PROFILES

TASK = load("squiggly")


def _trial(profile, guidance="none", seed=1):
    config = SessionConfig(
        scenario=TASK, hand=profile, guidance=guidance, seed=seed, duration_s=20.0
    )
    session = Session(config)
    return session.run(), session.trainee.apparent_mass


def test_a_learner_before_practice_moves_like_its_starting_hand():
    start = PROFILES["novice"]
    learned, _ = _trial(Learner(start, seed=0).profile())
    plain, _ = _trial(start)
    np.testing.assert_allclose(learned.true, plain.true, rtol=0, atol=1e-12)


def test_the_experienced_damping_error_has_the_sign_of_the_mismatch():
    start = PROFILES["right"]
    needed = start.damping_ns_m
    errors = {}
    for name, damping in (("under", needed - 4.0), ("over", needed + 8.0)):
        profile = dataclasses.replace(start, feedforward_damping_ns_m=damping)
        trace, mass = _trial(profile)
        errors[name] = experienced_error(trace, mass, profile.stiffness_n_m)[1]
    # too little damping in the model: the tip lags, and the learner is told to add damping
    assert errors["under"] > 2.0 > 0 > errors["over"]
    # a 40 N s/m viscous field is felt as damping the model misses
    trace, mass = _trial(start, guidance="damping")
    assert experienced_error(trace, mass, start.stiffness_n_m)[1] > 15.0


def test_learning_is_the_two_state_update_of_the_experienced_error():
    learner = Learner(PROFILES["novice"], seed=0)
    a_f, b_f, a_s, b_s = TWO_STATE["smith-2006"]
    model = learner.internal_model.copy()
    trace, mass = _trial(learner.profile())
    got = learner.learn(trace, mass)
    error = np.array([got["error_mass_gain"], got["error_damping_ns_m"]])
    np.testing.assert_allclose(learner.fast, b_f * error)
    np.testing.assert_allclose(learner.slow, b_s * error)
    np.testing.assert_allclose(learner.internal_model, model + (b_f + b_s) * error)
    fast, slow = learner.fast.copy(), learner.slow.copy()
    trace, mass = _trial(learner.profile(), seed=2)
    got = learner.learn(trace, mass)
    error = np.array([got["error_mass_gain"], got["error_damping_ns_m"]])
    np.testing.assert_allclose(learner.fast, a_f * fast + b_f * error)
    np.testing.assert_allclose(learner.slow, a_s * slow + b_s * error)


def test_joiner_smith_parameters_are_the_published_ones():
    learner = Learner(
        PROFILES["right"], seed=0, config=LearnerConfig(two_state="joiner-smith-2008")
    )
    assert (learner.a_fast, learner.b_fast, learner.a_slow, learner.b_slow) == (
        0.85,
        0.11,
        0.998,
        0.021,
    )


def test_a_day_of_rest_loses_the_fast_state_and_decays_the_slow():
    learner = Learner(PROFILES["novice"], seed=0)
    trace, mass = _trial(learner.profile())
    learner.learn(trace, mass)
    slow = learner.slow.copy()
    assert np.abs(learner.fast).max() > 0
    learner.rest(2.0)
    np.testing.assert_array_equal(learner.fast, np.zeros(2))
    np.testing.assert_allclose(learner.slow, 0.9**2 * slow)


def test_variability_falls_exponentially_with_active_practice_toward_the_floor():
    start = PROFILES["novice"]
    learner = Learner(start, seed=0)
    config = learner.config
    learner.practice_s = 60.0 * config.variability_minutes  # one time constant
    excess = start.jerk_amp_m - config.jerk_floor_m
    assert learner.profile().jerk_amp_m == pytest.approx(config.jerk_floor_m + excess / math.e)
    learner.practice_s = 1e7
    assert learner.profile().wander_amp_m == pytest.approx(config.wander_floor_m)
    assert learner.profile().tremor_amp_m == start.tremor_amp_m  # physiology, by default
    drop = Learner(start, seed=0, config=LearnerConfig(tremor_drop=0.2))
    drop.practice_s = 1e7
    assert drop.profile().tremor_amp_m == pytest.approx(0.8 * start.tremor_amp_m)


def test_active_share_is_the_hands_unless_the_device_does_positive_work():
    trace, _ = _trial(PROFILES["right"])
    assert active_share(trace) == 1.0
    trace, _ = _trial(PROFILES["right"], guidance="damping")  # a damper only takes energy
    assert active_share(trace) == pytest.approx(1.0, abs=1e-3)
    # +-1 N of random force does most of the positive work on the stylus
    trace, _ = _trial(PROFILES["right"], guidance="random")
    assert 0.0 < active_share(trace) < 0.5


def test_unguided_practice_lowers_the_error_and_a_learner_is_its_seed():
    def course(seed):
        learner = Learner(PROFILES["novice"], seed=seed)
        errors = []
        for _ in range(8):
            trace, mass = _trial(learner.profile(), seed=learner.next_seed())
            errors.append(float(np.sqrt(np.mean(np.sum((trace.true - trace.target) ** 2, 1)))))
            learner.learn(trace, mass)
        return errors, learner.state()

    errors, state = course(0)
    assert np.mean(errors[-3:]) < 0.9 * np.mean(errors[:3])
    assert state["jerk_amp_mm"] < 1e3 * PROFILES["novice"].jerk_amp_m
    assert course(0) == (errors, state)
    assert course(1)[0] != errors


def test_a_cohort_learner_is_a_deterministic_draw_per_index():
    first, again = starting_hand("cohort:novice", 0, 7), starting_hand("cohort:novice", 0, 7)
    assert first == again
    assert starting_hand("cohort:novice", 1, 7) != first
    assert starting_hand("novice", 3, 7) == PROFILES["novice"]
