"""Which published findings a course study reproduces: the tests of docs/course/README.md.

    python examples/course_findings.py docs/course/novice docs/course/right > findings.md

Reads ``trials.csv`` and ``summary.json`` of a study of a less-skilled (first folder) and an
initially skilled (second folder) group that both ran ``none``, ``fixture``, ``damping``,
``fading``, ``assist-as-needed`` and ``error-augmentation``, and prints markdown: each finding,
the figures that test it, and whether it holds. A difference "holds" when it is larger than
twice its standard error over the paired learners; the criteria were written before the study.
"""

from __future__ import annotations

import csv
import json
import math
import sys
from pathlib import Path

import numpy as np


def load(folder: Path) -> tuple[list[dict], dict]:
    """The rows (numbers parsed) and the summary of a study folder."""
    with (folder / "trials.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    for row in rows:
        for key, value in row.items():
            try:
                row[key] = float(value)
            except ValueError:
                row[key] = None if value == "" else value
    return rows, json.loads((folder / "summary.json").read_text())


def test_rows(
    rows: list[dict], policy: str, phase: str, scenario: str, trial: int = 0
) -> np.ndarray:
    """One figure per learner: tracking RMSE of ``phase`` on ``scenario``."""
    mine = [
        r
        for r in rows
        if r["policy"] == policy
        and r["phase"] == phase
        and r["scenario"] == scenario
        and r["trial"] == trial
    ]
    return np.array([r["tracking_rmse_mm"] for r in sorted(mine, key=lambda r: r["learner"])])


def paired(a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    """Mean and standard error of a - b over learners."""
    d = a - b
    return float(d.mean()), float(d.std(ddof=1) / math.sqrt(len(d)))


def fit(curve: np.ndarray, form: str) -> float:
    """Least-squares SSE of y = c + a f(t) for the best rate (grid), f = exp(-t/tau) or
    (t + 1)^-b."""
    t = np.arange(len(curve), dtype=float)
    best = math.inf
    for rate in np.geomspace(0.05, 100.0, 400):
        f = np.exp(-t / rate) if form == "exponential" else (t + 1.0) ** (-1.0 / rate)
        design = np.stack([np.ones_like(t), f], axis=1)
        coefficients, *_ = np.linalg.lstsq(design, curve, rcond=None)
        best = min(best, float(np.sum((design @ coefficients - curve) ** 2)))
    return best


def verdict(holds: bool) -> str:
    return "**holds**" if holds else "**does not hold**"


def main(novice_folder: str, skilled_folder: str) -> None:
    groups = {"novice": load(Path(novice_folder)), "skilled": load(Path(skilled_folder))}
    lines = ["# Findings of the course study", ""]
    for name, (rows, summary) in groups.items():
        config = summary["config"]
        practice, transfer = config["scenario"], config["transfer_scenario"]

        def rmse(policy, phase, scenario=practice, trial=0, rows=rows):
            return test_rows(rows, policy, phase, scenario, trial)

        lines += [
            f"## {name} learners (`--hand {config['hand']}`, {len(rmse('none', 'pre'))} learners)",
            "",
        ]
        # 1. unguided practice: exponential curve, retention keeps most, transfer keeps part
        curve = np.array([m for m, _ in summary["policies"]["none"]["practice_curve_mm"]])
        sse_exp, sse_pow = fit(curve, "exponential"), fit(curve, "power")
        pre, post, kept = rmse("none", "pre"), rmse("none", "post"), rmse("none", "retention")
        learned, retained = paired(pre, post), paired(pre, kept)
        fraction = retained[0] / learned[0] if learned[0] > 0 else math.nan
        pre_t = rmse("none", "pre", transfer, 1)
        gain_t = paired(pre_t, rmse("none", "transfer", transfer))
        relative_t = gain_t[0] / float(pre_t.mean())
        relative_p = retained[0] / float(pre.mean())
        lines += [
            "1. **Unguided practice.** Practice curve (mean over learners, mm): "
            + ", ".join(f"{v:.3f}" for v in curve)
            + f". SSE of an exponential fit {sse_exp:.4f}, of a power law {sse_pow:.4f}. "
            f"Gain pre - post {learned[0]:.3f} ± {learned[1]:.3f} mm (mean ± SE), kept at "
            f"retention {retained[0]:.3f} ± {retained[1]:.3f} mm ({100 * fraction:.0f} %). "
            f"Transfer gain {gain_t[0]:.3f} ± {gain_t[1]:.3f} mm ({100 * relative_t:.0f} % of "
            f"the transfer pre-test, against {100 * relative_p:.0f} % on the practised task).",
            f"   - error falls along an exponential (better than a power law): "
            f"{verdict(curve[0] > curve[-1] and sse_exp <= sse_pow)}",
            f"   - retention keeps most but not all: {verdict(0.5 <= fraction < 1.0)}",
            f"   - the transfer task keeps part: "
            f"{verdict(gain_t[0] > 2 * gain_t[1] and relative_t < relative_p)}",
        ]
        # 2. the viscous field's after-effect and its washout
        along = {
            p: np.array(
                [
                    [
                        r["along_track_mm"]
                        for r in rows
                        if r["policy"] == p and r["phase"] == "post" and r["trial"] == k
                    ]
                    for k in range(int(config["post_trials"]))
                ]
            )
            for p in ("none", "damping")
        }
        effect = [paired(along["damping"][k], along["none"][k]) for k in range(len(along["none"]))]
        lines += [
            "2. **After-effect of the viscous field.** Along-track error of the post-tests, "
            "damping - none (mm, mean ± SE): "
            + ", ".join(f"{m:+.3f} ± {s:.3f}" for m, s in effect)
            + ".",
            f"   - an after-effect (the tip leads) that washes out: "
            f"{verdict(effect[0][0] > 2 * effect[0][1] and abs(effect[-1][0]) < effect[0][0])}",
        ]
        # 3. the guidance hypothesis
        during = {
            p: summary["policies"][p]["practice"]["tracking_rmse_mm"][0]
            for p in summary["policies"]
        }
        best = min(during, key=during.get)
        fixture = paired(rmse("fixture", "retention"), kept)
        lines += [
            "3. **Guidance hypothesis.** Guided practice error (mm): "
            + ", ".join(f"{p} {v:.3f}" for p, v in during.items())
            + f". Retention, fixture - none: {fixture[0]:+.3f} ± {fixture[1]:.3f} mm.",
            f"   - the fixture performs best while guided: {verdict(best == 'fixture')} "
            f"(best: {best})",
            f"   - and retains no better than unguided practice: "
            f"{verdict(fixture[0] > -2 * fixture[1])}",
        ]
        for policy in ("fading", "assist-as-needed"):
            versus = paired(rmse(policy, "retention"), rmse("fixture", "retention"))
            lines.append(
                f"5. **{policy}** retention - fixture retention: {versus[0]:+.3f} ± "
                f"{versus[1]:.3f} mm; at least as good: {verdict(versus[0] < 2 * versus[1])}"
            )
        lines.append("")
    # 4. skill decides
    benefit = {}
    for name, (rows, summary) in groups.items():
        practice = summary["config"]["scenario"]
        kept = test_rows(rows, "none", "retention", practice)
        benefit[name] = {
            p: paired(kept, test_rows(rows, p, "retention", practice))
            for p in ("fixture", "error-augmentation")
        }

    def more(first: tuple[float, float], second: tuple[float, float]) -> bool:
        """first > second by more than twice the standard error of the difference."""
        return first[0] - second[0] > 2 * math.hypot(first[1], second[1])

    assist = more(benefit["novice"]["fixture"], benefit["skilled"]["fixture"])
    augmented = benefit["skilled"]["error-augmentation"]
    augment = more(augmented, benefit["novice"]["error-augmentation"]) and more(augmented, (0, 0))
    lines += [
        "## 4. Skill decides",
        "",
        "Retention benefit over unguided practice (none - policy, mm, mean ± SE):",
        "",
        "| policy | novice | skilled |",
        "|---|---|---|",
        *(
            f"| {p} | {benefit['novice'][p][0]:+.3f} ± {benefit['novice'][p][1]:.3f} | "
            f"{benefit['skilled'][p][0]:+.3f} ± {benefit['skilled'][p][1]:.3f} |"
            for p in ("fixture", "error-augmentation")
        ),
        "",
        f"- assistance helps the less skilled more: {verdict(assist)}",
        f"- error augmentation helps the skilled (and more than the less skilled): "
        f"{verdict(augment)}",
        "",
        "## SkillNet as a learning curve",
        "",
    ]
    for name, (_, summary) in groups.items():
        net = summary["skillnet"]
        r_rmse, r_var = (
            "n/a" if v is None else f"{v:+.2f}"
            for v in (net["r_expert_prob_tracking_rmse"], net["r_expert_prob_variability"])
        )
        lines.append(
            f"- {name}: over {net['trials']} unguided trials, r(P(expert), tracking RMSE) = "
            f"{r_rmse}, r(P(expert), variability) = {r_var}"
        )
    print("\n".join(lines))


if __name__ == "__main__":
    main(*sys.argv[1:3])
