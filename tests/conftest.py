"""Shared helpers: small real runs of the simulator (no fakes)."""

from __future__ import annotations

import pytest

from skillsim import scenario
from skillsim.session import SessionConfig
from skillsim.trainee import PROFILES


def session_config(
    name: str = "squiggly", hand: str = "right", seed: int = 0, duration: float | None = 10.0, **kw
) -> SessionConfig:
    """A run of ``duration`` s of the built-in scenario ``name`` with the hand profile ``hand``."""
    task = scenario.load(name)
    return SessionConfig(
        scenario=task,
        hand_name=hand,
        hand=task.hand(PROFILES[hand]),
        seed=seed,
        duration_s=duration,
        **kw,
    )


@pytest.fixture(autouse=True)
def _no_rerun_analytics(monkeypatch):
    monkeypatch.setenv("RERUN_ANALYTICS", "0")
