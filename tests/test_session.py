"""The haptic loop: determinism, left vs right, servo commands, limits, divergence guard."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from skillsim import kinematics
from skillsim.policy import ForceCommand, GuidancePolicy, ImpedanceCommand
from skillsim.session import Session, SimulationDiverged
from skillsim.trace import summary
from skillsim.trainee import PROFILES, HandProfile
from tests.conftest import MAX_FORCE_N, session_config

TRACE_ARRAYS = (
    "time",
    "target",
    "measured",
    "true",
    "intent",
    "hand_force",
    "device_force",
    "joint_angles",
)


def test_trace_has_one_row_per_sample():
    trace = Session(session_config(duration=2.0)).run()
    assert trace.time.shape == (60,)
    for name in TRACE_ARRAYS[1:]:
        assert getattr(trace, name).shape == (60, 3), name
    np.testing.assert_allclose(np.diff(trace.time), 1 / 30)


def test_same_seed_same_trace_and_another_seed_another():
    first = Session(session_config(seed=7, duration=3.0)).run()
    again = Session(session_config(seed=7, duration=3.0)).run()
    other = Session(session_config(seed=8, duration=3.0)).run()
    for name in TRACE_ARRAYS:
        np.testing.assert_array_equal(getattr(first, name), getattr(again, name))
    assert not np.array_equal(first.measured, other.measured)


@pytest.mark.parametrize("seed", [0, 1])
def test_left_hand_shakes_more_and_tracks_worse_than_right(seed):
    right = summary(Session(session_config(hand="right", seed=seed, duration=None)).run())
    left = summary(Session(session_config(hand="left", seed=seed, duration=None)).run())
    # about 30 % more tremor at the tip (the non-dominant hand's), measured on the encoder
    assert left["tremor_energy"] / right["tremor_energy"] == pytest.approx(1.3, abs=0.15)
    assert left["tracking_rmse_mm"] > right["tracking_rmse_mm"]


def test_profiles_rank_expert_right_left_novice():
    figures = {
        hand: summary(Session(session_config(hand=hand, seed=2, duration=30.0)).run())
        for hand in ("expert", "right", "left", "novice")
    }
    for measure in ("tremor_energy", "tracking_rmse_mm"):
        values = [figures[h][measure] for h in ("expert", "right", "left", "novice")]
        assert values == sorted(values), measure


def test_true_position_and_joint_angles_describe_the_same_sample():
    trace = Session(session_config(duration=2.0)).run()
    np.testing.assert_allclose(kinematics.forward(trace.joint_angles), trace.true, atol=1e-9)


@pytest.mark.parametrize(
    "hand",
    [
        # corners of the allowed parameter space, each at its shortest allowed correction time
        dict(delay_s=0.5, stiffness_n_m=10.0, mass_kg=5.0, damping_ns_m=14.2),
        dict(delay_s=0.0, stiffness_n_m=2000.0, mass_kg=5.0, damping_ns_m=30.0),
        dict(delay_s=0.0, stiffness_n_m=2000.0, mass_kg=0.05, damping_ns_m=3.0),
        dict(delay_s=0.5, stiffness_n_m=135.0, mass_kg=0.55, damping_ns_m=6.5),
    ],
)
def test_every_allowed_hand_keeps_a_stable_feedback_loop(hand):
    profile = HandProfile(**hand, correction_time_s=5.0, feedforward_gain=1.5)
    profile = dataclasses.replace(profile, correction_time_s=profile.min_correction_time_s)
    config = dataclasses.replace(session_config(duration=30.0), hand=profile)
    assert summary(Session(config).run())["tracking_rmse_mm"] < 15.0


def test_profiles_differ_as_documented():
    right, left = PROFILES["right"], PROFILES["left"]
    assert left.tremor_amp_m == pytest.approx(1.3 * right.tremor_amp_m)
    assert left.tremor_hz == right.tremor_hz
    assert left.delay_s == pytest.approx(right.delay_s + 0.04)
    assert left.jerk_amp_m > right.jerk_amp_m and left.noise_amp_m > right.noise_amp_m


class Constant(GuidancePolicy):
    """Returns the same command at every sample."""

    def __init__(self, command) -> None:
        self._command = command

    def command(self, observation):
        return self._command


def test_impedance_command_is_evaluated_at_the_servo_rate():
    config = session_config(duration=4.0)
    anchor = config.scenario.target(np.zeros(1))[0]
    spring = ImpedanceCommand(anchor, np.full(3, 400.0), np.full(3, 5.0))
    held = Session(config, Constant(spring)).run()
    free = Session(config).run()
    distance = lambda tr: np.linalg.norm(tr.true - anchor, axis=1).mean()  # noqa: E731
    # the spring (400 N/m) outweighs the hand (135 N/m), though the trainee's visual correction
    # keeps winding up against it
    assert distance(held) < 0.6 * distance(free)
    # the recorded force is the spring's pull toward the anchor, at most the device limit
    pull = np.einsum("ij,ij->i", held.device_force[1:], anchor - held.true[1:])
    assert np.mean(pull > 0) > 0.9
    assert held.peak_force_n <= MAX_FORCE_N + 1e-9


def test_damping_command_opposes_the_measured_velocity():
    config = session_config(duration=6.0)
    viscous = ImpedanceCommand(np.zeros(3), np.zeros(3), np.full(3, 20.0))
    trace = Session(config, Constant(viscous)).run()
    velocity = np.gradient(trace.true, 1 / 30, axis=0)
    moving = np.linalg.norm(velocity, axis=1) > 0.01
    # F = -B v on the filtered encoder velocity: anti-parallel and about B |v|
    cosine = np.einsum("ij,ij->i", trace.device_force, velocity) / (
        np.linalg.norm(trace.device_force, axis=1) * np.linalg.norm(velocity, axis=1)
    )
    assert np.median(cosine[moving]) < -0.95
    ratio = (
        np.linalg.norm(trace.device_force, axis=1)[moving]
        / np.linalg.norm(velocity, axis=1)[moving]
    )
    assert np.median(ratio) == pytest.approx(20.0, rel=0.15)


def test_device_force_never_exceeds_the_limit_whatever_the_policy_asks():
    with pytest.raises(SimulationDiverged, match="growing energy") as caught:
        Session(session_config(duration=2.0), Constant(ForceCommand(np.array([0, 0, 1e4])))).run()
    trace = (
        caught.value.trace
    )  # the force limit held pushes the hand away: the energy guard stops it
    assert len(trace.time) > 1
    assert trace.peak_force_n == pytest.approx(MAX_FORCE_N)
    assert np.linalg.norm(trace.device_force, axis=1).max() <= MAX_FORCE_N + 1e-9


class CountingServo(GuidancePolicy):
    """A servo-rate law that counts its calls and adds nothing."""

    servo_rate = True

    def __init__(self) -> None:
        self.calls = 0

    def servo_force(self, encoder, velocity, t):
        self.calls += 1
        return np.zeros(3)


def test_servo_rate_law_runs_at_every_physics_step():
    policy = CountingServo()
    Session(session_config(duration=1.0), policy).run()
    assert policy.calls == 30 * 33


class NanAfter(GuidancePolicy):
    def command(self, observation):
        if observation.time >= 1.0:
            return ForceCommand(np.array([np.nan, 0.0, 0.0]))
        return ForceCommand(np.zeros(3))


def test_non_finite_command_stops_the_run_and_keeps_the_samples_so_far():
    with pytest.raises(SimulationDiverged, match=r"diverged at t = 1\.000 s") as err:
        Session(session_config(duration=3.0), NanAfter()).run()
    trace = err.value.trace
    assert len(trace.time) == 31
    assert np.isfinite(trace.measured).all()


def test_summary_reports_the_documented_keys():
    figures = summary(Session(session_config(duration=3.0)).run())
    assert set(figures) >= {
        "scenario", "hand", "guidance", "seed", "sim_seconds", "wall_seconds", "realtime_factor",
        "tracking_rmse_mm", "tremor_energy", "noise_energy", "apen", "mean_force_n", "peak_force_n",
    }  # fmt: skip
    assert figures["sim_seconds"] == pytest.approx(3.0)
    assert figures["mean_force_n"] == 0.0
