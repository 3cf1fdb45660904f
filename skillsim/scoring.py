"""How expert a trial looks: the paper's SkillNet and the graded skill score, per trial.

``assess`` gives a trace's SkillNet P(expert) and log-odds and its graded skill score
(``skillsim.skillnet.score``), each the mean over the trace's back-to-back 20 s windows (None
if shorter than one). The models are loaded once per process.
"""

from __future__ import annotations

import functools
from typing import Any

import numpy as np

from skillsim.guidance import load_skillnet
from skillsim.skillnet.checkpoint import load_score
from skillsim.skillnet.data import sliding_windows
from skillsim.skillnet.model import SkillNet, expert_scores
from skillsim.skillnet.score import ScoreNet, trial_score
from skillsim.trace import Trace


@functools.cache
def skillnet(weights: str) -> SkillNet:
    """SkillNet from ``weights`` ("" = the shipped weights), loaded once per process."""
    return load_skillnet(weights or None)


@functools.cache
def skill_score_model(weights: str = "") -> ScoreNet:
    """The graded skill score from ``weights`` ("" = the shipped weights), loaded once."""
    return load_score(weights or None)[0]


def assess(trace: Trace, weights: str = "") -> dict[str, Any]:
    """``expert_prob`` (SkillNet's mean P(expert), ``weights``; "" = the shipped ones),
    ``expert_logit`` (the mean of its windows' log-odds, nats) and ``skill_score`` (the graded
    score's mean, 0 novice to 1 expert) over ``trace``'s back-to-back 20 s windows; None each
    if the trace is shorter than one window."""
    model = skillnet(weights)
    window = model.config.window
    figures: dict[str, Any] = dict.fromkeys(("expert_prob", "expert_logit", "skill_score"))
    if len(trace.time) < window:
        return figures
    probs, logits = expert_scores(model, sliding_windows(trace.measured, window, window))
    figures["expert_prob"] = float(probs.mean())
    figures["expert_logit"] = float(np.mean(logits))
    figures["skill_score"] = trial_score(skill_score_model(), trace.measured, trace.target)
    return figures
