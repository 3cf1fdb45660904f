"""``skillsim/Guidance-v0``: learn (or compare) guidance for the simulated trainee.

A thin Gymnasium adapter over :class:`skillsim.session.Session`: ``reset`` starts a session,
``step`` is one guidance sample of the same loop :meth:`Session.run` drives.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from collections.abc import Mapping
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from skillsim import scenario as scenario_mod
from skillsim.config import ConfigError, replace
from skillsim.device import DeviceConfig
from skillsim.policy import (
    GUIDANCE,
    MAX_GUIDANCE_DAMPING,
    MAX_GUIDANCE_STIFFNESS,
    ForceCommand,
    GuidanceConfig,
    ImpedanceCommand,
    ServoCommand,
)
from skillsim.session import Session, SessionConfig, SimulationDiverged
from skillsim.skillnet.model import SkillNetConfig
from skillsim.trace import Trace, summary
from skillsim.trainee import PROFILES

#: samples of recent tip error in the observation (1/3 s)
HISTORY = 10
#: samples of the encoder window in ``info["window"]`` (SkillNet's)
WINDOW = SkillNetConfig.window
#: bounds of the observation, for the Box (the session stops a run long before them)
MAX_ERROR_M = 0.2
MAX_SPEED_M_S = 10.0
MAX_POSITION_M = 0.5
#: bound of the impedance action's reference offset, m
MAX_OFFSET_M = 0.02
#: the observation's parts in order: name -> (size, bound); see the class docstring
OBSERVATION_PARTS = {
    "errors": (3 * HISTORY, MAX_ERROR_M),
    "velocity": (3, MAX_SPEED_M_S),
    "target": (3, MAX_POSITION_M),
    "direction": (3, 1.0),
}
#: name -> the slice of the observation vector that holds the part
OBSERVATION_SLICES = {
    name: slice(end - size, end)
    for (name, (size, _)), end in zip(
        OBSERVATION_PARTS.items(),
        itertools.accumulate(size for size, _ in OBSERVATION_PARTS.values()),
        strict=True,
    )
}
#: the observation Box's bounds
OBSERVATION_BOUNDS = np.concatenate(
    [np.full(size, bound) for size, bound in OBSERVATION_PARTS.values()]
).astype(np.float32)
#: bounds of the impedance action: reference offset (m), stiffness (N/m), damping (N s/m)
IMPEDANCE_LOW = np.array([-MAX_OFFSET_M] * 3 + [0.0] * 6, np.float32)
IMPEDANCE_HIGH = np.array(
    [MAX_OFFSET_M] * 3 + [MAX_GUIDANCE_STIFFNESS] * 3 + [MAX_GUIDANCE_DAMPING] * 3, np.float32
)
#: reward weights (all >= 0); see the class docstring
DEFAULT_REWARD = {"tracking": 1.0, "tremor": 1.0, "force": 0.1}


class GuidanceEnv(gym.Env):
    """Guide a synthetic trainee's hand on a Phantom Premium along a target path.

    ## Description
    The trainee (a hand profile, e.g. the non-dominant ``left``) tracks the scenario's
    target path through the stylus of a simulated Phantom Premium 1.5 (MuJoCo, physics at
    990 Hz). Every step is one encoder sample (1/30 s, 33 physics steps); the agent chooses the
    device's correction for that step. The episode is the same loop as ``skillsim run``.

    ## Action space
    ``action_mode="force"`` (default): ``Box(-F, F, (3,), float32)``, the Cartesian tip force
    held for the step, F = the device's ``max_force_n`` (8.5 N); the device also saturates
    the magnitude |F| at F.

    | index | action | unit | range |
    |---|---|---|---|
    | 0-2 | tip force x, y, z | N | [-8.5, 8.5] |

    ``action_mode="impedance"``: ``Box((9,), float32)``, the servo command of the built-in
    policies, evaluated against the encoder at every physics step:
    F = K (x_meas + offset - x_enc) - B v_enc.

    | index | action | unit | range |
    |---|---|---|---|
    | 0-2 | reference offset from the measured tip | m | [-0.02, 0.02] |
    | 3-5 | stiffness K (diagonal) | N/m | [0, 3500] |
    | 6-8 | damping B (diagonal) | N s/m | [0, 100] |

    With ``policy=NAME`` (``force`` mode only) a built-in guidance policy drives the device
    and the action is added to its force (residual guidance; a zero action is the policy).

    ## Observation space
    ``Box((39,), float32)``, SI units:

    | index | observation | unit | range |
    |---|---|---|---|
    | 0-29 | measured tip - target, last 10 samples, oldest first (x, y, z) | m | [-0.2, 0.2] |
    | 30-32 | tip velocity from the last two encoder samples | m/s | [-10, 10] |
    | 33-35 | target point | m | [-0.5, 0.5] |
    | 36-38 | unit direction of the target's motion (zero when still) | 1 | [-1, 1] |

    Before 10 samples exist the oldest available error is repeated.

    ## Reward
    r = -(w_tracking e^2 + w_tremor j^2 + w_force |F|^2) with e the tracking error of the
    encoder sample recorded after the action, in mm, j the norm of the third difference of
    the last four encoder samples up to it, in mm (high-frequency motion: tremor and jitter),
    and F the mean device force over the step, in N. (The episode's last step has no later
    sample and scores the last one recorded.) Default weights
    ``{"tracking": 1.0, "tremor": 1.0, "force": 0.1}``; ``info`` holds each term
    (``reward_tracking``, ``reward_tremor``, ``reward_force``).

    ## Episode end
    Truncated after ``duration_s`` (default: the scenario's); terminated if the session
    diverges (``info["diverged"]`` holds the message). The last step's ``info["summary"]``
    has the figures of ``skillsim run --json``.

    ## Info
    ``time`` (s), ``index``, ``target`` (3,) m, ``window`` (<= 600, 3) m: the encoder samples
    so far (the last 600, SkillNet's window), the reward terms.

    ## Arguments
    ``scenario`` (name or path, default ``"squiggly"``), ``hand`` (a profile name, default
    ``"left"``), ``hand_overrides`` (HandProfile fields, SI), ``duration_s`` (1 to 3600;
    default: the scenario's), ``reward_weights``, ``action_mode`` (``"force"`` or
    ``"impedance"``), ``policy`` (a built-in guidance name or None), ``guidance_config``
    (a :class:`GuidanceConfig` for it), ``seed``: the first episode's seed. ``reset(seed=s)``
    starts a new deterministic stream of episode seeds from s; ``reset()`` without a seed takes
    the stream's next one (new tremor and noise, the same task).
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": []}

    def __init__(
        self,
        scenario: str = "squiggly",
        hand: str = "left",
        hand_overrides: Mapping[str, float] | None = None,
        duration_s: float | None = None,
        reward_weights: Mapping[str, float] | None = None,
        action_mode: str = "force",
        policy: str | None = None,
        guidance_config: GuidanceConfig | None = None,
        seed: int = 0,
    ) -> None:
        if action_mode not in ("force", "impedance"):
            raise ConfigError(f"action_mode: expected 'force' or 'impedance', got {action_mode!r}")
        if policy is not None and action_mode != "force":
            raise ConfigError("policy: a built-in policy takes a residual force action only")
        if policy is not None and policy not in GUIDANCE:
            raise ConfigError(f"policy: expected one of {', '.join(GUIDANCE)}, got {policy!r}")
        if hand not in PROFILES:
            raise ConfigError(f"hand: expected one of {', '.join(PROFILES)}, got {hand!r}")
        weights = {**DEFAULT_REWARD, **dict(reward_weights or {})}
        unknown = sorted(set(weights) - set(DEFAULT_REWARD))
        if unknown or any(not np.isfinite(w) or w < 0 for w in weights.values()):
            raise ConfigError(
                f"reward_weights: expected non-negative numbers for {sorted(DEFAULT_REWARD)}, "
                f"got {dict(reward_weights or {})}"
            )
        task = scenario_mod.load(scenario)
        profile = replace(task.hand(PROFILES[hand]), "hand_overrides", **dict(hand_overrides or {}))
        self.config = SessionConfig(
            scenario=task,
            hand_name=hand,
            hand=profile,
            guidance=policy or "none",
            guidance_config=guidance_config or GuidanceConfig(),
            seed=seed,
            duration_s=duration_s,
        )
        self.weights = weights
        self.action_mode = action_mode
        max_force = DeviceConfig().max_force_n
        if action_mode == "force":
            self.action_space = spaces.Box(-max_force, max_force, (3,), np.float32)
        else:
            self.action_space = spaces.Box(IMPEDANCE_LOW, IMPEDANCE_HIGH, dtype=np.float32)
        self.observation_space = spaces.Box(-OBSERVATION_BOUNDS, OBSERVATION_BOUNDS)
        self.session: Session | None = None
        self._episode_seeds = np.random.default_rng(seed)
        self._index = 0
        self._done = False

    # --- Gymnasium API ----------------------------------------------------------------------

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        if seed is not None:  # a new stream of episode seeds
            self._episode_seeds = np.random.default_rng(int(seed))
            self.config = dataclasses.replace(self.config, seed=int(seed))
        elif self.session is not None:  # the next episode of the stream: new noise, same start
            self.config = dataclasses.replace(
                self.config, seed=int(self._episode_seeds.integers(2**31))
            )
        self.session = Session(self.config)
        self.session.start()
        self._index = 0
        self._done = False
        self._observation = self.session.observe(0)
        return self._obs(), self._info()

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        try:
            self.session.advance(self._index, self.command(action))
        except SimulationDiverged as exc:
            return self.finish_step(exc)
        return self.finish_step(None)

    # --- the two halves of a step (``skillsim/Guidance-v0``'s vector env steps many) --------

    def command(self, action: np.ndarray) -> ServoCommand:
        """The servo command of this step for ``action`` (checked, then clipped to the action
        space); raises :class:`SimulationDiverged` if the residual policy failed."""
        if self.session is None or self._done:
            raise RuntimeError("call reset() before step() (the episode has ended)")
        action = np.asarray(action, dtype=float)
        if action.shape != self.action_space.shape or not np.isfinite(action).all():
            raise ValueError(
                f"action: expected {self.action_space.shape} finite numbers, got {action!r}"
            )
        space = self.action_space
        return self._command(np.minimum(np.maximum(action, space.low), space.high))  # a clip

    def finish_step(
        self, error: SimulationDiverged | None
    ) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """What :meth:`step` returns once the session has advanced through this step's
        sample period, or stopped with ``error``."""
        if error is not None:
            self._done = True
            info = {**self._info(), "diverged": str(error), "summary": summary(error.trace)}
            return self._obs(), -self._penalty(), True, False, info
        session, i = self.session, self._index
        self._index = i + 1
        truncated = self._index >= self.config.n_samples
        if truncated:
            self._done = True
            terms = self._reward_terms(i, i)  # no sample after the last one
            info = {**self._info(), "summary": summary(self.trace())}
        else:
            self._observation = session.observe(self._index)
            terms = self._reward_terms(i + 1, i)
            info = self._info()
        reward = -sum(self.weights[k] * v for k, v in terms.items())
        info.update({f"reward_{k}": -self.weights[k] * v for k, v in terms.items()})
        return self._obs(), float(reward), False, truncated, info

    @property
    def observation(self):
        """What the session's policy sees at the current sample (``skillsim.policy``)."""
        return self._observation

    @property
    def index(self) -> int:
        """The sample the next step acts at."""
        return self._index

    # --- helpers ----------------------------------------------------------------------------

    def trace(self) -> Trace:
        """The trace of the episode so far (complete samples only)."""
        if self.session is None:
            raise RuntimeError("call reset() first")
        return self.session.finish(self._index)

    def _command(self, action: np.ndarray) -> ServoCommand:
        """The servo command for this step from the (clipped) action."""
        session = self.session
        if self.action_mode == "impedance":
            return impedance_command(self._observation.encoder_history[-1], action)
        if self.config.guidance == "none":
            return ForceCommand(action)
        base = session.policy_command(self._observation)
        if isinstance(base, ForceCommand):
            return ForceCommand(base.force + action)
        return dataclasses.replace(base, force=action)

    def _reward_terms(self, sample: int, step: int) -> dict[str, float]:
        """The reward's terms: tracking and tremor of the encoder ``sample`` recorded after the
        action, force of the ``step`` just taken."""
        trace = self.session.trace  # on floats: three numbers each, no numpy
        measured, target = trace.measured[sample].tolist(), trace.target[sample].tolist()
        error_mm = [1e3 * (x - t) for x, t in zip(measured, target, strict=True)]
        jerk_mm = [0.0, 0.0, 0.0]
        if sample >= 3:
            rows = trace.measured[sample - 3 : sample + 1].tolist()  # x[j-3] ... x[j]
            jerk_mm = [1e3 * (d - 3 * c + 3 * b - a) for a, b, c, d in zip(*rows, strict=True)]
        force = trace.device_force[step].tolist()
        return {
            "tracking": sum(e * e for e in error_mm),
            "tremor": sum(j * j for j in jerk_mm),
            "force": sum(f * f for f in force),
        }

    def _penalty(self) -> float:
        """Reward of a diverged step: the worst tracking term the episode can see."""
        return self.weights["tracking"] * (1e3 * MAX_ERROR_M) ** 2

    def _obs(self) -> np.ndarray:
        return observation_vector(self.session, self._index)

    def _info(self) -> dict[str, Any]:
        trace, i = self.session.trace, min(self._index, self.config.n_samples - 1)
        return {
            "time": float(trace.time[i]),
            "index": i,
            "target": trace.target[i].copy(),
            "window": trace.measured[max(0, i + 1 - WINDOW) : i + 1].copy(),
        }


def impedance_command(measured: np.ndarray, action: np.ndarray) -> ImpedanceCommand:
    """The servo command of an impedance action (9,) (offset m, K N/m, B N s/m; clipped to the
    action space's bounds) at the measured tip ``measured`` (3,) m."""
    action = np.clip(action, IMPEDANCE_LOW, IMPEDANCE_HIGH)
    return ImpedanceCommand(measured + action[:3], action[3:6], action[6:9])


def observation_vector(session: Session, index: int) -> np.ndarray:
    """The env's observation (39,) float32 at sample ``index`` of a running ``session``
    (see :class:`GuidanceEnv`); also what a learned policy sees inside ``skillsim run``."""
    trace = session.trace
    i = min(index, len(trace.time) - 1)
    out = np.empty(OBSERVATION_BOUNDS.size)
    part = OBSERVATION_SLICES
    errors = out[part["errors"]].reshape(HISTORY, 3)
    first = i - HISTORY + 1
    if first >= 0:
        np.subtract(trace.measured[first : i + 1], trace.target[first : i + 1], out=errors)
    else:  # repeat the oldest error until HISTORY samples exist
        rows = np.maximum(np.arange(first, i + 1), 0)
        np.subtract(trace.measured[rows], trace.target[rows], out=errors)
    previous = trace.measured[i - 1] if i > 0 else trace.measured[i]
    out[part["velocity"]] = (trace.measured[i] - previous) / session.config.sim.sample_dt
    out[part["target"]] = trace.target[i]
    step = session.targets[i + 1] - session.targets[i]
    norm = math.sqrt(float(step @ step))
    out[part["direction"]] = step / norm if norm > 0 else 0.0
    np.minimum(np.maximum(out, -OBSERVATION_BOUNDS, out=out), OBSERVATION_BOUNDS, out=out)
    return out.astype(np.float32)
