"""The shipped SkillNet on held-out synthetic subjects, the dominant-hand experiment, and
the properties the issue pins (fixed seeds, real simulator runs)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from skillsim import cohort, metrics
from skillsim.skillnet import data
from skillsim.skillnet.checkpoint import DEFAULT_WEIGHTS, load_checkpoint
from skillsim.skillnet.model import EXPERT, expert_probability
from skillsim.skillnet.train import accuracies, reference_accuracy
from tests.conftest import WINDOW

pytestmark = pytest.mark.slow

#: the held-out split `skillsim train` evaluates on: seeds never used in training
HELD_OUT = cohort.CohortConfig(subjects_per_class=100, seed=0, split="test")


@pytest.fixture(scope="module")
def model():
    return load_checkpoint(DEFAULT_WEIGHTS)[0]


@pytest.fixture(scope="module")
def held_out():
    return cohort.generate(HELD_OUT)


@pytest.fixture(scope="module")
def held_out_windows(held_out):
    return data.windows_of(held_out, WINDOW, 30)


def test_training_and_held_out_subjects_never_share_a_seed():
    train = {s.seed for s in cohort.subjects(cohort.CohortConfig(split="train"))}
    val = {s.seed for s in cohort.subjects(cohort.CohortConfig(split="val", subjects_per_class=25))}
    test = {s.seed for s in cohort.subjects(HELD_OUT)}
    assert not (train & test) and not (val & test) and not (train & val)


def test_held_out_accuracy_is_pinned_and_at_least_the_reference(model, held_out, held_out_windows):
    skillnet = accuracies(expert_probability(model, held_out_windows.x), held_out_windows)
    assert skillnet["subjects"] == 200 and skillnet["windows"] == 8800
    # measured 0.935 / 0.945 (the paper's 98 % is not reached: the synthetic classes overlap,
    # see docs/skill.md); pinned a little below to absorb floating-point differences
    assert skillnet["window_accuracy"] >= 0.925
    assert skillnet["subject_accuracy"] >= 0.93
    # the reference has 8 parameters: the first 40 training subjects per class are plenty
    # (`skillsim train --report` fits it on all 150 and gets the same 0.92)
    train = cohort.generate(cohort.CohortConfig(subjects_per_class=40, split="train"))
    reference = reference_accuracy(train, held_out, WINDOW)
    assert skillnet["window_accuracy"] >= reference["window_accuracy"]
    assert skillnet["subject_accuracy"] >= reference["subject_accuracy"]
    # and against the reference fitted on all 150 training subjects, recorded at training time
    recorded = load_checkpoint(DEFAULT_WEIGHTS)[1]["metrics"]["reference"]
    assert skillnet["window_accuracy"] >= recorded["window_accuracy"]
    assert skillnet["subject_accuracy"] >= recorded["subject_accuracy"]


def test_the_cohort_is_not_separable_by_tremor_alone(held_out_windows):
    samples = np.swapaxes(held_out_windows.x, 1, 2)
    tremor = metrics.band_rms(samples, 30.0, metrics.TREMOR_BAND_HZ)
    expert = held_out_windows.y == EXPERT
    # the best threshold, chosen on the test windows themselves (an upper bound)
    best = max(np.mean((tremor < t) == expert) for t in np.quantile(tremor, np.linspace(0, 1, 401)))
    assert best < 0.90


def test_axis_permutation_invariance_is_learned(model, held_out_windows):
    pick = np.random.default_rng(0).choice(len(held_out_windows.y), 1500, replace=False)
    permuted = data.permute_axes(held_out_windows.x[pick])
    probs = np.stack([expert_probability(model, p) for p in permuted])
    assert np.abs(probs[1:] - probs[0]).mean() < 0.05


def test_dominant_hand_is_rated_more_expert_on_an_unseen_task(model):
    # the paper's experiment: 5 users x 6 trials of the squiggly line (never in training),
    # each trial with the right (dominant) and the left hand, same trial seeds
    config = cohort.CohortConfig(
        subjects_per_class=5,
        classes=("population",),
        tasks=("squiggly",),
        trial_s=60.0,
        trials_per_task=6,
        split="dominant-hand",
    )
    assert "squiggly" not in cohort.TRAINING_TASKS
    right = cohort.generate(config)
    left = cohort.generate(dataclasses.replace(config, hand="non_dominant"))

    def confidence(trial):
        return expert_probability(model, data.sliding_windows(trial.positions, WINDOW, 30)).mean()

    pairs = [(confidence(a), confidence(b)) for a, b in zip(right, left, strict=True)]
    assert len(pairs) == 30
    assert sum(dominant > other for dominant, other in pairs) >= 29
