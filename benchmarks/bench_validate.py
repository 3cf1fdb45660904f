"""Time of ``skillsim validate``.

    python benchmarks/bench_validate.py [--learners 2 --scale 0.1]

Runs every experiment of ``skillsim validate`` (reduced with ``--learners`` and ``--scale``;
without them, the full validation of the committed report) on 2 worker processes, one thread
each, and prints per experiment its trials, simulated seconds, wall seconds and real-time
factor (simulated seconds of all trials / wall seconds), then the total. Measured once: a
full run takes tens of minutes.
"""

from __future__ import annotations

import argparse
import os
import platform
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

from skillsim import validate


def line(label: str, trials: int, simulated: float, wall: float) -> str:
    """One row of the table."""
    return f"{label:<28} {trials:>7} {simulated:>8.0f} {wall:>8.1f} {simulated / wall:>6.0f}x"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--learners", type=int, default=None)
    parser.add_argument("--scale", type=float, default=1.0)
    args = parser.parse_args()
    print(f"{platform.machine()}, {os.cpu_count()} CPUs, Python {platform.python_version()}")
    run = "full" if args.learners is None and args.scale == 1.0 else "reduced"
    print(f"{run} validation: learners {args.learners or 'per protocol'}, scale {args.scale:g}")
    print(f"{'experiment':<28} {'trials':>7} {'sim s':>8} {'wall s':>8} {'x real':>7}")
    totals = [0, 0.0, 0.0]
    with tempfile.TemporaryDirectory() as scratch:
        for name in validate.EXPERIMENTS:
            protocol = validate.experiment_protocol(name, args.learners, args.scale)
            trials = protocol.population.learners * sum(
                b.trials for g in protocol.groups for b in g.blocks
            )
            simulated = protocol.population.learners * sum(
                b.trials * protocol.trial_s_of(b) for g in protocol.groups for b in g.blocks
            )
            started = time.perf_counter()
            validate.run([name], Path(scratch) / name, None, args.learners, args.scale)
            wall = time.perf_counter() - started
            totals = [totals[0] + trials, totals[1] + simulated, totals[2] + wall]
            print(line(name, trials, simulated, wall))
    print(line("total", *totals))


if __name__ == "__main__":
    main()
