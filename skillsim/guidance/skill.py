"""Skill execution (paper Sec. II-C, Eq. 6-7): guidance policies built on the skill transfer.

``paper`` (exact). On every sample with a full window: the last 600 encoder samples N are
transferred into C (``config.paper``); the next reference is Ĉ[t+1] = 2 C[t] - C[t-1]
(Eq. 6) or the median of the last ``median_k`` points of C; eps = SkillNet's novice
probability of N; the servo applies F = eps K (Ĉ[t+1] - x_enc) (Eq. 7) at every physics step
against the current encoder reading, the reference held for the sample period.
Stability: with C ≈ N, F ≈ eps K (N[t] - N[t-1]) ≈ eps K dt v pushes the hand along its own
motion, a negative damping of eps K dt (dt = sample period): against the hand's damping B_h
it is unstable once eps K > B_h / dt (the session's growing-energy guard stops such runs).

``skill`` (the product's). The same structure (SkillNet transfer -> reference -> variable
impedance scaled by eps), made stable and useful without knowing the target path:

* C comes from the product transfer (``config.skill``): N smoothed by the minimum-jerk prior
  within the deviation bound, until SkillNet rates it expert and its tremor is at the
  mentor's level. It is recomputed every ``update_every`` samples; while fewer than 600
  samples exist (from ``min_history_s`` on) the window is the motion so far mirrored back in
  time (a constant pad would look perfectly steady and give eps ≈ 0).
* The voluntary velocity v_vol is the encoder velocity low-passed (one pole) at
  ``voluntary_cutoff_hz`` at the servo rate. The reference starts at C[t] at each transfer and
  moves with v_vol between transfers: r' = v_vol.
* F = eps [K_s (r - x_enc) + B (v_vol - v_enc)]: the damper acts on the motion above the
  voluntary band (tremor, jitter), not on the voluntary motion; K_s =
  ``skill_stiffness_n_m`` pulls toward the enhanced path.
* K_s = 0 by default: in 8-12 Hz the hand and stylus are mass-dominated (K_h - w^2 M < 0),
  so a stiffness lowers the impedance the tremor force meets. The transfer then sets eps
  (SkillNet on N) and the recorded reference C, not the force's direction.

How the gains were chosen and what each setting measured: ``docs/guidance.md``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from skillsim import kernels, mentors, metrics
from skillsim.guidance.inputs import load_skillnet
from skillsim.policy import (
    ForceCommand,
    GuidanceConfig,
    GuidancePolicy,
    GuidanceStatus,
    ImpedanceCommand,
    Observation,
    ServoBatch,
    ServoCommand,
)
from skillsim.skillnet.model import SkillNet
from skillsim.transfer import TransferConfig, make_transfer

if TYPE_CHECKING:
    from skillsim.session import Session


def extrapolate(enhanced: np.ndarray) -> np.ndarray:
    """Eq. 6: Ĉ[t+1] = 2 C[t] - C[t-1] of ``enhanced`` (T, 3); (3,)."""
    return 2.0 * enhanced[-1] - enhanced[-2]


def median_of_last(enhanced: np.ndarray, k: int) -> np.ndarray:
    """The per-axis median of the last ``k`` points of ``enhanced`` (T, 3); (3,)."""
    return np.median(enhanced[-k:], axis=0)


def predict(enhanced: np.ndarray, config: GuidanceConfig) -> np.ndarray:
    """The next reference point Ĉ[t+1] (3,) from C (T, 3) with ``config.predictor``."""
    if config.predictor == "median":
        return median_of_last(enhanced, config.median_k)
    return extrapolate(enhanced)


class _TransferPolicy(GuidancePolicy):
    """Shared set-up of the policies that run a skill transfer: the transfer config and the
    spring are the fields ``transfer_field`` and ``stiffness_field`` of the GuidanceConfig.
    ``model`` (SkillNet) and ``mentor`` (600, 3) m default to ``config.weights`` and
    ``config.mentor``."""

    transfer_field = "paper"
    stiffness_field = "stiffness_n_m"

    def __init__(
        self,
        config: GuidanceConfig,
        model: SkillNet | None = None,
        mentor: np.ndarray | None = None,
    ) -> None:
        self.config = config
        self.model = model if model is not None else load_skillnet(config.weights or None)
        window = self.model.config.window
        mentor = mentor if mentor is not None else mentors.load(config.mentor, window)
        transfer: TransferConfig = getattr(config, self.transfer_field)
        self.transfer = make_transfer(self.model, mentor, transfer)
        self.window = window
        self.stiffness = np.asarray(getattr(config, self.stiffness_field), dtype=float)

    #: the transfer of the window the next command needs, computed by a batch
    #: (``skillsim.batch``) together with other trials' (None: the command computes it)
    supplied: tuple[np.ndarray, float] | None = None

    def transfers(self, observation: Observation) -> bool:
        """Whether :meth:`command` transfers a window at ``observation``."""
        raise NotImplementedError

    def transfer_window(self, observation: Observation) -> np.ndarray | None:
        """The window (T, 3) m that :meth:`command` will transfer at ``observation``, None if
        it transfers none (a batch computes the transfers of many trials at once and
        :meth:`supply` gives each its own)."""
        return self._window(observation.encoder_history) if self.transfers(observation) else None

    def supply(self, guided: tuple[np.ndarray, float]) -> None:
        """Hand over ``transfer.guide`` of :meth:`transfer_window`, computed elsewhere."""
        self.supplied = guided

    def _window(self, history: np.ndarray) -> np.ndarray:
        """The newest window (T, 3) of ``history``; shorter histories mirrored back in time."""
        recent = history[-self.window :]
        if len(recent) < self.window:
            recent = np.pad(recent, ((self.window - len(recent), 0), (0, 0)), mode="symmetric")
        return recent

    def _enhance(self, history: np.ndarray) -> tuple[np.ndarray, float, float]:
        """C (T, 3), eps and the max deviation (m) for the newest window of ``history``."""
        recent = self._window(history)
        guided, self.supplied = self.supplied, None
        enhanced, expert_before = guided if guided is not None else self.transfer.guide(recent)
        deviation, _ = metrics.deviation(enhanced, recent)
        return enhanced, 1.0 - expert_before, deviation


class PaperGuidance(_TransferPolicy):
    """Eq. 6-7 with the paper's transfer; see the module docstring."""

    name = "paper"

    def transfers(self, observation: Observation) -> bool:
        return len(observation.encoder_history) >= self.window

    def command(self, observation: Observation) -> ServoCommand:
        if not self.transfers(observation):
            return ForceCommand(np.zeros(3))
        enhanced, eps, deviation = self._enhance(observation.encoder_history)
        reference = predict(enhanced, self.config)
        self.status = GuidanceStatus(reference, enhanced[-1], eps, deviation)
        return ImpedanceCommand(
            reference=reference, stiffness=eps * self.stiffness, damping=np.zeros(3)
        )


class SkillGuidance(_TransferPolicy):
    """The product's stable variable impedance; see the module docstring."""

    name = "skill"
    servo_rate = True
    transfer_field = "skill"
    stiffness_field = "skill_stiffness_n_m"

    def reset(self, session: Session) -> None:
        super().reset(session)
        self.damping = self.config.damping_ns_m
        self.has_spring = bool(self.stiffness.any())
        self.sample_dt = session.config.sim.sample_dt
        self.sim_dt = session.config.sim.sim_dt
        self.min_samples = max(3, round(self.config.min_history_s / self.sample_dt))
        self.tank = self.config.energy_tank_j
        self.active = False
        self.novice_prob = 0.0
        # the servo state on Python floats (the 1 kHz path): reference r and v_vol, (3,)
        self.reference = [0.0, 0.0, 0.0]
        self.voluntary = [0.0, 0.0, 0.0]
        self.voluntary_alpha = float(
            1.0 - np.exp(-2 * np.pi * self.config.voluntary_cutoff_hz * self.sim_dt)
        )

    def transfers(self, observation: Observation) -> bool:
        if len(observation.encoder_history) < self.min_samples:
            return False
        due = (observation.index - self.min_samples + 1) % self.config.update_every == 0
        return due or not self.active

    def command(self, observation: Observation) -> ServoCommand:
        history = observation.encoder_history
        if len(history) < self.min_samples:
            return ForceCommand(np.zeros(3))
        if self.transfers(observation):
            enhanced, self.novice_prob, deviation = self._enhance(history)
            self.reference = enhanced[-1].tolist()
            self.active = True
            point = enhanced[-1]
        else:
            deviation = self.status.deviation_m
            point = self.status.enhanced
        self.status = GuidanceStatus(np.array(self.reference), point, self.novice_prob, deviation)
        return ForceCommand(np.zeros(3))

    scalar_servo = True

    def servo_force(self, encoder: tuple, velocity: tuple, t: float) -> tuple:
        if not self.active:
            return (0.0, 0.0, 0.0)
        alpha, dt, damping = self.voluntary_alpha, self.sim_dt, self.damping
        voluntary = [u + alpha * (v - u) for u, v in zip(self.voluntary, velocity, strict=True)]
        self.voluntary = voluntary
        self.reference = [r + u * dt for r, u in zip(self.reference, voluntary, strict=True)]
        force = [damping * (u - v) for u, v in zip(voluntary, velocity, strict=True)]
        if self.has_spring:  # K_s = 0 by default: no spring term on the 1 kHz path
            force = [
                f + k * (r - x)
                for f, k, r, x in zip(force, self.stiffness, self.reference, encoder, strict=True)
            ]
        return self._passive([self.novice_prob * f for f in force], velocity)

    def servo_kernel(self) -> tuple[int, np.ndarray] | None:
        if type(self).servo_force is not SkillGuidance.servo_force:
            return None  # a subclass with its own law runs it in Python
        state = [
            float(self.active),
            *self.voluntary,
            *self.reference,
            self.tank,
            self.novice_prob,
            self.voluntary_alpha,
            self.damping,
            *np.broadcast_to(self.stiffness, 3).tolist(),
            float(self.has_spring),
            self.config.energy_tank_j,
        ]
        return kernels.SERVO_SKILL, np.array(state, dtype=float)

    def take_servo_kernel(self, state: np.ndarray) -> None:
        values = state.tolist()
        if values[0]:  # an inactive law keeps its state
            self.voluntary, self.reference, self.tank = values[1:4], values[4:7], values[7]

    @classmethod
    def servo_batch(cls, policies: list[GuidancePolicy]) -> ServoBatch | None:
        # a subclass with its own law has no batch of it
        return _SkillServoBatch(policies) if cls.servo_force is SkillGuidance.servo_force else None

    def _passive(self, force: list[float], velocity: tuple) -> tuple:
        """``force`` (3 floats, N) limited by the energy tank; updates the tank."""
        fx, fy, fz = force
        vx, vy, vz = velocity
        power = fx * vx + fy * vy + fz * vz
        if power * self.sim_dt > self.tank:
            speed2 = vx * vx + vy * vy + vz * vz
            allowed = self.tank / self.sim_dt
            if speed2 > 1e-300:  # power > 0 means speed2 > 0 unless it underflowed
                cut = (power - allowed) / speed2
                fx, fy, fz = fx - cut * vx, fy - cut * vy, fz - cut * vz
                power = allowed
        self.tank = min(self.config.energy_tank_j, max(0.0, self.tank - power * self.sim_dt))
        return fx, fy, fz


class _SkillServoBatch(ServoBatch):
    """:meth:`SkillGuidance.servo_force` of G policies on (G, 3) arrays, row by row the same
    arithmetic (inactive rows give zero and keep their state)."""

    reads_time = False

    def __init__(self, policies: list[SkillGuidance]) -> None:
        self.policies = policies
        column = lambda name: np.array([getattr(p, name) for p in policies], dtype=float)  # noqa: E731
        self.active = np.array([p.active for p in policies])[:, None]
        self.every_active = bool(self.active.all())
        self.voluntary, self.reference = column("voluntary"), column("reference")
        self.stiffness, self.tank = column("stiffness"), column("tank")
        self.spring = np.array([p.has_spring for p in policies])[:, None]
        self.any_spring = bool(self.spring.any())
        self.alpha, self.damping = column("voluntary_alpha")[:, None], column("damping")[:, None]
        self.novice = column("novice_prob")[:, None]
        self.capacity = np.array([p.config.energy_tank_j for p in policies])
        self.dt = policies[0].sim_dt

    def _where(self, new: np.ndarray, old: np.ndarray | float) -> np.ndarray:
        """``new`` in the active rows, ``old`` in the others (``new`` itself when all are
        active, as they are once every trial has had its first transfer)."""
        if self.every_active:
            return new
        active = self.active if np.ndim(new) == 2 else self.active[:, 0]
        return np.where(active, new, old)

    def force(self, encoder: np.ndarray, velocity: np.ndarray, t: np.ndarray) -> np.ndarray:
        dt = self.dt
        voluntary = self.voluntary + self.alpha * (velocity - self.voluntary)
        self.voluntary = self._where(voluntary, self.voluntary)
        self.reference = self._where(self.reference + self.voluntary * dt, self.reference)
        force = self.damping * (self.voluntary - velocity)
        if self.any_spring:
            sprung = force + self.stiffness * (self.reference - encoder)
            force = np.where(self.spring, sprung, force)
        force = self.novice * force
        power = np.add.reduce(force * velocity, axis=1)
        speed2 = np.add.reduce(velocity * velocity, axis=1)
        allowed = self.tank / dt
        shrink = (power * dt > self.tank) & (speed2 > 1e-300) & self.active[:, 0]
        if shrink.any():
            excess = np.where(shrink, (power - allowed) / np.where(shrink, speed2, 1.0), 0.0)
            force = np.where(shrink[:, None], force - excess[:, None] * velocity, force)
            power = np.where(shrink, allowed, power)
        drained = np.minimum(self.capacity, np.maximum(0.0, self.tank - power * dt))
        self.tank = self._where(drained, self.tank)
        return self._where(force, 0.0)

    def close(self) -> None:
        for k, policy in enumerate(self.policies):
            if self.active[k, 0]:
                policy.voluntary = self.voluntary[k].tolist()
                policy.reference = self.reference[k].tolist()
                policy.tank = float(self.tank[k])
