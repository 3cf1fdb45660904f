"""Batched lock-step trials: each trial of a batch is the trial run alone, bit for bit."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from skillsim.batch import BatchInterrupted, BatchSession
from skillsim.device import SimConfig
from skillsim.guidance import SkillGuidance
from skillsim.policy import ForceCommand, GuidanceConfig, GuidancePolicy
from skillsim.session import Session, SimulationDiverged, trial_config
from skillsim.trace import Trace


def assert_same_trace(batched: Trace, alone: Trace) -> None:
    """The two traces record the same samples, bit for bit: every array of the trace."""
    assert len(batched.time) == len(alone.time)
    for field in dataclasses.fields(Trace):
        value = getattr(alone, field.name)
        if isinstance(value, np.ndarray):
            np.testing.assert_array_equal(getattr(batched, field.name), value, err_msg=field.name)
    assert batched.peak_force_n == alone.peak_force_n


def test_a_batch_gives_each_trial_its_trace_alone():
    """Every kind of policy (transfers batched, servo-rate laws, impedance, held forces, a
    scaled wrapper), two hands, two scenarios and a seed each: 21 s, so that ``paper`` (which
    waits for a 20 s window) guides for the last second."""
    cases = [
        ("squiggly", "left", "skill"),
        ("squiggly", "right", "skill"),
        ("circle", "left", "paper"),
        ("squiggly", "left", "paper"),
        ("squiggly", "right", "damping"),
        ("circle", "left", "canceller"),
        ("squiggly", "right", "canceller"),
        ("squiggly", "left", "fixture"),
        ("squiggly", "right", "random"),
        ("circle", "right", "none"),
        ("squiggly", "left", "fading:skill"),
    ]
    configs = [
        trial_config(task, hand, guidance=policy, seed=seed, duration_s=21.0)
        for seed, (task, hand, policy) in enumerate(cases)
    ]
    outcomes = BatchSession(configs).run()
    for config, outcome in zip(configs, outcomes, strict=True):
        assert_same_trace(outcome, Session(config).run())


class FailsAt(GuidancePolicy):
    """A held force of 0.1 N that turns non-finite at sample ``index``."""

    name = "fails"

    def __init__(self, index: int) -> None:
        self.index = index

    def command(self, observation):
        value = np.nan if observation.index == self.index else 0.1
        return ForceCommand(np.full(3, value))


def test_a_trial_that_diverges_stops_alone():
    configs = [trial_config("squiggly", "left", seed=s, duration_s=3.0) for s in range(3)]
    policies = [None, FailsAt(40), None]
    outcomes = BatchSession(configs, policies).run()
    assert isinstance(outcomes[1], SimulationDiverged)
    with pytest.raises(SimulationDiverged) as alone:
        Session(configs[1], FailsAt(40)).run()
    assert str(outcomes[1]) == str(alone.value)
    assert_same_trace(outcomes[1].trace, alone.value.trace)
    for k in (0, 2):
        assert_same_trace(outcomes[k], Session(configs[k]).run())


def test_an_interrupted_batch_keeps_every_trials_samples():
    configs = [trial_config("squiggly", hand, duration_s=3.0) for hand in ("left", "right")]

    def interrupt(done, total):
        raise KeyboardInterrupt

    with pytest.raises(BatchInterrupted) as stopped:
        BatchSession(configs).run(progress=interrupt)
    for config, outcome in zip(configs, stopped.value.outcomes, strict=True):
        assert len(outcome.time) == 30
        np.testing.assert_array_equal(outcome.measured, Session(config).run().measured[:30])


def test_the_trials_of_a_batch_share_a_time_base():
    short = trial_config("squiggly", "left", duration_s=3.0)
    with pytest.raises(ValueError, match="number of samples"):
        BatchSession([short, trial_config("squiggly", "left", duration_s=4.0)])
    slow = trial_config("squiggly", "left", duration_s=3.0, sim=SimConfig(sim_dt=1 / 660))
    with pytest.raises(ValueError, match="time base"):
        BatchSession([short, slow])


def test_a_subclass_with_its_own_servo_law_is_not_batched_as_its_parent():
    class Softer(SkillGuidance):
        def servo_force(self, encoder, velocity, t):
            return tuple(0.5 * f for f in super().servo_force(encoder, velocity, t))

    assert Softer.servo_batch([Softer(GuidanceConfig())]) is None
    config = trial_config("squiggly", "left", guidance="skill", duration_s=3.0)
    (batched,) = BatchSession([config], [Softer(GuidanceConfig())]).run()
    assert_same_trace(batched, Session(config, Softer(GuidanceConfig())).run())
