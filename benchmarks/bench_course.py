"""Speed of a training course.

    python benchmarks/bench_course.py [--repeats 3]

Prints, on one thread for torch and numpy:
* the wall time of one 20 s practice trial of a novice learner guided by ``none``,
  ``trajectory`` and ``skill`` (interleaved, best of the repeats), with everything a course
  does per trial (the session, SkillNet's P(expert), the learner's per-segment updates) and
  its real-time factor;
* the wall time and real-time factor (simulated seconds of all its trials / wall seconds) of
  the default ``skillsim course`` (no flags: 4 policies x 4 learners x 15 trials, 2 worker
  processes), measured once.
"""

from __future__ import annotations

import argparse
import os
import platform
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import torch

from skillsim import course
from skillsim.course import CourseConfig, LearnerCourse

POLICIES = ("none", "trajectory", "skill")


def practice_trial_s(policy: str) -> float:
    """Wall time of the first practice trial of a fresh novice learner's course under
    ``policy``, s (the pre-tests run first and are not timed)."""
    protocol = CourseConfig(policies=(policy,)).protocol()
    learner = LearnerCourse(protocol, protocol.groups[0], 0)
    steps = learner.protocol_steps()
    for step in steps[:2]:  # the pre-tests
        learner.trial(step)
    started = time.perf_counter()
    learner.trial(steps[2])
    return time.perf_counter() - started


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    torch.set_num_threads(1)
    print(f"{platform.machine()}, {os.cpu_count()} CPUs, Python {platform.python_version()}")
    config = CourseConfig()
    best = dict.fromkeys(POLICIES, float("inf"))
    for _ in range(args.repeats):  # interleaved
        for policy in best:
            best[policy] = min(best[policy], practice_trial_s(policy))
    print(f"{'measure':<44} {'value':>10}")
    for policy, seconds in best.items():
        print(f"{'practice trial (20 s), ' + policy + ', wall s':<44} {seconds:>10.3f}")
        print(f"{'  real-time factor':<44} {config.trial_s / seconds:>9.0f}x")
    print(f"{'skill / none, wall time':<44} {best['skill'] / best['none']:>9.1f}x")
    protocol = config.protocol()
    started = time.perf_counter()
    rows, _ = course.run(protocol)
    wall = time.perf_counter() - started
    simulated = len(rows) * config.trial_s
    print(f"{'default course: trials':<44} {len(rows):>10}")
    print(f"{'default course: wall s (2 workers)':<44} {wall:>10.1f}")
    print(f"{'default course: real-time factor':<44} {simulated / wall:>9.0f}x")


if __name__ == "__main__":
    main()
