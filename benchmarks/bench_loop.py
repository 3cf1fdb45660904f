"""Speed of the haptic loop: real-time factor of a 60 s unguided squiggly run, and the cost
per physics step of our loop against a bare ``mj_step`` loop on the same model.

    python benchmarks/bench_loop.py [--repeats 5]

Prints one table; every figure is the median over the repeats. One core (MuJoCo steps on one
thread; set OMP_NUM_THREADS=1 to keep numpy on one as well).
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import mujoco
import numpy as np

from skillsim import scenario
from skillsim.policy import GuidancePolicy, ImpedanceCommand
from skillsim.session import Session, SessionConfig
from skillsim.trainee import PROFILES


class HoldSpring(GuidancePolicy):
    """A weak spring to a fixed point: exercises the servo path at every physics step."""

    name = "spring"

    def __init__(self, anchor: np.ndarray) -> None:
        self.command_ = ImpedanceCommand(anchor, np.full(3, 20.0), np.full(3, 1.0))

    def command(self, observation):
        return self.command_


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    task = scenario.load("squiggly")
    config = SessionConfig(scenario=task, hand_name="left", hand=task.hand(PROFILES["left"]))
    steps = config.n_samples * config.sim.steps_per_sample

    loop, setup = [], []
    for _ in range(args.repeats):
        started = time.perf_counter()
        session = Session(config)
        setup.append(time.perf_counter() - started)
        loop.append(session.run().wall_seconds)

    servo = []
    for _ in range(args.repeats):
        spring = HoldSpring(config.scenario.target(np.zeros(1))[0])
        servo.append(Session(config, spring).run().wall_seconds)

    model, data = session.model, session.data
    bare, native = [], []
    for _ in range(args.repeats):
        mujoco.mj_resetData(model, data)
        started = time.perf_counter()
        for _ in range(steps):
            mujoco.mj_step(model, data)
        bare.append(time.perf_counter() - started)
        mujoco.mj_resetData(model, data)
        started = time.perf_counter()
        mujoco.mj_step(model, data, nstep=steps)
        native.append(time.perf_counter() - started)

    med = statistics.median
    per_step = {
        k: 1e6 * med(v) / steps for k, v in (("loop", loop), ("bare", bare), ("native", native))
    }
    print(f"# skillsim loop benchmark · {platform.processor() or platform.machine()} · "
          f"mujoco {mujoco.__version__} · {args.repeats} repeats")  # fmt: skip
    print(
        f"60 s squiggly, left hand, no guidance: {config.n_samples} samples, {steps} physics steps"
    )
    print(f"{'measure':44s} {'value':>12s}")
    print(f"{'real-time factor (loop only)':44s} {60.0 / med(loop):11.0f}x")
    print(f"{'real-time factor (incl. model build)':44s} {60.0 / (med(loop) + med(setup)):11.0f}x")
    print(f"{'session setup (compile, trainee signals)':44s} {1e3 * med(setup):10.1f} ms")
    print(f"{'real-time factor with a servo-rate impedance':44s} {60.0 / med(servo):11.0f}x")
    print(f"{'our loop, per physics step':44s} {per_step['loop']:9.2f} us")
    print(f"{'  with the servo evaluating an impedance':44s} {1e6 * med(servo) / steps:9.2f} us")
    print(f"{'bare mj_step Python loop, per step':44s} {per_step['bare']:9.2f} us")
    print(f"{'native mj_step(nstep=...), per step':44s} {per_step['native']:9.2f} us")
    print(f"{'ratio ours / bare mj_step loop':44s} {per_step['loop'] / per_step['bare']:11.2f}x")


if __name__ == "__main__":
    main()
