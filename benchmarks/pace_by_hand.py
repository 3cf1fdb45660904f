"""Self-paced task time by hand: three laps of the squiggly line at each profile's own pace
(``skillsim.pace``), unguided, seeds 0-4, the mean and std of ``task_time_s`` and the lap
each chose (the table in docs/skill.md).

    python benchmarks/pace_by_hand.py [--seeds 5]
"""

from __future__ import annotations

import argparse

import numpy as np

from skillsim import pace, scenario
from skillsim.session import run, trial_config
from skillsim.trace import objective


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5)
    args = parser.parse_args()
    task = scenario.load("squiggly").with_pace("self")
    print(f"# self-paced squiggly, 3 laps, unguided, seeds 0-{args.seeds - 1}")
    for hand in ("expert", "right", "left", "novice"):
        times, laps = [], []
        for seed in range(args.seeds):
            config, chosen = pace.self_paced(trial_config(task, hand, seed=seed))
            times.append(objective(run(config))["task_time_s"])
            laps.append(chosen.lap_s)
        print(
            f"{hand:8s} task time {np.mean(times):5.1f} ± {np.std(times, ddof=1):3.1f} s"
            f"   lap {np.mean(laps):4.2f} s"
        )


if __name__ == "__main__":
    main()
