"""Speed of skill transfer and of the guided loop.

    python benchmarks/bench_guidance.py [--repeats 3]

Prints one table (medians over the repeats, one thread for torch and numpy):
* one transfer iteration on a 600-sample window: the paper's (forward + backward through
  SkillNet) and the product's (minimum-jerk step + projection + SkillNet's judgement);
* the real-time factor of a 60 s left-hand squiggly run unguided, with ``skill`` guidance
  (the default of ``skillsim run``) and with ``paper`` guidance, side by side.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import torch

from skillsim import mentors
from skillsim.guidance import load_skillnet
from skillsim.session import Session, SessionConfig, trial_config
from skillsim.transfer import PaperTransferConfig, SkillTransferConfig, Transfer, make_transfer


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
        ),
        (
            "skill transfer: one call with the default stops",
            call_ms(make_transfer(model, mentor, SkillTransferConfig()), window, args.repeats),
            "ms",
        ),
    ]
    factors = {}
    for policy in ("none", "skill", "paper"):
        walls = [
            Session(left_squiggly(guidance=policy)).run().wall_seconds for _ in range(args.repeats)
        ]
        factors[policy] = 60.0 / statistics.median(walls)
        rows.append((f"real-time factor, 60 s squiggly, guidance {policy}", factors[policy], "x"))
    rows.append(("guided (skill) / unguided speed", factors["skill"] / factors["none"], "ratio"))
    print(f"# {platform.processor() or platform.machine()}, torch {torch.__version__}, 1 thread")
    for name, value, unit in rows:
        print(f"{name:55s} {value:10.3f} {unit}")


if __name__ == "__main__":
    main()
