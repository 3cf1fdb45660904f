"""Soak: memory of one long guided trial. A 30-minute `skill`-guided run of the left hand on
the squiggly task; the process's resident memory (RSS) at 5, 15 and 30 simulated minutes.

    python benchmarks/bench_soak.py [--minutes 30] [--guidance skill]

Goal: RSS at the end within 10 % of the 5-minute figure (the trace is allocated up front, so
anything that grows with the run is a leak). One thread.
"""

from __future__ import annotations

import argparse
import os
import platform
import resource
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import torch

from skillsim.session import Session, trial_config

#: simulated minutes at which RSS is read (the last is the run's length)
CHECKPOINTS_MIN = (5, 15, 30)


def rss_mib() -> float:
    """Resident memory of this process now, MiB (Linux /proc; else the peak so far)."""
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) / 1024
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=30.0)
    parser.add_argument("--guidance", default="skill")
    args = parser.parse_args()
    torch.set_num_threads(1)
    checkpoints = [m for m in CHECKPOINTS_MIN if m < args.minutes] + [args.minutes]
    config = trial_config(
        "squiggly", "left", guidance=args.guidance, duration_s=60.0 * args.minutes, seed=0
    )
    rate = 1.0 / config.sim.sample_dt
    marks = {round(60.0 * m * rate): m for m in checkpoints}
    readings: dict[float, tuple[float, float]] = {}
    started = time.perf_counter()

    def progress(done: int, total: int) -> None:
        if done in marks:
            readings[marks[done]] = (rss_mib(), time.perf_counter() - started)

    before = rss_mib()
    trace = Session(config).run(progress)
    print(f"soak · {args.guidance}-guided left-hand squiggly · {args.minutes:g} simulated min")
    print(f"python {platform.python_version()} · {platform.machine()} · 1 thread")
    print(f"RSS before the session: {before:.1f} MiB")
    print("| simulated min | RSS (MiB) | wall (s) |")
    print("|---|---|---|")
    for minute in checkpoints:
        rss, wall = readings[minute]
        print(f"| {minute:g} | {rss:.1f} | {wall:.1f} |")
    first, last = readings[checkpoints[0]][0], readings[checkpoints[-1]][0]
    change = 100.0 * (last / first - 1.0)
    verdict = "met" if abs(change) <= 10.0 else "NOT met"
    print(
        f"end vs {checkpoints[0]:g} min: {change:+.1f} % (goal within ±10 %: {verdict}); "
        f"real-time factor {len(trace.time) * config.sim.sample_dt / trace.wall_seconds:.1f}x"
    )


if __name__ == "__main__":
    main()
