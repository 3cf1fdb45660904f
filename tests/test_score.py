"""The graded skill score: its cohort, its network, its checkpoint, and what it says of real
simulated hands and learners."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from skillsim import cohort, scoring, session
from skillsim.skillnet import score
from skillsim.skillnet.checkpoint import (
    DEFAULT_WEIGHTS,
    CheckpointError,
    load_score,
    save_checkpoint,
)
from skillsim.trainee import HandProfile
from tests.conftest import run_cli


def test_the_network_takes_the_inputs_its_config_names():
    rng = np.random.default_rng(0)
    for kind, channels in (("hand", 3), ("error", 3), ("both", 6)):
        model = score.ScoreNet(score.ScoreConfig(input=kind)).eval()
        logits = model(
            torch.as_tensor(rng.normal(0, 1e-3, (2, channels, 600)), dtype=torch.float32)
        )
        assert logits.shape == (2,) and torch.isfinite(logits).all()
    with pytest.raises(ValueError, match=r"\(B, 6, 600\)"):
        score.ScoreNet(score.ScoreConfig(input="both"))(torch.zeros(1, 3, 600))


def test_model_input_and_true_score():
    tip = np.arange(12.0).reshape(4, 3)
    target = np.ones((4, 3))
    assert np.array_equal(score.model_input(tip, target, "hand"), tip)
    assert np.array_equal(score.model_input(tip, target, "error"), tip - 1)
    assert score.model_input(tip, target, "both").shape == (4, 6)
    assert score.true_score((0.2, 0.6), "learnable") == pytest.approx(0.8)
    assert score.true_score((0.2, 0.6), "all") == pytest.approx(0.6)


def test_augmentation_permutes_both_stacked_signals_alike():
    rng = np.random.default_rng(1)
    x = rng.normal(size=(64, 6, 5))
    x[:, 3:] = 10 * x[:, :3]  # the second signal a multiple of the first, axis by axis
    out = score._augment(x, np.random.default_rng(2))
    assert np.allclose(out[:, 3:], 10 * out[:, :3])
    assert not np.allclose(out[:, :3], x[:, :3])  # some windows were permuted


def test_graded_subjects_place_the_learnable_traits_by_their_own_weight():
    config = cohort.CohortConfig(
        subjects_per_class=300, classes=("graded",), tasks=cohort.GRADED_TASKS, split="t"
    )
    people = cohort.subjects(config)
    learnable = np.array([p.weights[0] for p in people])
    fixed = np.array([p.weights[1] for p in people])
    jerk = np.log([p.profile.jerk_amp_m for p in people])
    tremor = np.log([p.profile.tremor_amp_m for p in people])
    assert learnable.min() >= 0 and learnable.max() <= 1
    assert np.corrcoef(learnable, jerk)[0, 1] > 0.5  # ln 3 against 0.45: r = 0.58 expected
    assert abs(np.corrcoef(fixed, jerk)[0, 1]) < 0.15  # the weights are independent
    # tremor's medians differ by ln(130 / 70) against a spread of 0.4: r = 0.41 expected
    assert np.corrcoef(fixed, tremor)[0, 1] > 0.3
    assert abs(np.corrcoef(learnable, tremor)[0, 1]) < 0.15


@pytest.mark.parametrize("weight", [0.0, 0.3, 1.0])
def test_learnable_skill_inverts_the_cohort_interpolation(weight):
    def between(expert: float, novice: float, log: bool) -> float:
        if log:
            return math.exp((1 - weight) * math.log(expert) + weight * math.log(novice))
        return (1 - weight) * expert + weight * novice

    hand = HandProfile(
        jerk_amp_m=between(1.5e-4, 4.5e-4, True),
        wander_amp_m=between(3e-4, 7e-4, True),
        feedforward_gain=between(0.93, 0.78, False),
    )
    assert cohort.learnable_skill(hand) == pytest.approx(1 - weight, abs=1e-12)


def test_the_shipped_score_ranks_simulated_hands_and_its_checkpoint_documents_it():
    _, meta = load_score()
    assert meta["model"]["input"] in score.INPUTS and meta["command"].startswith("skillsim train")
    metrics = meta["metrics"]  # the figures docs/skill.md quotes, pinned
    assert metrics["held_out_graded"]["subject_r"] == pytest.approx(0.622, abs=1e-3)
    assert metrics["expert_vs_novice"]["subject_accuracy"] == pytest.approx(0.89)
    assert metrics["skillnet_expert_vs_novice"]["subject_accuracy"] == pytest.approx(0.945)
    scores = {}
    for hand in ("expert", "right", "novice"):
        trace = session.run(session.trial_config("squiggly", hand, seed=4, duration_s=20.0))
        scores[hand] = scoring.assess(trace)["skill_score"]
    assert scores["expert"] > scores["right"] > scores["novice"]
    assert scores["expert"] - scores["novice"] > 0.3


def test_a_score_checkpoint_round_trips_and_a_skillnet_one_is_refused(tmp_path):
    model = score.ScoreNet(score.ScoreConfig(input="both", target="all")).eval()
    save_checkpoint(model, tmp_path / "skill_score", {"command": "test"})
    loaded, meta = load_score(tmp_path)
    assert meta["model"]["input"] == "both" and loaded.config == model.config
    x = torch.zeros(1, 6, 600).normal_(0, 1e-3)
    assert torch.equal(loaded(x), model(x))
    with pytest.raises(CheckpointError, match=r"skillnet\.json"):
        load_score(DEFAULT_WEIGHTS)


def test_assess_reports_the_log_odds_beside_the_probability(tmp_path, capsys):
    from tests.conftest import strict_json

    path = tmp_path / "assess.json"
    code, out, _ = run_cli(["assess", "--duration", "40", "--json", str(path)], capsys)
    data = strict_json(path)
    assert code == 0 and "log-odds" in out
    windows = data["windows"]
    assert len(windows) == 2
    for row in windows:
        p = row["expert_prob"]
        if 1e-6 < p < 1 - 1e-6:  # float32 probabilities: their log-odds hold where not saturated
            assert row["expert_logit"] == pytest.approx(math.log(p / (1 - p)), abs=1e-3)
    assert data["expert_logit"] == pytest.approx(np.mean([w["expert_logit"] for w in windows]))


@pytest.mark.slow
def test_train_the_score_on_a_small_graded_cohort(tmp_path, capsys):
    out = tmp_path / "score"
    args = ["train", "--model", "score", "--input", "both", "--subjects", "4",
            "--test-subjects", "2", "--epochs", "1", "--out", str(out)]  # fmt: skip
    code, stdout, _ = run_cli(args, capsys)
    assert code == 0 and "SkillNet: subject accuracy" in stdout
    model, meta = load_score(out)
    assert model.config.input == "both"
    assert meta["data"]["train"]["tasks"] == sorted(cohort.GRADED_TASKS)
    assert meta["data"]["train"]["subjects"] == 4 and meta["data"]["test"]["subjects"] == 2
    assert set(meta["metrics"]) >= {"held_out_graded", "expert_vs_novice"}


def test_the_score_needs_synthetic_data(capsys, tmp_path):
    code, _, err = run_cli(
        [
            "train",
            "--model",
            "score",
            "--data",
            f"jigsaws:{tmp_path}",
            "--out",
            str(tmp_path / "o"),
        ],
        capsys,
    )
    assert code == 2 and "--model score" in err and len(err.strip().splitlines()) == 1
