"""SkillNet and graded-score speed: end-to-end `skillsim train` of each on its default cohort
(simulating the cohorts included, no cache), and inference per window at batch 1 and 64, one
thread, the two models interleaved (best of three rounds of medians), with their ratio.

    python benchmarks/bench_skillnet.py [--skip-train] [--repeats 200]
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time

import torch

from skillsim.skillnet.checkpoint import DEFAULT_WEIGHTS, load_checkpoint, load_score

#: the shipped score's command (its JSON records it), less the output folder
SCORE_TRAIN = ["--model", "score", "--input", "both", "--subjects", "240", "--test-subjects", "100"]


def latency_ms(model: torch.nn.Module, batch: int, repeats: int, channels: int = 3) -> float:
    """Median wall time per window (ms) of a forward pass on ``batch`` windows."""
    x = torch.randn(batch, channels, 600) * 1e-3 + 0.25
    times = []
    with torch.no_grad():
        for _ in range(10):
            model(x)
        for _ in range(repeats):
            started = time.perf_counter()
            model(x)
            times.append(time.perf_counter() - started)
    return 1e3 * statistics.median(times) / batch


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--skip-train", action="store_true")
    parser.add_argument("--repeats", type=int, default=200)
    args = parser.parse_args()
    print(f"# SkillNet benchmark · torch {torch.__version__} · {os.cpu_count()} cores")
    if not args.skip_train:
        for name, extra in (("SkillNet", []), ("graded score", SCORE_TRAIN)):
            with tempfile.TemporaryDirectory() as tmp:
                env = {**os.environ, "SKILLSIM_CACHE": tmp}
                command = ["skillsim", "train", "--data", "synthetic", "--seed", "0", *extra,
                           "--out", f"{tmp}/run", "--no-cache"]  # fmt: skip
                started = time.perf_counter()
                subprocess.run(command, check=True, env=env, capture_output=True)
                elapsed = time.perf_counter() - started
            label = f"skillsim train, {name} (its cohorts simulated), wall"
            print(f"{label:56s} {elapsed / 60:8.2f} min")
    torch.set_num_threads(1)
    skillnet, _ = load_checkpoint(DEFAULT_WEIGHTS)
    graded, _ = load_score()
    for batch in (1, 64):
        best = {"SkillNet": float("inf"), "graded score": float("inf")}
        for _ in range(3):  # interleaved rounds: a noisy machine slows both alike
            best["SkillNet"] = min(best["SkillNet"], latency_ms(skillnet, batch, args.repeats))
            channels = graded.config.channels
            score_ms = latency_ms(graded, batch, args.repeats, channels)
            best["graded score"] = min(best["graded score"], score_ms)
        for name, ms in best.items():
            print(f"{f'{name}: inference per window, batch {batch}, 1 thread':56s} {ms:8.3f} ms")
        ratio = best["graded score"] / best["SkillNet"]
        print(f"{f'graded score / SkillNet, batch {batch}':56s} {ratio:8.2f}")


if __name__ == "__main__":
    sys.exit(main())
