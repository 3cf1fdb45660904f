"""The paper's evaluation reproduced in simulation (``skillsim reproduce``): tables, figures.

Four experiments, each for the ``paper`` transfer and the product's ``skill`` transfer where
it applies, every number from a fixed seed:

* ``transfer``: Fig. 6(b)/(c) analogue. Skill enhancement, change of ApEn, tremor and noise
  energy and max deviation over novice windows of the synthetic surgical tasks (mentor: the
  expert on the same task) and over left-hand squiggly windows (mentor: squiggly expert),
  beside a zero-phase low-pass of N at the same max deviation.
* ``hands``: Fig. 6(a). SkillNet's expert probability of the right vs the left hand of
  right-handed users (dominant profiles sampled like the cohort's population, the left hand
  = ``trainee.non_dominant``), users x trials on squiggly.
* ``mentors``: Fig. 5. Two mentors (squiggly expert, squiggly right hand) x three trainees
  (novice, left, right), with the paper's qualitative claims checked.
* ``closed_loop``: left-hand squiggly over seeds: ``none``, ``paper`` at several K, ``skill``
  and a viscous field: tremor energy, tracking RMSE, ApEn, SkillNet's expert probability of
  the executed trajectory, mean and peak force, and how many runs diverged.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from pathlib import Path
from typing import Any

import numpy as np

from skillsim import cohort, compare, jobs, mentors, plots, scenario, scoring, trainee
from skillsim.config import SkillsimError
from skillsim.jobs import Backend, JobFailed, SweepInterrupted, run_jobs
from skillsim.journal import Journal
from skillsim.outputs import to_json, writing
from skillsim.policy import GuidanceConfig
from skillsim.progress import Tracker, untracked
from skillsim.scenario import PATH_OUTLINE_POINTS
from skillsim.skillnet.data import sliding_windows
from skillsim.skillnet.model import SkillNetConfig, expert_probability
from skillsim.transfer import (
    PaperTransferConfig,
    SkillTransferConfig,
    Transfer,
    evaluate,
    make_transfer,
)

#: samples of a SkillNet window (20 s)
WINDOW = SkillNetConfig.window

METHODS = {"paper": PaperTransferConfig(), "skill": SkillTransferConfig()}
PAPER_GAINS_N_M = (100.0, 400.0, 1500.0, 3500.0)
VISCOUS_NS_M = 15.0
SKILL_SPRING_N_M = 100.0


@dataclasses.dataclass(frozen=True)
class ReproduceConfig:
    """Sizes of the experiments (the defaults are the issue's)."""

    windows: int = 30  # windows per transfer data set
    users: int = 5
    trials: int = 6
    seeds: int = 10  # closed-loop seeds
    seed: int = 0
    weights: str = ""  # the SkillNet checkpoint of every experiment's jobs ("" = shipped)


#: the trainees of the mentors experiment, and the seed offset of their windows
MENTOR_TRAINEES = {"novice": 300, "left": 400, "right": 500}
#: the mentors of the mentors experiment
MENTORS = ("squiggly-expert", "squiggly-right")


def novice_task_windows(count: int, seed: int) -> list[tuple[str, np.ndarray]]:
    """``count`` (task, window (600, 3) m) of sampled novices on the surgical training tasks;
    each window is 10-30 s of its own trial."""
    rng = np.random.default_rng([seed, 1])
    out = []
    for k in range(count):
        task = cohort.TRAINING_TASKS[k % len(cohort.TRAINING_TASKS)]
        profile = cohort.sample_profile("novice", rng)
        positions = cohort.simulate(profile, task, 30.0, int(rng.integers(2**31)))
        start = round(mentors.SETTLE_S * mentors.RATE_HZ)
        out.append((task, positions[start : start + WINDOW]))
    return out


def squiggly_windows(hand: str, count: int, seed: int) -> list[tuple[str, np.ndarray]]:
    """``count`` back-to-back 20 s windows of ``hand`` on squiggly, three per 60 s trial."""
    out: list[tuple[str, np.ndarray]] = []
    trial = 0
    while len(out) < count:
        positions = cohort.simulate(trainee.PROFILES[hand], "squiggly", 60.0, seed + trial)
        out.extend(("squiggly", w.T) for w in sliding_windows(positions, WINDOW, WINDOW))
        trial += 1
    return out[:count]


def transfer_rows(model, windows, method: str, mentor: str | None = None) -> list[dict[str, Any]]:
    """:func:`transfer.evaluate` of every (task, window) with ``method`` and the mentor
    ``mentor`` (None: the expert of the window's task, ``TASK-expert``). One row per window
    (the windows themselves left out)."""
    engines: dict[str, Transfer] = {}
    rows = []
    for task, window in windows:
        name = mentor or f"{task}-expert"
        if name not in engines:
            engines[name] = make_transfer(model, mentors.load(name), METHODS[method])
        figures = evaluate(engines[name], window)
        figures.pop("enhanced")
        figures.pop("lowpassed")
        rows.append({"task": task, "mentor": name, **figures})
    return rows


def _mean(rows: list[dict[str, Any]], key: str) -> float:
    return float(np.mean([r[key] for r in rows]))


def transfer_summary(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Means over windows; changes relative to N in %; how often C beat N and the low-pass."""
    trios = [(r["windows"]["N"], r["windows"]["C"], r["windows"]["lowpass"]) for r in rows]

    def share(predicate) -> float:
        return float(np.mean([predicate(n, c, lp) for n, c, lp in trios]))

    def change_pct(which: int, key: str) -> float:
        return 100 * float(np.mean([t[which][key] / t[0][key] - 1 for t in trios]))

    reasons = [r["stop_reason"] for r in rows]
    return {
        "windows": len(rows),
        "skill_enhancement_pct": _mean(rows, "skill_enhancement_pct"),
        "lowpass_enhancement_pct": _mean(rows, "lowpass_enhancement_pct"),
        "max_deviation_mm": _mean(rows, "max_deviation_mm"),
        "max_deviation_mm_worst": float(max(r["max_deviation_mm"] for r in rows)),
        "apen_change": _mean(rows, "apen_after") - _mean(rows, "apen_before"),
        "tremor_change_pct": change_pct(1, "tremor_mm"),
        "noise_change_pct": change_pct(1, "noise_mm"),
        "lowpass_tremor_change_pct": change_pct(2, "tremor_mm"),
        "lowpass_noise_change_pct": change_pct(2, "noise_mm"),
        "tremor_and_noise_below_N": share(
            lambda n, c, lp: c["tremor_mm"] < n["tremor_mm"] and c["noise_mm"] < n["noise_mm"]
        ),
        "tremor_below_lowpass": share(lambda n, c, lp: c["tremor_mm"] < lp["tremor_mm"]),
        "noise_below_lowpass": share(lambda n, c, lp: c["noise_mm"] < lp["noise_mm"]),
        "expert_above_lowpass": share(lambda n, c, lp: c["expert_prob"] > lp["expert_prob"]),
        "stop_reasons": {reason: reasons.count(reason) for reason in sorted(set(reasons))},
    }


def hands_user(weights: str, user: int, dominant: trainee.HandProfile, trials: int) -> list[dict]:
    """Fig. 6(a) for one user of dominant hand ``dominant``: per trial, SkillNet's
    (``weights``) P(expert) of the right and the left hand (mean over the trial's 20 s
    windows)."""
    model = scoring.skillnet(weights)
    pairs = []
    for trial in range(trials):
        seed = 1000 * user + trial
        probs = {}
        for hand, profile in (("right", dominant), ("left", trainee.non_dominant(dominant))):
            positions = cohort.simulate(profile, "squiggly", 60.0, seed)
            windows = sliding_windows(positions, WINDOW, WINDOW)
            probs[hand] = float(expert_probability(model, windows).mean())
        pairs.append(
            {"user": user, "trial": trial, **probs, "difference": probs["right"] - probs["left"]}
        )
    return pairs


def hands_jobs(config: ReproduceConfig) -> dict[str, tuple]:
    """The jobs of Fig. 6(a), one per user (dominant hands sampled like the cohort's
    population)."""
    rng = np.random.default_rng([config.seed, 2])
    profiles = [cohort.sample_profile("population", rng) for _ in range(config.users)]
    return {
        f"hands/user-{user}": (hands_user, config.weights, user, profile, config.trials)
        for user, profile in enumerate(profiles)
    }


def hands_summary(outputs: dict[str, Any], config: ReproduceConfig) -> dict[str, Any]:
    """Fig. 6(a) from the outputs of :func:`hands_jobs`: every pair and how often the right
    hand was rated more expert."""
    pairs = [pair for key in hands_jobs(config) for pair in outputs[key]]
    right_more = sum(p["difference"] > 0 for p in pairs)
    return {"pairs": pairs, "right_more_expert": right_more, "total": len(pairs)}


def hands_experiment(config: ReproduceConfig, backend: Backend | None = None) -> dict[str, Any]:
    """Fig. 6(a) on its own: :func:`hands_jobs` on ``backend``, summarised."""
    return hands_summary(run_stage(hands_jobs(config), backend), config)


def transfer_job(weights: str, windows: list, method: str, mentor: str | None) -> list[dict]:
    """:func:`transfer_rows` with SkillNet from ``weights`` ("" = shipped)."""
    return transfer_rows(scoring.skillnet(weights), windows, method, mentor)


def window_jobs(config: ReproduceConfig) -> dict[str, tuple]:
    """The jobs that simulate the windows of the transfer and the mentors experiments."""
    count = max(3, config.windows // 5)
    return {
        "windows/novice_tasks": (novice_task_windows, config.windows, config.seed),
        "windows/left_squiggly": (squiggly_windows, "left", config.windows, config.seed + 100),
        **{
            f"windows/mentors-{who}": (squiggly_windows, who, count, config.seed + offset)
            for who, offset in MENTOR_TRAINEES.items()
        },
    }


def mentors_jobs(config: ReproduceConfig, windows: dict[str, Any]) -> dict[str, tuple]:
    """The transfers of Fig. 5 on the ``windows`` of :func:`window_jobs`: method x mentor x
    trainee."""
    return {
        f"mentors/{method}/{name}/{who}": (
            transfer_job,
            config.weights,
            windows[f"windows/mentors-{who}"],
            method,
            name,
        )
        for method in METHODS
        for name in MENTORS
        for who in MENTOR_TRAINEES
    }


def mentors_summary(model, outputs: dict[str, Any]) -> dict[str, Any]:
    """Fig. 5 from the outputs of :func:`mentors_jobs`: per method, mentor and trainee the
    expert probability before, the enhancement and the deviation; the paper's claims."""
    table: dict[tuple[str, str, str], dict[str, float]] = {}  # (method, mentor, trainee) ->
    for method in METHODS:
        for name in MENTORS:
            for who in MENTOR_TRAINEES:
                rows = outputs[f"mentors/{method}/{name}/{who}"]
                windows = len(rows)
                table[(method, name, who)] = {
                    "expert_before": float(
                        np.mean([r["windows"]["N"]["expert_prob"] for r in rows])
                    ),
                    "skill_enhancement_pct": _mean(rows, "skill_enhancement_pct"),
                    "max_deviation_mm": _mean(rows, "max_deviation_mm"),
                }
    claims = {}
    for method in METHODS:

        def row(mentor: str, who: str, method=method) -> dict[str, float]:
            return table[(method, mentor, who)]

        gains = [
            (
                row("squiggly-expert", w)["skill_enhancement_pct"],
                row("squiggly-right", w)["skill_enhancement_pct"],
            )
            for w in MENTOR_TRAINEES
        ]
        by_skill = [row("squiggly-expert", w) for w in ("novice", "left", "right")]
        pairs = list(itertools.pairwise(by_skill))
        claims[method] = {
            "more expert mentor gives more enhancement": _verdict(
                all(a > b + 0.05 for a, b in gains), all(abs(a - b) <= 0.05 for a, b in gains)
            ),
            "more skilled trainee gains more": _verdict(
                all(b["skill_enhancement_pct"] > a["skill_enhancement_pct"] for a, b in pairs),
                False,
            ),
            "more skilled trainee needs less deviation": _verdict(
                all(b["max_deviation_mm"] < a["max_deviation_mm"] for a, b in pairs), False
            ),
        }
    return {
        "table": [
            {"method": method, "mentor": mentor, "trainee": who, **row}
            for (method, mentor, who), row in table.items()
        ],
        "claims": claims,
        "windows": windows,  # per method x mentor x trainee
        "mentor_expert_prob": {
            name: float(expert_probability(model, mentors.load(name).T[None])[0])
            for name in MENTORS
        },
    }


def mentors_experiment(
    model, config: ReproduceConfig, backend: Backend | None = None
) -> dict[str, Any]:
    """Fig. 5 on its own: its windows, then :func:`mentors_jobs` on ``backend``, summarised
    (``model``: SkillNet of the mentors' own probabilities)."""
    windows = run_stage(
        {k: job for k, job in window_jobs(config).items() if "mentors" in k}, backend
    )
    return mentors_summary(model, run_stage(mentors_jobs(config, windows), backend))


def _verdict(holds: bool, tie: bool) -> str:
    return "holds" if holds else ("tie" if tie else "does not hold")


def closed_loop_policies(weights: str = "") -> dict[str, tuple[str, GuidanceConfig]]:
    """Label -> (policy, config) of the closed-loop comparison, SkillNet from ``weights``."""
    base = GuidanceConfig(weights=weights)
    policies = {"none": ("none", base)}
    for k in PAPER_GAINS_N_M:
        policies[f"paper K={k:g}"] = ("paper", dataclasses.replace(base, stiffness_n_m=(k,) * 3))
    policies["skill"] = ("skill", base)
    policies[f"skill K_s={SKILL_SPRING_N_M:g}"] = (
        "skill",
        dataclasses.replace(base, skill_stiffness_n_m=(SKILL_SPRING_N_M,) * 3),
    )
    policies[f"viscous B={VISCOUS_NS_M:g}"] = (
        "damping",
        dataclasses.replace(base, damping_ns_m=VISCOUS_NS_M),
    )
    return policies


def closed_loop_run(job: tuple[str, str, GuidanceConfig, int]) -> dict[str, Any]:
    """One left-hand squiggly run (:func:`compare.trial`), labelled."""
    label, policy, guidance, seed = job
    return {"label": label, **compare.trial(policy, guidance, "squiggly", "left", seed)}


def closed_loop_jobs(config: ReproduceConfig) -> dict[str, tuple]:
    """The runs of the closed-loop comparison: every policy of :func:`closed_loop_policies`
    over ``config.seeds`` seeds."""
    return {
        f"closed_loop/{label}/{config.seed + s}": (
            closed_loop_run,
            (label, policy, guidance, config.seed + s),
        )
        for label, (policy, guidance) in closed_loop_policies(config.weights).items()
        for s in range(config.seeds)
    }


def closed_loop_summary(outputs: dict[str, Any], config: ReproduceConfig) -> dict[str, Any]:
    """The closed-loop comparison from the outputs of :func:`closed_loop_jobs`; changes are
    relative to the unguided run of the same seed, over the runs that did not diverge."""
    runs = [outputs[key] for key in closed_loop_jobs(config)]
    base = {r["seed"]: r for r in runs if r["label"] == "none"}
    for run in runs:  # paired changes against the unguided run of the same seed, %
        for key in ("tremor_energy", "tracking_rmse_mm"):
            run[f"{key}_change_pct"] = 100 * (run[key] / base[run["seed"]][key] - 1)
    measures = (
        "tremor_energy_change_pct",
        "tracking_rmse_mm_change_pct",
        "tracking_rmse_mm",
        "tremor_energy",
        "apen",
        "expert_prob",
        "mean_force_n",
    )
    stats = compare.table(runs, group=lambda r: r["label"], measures=measures)
    table = {}
    for label, entry in stats.items():

        def mean(key: str, entry=entry) -> float | None:
            value = entry[key][0]
            return None if math.isnan(value) else value

        table[label] = {
            "runs": entry["runs"],
            "diverged": entry["diverged"],
            "tremor_change_pct": mean("tremor_energy_change_pct"),
            "rmse_change_pct": mean("tracking_rmse_mm_change_pct"),
            "tracking_rmse_mm": mean("tracking_rmse_mm"),
            "tremor_energy_mm": mean("tremor_energy"),
            "apen": mean("apen"),
            "expert_prob": mean("expert_prob"),
            "mean_force_n": mean("mean_force_n"),
            "peak_force_n": max(r["peak_force_n"] for r in runs if r["label"] == label),
        }
    return {"table": table, "runs": runs}


def _call(job: tuple) -> Any:
    """Run a job of :func:`reproduce`: a module-level function and its arguments."""
    function, *args = job
    return function(*args)


def run_stage(
    jobs: dict[str, tuple],
    backend: Backend | None = None,
    journal: Journal | None = None,
    tracker: Tracker = untracked,
    label: str = "reproducing",
) -> dict[str, Any]:
    """The outputs of ``jobs`` (key -> (function, *args)) on ``backend``, by key, journaled
    under their keys; ``tracker(label, "jobs", total)`` shows the progress. Raises
    :class:`SkillsimError` if a job failed twice (the others are in the journal)."""
    keys = list(jobs)
    with tracker(label, "jobs", len(keys)) as update:
        outputs = run_jobs(
            _call, list(jobs.values()), backend, lambda done, _: update(done), None, journal, keys
        )
    failed = [(k, out) for k, out in zip(keys, outputs, strict=True) if isinstance(out, JobFailed)]
    if failed:
        key, first = failed[0]
        resume = " (--resume runs them again)" if journal is not None else ""
        raise SkillsimError(
            f"reproduce: {len(failed)} of {len(keys)} jobs failed twice{resume}; "
            f"{key}: {first.error}"
        )
    return dict(zip(keys, outputs, strict=True))


def reproduce(
    model,
    config: ReproduceConfig,
    backend: Backend | None = None,
    journal: Journal | None = None,
    tracker: Tracker = untracked,
) -> dict[str, Any]:
    """Run all four experiments on ``backend`` (default: 2 local processes) in two stages of
    jobs: the simulations (windows, hands, closed loop), then the transfers of the windows.
    ``model`` (SkillNet of ``config.weights``) computes what the driver does itself. Returns
    the results (JSON-ready but for ``trajectory``, the arrays of the example trajectory
    figure)."""
    stage = {**window_jobs(config), **hands_jobs(config), **closed_loop_jobs(config)}
    outputs = run_stage(stage, backend, journal, tracker, "reproduce: simulating")
    sets = ("novice_tasks", "left_squiggly")
    transfers = {
        f"transfer/{name}/{method}": (
            transfer_job,
            config.weights,
            outputs[f"windows/{name}"],
            method,
            None,
        )
        for name in sets
        for method in METHODS
    }
    transfers.update(mentors_jobs(config, outputs))
    outputs.update(run_stage(transfers, backend, journal, tracker, "reproduce: transferring"))
    results: dict[str, Any] = {"config": dataclasses.asdict(config)}
    results["transfer"] = [
        {
            "method": method,
            "windows": name,
            "summary": transfer_summary(outputs[f"transfer/{name}/{method}"]),
            "rows": outputs[f"transfer/{name}/{method}"],
        }
        for name in sets
        for method in METHODS
    ]
    results["trajectory"] = example_trajectory(model, outputs["windows/left_squiggly"][0][1])
    results["hands"] = hands_summary(outputs, config)
    results["mentors"] = mentors_summary(model, outputs)
    results["closed_loop"] = closed_loop_summary(outputs, config)
    return results


def sweep(
    model,
    config: ReproduceConfig,
    out: Path,
    backend: Backend | None = None,
    resume: bool = False,
    tracker: Tracker = untracked,
) -> tuple[dict[str, Any], list[Path]]:
    """:func:`reproduce`, journaled in the folder ``out`` (``resume``: going on from the
    journal there), then :func:`write` there. Returns the results and the files written. An
    interrupt writes nothing but the journal and raises a ``KeyboardInterrupt`` that says
    so."""
    with jobs.journal_for(out, jobs.identity("reproduce", config), resume) as journal:
        try:
            results = reproduce(model, config, backend, journal, tracker)
        except SweepInterrupted as exc:
            finished = sum(r is not None for r in exc.results)
            head = f"{finished} of {len(exc.results)} jobs of the stage finished"
            jobs.keep_interrupted(exc, head, [], journal)
        written = jobs.publish(out, lambda folder: write(results, folder), journal)
    return results, written


def _fmt(value: Any, spec: str = ".2f") -> str:
    return "n/a" if value is None else format(value, spec)


def markdown(results: dict[str, Any]) -> str:
    """The report as markdown tables."""
    lines = ["# skillsim reproduce: the paper's evaluation in simulation", ""]
    lines += _transfer_section(results) + _hands_and_mentors_section(results)
    lines += _closed_loop_section(results)
    return "\n".join(lines) + "\n"


def _transfer_section(results: dict[str, Any]) -> list[str]:
    lines: list[str] = []
    lines += ["## Skill transfer (Fig. 6 b/c analogue)", ""]
    lines += [
        "| method / windows | skill enh. (pts) | low-pass enh. | max dev (mm) | ApEn change | "
        "tremor change | low-pass tremor | noise change | low-pass noise | tremor & noise < N "
        "| C vs low-pass: less tremor / less noise / more expert | stops |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for entry in results["transfer"]:
        s = entry["summary"]
        lines.append(
            f"| {entry['method']} / {entry['windows']} | {s['skill_enhancement_pct']:+.1f} | "
            f"{s['lowpass_enhancement_pct']:+.1f} | {s['max_deviation_mm']:.3g} | "
            f"{s['apen_change']:+.3f} | {s['tremor_change_pct']:+.0f} % | "
            f"{s['lowpass_tremor_change_pct']:+.0f} % | {s['noise_change_pct']:+.0f} % | "
            f"{s['lowpass_noise_change_pct']:+.0f} % | "
            f"{100 * s['tremor_and_noise_below_N']:.0f} % | "
            f"{100 * s['tremor_below_lowpass']:.0f} / {100 * s['noise_below_lowpass']:.0f} / "
            f"{100 * s['expert_above_lowpass']:.0f} % | {_counts(s['stop_reasons'])} |"
        )
    return lines


def _counts(counts: dict[str, int]) -> str:
    """``{"target": 29, "deviation bound": 1}`` as ``target 29, deviation bound 1``."""
    return ", ".join(f"{name} {count}" for name, count in counts.items())


def _hands_and_mentors_section(results: dict[str, Any]) -> list[str]:
    lines: list[str] = []
    hands = results["hands"]
    lines += [
        "",
        "## Right vs left hand (Fig. 6 a)",
        "",
        f"SkillNet rated the right hand more expert in {hands['right_more_expert']} of "
        f"{hands['total']} user-trial pairs (paper: 29 of 30).",
        "",
        "## Mentors x trainees (Fig. 5)",
        "",
        "| method | mentor | trainee | P(expert) of N | enhancement (pts) | max dev (mm) |",
        "|---|---|---|---|---|---|",
    ]
    for row in results["mentors"]["table"]:
        lines.append(
            f"| {row['method']} | {row['mentor']} | {row['trainee']} | "
            f"{row['expert_before']:.3f} | "
            f"{row['skill_enhancement_pct']:+.1f} | {row['max_deviation_mm']:.3g} |"
        )
    lines += [""]
    for method, claims in results["mentors"]["claims"].items():
        for claim, verdict in claims.items():
            lines.append(f"- {method}: {claim}: **{verdict}**")
    return lines


def _closed_loop_section(results: dict[str, Any]) -> list[str]:
    lines: list[str] = []
    lines += [
        "",
        "## Closed loop, left hand, squiggly (not measured in the paper)",
        "",
        "| policy | runs | diverged | tremor change | RMSE change | RMSE (mm) | ApEn | "
        "P(expert) | mean force (N) | peak force (N) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for label, row in results["closed_loop"]["table"].items():
        lines.append(
            f"| {label} | {row['runs']} | {row['diverged']} | "
            f"{_fmt(row['tremor_change_pct'], '+.1f')} % | "
            f"{_fmt(row['rmse_change_pct'], '+.1f')} % | "
            f"{_fmt(row['tracking_rmse_mm'], '.3f')} | {_fmt(row['apen'], '.3f')} | "
            f"{_fmt(row['expert_prob'], '.3f')} | {_fmt(row['mean_force_n'], '.3f')} | "
            f"{row['peak_force_n']:.2f} |"
        )
    return lines


def write(results: dict[str, Any], out: Path) -> list[Path]:
    """Write ``results.json`` (all but the example trajectory's arrays), ``report.md`` and the
    figures into the folder ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    with writing(out / "results.json") as path:
        path.write_text(to_json({k: v for k, v in results.items() if k != "trajectory"}))
    with writing(out / "report.md") as path:
        path.write_text(markdown(results))
    return [out / "results.json", out / "report.md", *plots.reproduce_figures(results, out)]


def example_trajectory(model, window: np.ndarray) -> dict[str, Any]:
    """The arrays of the trajectory figure: one left-hand squiggly window N (T, 3) m, its
    ``skill`` transfer C and the low-pass of N at C's deviation, the target path and the two
    axes of its plane."""
    engine = make_transfer(model, mentors.load("squiggly-expert"), METHODS["skill"])
    figures = evaluate(engine, window)
    path = scenario.load("squiggly").path_points(PATH_OUTLINE_POINTS)
    plane = sorted(np.argsort(np.ptp(path, axis=0))[-2:].tolist())
    return {
        "label": "skill transfer, left hand, squiggly",
        "N": window,
        "C": figures["enhanced"],
        "lowpass": figures["lowpassed"],
        "path": path,
        "axes": plane,
        "rate_hz": model.config.rate_hz,
    }
