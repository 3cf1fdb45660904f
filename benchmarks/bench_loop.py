"""Speed of the haptic loop: a 60 s unguided squiggly run, the same run with a servo-rate
impedance, and the cost per physics step of each against MuJoCo's own stepping.

    python benchmarks/bench_loop.py [--repeats 3]

Prints one table with each goal of issue 12 beside its measured value. The variants run
interleaved, ``--repeats`` rounds, and each figure is the best round (the machines are
shared and noisy). One core (MuJoCo steps on one thread; OMP_NUM_THREADS=1 keeps numpy on
one as well).
"""

from __future__ import annotations

import argparse
import os
import platform
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import mujoco
import numpy as np
from timing import best_of

from skillsim.policy import GuidancePolicy, ImpedanceCommand
from skillsim.session import Session, trial_config


class HoldSpring(GuidancePolicy):
    """A weak spring to a fixed point: exercises the servo path at every physics step."""

    name = "spring"

    def __init__(self, anchor: np.ndarray) -> None:
        self.command_ = ImpedanceCommand(anchor, np.full(3, 20.0), np.full(3, 1.0))

    def command(self, observation):
        return self.command_


def row(name: str, value: float, unit: str, goal: str = "", met: bool | None = None) -> str:
    verdict = "" if met is None else ("met" if met else "NOT met")
    return f"{name:46s} {value:10.2f} {unit:6s} {goal:>12s} {verdict:>8s}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    config = trial_config("squiggly", "left", duration_s=60.0)
    steps = config.n_samples * config.sim.steps_per_sample
    anchor = config.scenario.target(np.zeros(1))[0]
    model_session = Session(config)
    model, data = model_session.model, model_session.data

    def native() -> float:
        mujoco.mj_resetData(model, data)
        started = time.perf_counter()
        mujoco.mj_step(model, data, nstep=steps)
        return time.perf_counter() - started

    def bare() -> float:
        mujoco.mj_resetData(model, data)
        started = time.perf_counter()
        for _ in range(steps):
            mujoco.mj_step(model, data)
        return time.perf_counter() - started

    jacp, site = np.zeros((3, model.nv)), model_session.device.tip_id

    def guided_floor() -> float:
        """What MuJoCo does in a guided step, with no servo arithmetic at all."""
        mujoco.mj_resetData(model, data)
        started = time.perf_counter()
        for _ in range(steps):
            mujoco.mj_step1(model, data)
            mujoco.mj_jacSite(model, data, jacp, None, site)
            mujoco.mj_step2(model, data)
        return time.perf_counter() - started

    walls = best_of(
        args.repeats,
        {
            "unguided": lambda: Session(config).run().wall_seconds,
            "impedance": lambda: Session(config, HoldSpring(anchor)).run().wall_seconds,
            "bare": bare,
            "floor": guided_floor,
            "native": native,
        },
    )
    per_step = {name: 1e6 * wall / steps for name, wall in walls.items()}
    ratio = per_step["impedance"] / per_step["unguided"]
    print(f"# skillsim loop benchmark · {platform.processor() or platform.machine()} · "
          f"mujoco {mujoco.__version__} · best of {args.repeats} interleaved rounds")  # fmt: skip
    print(f"60 s squiggly, left hand: {config.n_samples} samples, {steps} physics steps")
    print(f"{'measure':46s} {'value':>10s} {'unit':6s} {'goal':>12s} {'':>8s}")
    print(row("real-time factor, unguided", 60.0 / walls["unguided"], "x"))
    print(row("real-time factor, servo-rate impedance", 60.0 / walls["impedance"], "x"))
    print(row("per physics step, unguided", per_step["unguided"], "us"))
    print(row("per physics step, servo-rate impedance", per_step["impedance"], "us"))
    print(row("per physics step, bare mj_step Python loop", per_step["bare"], "us"))
    print(row("per physics step, native mj_step(nstep=...)", per_step["native"], "us"))
    print(row("per physics step, bare mj_step1+jacSite+step2", per_step["floor"], "us"))
    print(row("impedance step / unguided step", ratio, "ratio", "<= 2", ratio <= 2.0))


if __name__ == "__main__":
    main()
