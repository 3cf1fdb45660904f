"""SkillNet speed: end-to-end `skillsim train` on the default synthetic cohort (simulating the
cohort included, no cache) and inference latency per window at batch 1 and 64, one thread.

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

from skillsim.skillnet.checkpoint import DEFAULT_WEIGHTS, load_checkpoint


def latency_ms(model: torch.nn.Module, batch: int, repeats: int) -> float:
    """Median wall time per window (ms) of a forward pass on ``batch`` windows."""
    x = torch.randn(batch, 3, 600) * 1e-3 + 0.25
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
        with tempfile.TemporaryDirectory() as tmp:
            env = {**os.environ, "SKILLSIM_CACHE": tmp}
            command = ["skillsim", "train", "--data", "synthetic", "--seed", "0",
                       "--out", f"{tmp}/run", "--no-cache"]  # fmt: skip
            started = time.perf_counter()
            subprocess.run(command, check=True, env=env, capture_output=True)
            elapsed = time.perf_counter() - started
        print(f"{'skillsim train (default cohort, no cache), wall':48s} {elapsed / 60:8.2f} min")
    torch.set_num_threads(1)
    model, _ = load_checkpoint(DEFAULT_WEIGHTS)
    for batch in (1, 64):
        print(f"{f'inference per window, batch {batch}, 1 thread':48s} "
              f"{latency_ms(model, batch, args.repeats):8.3f} ms")  # fmt: skip


if __name__ == "__main__":
    sys.exit(main())
