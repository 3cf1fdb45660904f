"""The learning trainee: what practice changes in a hand, trial by trial and between days.

A :class:`Learner` is a seed and a starting :class:`~skillsim.trainee.HandProfile`. Before
each trial it gives the profile the hand has now (:meth:`Learner.profile`); after it, it
learns from what it experienced in that trial (:meth:`Learner.learn`); between days it
forgets (:meth:`Learner.rest`). The hand model itself (``skillsim.trainee``) is unchanged:
learning moves a few of its fields.

**What learns.** The internal model of the dynamics the hand moves: the feedforward
(g_M M a + B_ff v) / K of the intended point, with g_M the fraction of the felt mass it
expects (``feedforward_gain``) and B_ff the damping it expects to overcome, N s/m
(``feedforward_damping_ns_m``). Both start where the profile puts them (B_ff = g_M B of the
hand's own damping). A viscous field the device applies during practice is felt damping, so
it is learned too, and its removal leaves an after-effect. The variability components
(``wander_amp_m``, 0.05-0.5 Hz drift; ``jerk_amp_m``, 1-4 Hz submovements) fall with
practice. Tremor, jitter and delay are physiology and stay fixed (``tremor_drop`` > 0 lets
tremor fall a little with practice, Mürbe et al. 2001).

**How it learns, trial by trial.** The error the learner experienced in trial i is the
regression of its tracking error (true tip - target, what it sees) on the feedforward basis,
x - target ≈ -(δg M a + δB v) / K over the trial's samples: e_i = (δg, δB), the part of the
felt dynamics its internal model missed (the visual delay's lag is in it too: the learner
learns to lead). Guidance changes that error (a spring that holds the tip on the path leaves
little of it; a viscous field adds to it), and so changes learning. The two-state model
(Smith, Ghazizadeh & Shadmehr 2006) integrates it: x_f <- A_f x_f + B_f e_i,
x_s <- A_s x_s + B_s e_i, and the internal model is the start plus x_f + x_s (clipped to the
profile's ranges). Retention factors A < 1 let the model fall back toward its start when the
errors are small: a learner slacks when the device does the tracking (Emken et al. 2007).
Variability falls exponentially with active practice (Heathcote, Brown & Mewhort 2000):
excess = exp(-P / P_0) of its start above a floor, P the accumulated practice time weighted
by the learner's active share of the trial's positive mechanical work (hand / (hand +
device)), so practice in which the device does the work counts less.

**Between days** the fast state is lost and the slow state keeps ``day_retention`` per day;
practiced variability is kept.

Parameters (all in :class:`LearnerConfig`; fixed before the study in ``docs/course``):

==================  =========================  ======================================
parameter           default                    source
==================  =========================  ======================================
A_f, B_f, A_s, B_s  0.59, 0.21, 0.992, 0.02    Smith, Ghazizadeh & Shadmehr 2006
                                               (PLoS Biol; values from the Smith lab's
                                               code); ``joiner-smith-2008``: 0.85,
                                               0.11, 0.998, 0.021 (Joiner & Smith 2008)
update unit         one trial (20 s)           assumption (the model's trials were
                                               single reaches)
error basis         (M a / K, v / K)           the trainee's own feedforward
day_retention       0.9 of x_s per day         assumption (no sourced value found)
P_0                 10 min of active practice  assumption (Heathcote 2000 gives the
                                               form, not a rate for this task)
variability floor   the ``expert`` profile's   assumption (skillsim's expert profile)
                    wander 0.3 mm, jerk 0.15 mm
active share        positive work, hand /      assumption
                    (hand + device)
tremor_drop         0 (option: up to 0.5)      Mürbe et al. 2001 (lower with
                                               experience; no rate given)
==================  =========================  ======================================
"""

from __future__ import annotations

import dataclasses
import math
import typing
from typing import Any

import numpy as np

from skillsim import cohort
from skillsim.config import bounded, check_bounds
from skillsim.trace import Trace
from skillsim.trainee import PROFILES, HandProfile

#: (A_f, B_f, A_s, B_s) of the two-state model, per published fit
TWO_STATE: dict[str, tuple[float, float, float, float]] = {
    "smith-2006": (0.59, 0.21, 0.992, 0.02),
    "joiner-smith-2008": (0.85, 0.11, 0.998, 0.021),
}

#: bounds of the internal model (mass gain, damping N s/m): the declared ranges of the
#: profile's fields it sets
MODEL_LOW, MODEL_HIGH = np.array(
    [
        HandProfile.__dataclass_fields__[name].metadata["bounds"][:2]
        for name in ("feedforward_gain", "feedforward_damping_ns_m")
    ]
).T


@dataclasses.dataclass(frozen=True)
class LearnerConfig:
    """How a learner learns (see the module docstring for the sources)."""

    #: the two-state model's parameter set, a key of ``TWO_STATE``
    two_state: typing.Literal["smith-2006", "joiner-smith-2008"] = "smith-2006"
    #: fraction of the slow state kept per day without practice (assumption)
    day_retention: float = bounded(0.9, 0.0, 1.0)
    #: active practice that cuts the excess variability by a factor e (assumption)
    variability_minutes: float = bounded(10.0, 0.1, 1e4, "min")
    #: the variability a long practice tends to (assumption: the expert profile's)
    wander_floor_m: float = bounded(PROFILES["expert"].wander_amp_m, 0.0, 0.01, "m")
    jerk_floor_m: float = bounded(PROFILES["expert"].jerk_amp_m, 0.0, 0.01, "m")
    #: fraction of the tremor amplitude that long practice removes (0: tremor is fixed)
    tremor_drop: float = bounded(0.0, 0.0, 0.5)

    def __post_init__(self) -> None:
        check_bounds(self)


def experienced_error(trace: Trace, apparent_mass: np.ndarray, stiffness: float) -> np.ndarray:
    """The internal-model error (δg, δB) the learner experienced in ``trace``: the least-squares
    fit of its tracking error (true tip - target, (N, 3) m) to -(δg M a + δB v) / K, with the
    target's velocity v and acceleration a, the felt mass ``apparent_mass`` (3, 3) kg and the
    hand's stiffness K N/m. Zero for a trace too short to fit."""
    if len(trace.time) < 3:
        return np.zeros(2)
    dt = trace.config.sim.sample_dt
    velocity = np.gradient(trace.target, dt, axis=0)
    acceleration = np.gradient(velocity, dt, axis=0)
    basis = (
        -np.stack([(acceleration @ apparent_mass.T).ravel(), velocity.ravel()], axis=1) / stiffness
    )
    error = (trace.true - trace.target).ravel()
    coefficients, *_ = np.linalg.lstsq(basis, error, rcond=None)
    return coefficients


def active_share(trace: Trace) -> float:
    """The hand's share of the positive mechanical work on the stylus in ``trace``,
    hand / (hand + device), in [0, 1] (1 without guidance)."""
    if len(trace.time) < 2:
        return 1.0
    dt = trace.config.sim.sample_dt
    velocity = np.gradient(trace.true, dt, axis=0)
    hand = float(np.sum(np.maximum(np.sum(trace.hand_force * velocity, axis=1), 0.0)) * dt)
    device = float(np.sum(np.maximum(trace.device_energy, 0.0)))
    return hand / (hand + device) if hand + device > 0 else 1.0


class Learner:
    """A trainee whose hand changes with practice: ``seed`` seeds every trial it does (the
    same seed, the same course), ``start`` is its hand before any practice."""

    def __init__(self, start: HandProfile, seed: int, config: LearnerConfig | None = None):
        self.start = start
        self.seed = seed
        self.config = config or LearnerConfig()
        self.a_fast, self.b_fast, self.a_slow, self.b_slow = TWO_STATE[self.config.two_state]
        damping = start.feedforward_damping_ns_m
        if damping is None:
            damping = start.feedforward_gain * start.damping_ns_m
        #: the internal model before practice: (mass gain, damping N s/m)
        self.model_start = np.array([start.feedforward_gain, damping])
        self.fast = np.zeros(2)
        self.slow = np.zeros(2)
        #: accumulated active practice, s
        self.practice_s = 0.0
        #: trials done so far (each draws its own seed)
        self.trials = 0

    @property
    def internal_model(self) -> np.ndarray:
        """(mass gain, damping N s/m) the hand's feedforward uses now."""
        return np.clip(self.model_start + self.fast + self.slow, MODEL_LOW, MODEL_HIGH)

    @property
    def variability(self) -> float:
        """The fraction of the start's excess variability (above the floor) left, in (0, 1]."""
        return math.exp(-self.practice_s / (60.0 * self.config.variability_minutes))

    def profile(self) -> HandProfile:
        """The hand as it is now, for the next trial."""
        config, left = self.config, self.variability

        def toward(start: float, floor: float) -> float:
            return min(start, floor) + left * max(0.0, start - floor)

        mass_gain, damping = self.internal_model
        tremor = self.start.tremor_amp_m * (1.0 - config.tremor_drop * (1.0 - left))
        return dataclasses.replace(
            self.start,
            feedforward_gain=float(mass_gain),
            feedforward_damping_ns_m=float(damping),
            wander_amp_m=toward(self.start.wander_amp_m, config.wander_floor_m),
            jerk_amp_m=toward(self.start.jerk_amp_m, config.jerk_floor_m),
            tremor_amp_m=tremor,
        )

    def next_seed(self) -> int:
        """The seed of the next trial: a pure function of the learner's seed and the count."""
        return int(np.random.SeedSequence([self.seed, self.trials]).generate_state(1)[0])

    def learn(self, trace: Trace, apparent_mass: np.ndarray) -> dict[str, float]:
        """Update from one trial the learner did (``trace``, with the felt mass
        ``apparent_mass`` (3, 3) kg); returns what it experienced: the error (δg, δB) and its
        active share."""
        error = experienced_error(trace, apparent_mass, trace.config.hand.stiffness_n_m)
        share = active_share(trace)
        self.fast = self.a_fast * self.fast + self.b_fast * error
        self.slow = self.a_slow * self.slow + self.b_slow * error
        self.practice_s += share * len(trace.time) * trace.config.sim.sample_dt
        self.trials += 1
        return {
            "error_mass_gain": float(error[0]),
            "error_damping_ns_m": float(error[1]),
            "active_share": share,
        }

    def rest(self, days: float) -> None:
        """``days`` without practice: the fast state is lost, the slow state decays."""
        if days > 0:
            self.fast = np.zeros(2)
            self.slow = self.slow * self.config.day_retention**days

    def state(self) -> dict[str, Any]:
        """The learner's state as flat figures (for a table): the internal model, its fast and
        slow states, the variability amplitudes (mm) and the practice so far."""
        profile = self.profile()
        mass_gain, damping = self.internal_model
        return {
            "model_mass_gain": float(mass_gain),
            "model_damping_ns_m": float(damping),
            "fast_damping_ns_m": float(self.fast[1]),
            "slow_damping_ns_m": float(self.slow[1]),
            "wander_amp_mm": 1e3 * profile.wander_amp_m,
            "jerk_amp_mm": 1e3 * profile.jerk_amp_m,
            "tremor_amp_mm": 1e3 * profile.tremor_amp_m,
            "practice_min": self.practice_s / 60.0,
        }


def starting_hand(hand: str, index: int, seed: int) -> HandProfile:
    """Learner ``index``'s hand before practice: the named profile ``hand`` (``PROFILES``), or a
    draw from a synthetic cohort class, ``cohort:expert`` / ``cohort:novice``."""
    if hand.startswith("cohort:"):
        rng = np.random.default_rng([seed, index, 11])
        return cohort.sample_profile(hand.removeprefix("cohort:"), rng)
    return PROFILES[hand]
