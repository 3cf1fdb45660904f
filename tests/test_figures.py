"""A seed gives the figures it gave: the whole loop against figures recorded before the
fast loop and the batched path (issue 12), for every kind of built-in guidance, alone and
in one batch. Relative tolerance 1e-6: well above the last-bit rounding of another CPU,
well below any change to what is simulated. The runs that SkillNet guides (``skill``,
``paper``) have figures per torch CPU capability: its float32 FFT block rounds differently
with the kernels torch picks, and the closed loop carries that into every figure."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import torch

from skillsim import kernels
from skillsim.batch import BatchSession
from skillsim.session import Session, trial_config
from skillsim.trace import summary

GOLDEN = json.loads((Path(__file__).parent / "fixtures" / "figures.json").read_text())
POLICIES = [name for name in GOLDEN if not name.startswith("_")]
#: torch's CPU kernels here (AVX2, AVX512, ...)
CAPABILITY = torch.backends.cpu.get_cpu_capability()


def recorded(policy: str) -> dict:
    """The figures recorded for ``policy`` (on this CPU capability, where they depend on it)."""
    figures = GOLDEN[policy]
    if "tracking_rmse_mm" in figures:
        return figures
    if CAPABILITY not in figures:
        pytest.skip(f"no {policy} figures recorded for torch's CPU capability {CAPABILITY}")
    return figures[CAPABILITY]


def config(policy: str):
    """The recorded run: left hand, squiggly, seed 3, 22 s (``paper`` guides from 20 s)."""
    return trial_config("squiggly", "left", guidance=policy, seed=3, duration_s=22.0)


def assert_figures(figures: dict, recorded: dict) -> None:
    for key, value in recorded.items():
        if value is None:
            assert figures[key] is None, key
        else:
            assert figures[key] == pytest.approx(value, rel=1e-6, abs=1e-12), key


@pytest.mark.parametrize("compiled", [True, False], ids=["kernels", "python"])
@pytest.mark.parametrize("policy", POLICIES)
def test_a_seed_gives_the_figures_it_gave(policy, compiled):
    """On the compiled kernels (the default) and on the Python reference path."""
    if compiled and not kernels.available():
        pytest.skip("numba is not installed")
    kernels.use(compiled)
    try:
        assert_figures(summary(Session(config(policy)).run()), recorded(policy))
    finally:
        kernels.use(None)


def test_a_batch_gives_the_figures_each_run_gave():
    outcomes = BatchSession([config(policy) for policy in POLICIES]).run()
    for policy, trace in zip(POLICIES, outcomes, strict=True):
        assert_figures(summary(trace), recorded(policy))
