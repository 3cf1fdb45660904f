"""The training policies, whose gain changes between the practice trials of a course:
``fading``, ``assist-as-needed`` (both wrap another policy, the ``fixture`` by default) and
``error-augmentation``."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from skillsim.guidance.baselines import TimedSpring
from skillsim.policy import (
    ForceCommand,
    GuidanceConfig,
    GuidancePolicy,
    ImpedanceCommand,
    Observation,
    PracticeTrial,
    ServoCommand,
)

if TYPE_CHECKING:
    from skillsim.session import Session


def scaled(command: ServoCommand, gain: float) -> ServoCommand:
    """``command`` with its forces, stiffness and damping scaled by ``gain``."""
    if gain == 0.0:
        return ForceCommand(np.zeros(3))
    if isinstance(command, ForceCommand):
        return ForceCommand(gain * command.force)
    force = None if command.force is None else gain * command.force
    return ImpedanceCommand(
        command.reference, gain * command.stiffness, gain * command.damping, force
    )


class ScaledGuidance(GuidancePolicy):
    """Another policy's output scaled by ``gain`` in [0, 1]: what a training policy changes
    between trials, and what ``skillsim/Course-v0``'s action sets. Its name is
    ``PREFIX:inner`` (``prefix``: the training policy's name)."""

    prefix = "scaled"

    def __init__(
        self, inner: GuidancePolicy, config: GuidanceConfig | None = None, *, gain: float = 1.0
    ) -> None:
        self.inner = inner
        self.config = config or GuidanceConfig()
        self.gain = gain
        self.servo_rate, self.scalar_servo = inner.servo_rate, inner.scalar_servo
        self.name = f"{self.prefix}:{inner.name}"

    def reset(self, session: Session) -> None:
        super().reset(session)
        self.inner.reset(session)

    def begin_trial(self, trial: PracticeTrial) -> None:
        self.inner.begin_trial(trial)  # a wrapped policy that adapts keeps adapting

    def transfer_window(self, observation: Observation) -> np.ndarray | None:
        return self.inner.transfer_window(observation)

    def supply(self, guided: tuple[np.ndarray, float]) -> None:
        self.inner.supply(guided)

    @property
    def transfer(self):
        """The wrapped policy's skill transfer (None if it runs none)."""
        return getattr(self.inner, "transfer", None)

    def command(self, observation: Observation) -> ServoCommand:
        command = self.inner.command(observation)
        self.status = self.inner.status
        return scaled(command, self.gain)

    def servo_force(self, encoder, velocity, t: float):
        force = self.inner.servo_force(encoder, velocity, t)
        if self.gain == 1.0:  # 1 kHz: no product at 1
            return force
        return tuple(self.gain * f for f in force) if self.scalar_servo else self.gain * force


class FadingGuidance(ScaledGuidance):
    """``fading:POLICY``: POLICY whose gain falls over the practice trials of a course, on the
    ``fading_schedule`` (linear: 1 - k / n at trial k of n; exponential:
    exp(-k / (``fading_time_constant`` n))). Plain ``fading`` fades the ``fixture``. A single
    run is its first trial (gain 1)."""

    prefix = "fading"

    def begin_trial(self, trial: PracticeTrial) -> None:
        super().begin_trial(trial)
        fraction = trial.index / trial.total
        if self.config.fading_schedule == "linear":
            self.gain = 1.0 - fraction
        else:
            self.gain = math.exp(-fraction / self.config.fading_time_constant)


class AssistAsNeeded(ScaledGuidance):
    """``assist-as-needed:POLICY`` (Emken, Benitez & Reinkensmeyer 2007): POLICY whose gain
    for the next practice trial follows the last trial's tracking error,
    gain <- f gain + g max(0, e - d) in [0, 1] (``aan_forgetting``, ``aan_gain_per_mm``,
    ``aan_deadband_mm``; f and g derived from the learner where unset, see
    :class:`~skillsim.policy.GuidanceConfig`), from 1. Plain ``assist-as-needed`` assists
    with the ``fixture``."""

    prefix = "assist-as-needed"
    #: the robot's forgetting factor without a learner's rate (Emken et al.'s condition
    #: f_R < f_H holds for any human retention above it; an assumption)
    DEFAULT_FORGETTING = 0.5
    #: the first practice trial's tracking error, mm (what g is normalised to)
    first_error_mm: float | None = None

    def begin_trial(self, trial: PracticeTrial) -> None:
        super().begin_trial(trial)
        error = None if trial.last is None else trial.last["tracking_rmse_mm"]
        if trial.index == 0 or error is None:
            self.gain, self.first_error_mm = 1.0, None
            return
        if self.first_error_mm is None:  # the first practice trial's, guided at gain 1
            self.first_error_mm = error
        c = self.config
        forgetting = c.aan_forgetting
        if forgetting is None:
            forgetting = self.DEFAULT_FORGETTING if trial.retention is None else trial.retention
        per_mm = c.aan_gain_per_mm
        if per_mm is None:
            per_mm = (1.0 - forgetting) / max(self.first_error_mm - c.aan_deadband_mm, 0.05)
        excess = max(0.0, error - c.aan_deadband_mm)
        self.gain = min(1.0, max(0.0, forgetting * self.gain + per_mm * excess))


class ErrorAugmentation(TimedSpring):
    """``error-augmentation``: a force away from the moving target point p(t), evaluated at
    every physics step, F = (1 - 1/G) K_arm (x_enc - p(t)), so that on an arm of stiffness
    K_arm the error from the target is G times larger (``augmentation_gain``, default 2, as
    Patton et al. 2013 amplified errors; ``arm_stiffness_n_m``, van Beek et al. 2015), along
    the path (timing, as Milot et al. 2010 amplified timing errors) and across it; at most
    ``augmentation_max_force_n``. It is the mirror of ``trajectory`` guidance. The net
    stiffness K_arm / G stays positive, so the hand remains stable."""

    name = "error-augmentation"

    def __init__(self, config: GuidanceConfig) -> None:
        self.config = config
        self.stiffness = -(1.0 - 1.0 / config.augmentation_gain) * config.arm_stiffness_n_m
        self.damping = 0.0
        self.limit = config.augmentation_max_force_n

    def servo_force(self, encoder: tuple, velocity: tuple, t: float) -> tuple:
        fx, fy, fz = super().servo_force(encoder, velocity, t)
        size = math.sqrt(fx * fx + fy * fy + fz * fz)
        if size <= self.limit:
            return fx, fy, fz
        scale = self.limit / size
        return fx * scale, fy * scale, fz * scale
