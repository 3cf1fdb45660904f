"""Shared helpers: small real runs of the simulator (no fakes)."""

from __future__ import annotations

import pytest

from skillsim.session import SessionConfig, trial_config


def session_config(
    name: str = "squiggly", hand: str = "right", seed: int = 0, duration: float | None = 10.0, **kw
) -> SessionConfig:
    """A run of ``duration`` s of the built-in scenario ``name`` with the hand profile ``hand``."""
    return trial_config(name, hand, seed=seed, duration_s=duration, **kw)


@pytest.fixture(autouse=True)
def _no_rerun_analytics(monkeypatch):
    monkeypatch.setenv("RERUN_ANALYTICS", "0")


@pytest.fixture(scope="session", autouse=True)
def _cohort_cache(tmp_path_factory):
    """Generated cohorts go to a cache private to this test session."""
    import os

    previous = os.environ.get("SKILLSIM_CACHE")
    os.environ["SKILLSIM_CACHE"] = str(tmp_path_factory.mktemp("cohort-cache"))
    yield
    if previous is None:
        os.environ.pop("SKILLSIM_CACHE")
    else:
        os.environ["SKILLSIM_CACHE"] = previous
