"""Speed of skill transfer, of the guided loop and of batched lock-step trials.

    python benchmarks/bench_guidance.py [--repeats 3]

Prints one table with each goal of issue 12 beside its measured value (one thread for torch
and numpy; the loop variants run interleaved, ``--repeats`` rounds, best round each):
* one transfer iteration on a 600-sample window: the paper's (forward + backward through
  SkillNet) and the product's (minimum-jerk step + projection + SkillNet's judgement);
* the real-time factor of a 60 s left-hand squiggly run unguided, with ``skill`` guidance
  (the default of ``skillsim run``) and with ``paper`` guidance, and their ratios;
* 16 guided 20 s trials (``skill``; and the six policies of ``skillsim compare``, left and
  right hands) as one batch (``skillsim.batch``) against one after another.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import torch
from timing import best_of

from skillsim import mentors
from skillsim.batch import BatchSession
from skillsim.guidance import load_skillnet
from skillsim.session import Session, SessionConfig, trial_config
from skillsim.transfer import PaperTransferConfig, SkillTransferConfig, Transfer, make_transfer

#: the policies of ``skillsim compare``'s default
COMPARED = ("none", "paper", "skill", "damping", "canceller", "fixture")


def left_squiggly(duration_s: float | None = None, guidance: str = "none") -> SessionConfig:
    """The benchmark's run: left hand on squiggly, seed 1."""
    return trial_config("squiggly", "left", seed=1, duration_s=duration_s, guidance=guidance)


def call_ms(engine: Transfer, window, repeats: int) -> float:
    """Median wall time of one transfer call, ms."""
    times = []
    for _ in range(repeats * 5):
        started = time.perf_counter()
        engine(window)
        times.append(time.perf_counter() - started)
    return 1e3 * statistics.median(times)


def marginal_iteration_ms(model, mentor, window, config_of, repeats: int) -> float:
    """Cost of one more iteration, ms: (call with 20 iterations - call with 10) / 10, so the
    fixed cost of a call (SkillNet on N, the final judgement) is not counted."""
    long, short = (
        call_ms(make_transfer(model, mentor, config_of(k)), window, repeats) for k in (20, 10)
    )
    return (long - short) / 10


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    torch.set_num_threads(1)
    model, mentor = load_skillnet(), mentors.load("squiggly-expert")
    window = Session(left_squiggly(40.0)).run().measured[600:1200]
    rows = [
        (
            "paper transfer: one iteration (forward + backward)",
            marginal_iteration_ms(
                model, mentor, window, lambda k: PaperTransferConfig(iterations=k), args.repeats
            ),
            "ms",
            "",
        ),
        (
            "skill transfer: one iteration (step, projection, SkillNet)",
            marginal_iteration_ms(
                model,
                mentor,
                window,
                lambda k: SkillTransferConfig(target_gain_pct=100.0, max_iterations=k),
                args.repeats,
            ),
            "ms",
            "",
        ),
        (
            "skill transfer: one call with the default stops",
            call_ms(make_transfer(model, mentor, SkillTransferConfig()), window, args.repeats),
            "ms",
            "",
        ),
    ]
    runs = {
        policy: (lambda policy=policy: Session(left_squiggly(guidance=policy)).run().wall_seconds)
        for policy in ("none", "skill", "paper")
    }
    walls = best_of(args.repeats, runs)
    factors = {policy: 60.0 / wall for policy, wall in walls.items()}
    for policy, factor in factors.items():
        rows.append((f"real-time factor, 60 s squiggly, guidance {policy}", factor, "x", ""))
    for policy, goal in (("skill", 0.5), ("paper", 0.3)):
        ratio = factors[policy] / factors["none"]
        rows.append((f"{policy}-guided / unguided real-time factor", ratio, "ratio", goal))
    for label, policies in (("skill", ["skill"]), ("mixed", list(COMPARED))):
        configs = [
            trial_config("squiggly", hand, guidance=policies[k % len(policies)], seed=k,
                         duration_s=20.0)
            for k, hand in enumerate(["left", "right"] * 8)
        ]  # fmt: skip
        walls = best_of(
            args.repeats,
            {
                "alone": lambda configs=configs: one_after_another(configs),
                "batch": lambda configs=configs: timed(BatchSession(configs).run),
            },
        )
        speedup = walls["alone"] / walls["batch"]
        rows.append((f"16 {label} trials of 20 s, one after another", walls["alone"], "s", ""))
        rows.append((f"16 {label} trials of 20 s, one batch", walls["batch"], "s", ""))
        goal = 3.0 if label == "skill" else ""
        rows.append((f"16 {label} trials, batch speed-up", speedup, "ratio", goal))
    print(f"# {platform.processor() or platform.machine()}, torch {torch.__version__}, 1 thread, "
          f"best of {args.repeats} interleaved rounds")  # fmt: skip
    print(f"{'measure':60s} {'value':>9s} {'unit':6s} {'goal':>6s}")
    for name, value, unit, goal in rows:
        verdict = "" if goal == "" else ("met" if value >= goal else "NOT met")
        target = "" if goal == "" else f">= {goal:g}"
        print(f"{name:60s} {value:9.3f} {unit:6s} {target:>6s} {verdict}")


def timed(function) -> float:
    """Wall time of ``function()``, s."""
    started = time.perf_counter()
    function()
    return time.perf_counter() - started


def one_after_another(configs: list[SessionConfig]) -> float:
    """Wall time of the trials of ``configs`` run alone, one after the other, s."""
    return timed(lambda: [Session(config).run() for config in configs])


if __name__ == "__main__":
    main()
