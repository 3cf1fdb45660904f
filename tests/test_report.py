"""The reproduced claims that the implementation meets, pinned with fixed seeds (small sizes
of the experiments behind `skillsim reproduce`)."""

from __future__ import annotations

import pytest

from skillsim import report
from skillsim.guidance import load_skillnet


@pytest.fixture(scope="module")
def model():
    return load_skillnet()


def test_fig5_claims_mentor_and_trainee_skill(model):
    results = report.mentors_experiment(model, report.ReproduceConfig(windows=15))
    claims = results["claims"]
    assert claims["skill"]["more expert mentor gives more enhancement"] == "holds"
    assert claims["skill"]["more skilled trainee needs less deviation"] == "holds"
    # the paper's transfer ignores the mentor (a tie), and SkillNet's ceiling keeps the more
    # skilled trainee from gaining more: both reported, not hidden
    assert claims["paper"]["more expert mentor gives more enhancement"] == "tie"
    assert claims["skill"]["more skilled trainee gains more"] == "does not hold"
    assert (
        results["mentor_expert_prob"]["squiggly-expert"]
        > (results["mentor_expert_prob"]["squiggly-right"])
    )


def test_fig6_transfer_on_left_hand_windows(model):
    windows = report.squiggly_windows("left", 6, seed=100)
    summaries = {
        method: report.transfer_summary(report.transfer_rows(model, windows, method))
        for method in report.METHODS
    }
    skill, paper = summaries["skill"], summaries["paper"]
    assert skill["skill_enhancement_pct"] >= 20 and skill["max_deviation_mm_worst"] <= 1.0
    assert skill["tremor_and_noise_below_N"] == 1.0
    assert skill["tremor_below_lowpass"] == 1.0  # at the same max deviation
    assert skill["apen_change"] < 0
    assert paper["max_deviation_mm"] > 10  # lambda = 0.1 on metres: far beyond 1 mm
    assert paper["skill_enhancement_pct"] < skill["skill_enhancement_pct"]


def test_fig6a_right_hand_rated_more_expert(model):
    results = report.hands_experiment(report.ReproduceConfig(users=2, trials=2))
    assert results["right_more_expert"] == results["total"] == 4
