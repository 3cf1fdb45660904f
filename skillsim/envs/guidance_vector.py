"""``skillsim/Guidance-v0`` as a Gymnasium vector env whose episodes step together.

    envs = gym.make_vec("skillsim/Guidance-v0", num_envs=8,
                        vectorization_mode="vector_entry_point", hand="left", policy="skill")

is :class:`GuidanceVectorEnv`: ``num_envs`` copies of :class:`GuidanceEnv` (the same
arguments) stepped in lock-step by ``skillsim.batch``: the residual policies' skill transfers
due at a step run in one call, and the guided sample periods on (N, 3) arrays. Each copy's
episode is the one it has alone, bit for bit (``tests/test_env.py`` compares it with
Gymnasium's ``SyncVectorEnv``), so it is a faster ``"sync"`` vector env.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from skillsim.batch import advance_together, supply_transfers
from skillsim.envs.guidance_env import GuidanceEnv
from skillsim.session import SimulationDiverged


class GuidanceVectorEnv(VectorEnv):
    """``num_envs`` :class:`GuidanceEnv` episodes stepped together; ``kwargs`` are each
    env's arguments. Spaces, observations, rewards and infos are those of the envs batched,
    as Gymnasium's ``SyncVectorEnv`` gives them; an episode that ends is reset at the next
    step (Gymnasium's default autoreset: that step's action is ignored). ``reset(seed=s)``
    seeds env k with s + k (or each with its entry of a list)."""

    metadata: ClassVar[dict[str, Any]] = {
        "render_modes": [],
        "autoreset_mode": AutoresetMode.NEXT_STEP,
    }

    def __init__(self, num_envs: int = 1, **kwargs: Any) -> None:
        if num_envs < 1:
            raise ValueError(f"num_envs: expected at least 1, got {num_envs}")
        self.envs = [GuidanceEnv(**kwargs) for _ in range(num_envs)]
        self.num_envs = num_envs
        self.single_observation_space = self.envs[0].observation_space
        self.single_action_space = self.envs[0].action_space
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self._autoreset = np.zeros(num_envs, dtype=bool)

    def reset(
        self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        if seed is None or isinstance(seed, int):
            seeds = [None if seed is None else seed + k for k in range(self.num_envs)]
        else:
            seeds = list(seed)
        if len(seeds) != self.num_envs:
            raise ValueError(f"seed: expected {self.num_envs} seeds, got {len(seeds)}")
        observations, infos = [], {}
        for k, (env, env_seed) in enumerate(zip(self.envs, seeds, strict=True)):
            observation, info = env.reset(seed=env_seed, options=options)
            observations.append(observation)
            infos = self._add_info(infos, info, k)
        self._autoreset[:] = False
        return np.stack(observations), infos

    def step(
        self, actions: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        actions = np.asarray(actions)
        if len(actions) != self.num_envs:
            raise ValueError(f"actions: expected {self.num_envs} actions, got {len(actions)}")
        results: list[tuple | None] = [None] * self.num_envs
        running = []
        for k, env in enumerate(self.envs):
            if self._autoreset[k]:
                observation, info = env.reset()
                results[k] = (observation, 0.0, False, False, info)
            else:
                running.append(k)
        envs = self.envs
        supply_transfers([(envs[k].session, envs[k].observation) for k in running])
        commands = {}
        for k in running:
            try:
                commands[k] = envs[k].command(actions[k])
            except SimulationDiverged as exc:
                results[k] = envs[k].finish_step(exc)
        moving = list(commands)
        errors = advance_together(
            [envs[k].session for k in moving],
            [envs[k].index for k in moving],
            [commands[k] for k in moving],
        )
        for k, error in zip(moving, errors, strict=True):
            results[k] = envs[k].finish_step(error)
        infos: dict[str, Any] = {}
        for k, (_, _, _, _, info) in enumerate(results):
            infos = self._add_info(infos, info, k)
        observations, rewards, terminated, truncated, _ = zip(*results, strict=True)
        terminations = np.array(terminated, dtype=bool)
        truncations = np.array(truncated, dtype=bool)
        self._autoreset = terminations | truncations
        return (
            np.stack(observations),
            np.array(rewards, dtype=np.float64),
            terminations,
            truncations,
            infos,
        )
