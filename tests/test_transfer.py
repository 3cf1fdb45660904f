"""Skill transfer: the paper's method literally, the product's bounded method, bad input."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from skillsim import mentors, metrics
from skillsim.guidance import load_skillnet
from skillsim.skillnet.data import DataError
from skillsim.transfer import (
    STOP_BOUND,
    STOP_CAP,
    STOP_ITERATIONS,
    STOP_TARGET,
    PaperTransfer,
    PaperTransferConfig,
    SkillTransfer,
    SkillTransferConfig,
    TransferError,
    deviation_schedule,
    evaluate,
    make_transfer,
)
from tests.conftest import session_config


@pytest.fixture(scope="module")
def model():
    return load_skillnet()


@pytest.fixture(scope="module")
def mentor():
    return mentors.load("squiggly-expert")


@pytest.fixture(scope="module")
def left_window():
    from skillsim.session import Session

    return Session(session_config(hand="left", seed=1, duration=40.0)).run().measured[600:1200]


def test_library_mentors_are_deterministic_and_expert(model, mentor):
    again = mentors.simulate("squiggly", "expert")
    np.testing.assert_array_equal(mentor, again)
    engine = make_transfer(model, mentor, SkillTransferConfig())
    assert engine.mentor_expert > 0.9
    assert "squiggly-right" in mentors.names()


def test_paper_method_is_one_literal_gradient_step(model, mentor, left_window):
    import torch

    config = PaperTransferConfig()
    result = make_transfer(model, mentor, config)(left_window)
    # the same step by hand: at C = N only beta * L_skill has a gradient
    engine = make_transfer(model, mentor, config)
    c = torch.tensor(left_window.T[None], dtype=torch.float32, requires_grad=True)
    loss = config.beta * engine.skill_loss(model(c).features)
    (grad,) = torch.autograd.grad(loss, c)
    expected = (c - config.step * grad).detach()[0].T.double().numpy()
    np.testing.assert_allclose(result.enhanced, expected, atol=1e-7)
    assert result.stop_reason == STOP_ITERATIONS and result.iterations == 1
    # lambda = 0.1 on metres moves C far beyond the paper's 1 mm
    assert metrics.deviation(result.enhanced, left_window)[0] > 1e-2


def test_paper_latent_intention_acts_from_the_second_step(model, mentor, left_window):
    """Both intention terms are zero with a zero gradient at C = N, so the first step is the
    same; from the second on, the latent form pulls f_C (not C) back toward f_N."""

    def enhanced(intention: str, iterations: int) -> np.ndarray:
        config = PaperTransferConfig(intention=intention, iterations=iterations, step=1e-5)
        result = make_transfer(model, mentor, config)(left_window)
        assert result.iterations == iterations
        return result.enhanced

    np.testing.assert_array_equal(enhanced("latent", 1), enhanced("trajectory", 1))
    assert np.abs(enhanced("latent", 2) - enhanced("trajectory", 2)).max() > 1e-5


def test_skill_method_meets_its_goal_on_a_left_hand_window(model, mentor, left_window):
    figures = evaluate(make_transfer(model, mentor, SkillTransferConfig()), left_window)
    assert figures["stop_reason"] == STOP_TARGET
    assert figures["skill_enhancement_pct"] >= 20
    assert figures["max_deviation_mm"] <= 1.0
    assert figures["tremor_after"] < figures["tremor_before"]
    assert figures["noise_after"] < figures["noise_before"]


def test_skill_method_reports_the_iteration_cap_and_the_bound(model, mentor, left_window):
    config = SkillTransferConfig(target_gain_pct=100.0, max_iterations=25)
    result = make_transfer(model, mentor, config)(left_window)
    assert result.stop_reason == STOP_CAP and result.iterations == 25
    config = SkillTransferConfig(target_gain_pct=100.0, max_deviation_m=1e-4)
    result = make_transfer(model, mentor, config)(left_window)
    assert result.stop_reason == STOP_BOUND and result.bound_m == pytest.approx(1e-4)
    assert result.iterations == config.steps_per_bound * len(deviation_schedule(config))


def test_deviation_schedule_grows_to_the_bound():
    bounds = deviation_schedule(SkillTransferConfig())
    assert bounds[0] == pytest.approx(5e-5) and bounds[-1] == pytest.approx(1e-3)
    assert np.all(np.diff(bounds) > 0)
    assert deviation_schedule(SkillTransferConfig(start_deviation_m=2e-3)).tolist() == [1e-3]


def test_skill_method_beats_a_lowpass_at_the_same_deviation_on_tremor(model, mentor, left_window):
    figures = evaluate(make_transfer(model, mentor, SkillTransferConfig()), left_window)
    windows = figures["windows"]
    assert windows["C"]["tremor_mm"] < 0.8 * windows["lowpass"]["tremor_mm"]


@settings(max_examples=15, deadline=None)
@given(
    seed=st.integers(0, 2**31 - 1),
    bound_mm=st.floats(0.001, 2.0),
    scale_mm=st.floats(0.001, 50.0),
    weight=st.sampled_from([0.0, 1.0, 100.0]),
)
def test_deviation_bound_holds_for_any_window_and_parameters(
    model, mentor, seed, bound_mm, scale_mm, weight
):
    rng = np.random.default_rng(seed)
    window = 0.25 + 1e-3 * scale_mm * np.cumsum(rng.standard_normal((600, 3)), axis=0) / 20
    config = SkillTransferConfig(
        max_deviation_m=1e-3 * bound_mm, skill_weight=weight, max_iterations=12
    )
    result = make_transfer(model, mentor, config)(window)
    distance = np.linalg.norm(result.enhanced - window, axis=1)
    assert distance.max() <= 1e-3 * bound_mm * (1 + 1e-9)
    assert np.isfinite(result.enhanced).all()


@pytest.mark.parametrize(
    ("window", "message"),
    [
        (np.zeros((599, 3)), "599 samples"),
        (np.zeros((601, 3)), "exactly 600"),
        (np.zeros((600, 2)), "T x 3"),
        (np.full((600, 3), np.nan), "not finite"),
    ],
)
def test_bad_trainee_windows_are_clear_errors(model, mentor, window, message):
    with pytest.raises(DataError, match=message):
        make_transfer(model, mentor, SkillTransferConfig())(window)


def test_bad_mentor_is_a_clear_error(model):
    with pytest.raises(DataError, match="mentor"):
        make_transfer(model, np.zeros((100, 3)), SkillTransferConfig())
    bad = np.zeros((600, 3))
    bad[5, 1] = np.inf
    with pytest.raises(DataError, match="mentor: row 6"):
        make_transfer(model, bad, SkillTransferConfig())


def test_a_failing_transfer_stops_a_guided_run_as_diverged():
    from skillsim.policy import GuidancePolicy
    from skillsim.session import Session, SimulationDiverged

    class Failing(GuidancePolicy):
        def command(self, observation):
            if observation.time >= 1.0:
                raise TransferError("the paper transfer produced a non-finite window")
            return super().command(observation)

    with pytest.raises(SimulationDiverged, match="non-finite window") as caught:
        Session(session_config(duration=3.0), Failing()).run()
    assert len(caught.value.trace.time) == 31


def test_each_config_picks_its_own_method(model, mentor):
    assert type(make_transfer(model, mentor, PaperTransferConfig())) is PaperTransfer
    assert type(make_transfer(model, mentor, SkillTransferConfig())) is SkillTransfer
