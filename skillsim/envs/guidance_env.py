"""``skillsim/Guidance-v0``: learn (or compare) guidance for the simulated trainee.

A thin Gymnasium adapter over :class:`skillsim.session.Session`: ``reset`` starts a session,
``step`` is one guidance sample of the same loop :meth:`Session.run` drives.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import os
from collections.abc import Mapping
from typing import Any, ClassVar

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces

from skillsim import scenario as scenario_mod
from skillsim.config import ConfigError, build, replace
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
from skillsim.scenario import PATH_POINTS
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
#: what the episode's last ``info["summary"]`` leaves out of the figures of ``skillsim run``:
#: the wall-clock figures (an env's episode is deterministic, its info too)
WALL_CLOCK = ("wall_seconds", "realtime_factor")
#: size of a rendered frame, pixels; the free camera (distance m, angles deg) that looks at
#: the point halfway between the device's origin (its shoulder) and the scenario's path; the
#: headlight (ambient and diffuse, 0-1: the device model itself has no lights)
FRAME_SIZE = 480
CAMERA = {"distance": 0.6, "azimuth": 225.0, "elevation": -25.0}
BASE_M = np.array([0.0, 0.0, 0.0])
HEADLIGHT = (0.35, 0.65)
#: what a rendered frame draws besides the arm: the path (every ``PATH_STRIDE``-th of its
#: points, small green spheres) and the target point (a translucent red sphere, larger than
#: the 9 mm gimbal at the tip, so that it shows when the tip is on target); radii in m
PATH_STRIDE = 10
PATH_MARKER = {
    "type": mujoco.mjtGeom.mjGEOM_SPHERE,
    "size": np.full(3, 0.0015),
    "rgba": np.array([0.2, 0.8, 0.3, 1.0]),
}
TARGET_MARKER = {
    "type": mujoco.mjtGeom.mjGEOM_SPHERE,
    "size": np.full(3, 0.012),
    "rgba": np.array([1.0, 0.15, 0.15, 0.4]),
}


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

    With ``normalize_actions=True`` the action space is ``Box(-1, 1)`` of the same shape, and
    an action a stands for low + (a + 1) / 2 (high - low) of the table's range (for RL
    libraries that expect normalised boxes). An action must be finite and of the space's
    shape (else ``ValueError``); one outside the box is clipped to it.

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
    diverges. The registration's ``max_episode_steps`` is 1800 (the default 60 s): Gymnasium's
    ``TimeLimit`` cuts a longer episode there unless ``gym.make`` is given a larger
    ``max_episode_steps``.

    ## Info
    Every step: ``time`` (s), ``index`` (the sample), ``target`` (3,) m and the three reward
    terms; ``reset`` gives the first three. The step that ends the episode also has
    ``summary``, the figures of ``skillsim run --json`` without its wall-clock ones (and
    without a figure the episode cannot give, e.g. ApEn of a run shorter than 1 s), and, if
    it diverged, ``diverged`` (the message). The encoder window that SkillNet judges (the
    last <= 600 samples, m) is :meth:`window`; the whole episode, :meth:`trace`.
    Everything in ``info`` is deterministic: the same seed gives the same infos.

    ## Rendering
    ``render_mode`` ``"rgb_array"`` (a (480, 480, 3) uint8 frame; ``width``, ``height``),
    ``"depth_array"`` or ``"human"`` (a window, where a display exists), through Gymnasium's
    ``MujocoRenderer``: the arm, the path (green) and the target point (red). Without a
    display, and ``MUJOCO_GL`` unset, it renders with EGL (``MUJOCO_GL=egl``; ``osmesa`` is
    the other headless choice). Gymnasium's ``RecordVideo`` records ``"rgb_array"`` episodes
    (``render_fps`` 30: one frame per step; it needs ``pip install moviepy``).

    ## Arguments
    ``scenario`` (name or path, default ``"squiggly"``), ``hand`` (a profile name, default
    ``"left"``), ``hand_overrides`` (HandProfile fields, SI), ``duration_s`` (1 to 3600;
    default: the scenario's), ``reward_weights``, ``action_mode`` (``"force"`` or
    ``"impedance"``), ``normalize_actions``, ``policy`` (a built-in guidance name or None),
    ``guidance_config`` (a :class:`GuidanceConfig` for it, or its fields as a dict: what
    ``EnvSpec.to_json`` turns it into), ``seed``: the first episode's seed, ``render_mode``,
    ``width``, ``height``. ``reset(seed=s)`` starts a new deterministic stream of episode
    seeds from s; ``reset()`` without a seed takes the stream's next one (new tremor and
    noise, the same task). An env pickles, mid-episode too (the renderer is made anew).
    """

    metadata: ClassVar[dict[str, Any]] = {
        "render_modes": ["human", "rgb_array", "depth_array"],
        "render_fps": 30,
    }

    def __init__(  # noqa: PLR0913 (Gymnasium's keyword options, as gymnasium.make passes them)
        self,
        scenario: str = "squiggly",
        hand: str = "left",
        hand_overrides: Mapping[str, float] | None = None,
        duration_s: float | None = None,
        reward_weights: Mapping[str, float] | None = None,
        action_mode: str = "force",
        policy: str | None = None,
        guidance_config: GuidanceConfig | Mapping[str, Any] | None = None,
        seed: int = 0,
        normalize_actions: bool = False,
        render_mode: str | None = None,
        width: int = FRAME_SIZE,
        height: int = FRAME_SIZE,
    ) -> None:
        _check_choices(action_mode, policy, hand, render_mode)
        task = scenario_mod.load(scenario, "scenario")
        profile = replace(task.hand(PROFILES[hand]), "hand_overrides", **dict(hand_overrides or {}))
        if isinstance(guidance_config, Mapping):
            guidance_config = build(GuidanceConfig, guidance_config, "guidance_config")
        self.config = SessionConfig(
            scenario=task,
            hand_name=hand,
            hand=profile,
            guidance=policy or "none",
            guidance_config=guidance_config or GuidanceConfig(),
            seed=seed,
            duration_s=duration_s,
        )
        self.weights = _reward_weights(reward_weights)
        self.action_mode = action_mode
        max_force = DeviceConfig().max_force_n
        if action_mode == "force":
            self.bounds = spaces.Box(-max_force, max_force, (3,), np.float32)
        else:
            self.bounds = spaces.Box(IMPEDANCE_LOW, IMPEDANCE_HIGH, dtype=np.float32)
        self.normalize_actions = bool(normalize_actions)
        if self.normalize_actions:
            self.action_space = spaces.Box(-1.0, 1.0, self.bounds.shape, np.float32)
        else:
            self.action_space = self.bounds
        self.observation_space = spaces.Box(-OBSERVATION_BOUNDS, OBSERVATION_BOUNDS)
        self.render_mode = render_mode
        self.frame_size = (int(width), int(height))
        self.session: Session | None = None
        self._renderer = None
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
        self._close_renderer()  # it draws the last episode's model
        self.session = Session(self.config)
        self.session.start()
        self._index = 0
        self._done = False
        self._observation = self.session.observe(0)
        if self.render_mode == "human":
            self.render()
        return self._obs(), self._info()

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        try:
            self.session.advance(self._index, self.command(action))
        except SimulationDiverged as exc:
            return self.finish_step(exc)
        return self.finish_step(None)

    def render(self) -> np.ndarray | None:
        """The current frame in ``render_mode`` (see the class docstring); None without one."""
        if self.render_mode is None:
            gym.logger.warn("GuidanceEnv.render: no render_mode was given to the env")
            return None
        if self.session is None:
            raise RuntimeError("call reset() before render()")
        path = self.config.scenario.path_points(PATH_POINTS)
        if self._renderer is None:
            self._renderer = self._make_renderer(0.5 * (BASE_M + path.mean(0)))
        try:
            viewer = self._renderer._get_viewer(self.render_mode)  # markers for this frame
        except Exception as exc:  # no OpenGL here: MuJoCo's FatalError, GLFW's or EGL's error
            backend = os.environ.get("MUJOCO_GL", "glfw")
            raise RuntimeError(
                f"render_mode {self.render_mode!r}: MuJoCo found no OpenGL context with "
                f"MUJOCO_GL={backend} ({type(exc).__name__}: {exc}); headless, set MUJOCO_GL=egl "
                "or osmesa (with its library installed) before the first render"
            ) from None
        for point in path[::PATH_STRIDE]:
            viewer.add_marker(pos=point, **PATH_MARKER)
        target = self.session.trace.target[min(self._index, self.config.n_samples - 1)]
        viewer.add_marker(pos=target, **TARGET_MARKER)
        return self._renderer.render(self.render_mode)

    def close(self) -> None:
        self._close_renderer()
        super().close()

    def _make_renderer(self, lookat: np.ndarray):
        """Gymnasium's ``MujocoRenderer`` of this episode's model, its camera on ``lookat``
        (3,) m. Without a display (and MUJOCO_GL unset) it renders with EGL."""
        from gymnasium.envs.mujoco.mujoco_rendering import MujocoRenderer

        if not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"):
            os.environ.setdefault("MUJOCO_GL", "egl")
        model = self.session.model  # visual settings only: the physics is not changed
        model.vis.headlight.ambient[:], model.vis.headlight.diffuse[:] = HEADLIGHT
        width, height = self.frame_size
        camera = {**CAMERA, "lookat": lookat}
        return MujocoRenderer(model, self.session.data, camera, width, height)

    def _close_renderer(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def __getstate__(self) -> dict[str, Any]:
        state = dict(self.__dict__)
        state["_renderer"] = None  # a GL context does not pickle: made anew when rendering
        return state

    # --- the two halves of a step (``skillsim/Guidance-v0``'s vector env steps many) --------

    def command(self, action: np.ndarray) -> ServoCommand:
        """The servo command of this step for ``action`` (checked, then clipped to the action
        space and, with ``normalize_actions``, scaled to the device's bounds); raises
        :class:`SimulationDiverged` if the residual policy failed."""
        if self.session is None or self._done:
            raise RuntimeError("call reset() before step() (the episode has ended)")
        action = np.asarray(action, dtype=float)
        if action.shape != self.action_space.shape or not np.isfinite(action).all():
            raise ValueError(
                f"action: expected {self.action_space.shape} finite numbers, got {action!r}"
            )
        space = self.action_space
        action = np.minimum(np.maximum(action, space.low), space.high)  # a clip
        if self.normalize_actions:
            action = from_unit_box(action, self.bounds.low, self.bounds.high)
        return self._command(action)

    def finish_step(
        self, error: SimulationDiverged | None
    ) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """What :meth:`step` returns once the session has advanced through this step's
        sample period, or stopped with ``error``."""
        if error is not None:
            self._done = True
            penalty = self._penalty()  # all of it the tracking term's
            info = {**self._info(), **self._reward_info({"tracking": penalty})}
            info["summary"], info["diverged"] = episode_summary(error.trace), str(error)
            self._render_step()
            return self._obs(), -penalty, True, False, info
        session, i = self.session, self._index
        self._index = i + 1
        truncated = self._index >= self.config.n_samples
        if truncated:
            self._done = True
            terms = self._reward_terms(i, i)  # no sample after the last one
        else:
            self._observation = session.observe(self._index)
            terms = self._reward_terms(i + 1, i)
        weighted = {k: self.weights[k] * v for k, v in terms.items()}
        info = {**self._info(), **self._reward_info(weighted)}
        if truncated:
            info["summary"] = episode_summary(self.trace())
        self._render_step()
        return self._obs(), -sum(weighted.values()), False, truncated, info

    def _render_step(self) -> None:
        """In ``"human"`` mode, every step is drawn (as Gymnasium's MuJoCo envs do)."""
        if self.render_mode == "human":
            self.render()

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

    def window(self) -> np.ndarray:
        """The encoder samples up to the current one, at most SkillNet's 600 (the last 20 s),
        oldest first, (<= 600, 3) m."""
        if self.session is None:
            raise RuntimeError("call reset() first")
        i = min(self._index, self.config.n_samples - 1)
        return self.session.trace.measured[max(0, i + 1 - WINDOW) : i + 1].copy()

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
        """Minus the reward of a diverged step: the worst tracking term the episode can see."""
        return self.weights["tracking"] * (1e3 * MAX_ERROR_M) ** 2

    @staticmethod
    def _reward_info(weighted: dict[str, float]) -> dict[str, float]:
        """``reward_tracking``, ``reward_tremor`` and ``reward_force`` of the weighted terms
        (a term not given is 0)."""
        return {f"reward_{k}": -float(weighted.get(k, 0.0)) for k in DEFAULT_REWARD}

    def _obs(self) -> np.ndarray:
        return observation_vector(self.session, self._index)

    def _info(self) -> dict[str, Any]:
        trace, i = self.session.trace, min(self._index, self.config.n_samples - 1)
        return {"time": float(trace.time[i]), "index": i, "target": trace.target[i].copy()}


def _check_choices(
    action_mode: str, policy: str | None, hand: str, render_mode: str | None
) -> None:
    """Check the env's arguments that are names; the error names the argument."""
    if action_mode not in ("force", "impedance"):
        raise ConfigError(f"action_mode: expected 'force' or 'impedance', got {action_mode!r}")
    if policy is not None and action_mode != "force":
        raise ConfigError("policy: a built-in policy takes a residual force action only")
    if policy is not None and policy not in GUIDANCE:
        raise ConfigError(f"policy: expected one of {', '.join(GUIDANCE)}, got {policy!r}")
    if hand not in PROFILES:
        raise ConfigError(f"hand: expected one of {', '.join(PROFILES)}, got {hand!r}")
    modes = GuidanceEnv.metadata["render_modes"]
    if render_mode is not None and render_mode not in modes:
        expected = ", ".join(modes)
        raise ConfigError(f"render_mode: expected one of {expected} or None, got {render_mode!r}")


def _reward_weights(given: Mapping[str, float] | None) -> dict[str, float]:
    """The reward's weights: ``given`` over :data:`DEFAULT_REWARD` (all non-negative)."""
    weights = {**DEFAULT_REWARD, **dict(given or {})}
    unknown = sorted(set(weights) - set(DEFAULT_REWARD))
    if unknown or any(not np.isfinite(w) or w < 0 for w in weights.values()):
        raise ConfigError(
            f"reward_weights: expected non-negative numbers for {sorted(DEFAULT_REWARD)}, "
            f"got {dict(given or {})}"
        )
    return weights


def episode_summary(trace: Trace) -> dict[str, Any]:
    """The figures of ``skillsim run --json`` of an episode's ``trace`` as ``info["summary"]``
    holds them: without the wall-clock figures and without those the episode cannot give
    (None in the JSON), so that every value is of a fixed type and deterministic."""
    return {
        key: value
        for key, value in summary(trace).items()
        if value is not None and key not in WALL_CLOCK
    }


def from_unit_box(action: np.ndarray, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """A normalised action in [-1, 1] as the action in [``low``, ``high``] it stands for."""
    return low + (action + 1.0) * 0.5 * (high - low)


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
