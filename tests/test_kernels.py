"""The compiled kernels (``skillsim.kernels``) against the Python path they replace, which
stays the reference: on fixed seeds, the same trace to 1e-9 (in fact bit for bit here)."""

from __future__ import annotations

import dataclasses
import subprocess
import sys

import numpy as np
import pytest

from skillsim import kernels, mentors
from skillsim.batch import BatchSession
from skillsim.guidance import load_skillnet
from skillsim.policy import ForceCommand, GuidancePolicy, ImpedanceCommand
from skillsim.session import Session, SimulationDiverged, trial_config
from skillsim.trace import Trace
from skillsim.transfer import SkillTransferConfig, make_transfer

pytestmark = pytest.mark.skipif(not kernels.available(), reason="numba is not installed")


@pytest.fixture
def path():
    """Run the body on the path chosen with ``path.use(compiled)``; the default rule after."""
    yield kernels
    kernels.use(None)


def assert_same_trace(compiled: Trace, reference: Trace) -> None:
    """Every array of the two traces equal to 1e-9, and the peak force."""
    for field in dataclasses.fields(Trace):
        value = getattr(reference, field.name)
        if isinstance(value, np.ndarray):
            np.testing.assert_allclose(
                getattr(compiled, field.name), value, rtol=1e-9, atol=1e-12, err_msg=field.name
            )
    assert compiled.peak_force_n == pytest.approx(reference.peak_force_n, rel=1e-9)


def both_paths(path, run):
    """``run()`` on the compiled kernels and on the Python path."""
    path.use(True)
    compiled = run()
    path.use(False)
    return compiled, run()


@pytest.mark.parametrize(
    ("guidance", "seconds"),
    # unguided (the hand's period), an impedance (no servo-rate law), ``skill`` (its law
    # compiled), ``paper`` (guides from 20 s), ``canceller`` (a law with no compiled form:
    # the Python path on both)
    [("none", 4.0), ("damping", 4.0), ("skill", 6.0), ("paper", 20.5), ("canceller", 3.0)],
)
def test_a_run_on_the_kernels_is_the_run_on_the_python_path(path, guidance, seconds):
    config = trial_config("squiggly", "left", guidance=guidance, seed=5, duration_s=seconds)
    compiled, reference = both_paths(path, lambda: Session(config).run())
    assert_same_trace(compiled, reference)
    assert np.abs(reference.device_force).max() > 0 or guidance == "none"
    path.use(True)
    session = Session(config)
    session.start()
    assert (session.compiled_law() is None) == (guidance == "canceller")


def test_a_batch_on_the_kernels_is_the_batch_on_the_python_path(path):
    """Compiled periods, one trial at a time, against the Python batch's lock-step."""
    configs = [
        trial_config("squiggly", hand, guidance=guidance, seed=k, duration_s=5.0)
        for k, (hand, guidance) in enumerate(
            [("left", "skill"), ("right", "skill"), ("left", "damping"), ("right", "fixture")]
        )
    ]
    compiled, reference = both_paths(path, lambda: BatchSession(configs).run())
    for one, other in zip(compiled, reference, strict=True):
        assert_same_trace(one, other)


class Explodes(GuidancePolicy):
    """An impedance whose stiffness turns infinite at sample 40: a non-finite force."""

    name = "explodes"

    def command(self, observation):
        if observation.index < 20:
            return ForceCommand(np.zeros(3))
        stiffness = np.inf if observation.index == 40 else 50.0
        return ImpedanceCommand(observation.encoder_history[-1], np.full(3, stiffness), 1.0)


def test_a_non_finite_force_stops_both_paths_alike(path):
    config = trial_config("squiggly", "right", seed=2, duration_s=3.0)

    def diverge():
        with pytest.raises(SimulationDiverged) as stopped:
            Session(config, Explodes()).run()
        return stopped.value

    compiled, reference = both_paths(path, diverge)
    assert "non-finite device force command" in str(compiled)
    assert str(compiled) == str(reference)
    assert_same_trace(compiled.trace, reference.trace)


def test_the_skill_transfer_descends_alike_on_both_paths(path):
    model = load_skillnet(None)
    mentor = mentors.load("squiggly-expert", model.config.window)
    trace = Session(trial_config("squiggly", "left", seed=1, duration_s=21.0)).run()
    windows = np.array([trace.measured[:600], trace.measured[-600:]])
    transfer = make_transfer(model, mentor, SkillTransferConfig(max_iterations=35))
    compiled, reference = both_paths(path, lambda: transfer.enhance_batch(windows))
    for one, other in zip(compiled, reference, strict=True):
        np.testing.assert_allclose(one.enhanced, other.enhanced, rtol=1e-9, atol=1e-15)
        assert (one.iterations, one.stop_reason) == (other.iterations, other.stop_reason)
        assert one.expert_after == other.expert_after


def test_the_environment_variable_keeps_runs_on_the_python_path(monkeypatch, path):
    path.use(None)
    monkeypatch.setenv(kernels.ENVIRONMENT, "python")
    assert not kernels.enabled()
    monkeypatch.setenv(kernels.ENVIRONMENT, "")
    assert kernels.enabled()
    assert hasattr(kernels.servo_period, "signatures")  # numba's dispatcher, not Python


def test_importing_skillsim_does_not_import_numba():
    """numba is imported when a kernel is first needed, not by ``import skillsim`` (a
    command that only checks its arguments does not pay for it)."""
    code = "import sys, skillsim; print('numba' in sys.modules)"
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.stdout.strip() == "False", result.stderr
