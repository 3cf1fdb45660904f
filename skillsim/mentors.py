"""Mentor windows: named expert recordings made with the simulator, or a user's own file.

A library mentor is ``TASK-HAND``: the unguided run of hand profile HAND (``expert``, or
``right`` for a less expert, healthy dominant hand) on scenario TASK with a fixed seed; its
window is the 20 s after the first 10 s (the hand has settled onto the path). The same name
always gives the same window. Anything else is read as a CSV/NPY file of positions
(T, 3) m at 30 Hz (e.g. a JIGSAWS expert) whose first 600 samples are the window.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from skillsim import cohort, trainee
from skillsim.config import ConfigError
from skillsim.skillnet.data import read_positions
from skillsim.skillnet.model import SkillNetConfig

MENTOR_HANDS = ("expert", "right")
MENTOR_TASKS = ("squiggly", "circle", "figure8", "suturing", "needle_passing")
MENTOR_SEED = 20
SETTLE_S = 10.0
WINDOW = SkillNetConfig.window
RATE_HZ = 30.0

_CACHE: dict[tuple[str, int], np.ndarray] = {}


def names() -> list[str]:
    """Every library mentor's name."""
    return [f"{task}-{hand}" for task in MENTOR_TASKS for hand in MENTOR_HANDS]


def simulate(task: str, hand: str, seed: int = MENTOR_SEED, window: int = WINDOW) -> np.ndarray:
    """The window (``window``, 3) m of an unguided run of profile ``hand`` on ``task``."""
    start = round(SETTLE_S * RATE_HZ)
    positions = cohort.simulate(trainee.PROFILES[hand], task, SETTLE_S + window / RATE_HZ, seed)
    return positions[start : start + window].copy()


def load(name_or_path: str, window: int = WINDOW) -> np.ndarray:
    """The mentor window (``window``, 3) m named ``name_or_path`` (library name or file)."""
    if name_or_path in names():
        key = (name_or_path, window)
        if key not in _CACHE:
            task, hand = name_or_path.rsplit("-", 1)
            _CACHE[key] = simulate(task, hand, window=window)
        return _CACHE[key].copy()
    path = Path(name_or_path)
    if path.suffix.lower() not in (".csv", ".npy"):
        raise ConfigError(
            f"mentor: {name_or_path!r} is neither a library mentor ({', '.join(names())}) "
            "nor a .csv/.npy file"
        )
    return read_positions(path, window)[:window]
