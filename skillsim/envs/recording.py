"""Record episodes of a skillsim env to Rerun, like ``skillsim run --record``."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym

from skillsim import viz
from skillsim.outputs import check_writable
from skillsim.session import config_dict


class RecordEpisode(gym.Wrapper):
    """Write every finished episode of ``env`` (a ``skillsim/Guidance-v0``) to ``path``; with
    several episodes the k-th goes to ``NAME-k.rrd`` (k from 1). The recording holds the
    episode's trace and resolved config, as ``skillsim run --record`` does."""

    def __init__(self, env: gym.Env, path: str | Path) -> None:
        super().__init__(env)
        self.path = Path(path)
        check_writable(self.path, "path")
        self.episodes = 0
        self.written: list[Path] = []

    def step(self, action: Any):
        result = self.env.step(action)
        if result[2] or result[3]:
            self.episodes += 1
            target = (
                self.path
                if self.episodes == 1
                else self.path.with_name(f"{self.path.stem}-{self.episodes}{self.path.suffix}")
            )
            trace = self.env.unwrapped.trace()
            viz.record(trace, target, config_dict(trace.config))
            self.written.append(target)
        return result
