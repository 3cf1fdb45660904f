"""Which graded skill score to ship: every input x target of ``skillsim.skillnet.score``
trained on the same graded cohort and measured four ways, beside the paper's SkillNet.

1. **held-out graded subjects**: Pearson r and RMSE of the subject's mean score against its
   true score (the definition the model was trained for);
2. **expert vs novice**: window and subject accuracy (score >= 0.5 = expert) on the paper's
   held-out test cohort (100 experts, 100 novices, the paper's four tasks), beside SkillNet's;
3. **sees learning**: over the unguided trials of novice learners practising squiggly
   (``skillsim course`` with no guidance: pre-test, practice, post, retention), Pearson r of
   the trial's score with its true tracking RMSE, with the learner's true learnable skill
   (``true_skill``: :func:`skillsim.cohort.learnable_skill`), and the share of learners
   whose score improves from pre-test to retention; the same for SkillNet's P(expert) and
   log-odds and the objective measures;
4. **cost**: training time on this machine (2 threads).

Run: ``python benchmarks/score_alternatives.py [--out docs/score]`` (about 25 min on 2 cores
with the cohorts cached; it simulates them otherwise). Writes ``alternatives.json``.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from skillsim import cohort, course, scoring
from skillsim.skillnet import score
from skillsim.skillnet.data import sliding_windows
from skillsim.skillnet.model import expert_scores
from skillsim.skillnet.train import TrainConfig, evaluate
from skillsim.trace import Trace, summary

#: the graded cohort of the shipped score (its checkpoint's command): seed, subjects, test
SIZES = (0, 240, 100)
MEASURES = ("expert_prob", "expert_logit", "economy_of_motion", "sparc", "lag_ms")


def ceiling(graded: dict) -> dict[str, float]:
    """How well a least-squares line on the subjects' *true* parameters (log amplitudes,
    gain, delay) predicts each target on the held-out graded subjects: Pearson r, the most a
    score could reach from what the cohort draws (the traits' own spread hides the rest)."""

    def table(trials: list) -> tuple[np.ndarray, np.ndarray]:
        people = {t.subject: t for t in trials}
        rows, weights = [], []
        for t in people.values():
            hand = people_hand[t.subject]
            rows.append([
                np.log(hand.jerk_amp_m), np.log(hand.wander_amp_m), hand.feedforward_gain,
                np.log(hand.tremor_amp_m), np.log(hand.noise_amp_m), hand.delay_s, 1.0,
            ])  # fmt: skip
            weights.append(t.weights)
        return np.array(rows), np.array(weights)

    people_hand = {
        person.name: person.profile
        for split in ("train", "test")
        for person in cohort.subjects(cohort.graded_splits(*SIZES)[split])
    }
    fit_x, fit_w = table(graded["train"][1])
    test_x, test_w = table(graded["test"][1])
    out = {}
    for target in score.TARGETS:
        truth = [
            np.array([score.true_score(tuple(w), target) for w in ws]) for ws in (fit_w, test_w)
        ]
        coefficients = np.linalg.lstsq(fit_x, truth[0], rcond=None)[0]
        out[target] = float(np.corrcoef(test_x @ coefficients, truth[1])[0, 1])
    return out


def learning_traces(learners: int) -> list[tuple[dict, Trace]]:
    """The unguided novice course's trials on its practice scenario: (row, trace), the row
    holding what ``trials.csv`` would (SkillNet's figures, the objective measures, the true
    state), measured without the graded score (which is what is being chosen)."""
    config = course.CourseConfig(
        policies=("none",), hand="cohort:novice", learners=learners, sessions=4, trials=5
    )
    protocol = config.protocol()
    out = []
    for k in range(learners):
        learner = course.LearnerCourse(protocol, protocol.groups[0], k)
        for step in learner.protocol_steps():
            session, head = learner.session(step)
            trace = session.run()
            probs, logits = expert_scores(
                scoring.skillnet(""), sliding_windows(trace.measured, 600, 600)
            )
            row = {
                **head,
                **summary(trace),
                "expert_prob": float(probs.mean()),
                "expert_logit": float(logits.mean()),
                "true_skill": cohort.learnable_skill(session.config.hand),
            }
            learner.learner.learn(session, trace)
            if row["scenario"] == config.scenario:
                out.append((row, trace))
    return out


def sees_learning(
    values: np.ndarray, rows: list[dict], skills: np.ndarray, better: int = 1
) -> dict[str, float]:
    """r with tracking RMSE and with the true skill, and the share of learners improving
    (``better``: +1 higher is better, -1 lower) from pre-test to retention."""
    rmse = np.array([r["tracking_rmse_mm"] for r in rows])
    improving = []
    for learner in sorted({r["learner"] for r in rows}):
        mine = {r["block"]: v for r, v in zip(rows, values, strict=True) if r["learner"] == learner}
        improving.append(better * (mine["retention"] - mine["pre"]) > 0)
    return {
        "r_tracking_rmse": float(np.corrcoef(values, rmse)[0, 1]),
        "r_true_skill": float(np.corrcoef(values, skills)[0, 1]),
        "improving_pre_to_retention": float(np.mean(improving)),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=None, help="write alternatives.json here")
    parser.add_argument("--learners", type=int, default=12)
    args = parser.parse_args()
    graded = cohort.synthetic_sets(*SIZES, graded=True)
    paper_test = cohort.generate(cohort.synthetic_splits(0, 150, 100)["test"])
    skillnet = scoring.skillnet("")
    course_trials = learning_traces(args.learners)
    rows = [r for r, _ in course_trials]
    skills = np.array([r["true_skill"] for r in rows])
    results: dict = {
        "paper": evaluate(skillnet, paper_test),
        "ceiling_subject_r": ceiling(graded),
        "measures": {},
        "models": [],
    }
    print("ceiling", results["ceiling_subject_r"], flush=True)
    for key in MEASURES:
        values = np.array([r[key] for r in rows], dtype=float)
        better = course.LEARNING_MEASURES[key]
        results["measures"][key] = sees_learning(values, rows, skills, better)
        print(key, results["measures"][key], flush=True)
    for target in score.TARGETS:
        for kind in score.INPUTS:
            config = score.ScoreConfig(input=kind, target=target)
            fit, val, test = (
                score.score_windows(graded[split][1], cohort.trial_target, config)
                for split in ("train", "val", "test")
            )
            start = time.perf_counter()
            model, history = score.train(fit, val, config, TrainConfig())
            seconds = time.perf_counter() - start
            values = np.array(
                [score.trial_score(model, t.measured, t.target) for _, t in course_trials]
            )
            entry = {
                "input": kind,
                "target": target,
                "train_s": seconds,
                "epochs": len(history.val_loss),
                "best_epoch": history.best_epoch,
                "held_out": score.evaluate(model, test),
                "expert_vs_novice": score.class_accuracy(model, paper_test, cohort.trial_target),
                "sees_learning": sees_learning(values, rows, skills),
            }
            results["models"].append(entry)
            print(json.dumps(entry), flush=True)
            if args.out is not None:  # after each model: an interrupted run keeps them
                args.out.mkdir(parents=True, exist_ok=True)
                (args.out / "alternatives.json").write_text(json.dumps(results, indent=2) + "\n")


if __name__ == "__main__":
    main()
