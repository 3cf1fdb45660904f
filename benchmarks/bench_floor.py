"""Guided runs against the physics floor: MuJoCo's own ``mj_step(m, d, n)`` on
``models/scene.xml``, in the same process, on one thread.

    python benchmarks/bench_floor.py [--repeats 3] [--seconds 60]

Prints one table, each goal of issue 22 beside its figure. Every variant runs interleaved
with the floor, ``--repeats`` rounds: each run between two of the floor's, its ratio to
their mean, and the best round's ratio is the figure (the machines are shared and noisy,
and their speed drifts):

* per physics step, as a multiple of the floor, a 60 s left-hand ``squiggly`` run unguided,
  under servo-rate impedance (``damping``), with ``skill`` and with ``paper`` guidance: on
  the compiled kernels (``skillsim.kernels``, the default) and on the Python reference path
  (``SKILLSIM_KERNELS=python``), so that the kernels show what they earn;
* 16 ``skill`` trials of 20 s (left and right hands) as one batch (``skillsim.batch``),
  per trial, against the same trials one after another; and the batch with SkillNet's
  judgements of a sample's windows in one batched pass (the rejected alternative: its
  float32 rows differ from single passes in the last bits), its time and how far its
  figures move from the trials alone;
* what bounds the runs: the device-and-hand model's own ``mj_step(m, d, n)``; one call of
  each transfer and one SkillNet judgement; in a ``skill`` and a ``paper`` run, the share
  of the wall time its transfers take (timed inside the run) and the rest per physics step.

The env against Gymnasium's ``Reacher-v5``: ``benchmarks/bench_env.py``; the default
``skillsim course`` and ``skillsim validate``: ``bench_course.py`` and ``bench_validate.py``.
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
import torch
from timing import best_of, best_ratios

from skillsim import kernels, mentors
from skillsim.batch import BatchSession
from skillsim.guidance import load_skillnet
from skillsim.resources import model_path
from skillsim.session import Session, trial_config
from skillsim.skillnet.model import judge
from skillsim.trace import summary
from skillsim.transfer import (
    PaperTransferConfig,
    SkillTransferConfig,
    Transfer,
    make_transfer,
)

RUNS = ("none", "damping", "skill", "paper")
#: the mixed batch of ``tests/test_batch.py`` (a scenario, a hand, a policy; seeds 0-10, 21 s)
MIXED_BATCH = [
    trial_config(task, hand, guidance=policy, seed=seed, duration_s=21.0)
    for seed, (task, hand, policy) in enumerate(
        [
            ("squiggly", "left", "skill"),
            ("squiggly", "right", "skill"),
            ("circle", "left", "paper"),
            ("squiggly", "left", "paper"),
            ("squiggly", "right", "damping"),
            ("circle", "left", "canceller"),
            ("squiggly", "right", "canceller"),
            ("squiggly", "left", "fixture"),
            ("squiggly", "right", "random"),
            ("circle", "right", "none"),
            ("squiggly", "left", "fading:skill"),
        ]
    )
]
#: issue 22's goals, per physics step as a multiple of the floor
GOALS = {"none": 1.6, "damping": 2.0, "skill": 4.0, "paper": 6.0}
BATCH_GOAL = 0.4


def run_seconds(guidance: str, seconds: float, compiled: bool) -> float:
    """Wall time of one left-hand ``squiggly`` run of ``seconds`` s with ``guidance``, s."""
    kernels.use(compiled)
    config = trial_config("squiggly", "left", seed=1, duration_s=seconds, guidance=guidance)
    return Session(config).run().wall_seconds


def batch_configs(count: int = 16, seconds: float = 20.0) -> list:
    """``count`` ``skill`` trials of ``seconds`` s, left and right hands, a seed each."""
    return [
        trial_config("squiggly", ("left", "right")[k % 2], seed=k, duration_s=seconds,
                     guidance="skill")
        for k in range(count)
    ]  # fmt: skip


def batched_seconds(configs: list, outcomes: list | None = None) -> float:
    """Wall time of ``configs`` as one batch, s (their traces appended to ``outcomes``)."""
    kernels.use(True)
    started = time.perf_counter()
    ended = BatchSession(configs).run()
    wall = time.perf_counter() - started
    if outcomes is not None:
        outcomes += ended
    return wall


def one_by_one_seconds(configs: list, outcomes: list | None = None) -> float:
    """Wall time of ``configs`` run one after another, s."""
    kernels.use(True)
    started = time.perf_counter()
    ended = [Session(config).run() for config in configs]
    wall = time.perf_counter() - started
    if outcomes is not None:
        outcomes += ended
    return wall


def batched_pass(transfer: Transfer, windows: np.ndarray) -> np.ndarray:
    """P(expert) (B,) of windows (B, T, 3) m in one batched SkillNet pass."""
    batch = torch.as_tensor(np.asarray(windows).transpose(0, 2, 1), dtype=torch.float32)
    return judge(transfer.model, batch).double().numpy()


def batched_judgements_seconds(configs: list, outcomes: list | None = None) -> float:
    """:func:`batched_seconds` with each transfer call's judgements in one batched pass."""
    single = Transfer.expert_probabilities
    Transfer.expert_probabilities = batched_pass
    try:
        return batched_seconds(configs, outcomes)
    finally:
        Transfer.expert_probabilities = single


def largest_change(moved: list, alone: list) -> float:
    """The largest relative difference of a summary figure between two lists of traces."""
    largest = 0.0
    for one, other in zip(moved, alone, strict=True):
        figures = summary(one)
        for key, value in summary(other).items():
            if key in ("wall_seconds", "realtime_factor") or not isinstance(value, float):
                continue
            if np.isfinite(value) and value != 0:
                largest = max(largest, abs(figures[key] - value) / abs(value))
    return largest


def median_ms(call, repeats: int = 30) -> float:
    """Median wall time of ``call()``, ms."""
    times = []
    for _ in range(repeats):
        started = time.perf_counter()
        call()
        times.append(time.perf_counter() - started)
    return 1e3 * statistics.median(times)


def bounds(seconds: float, floor) -> dict[str, float]:
    """One call of each transfer and one SkillNet judgement on a 600-sample window of a
    left-hand run (median, ms); and, in a ``skill`` and a ``paper`` run of ``seconds`` s,
    how many transfers it makes, the share of its wall time they take, and the rest per
    physics step as a multiple of the floor (``floor()``'s wall time, timed before and after
    the run)."""
    kernels.use(True)
    model = load_skillnet(None)
    mentor = mentors.load("squiggly-expert", model.config.window)
    trace = Session(trial_config("squiggly", "left", seed=1, duration_s=21.0)).run()
    window = trace.measured[-model.config.window :]
    skill = make_transfer(model, mentor, SkillTransferConfig())
    paper = make_transfer(model, mentor, PaperTransferConfig())
    figures = {
        "skill_ms": median_ms(lambda: skill.guide(window)),
        "paper_ms": median_ms(lambda: paper.guide(window)),
        "judge_ms": median_ms(lambda: skill.expert_probability(window), 100),
    }
    for name in ("skill", "paper"):
        config = trial_config("squiggly", "left", seed=1, duration_s=seconds, guidance=name)
        session = Session(config)
        spent = [0, 0.0]  # calls, seconds
        guide = session.policy.transfer.guide

        def timed(trainee, guide=guide, spent=spent):
            started = time.perf_counter()
            result = guide(trainee)
            spent[0] += 1
            spent[1] += time.perf_counter() - started
            return result

        session.policy.transfer.guide = timed
        before = floor()
        wall = session.run().wall_seconds
        after = floor()
        figures[f"{name}_calls"] = spent[0]
        figures[f"{name}_share"] = spent[1] / wall
        figures[f"{name}_rest"] = (wall - spent[1]) / (0.5 * (before + after))
    return figures


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--seconds", type=float, default=60.0)
    args = parser.parse_args()
    torch.set_num_threads(1)
    scene = mujoco.MjModel.from_xml_path(str(model_path().parent / "scene.xml"))
    scene_data = mujoco.MjData(scene)
    config = trial_config("squiggly", "left", seed=1, duration_s=args.seconds)
    steps = config.n_samples * config.sim.steps_per_sample
    hand_session = Session(config)
    hand_model, hand_data = hand_session.model, hand_session.data

    def native(model, data):
        def timed() -> float:
            mujoco.mj_resetData(model, data)
            started = time.perf_counter()
            mujoco.mj_step(model, data, nstep=steps)
            return time.perf_counter() - started

        return timed

    configs = batch_configs()
    variants = {"hand": native(hand_model, hand_data)}
    for guidance in RUNS:
        for compiled in (True, False):
            variants[f"{guidance} {'compiled' if compiled else 'python'}"] = (
                lambda g=guidance, c=compiled: run_seconds(g, args.seconds, c)
            )
    run_seconds("skill", 4.0, True)  # the kernels loaded (compiled once per install)
    ratios, floor = best_ratios(args.repeats, native(scene, scene_data), variants)
    walls = best_of(
        args.repeats,
        {
            "batch": lambda: batched_seconds(configs),
            "batched judgements": lambda: batched_judgements_seconds(configs),
            "one by one": lambda: one_by_one_seconds(configs),
        },
    )
    bound = bounds(args.seconds, native(scene, scene_data))
    alone, batched, judged = [], [], []
    one_by_one_seconds(configs, alone)
    batched_seconds(configs, batched)
    batched_judgements_seconds(configs, judged)
    mixed = MIXED_BATCH
    mixed_alone, mixed_judged = [], []
    one_by_one_seconds(mixed, mixed_alone)
    batched_judgements_seconds(mixed, mixed_judged)
    kernels.use(None)
    changes = {
        "batch": largest_change(batched, alone),
        "judged": largest_change(judged, alone),
        "mixed": largest_change(mixed_judged, mixed_alone),
    }
    print_table(args, steps, floor, ratios, walls, bound, changes)


def row(name: str, value: float, unit: str, goal: float | None = None) -> None:
    """One line of the table: ``value`` in ``unit`` beside its goal, met or not."""
    verdict = "" if goal is None else ("met" if value <= goal else "NOT met")
    goal_text = "" if goal is None else f"<= {goal:g}"
    shown = f"{value:9.2e}" if 0 < abs(value) < 0.01 else f"{value:9.2f}"
    print(f"{name:62s} {shown} {unit:8s} {goal_text:>8s} {verdict:>8s}")


def print_table(args, steps, floor, ratios, walls, bound, changes) -> None:
    """The issue's table from :func:`main`'s measurements."""
    print(f"# skillsim floor benchmark · {platform.processor() or platform.machine()} · "
          f"{os.cpu_count()} cores · mujoco {mujoco.__version__} · torch {torch.__version__} "
          f"· numba {'yes' if kernels.available() else 'no'} · one thread · best of "
          f"{args.repeats} interleaved rounds")  # fmt: skip
    print(f"# {args.seconds:g} s squiggly, left hand: {steps} physics steps; floor = "
          f"mj_step(m, d, n) on models/scene.xml")  # fmt: skip
    print(f"{'measure':62s} {'value':>9s} {'unit':8s} {'goal':>8s}")
    row("floor: mj_step(m, d, n) on scene.xml, per physics step", 1e6 * floor / steps, "us")
    row("device + hand model, mj_step(m, d, n), per physics step", ratios["hand"], "x floor")
    names = {"none": "unguided", "damping": "servo-rate impedance (damping)"}
    for guidance in RUNS:
        label = names.get(guidance, f"`{guidance}` guidance")
        row(f"{label}, compiled", ratios[f"{guidance} compiled"], "x floor",
            GOALS[guidance])  # fmt: skip
        row(f"{label}, Python reference path", ratios[f"{guidance} python"], "x floor")
    ratio = walls["batch"] / walls["one by one"]
    row("16 `skill` trials of 20 s, one batch / one by one, per trial", ratio, "ratio",
        BATCH_GOAL)  # fmt: skip
    row("16 `skill` trials of 20 s, one by one", walls["one by one"], "s")
    row("  the batch: largest relative change of a figure", changes["batch"], "")
    row("  batched judgements: one batch / one by one, per trial",
        walls["batched judgements"] / walls["one by one"], "ratio")  # fmt: skip
    row("  batched judgements: largest relative change of a figure",
        changes["judged"], "")  # fmt: skip
    row("  the same, the 11 mixed trials of tests/test_batch.py",
        changes["mixed"], "")  # fmt: skip
    row("one `skill` transfer (guide), 600-sample window", bound["skill_ms"], "ms")
    row("one `paper` transfer (guide), 600-sample window", bound["paper_ms"], "ms")
    row("one SkillNet judgement, one window", bound["judge_ms"], "ms")
    for name in ("skill", "paper"):
        row(f"`{name}` run: its {bound[f'{name}_calls']} transfers' share of its wall time",
            bound[f"{name}_share"], "share")  # fmt: skip
        row(f"`{name}` run without its transfers, per physics step", bound[f"{name}_rest"],
            "x floor")  # fmt: skip


if __name__ == "__main__":
    main()
