"""``skillsim/Course-v0``: learn a curriculum, a guidance gain per practice trial.

A thin Gymnasium adapter over :class:`skillsim.course.LearnerCourse`: ``reset`` draws a
learner and runs its unguided pre-tests, each ``step`` is one practice trial, and the episode
ends after the unguided post-tests, the retention test and the transfer test.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from skillsim.config import ConfigError, build
from skillsim.course import CourseConfig, LearnerCourse
from skillsim.guidance import ScaledGuidance
from skillsim.policy import GUIDANCE, policy_factory

#: the observation's figures of the last trial, in order, with their upper bounds
OBSERVED = {
    "tracking_rmse_mm": 100.0,
    "path_rmse_mm": 100.0,
    "tremor_energy": 100.0,
    "noise_energy": 100.0,
    "expert_prob": 1.0,
    "mean_force_n": 10.0,
}


class CourseEnv(gym.Env):
    """A learner's course; the agent sets the guidance gain of each practice trial.

    ============  =================================================================
    action        (1,) float32 in [0, 1]: the gain of ``policy`` (a built-in policy) for
                  the next practice trial (its forces, stiffness and damping scaled); it
                  must be finite and of shape (1,) (else ``ValueError``); outside [0, 1]
                  it is clipped
    observation   (8,) float32: the last trial's tracking RMSE (mm), path RMSE (mm),
                  tremor and noise energy (mm), SkillNet's P(expert), mean device
                  force (N); the fraction of practice done; the last gain
    reward        0 per practice trial; at the end, minus the retention test's tracking
                  RMSE in mm (what the learner kept; -100 if it had no samples)
    episode       ``sessions`` x ``trials`` steps, then terminated; a step after the end
                  is a ``RuntimeError`` until ``reset``
    info          ``row``: the last trial's row of ``trials.csv``; at the end ``tests``:
                  the post, retention and transfer rows
    ============  =================================================================

    Args:
        policy: the built-in policy whose gain the action sets (default the ``fixture``).
        config: the course (its ``policies``, ``learners`` and ``paired`` are not used), a
            :class:`CourseConfig` or its fields as a dict (what ``EnvSpec.to_json`` turns it
            into); the learner is drawn from the reset seed (a cohort draw by default).
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": []}

    def __init__(
        self, policy: str = "fixture", config: CourseConfig | Mapping[str, Any] | None = None
    ) -> None:
        if policy not in GUIDANCE or policy == "none":
            raise ConfigError(f"policy: expected a built-in guidance policy, got {policy!r}")
        if isinstance(config, Mapping):
            config = build(CourseConfig, config, "config")
        if config is not None and not isinstance(config, CourseConfig):
            raise ConfigError(f"config: expected a CourseConfig or a dict, got {config!r}")
        self.policy = policy
        self.config = config or CourseConfig()
        #: the course: one group, practising with ``policy``
        self.protocol = dataclasses.replace(self.config, policies=(policy,)).protocol()
        self.action_space = spaces.Box(0.0, 1.0, shape=(1,), dtype=np.float32)
        high = np.array([*OBSERVED.values(), 1.0, 1.0], dtype=np.float32)
        self.observation_space = spaces.Box(np.zeros_like(high), high, dtype=np.float32)
        self.course: LearnerCourse | None = None
        self.gain = 0.0

    def _observe(self, row: dict[str, Any]) -> np.ndarray:
        figures = [0.0 if row[key] is None else row[key] for key in OBSERVED]
        done = self.course.practiced / self.config.practice_trials
        values = np.array([*figures, done, self.gain], dtype=np.float32)
        return np.clip(values, self.observation_space.low, self.observation_space.high)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        learner = int(self.np_random.integers(2**31))
        guidance = ScaledGuidance(policy_factory(self.policy)(self.config.guidance), gain=0.0)
        group = self.protocol.groups[0]
        self.course = LearnerCourse(self.protocol, group, learner, guidance)
        self._guidance = guidance
        self._protocol = self.course.protocol_steps()
        self._next = 0  # the protocol's next trial
        self.gain = 0.0
        row = self._trial()  # the pre-tests
        self._trial()
        return self._observe(row), {"row": row}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if self.course is None:
            raise RuntimeError("call reset() before step()")
        if self._next >= len(self._protocol):
            raise RuntimeError("the course has ended: call reset() to start another")
        action = np.asarray(action, dtype=float)
        if action.shape != self.action_space.shape or not np.isfinite(action).all():
            raise ValueError(f"action: expected (1,) finite numbers (a gain), got {action!r}")
        self.gain = float(np.clip(action[0], 0.0, 1.0))
        self._guidance.gain = self.gain
        row = self._trial()
        info: dict[str, Any] = {"row": row}
        if self.course.practiced < self.config.practice_trials:
            return self._observe(row), 0.0, False, False, info
        tests = [self._trial() for _ in self._protocol[self._next :]]
        retention = next(r for r in tests if r["block"] == "retention")
        info["tests"] = tests
        error = retention["tracking_rmse_mm"]  # None only if the trial diverged at once
        reward = -(OBSERVED["tracking_rmse_mm"] if error is None else float(error))
        return self._observe(row), reward, True, False, info

    def _trial(self) -> dict[str, Any]:
        """Run the protocol's next trial; its row."""
        step = self._protocol[self._next]
        self._next += 1
        return self.course.trial(step)
