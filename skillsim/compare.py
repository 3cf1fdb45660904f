"""Paired comparison of guidance policies on the simulated trainee (``skillsim compare``).

Every policy x hand x seed is one run of the same loop as ``skillsim run``; the same seeds
are used for every policy, so differences are paired. Results: one row per run
(``results.csv``), mean ± std per policy and hand (``summary.md``), and PNG figures.
"""

from __future__ import annotations

import csv
import dataclasses
import math
from collections.abc import Callable, Hashable
from pathlib import Path
from typing import Any

import numpy as np

from skillsim import jobs as jobs_mod
from skillsim import plots, scoring, stats
from skillsim import scenario as scenario_mod
from skillsim.batch import BatchSession
from skillsim.config import ConfigError
from skillsim.guidance import check_inputs
from skillsim.jobs import Backend, JobFailed, SweepInterrupted, run_jobs
from skillsim.journal import Journal
from skillsim.outputs import writing
from skillsim.policy import GuidanceConfig, policy_factory
from skillsim.session import (
    Ended,
    Session,
    SessionConfig,
    SimulationDiverged,
    ended_trace,
    run_to_end,
    trial_config,
)
from skillsim.trace import Trace, summary
from skillsim.trainee import PROFILES

#: per-run measures, in the table's order (units in ``LABELS``)
MEASURES = (
    "tracking_rmse_mm",
    "path_rmse_mm",
    "tremor_energy",
    "noise_energy",
    "apen",
    "expert_prob",
    "mean_force_n",
    "peak_force_n",
)
#: per-run measures in every row beside ``MEASURES`` (not in the summary table): SkillNet's
#: log-odds, the graded skill score and the objective measures of motion
SCORES = ("expert_logit", "skill_score")
OBJECTIVE = ("economy_of_motion", "sparc", "lag_ms", "task_time_s")
#: the summary table's measures: ``MEASURES`` with SkillNet's log-odds beside its P(expert)
#: and the graded score after them (a paced comparison has no task time)
SUMMARY = (
    "tracking_rmse_mm",
    "path_rmse_mm",
    "tremor_energy",
    "noise_energy",
    "apen",
    "expert_prob",
    "expert_logit",
    "skill_score",
    "mean_force_n",
    "peak_force_n",
    "economy_of_motion",
    "sparc",
    "lag_ms",
)
LABELS = {
    "tracking_rmse_mm": "tracking RMSE (mm)",
    "path_rmse_mm": "path RMSE (mm)",
    "tremor_energy": "tremor energy (mm)",
    "noise_energy": "noise energy (mm)",
    "apen": "ApEn",
    "expert_prob": "SkillNet P(expert)",
    "mean_force_n": "mean force (N)",
    "peak_force_n": "peak force (N)",
    "expert_logit": "SkillNet log-odds (expert)",
    "skill_score": "skill score (0 novice, 1 expert)",
    "economy_of_motion": "economy of motion",
    "sparc": "SPARC (per lap)",
    "lag_ms": "along-track lag (ms)",
    "task_time_s": "task time (s)",
}


@dataclasses.dataclass(frozen=True)
class CompareConfig:
    """What to compare: ``policies`` (names as ``skillsim run --guidance`` takes them) x
    ``hands`` x ``seeds`` seeds from ``first_seed``, on ``scenario`` for ``duration_s``."""

    policies: tuple[str, ...]
    hands: tuple[str, ...] = ("left",)
    seeds: int = 10
    scenario: str = "squiggly"
    duration_s: float | None = None
    first_seed: int = 0
    guidance: GuidanceConfig = dataclasses.field(default_factory=GuidanceConfig)
    #: runs stepped together in lock-step by one worker (``skillsim.batch``)
    batch: int = 8

    def __post_init__(self) -> None:
        if self.batch < 1:
            raise ConfigError(f"batch: expected at least 1 run, got {self.batch}")
        if not self.policies:
            raise ConfigError("policies: expected at least one policy name")
        for policy in self.policies:
            policy_factory(policy)  # an unknown or unloadable policy fails before any run
        if not self.hands:
            raise ConfigError("hands: expected at least one hand")
        for key in ("policies", "hands"):
            values = getattr(self, key)
            if len(set(values)) != len(values):
                raise ConfigError(f"{key}: {', '.join(values)} names one twice")
        for hand in self.hands:
            if hand not in PROFILES:
                raise ConfigError(f"hands: expected names from {', '.join(PROFILES)}, got {hand!r}")
        if scenario_mod.load(self.scenario, "scenario").self_paced:
            raise ConfigError(
                f"scenario: {self.scenario!r} is self-paced; compare runs paced trials of one "
                "length (run it with skillsim run --pace self, or in a course)"
            )


def measure(trace: Trace, weights: str = "") -> dict[str, Any]:
    """The run's figures (``trace.summary``) with SkillNet's (``weights``; "" = the shipped
    ones) and the graded score's assessment (:func:`skillsim.scoring.assess`)."""
    return {**summary(trace), **scoring.assess(trace, weights)}


#: one run of a comparison: policy, guidance config, scenario, hand, seed, duration (s)
Job = tuple[str, GuidanceConfig, str, str, int, float | None]


def _config(job: Job) -> SessionConfig:
    """The session config of one run."""
    policy, guidance, task, hand, seed, duration_s = job
    return trial_config(
        task, hand, guidance=policy, guidance_config=guidance, seed=seed, duration_s=duration_s
    )


def _row(job: Job, outcome: Ended) -> dict[str, Any]:
    """The result row of the run ``job`` that ended with ``outcome``."""
    policy, guidance, _, hand, seed, _ = job
    diverged = str(outcome) if isinstance(outcome, SimulationDiverged) else None
    figures = measure(ended_trace(outcome), guidance.weights)
    return {
        "policy": policy,
        "hand": hand,
        "seed": seed,
        "status": "done" if diverged is None else "diverged",
        "diverged": diverged,
        "error": None,
        "mean_novice_prob": figures["mean_novice_prob"],
        **{key: figures[key] for key in (*MEASURES, *SCORES, *OBJECTIVE)},
    }


def trial(
    policy: str,
    guidance: GuidanceConfig,
    task: str,
    hand: str,
    seed: int,
    duration_s: float | None = None,
) -> dict[str, Any]:
    """One run: ``MEASURES`` (SkillNet's expert probability is the mean over the executed
    trajectory's 20 s windows, None if shorter), ``mean_novice_prob``, the divergence message
    and the ``status`` ("done" or "diverged")."""
    job = (policy, guidance, task, hand, seed, duration_s)
    return _row(job, run_to_end(Session(_config(job))))


def trials(jobs: list[Job]) -> list[dict[str, Any]]:
    """The rows of :func:`trial` for runs of one duration and scenario time base, stepped
    together (``skillsim.batch``: each the same as run alone)."""
    outcomes = BatchSession([_config(job) for job in jobs]).run()
    return [_row(job, outcome) for job, outcome in zip(jobs, outcomes, strict=True)]


def plan(config: CompareConfig) -> list[list[Job]]:
    """The jobs of a comparison, policy-major: batches of ``config.batch`` runs."""
    runs = [
        (policy, config.guidance, config.scenario, hand, config.first_seed + s, config.duration_s)
        for policy in config.policies
        for hand in config.hands
        for s in range(config.seeds)
    ]
    return [runs[k : k + config.batch] for k in range(0, len(runs), config.batch)]


def _rows(batch: list[Job], output: list[dict[str, Any]] | JobFailed | None) -> list[dict]:
    """The rows of one batch of runs: its output, or rows that say it failed or did not run."""
    if isinstance(output, list):
        return output
    status, error = ("not run", None) if output is None else ("failed", output.error)
    return [empty_row(policy, hand, seed, status, error) for policy, _, _, hand, seed, _ in batch]


def run(
    config: CompareConfig,
    backend: Backend | None = None,
    progress: Callable[[int, int], None] | None = None,
    journal: Journal | None = None,
) -> list[dict[str, Any]]:
    """Every policy x hand x seed of ``config`` on ``backend`` (default: 2 local processes),
    one row each, once the files they read are checked (:func:`check_inputs`); the runs of a
    batch that failed twice have status "failed" and its ``error``. With a ``journal``,
    batches it has are not run again and each finished one is recorded. On an interrupt,
    raises :class:`SweepInterrupted` whose ``results`` are the rows of every planned run:
    those that finished, and the others with status "not run"."""
    check_inputs(config.guidance)
    batches = plan(config)
    sizes = [len(batch) for batch in batches]
    try:
        done = run_jobs(trials, batches, backend, progress, sizes, journal)
    except SweepInterrupted as exc:
        exc.results = [
            row
            for batch, out in zip(batches, exc.results, strict=True)
            for row in _rows(batch, out)
        ]
        raise
    return [row for batch, out in zip(batches, done, strict=True) for row in _rows(batch, out)]


def sweep(
    config: CompareConfig,
    out: Path | None,
    backend: Backend | None = None,
    resume: bool = False,
    progress: Callable[[int, int], None] | None = None,
) -> tuple[list[dict[str, Any]], list[Path]]:
    """:func:`run`, journaled in the folder ``out`` (None: nowhere), then :func:`write` the rows
    there; ``resume`` goes on from the journal there. Returns the rows and the files written.
    An interrupted sweep writes the rows it has (marked incomplete) and raises a
    ``KeyboardInterrupt`` that says so."""
    with jobs_mod.journal_for(out, jobs_mod.identity("compare", config), resume) as journal:
        try:
            rows = run(config, backend, progress, journal)
        except SweepInterrupted as exc:
            partial = exc.results
            finished = sum(r["status"] != "not run" for r in partial)
            head = f"{finished} of {len(partial)} runs finished"
            writes = []
            if out is not None:
                kept = f"{out / 'results.csv'} keeps them, marked incomplete"
                writes.append((out, lambda folder: write(partial, config, folder), kept))
            jobs_mod.keep_interrupted(exc, head, writes, journal)
        written = []
        if out is not None:
            written = jobs_mod.publish(out, lambda folder: write(rows, config, folder), journal)
    return rows, written


def empty_row(
    policy: str, hand: str, seed: int, status: str = "not run", error: str | None = None
) -> dict[str, Any]:
    """The row of a run without figures: one an interrupt kept from running ("not run"), or
    one whose job failed ("failed", with its ``error``)."""
    empty = dict.fromkeys(("diverged", "mean_novice_prob", *MEASURES, *SCORES, *OBJECTIVE))
    return {"policy": policy, "hand": hand, "seed": seed, "status": status, **empty, "error": error}


def table(
    rows: list[dict[str, Any]],
    group: Callable[[dict[str, Any]], Hashable] = lambda r: (r["policy"], r["hand"]),
    measures: tuple[str, ...] = MEASURES,
) -> dict[Hashable, dict[str, Any]]:
    """``group(row)`` (default (policy, hand)) -> runs, diverged and (mean, std) of each of
    ``measures`` over the runs that did not diverge (std with ddof = 1; NaN for one run).
    Rows without figures (runs that did not run or whose job failed) are not counted."""
    out: dict[Hashable, dict[str, Any]] = {}
    rows = [r for r in rows if r.get("status") not in ("not run", "failed")]
    for key in dict.fromkeys(group(r) for r in rows):
        mine = [r for r in rows if group(r) == key]
        ok = [r for r in mine if r["diverged"] is None]
        entry: dict[str, Any] = {"runs": len(mine), "diverged": len(mine) - len(ok)}
        for measure in measures:
            values = np.array([r[measure] for r in ok if r[measure] is not None], dtype=float)
            mean = float(values.mean()) if values.size else math.nan
            std = float(values.std(ddof=1)) if values.size > 1 else math.nan
            entry[measure] = (mean, std)
        out[key] = entry
    return out


def markdown(rows: list[dict[str, Any]], config: CompareConfig) -> str:
    """The summary table (mean ± std per policy and hand) as markdown; an interrupted sweep's
    table says so first."""
    missing = sum(r.get("status") == "not run" for r in rows)
    failed = [r for r in rows if r.get("status") == "failed"]
    lines = [
        f"# skillsim compare · {config.scenario} · seeds {config.first_seed}-"
        f"{config.first_seed + config.seeds - 1} (paired across policies)",
        "",
        *(
            [
                f"**Incomplete**: interrupted with {len(rows) - missing} of {len(rows)} runs "
                "finished; the others are rows with status `not run` in results.csv.",
                "",
            ]
            if missing
            else []
        ),
        *(
            [
                f"**Failed**: {len(failed)} runs failed twice and have no figures (status "
                f"`failed` in results.csv); the first error: {failed[0]['error']}",
                "",
            ]
            if failed
            else []
        ),
        "| policy | hand | runs | diverged | " + " | ".join(LABELS[m] for m in SUMMARY) + " |",
        "|---|---|---|---|" + "---|" * len(SUMMARY),
    ]
    for (policy, hand), entry in table(rows, measures=SUMMARY).items():
        cells = [stats.mean_std_text(m, s) for m, s in (entry[k] for k in SUMMARY)]
        lines.append(
            f"| {policy} | {hand} | {entry['runs']} | {entry['diverged']} | "
            + " | ".join(cells)
            + " |"
        )
    return "\n".join(lines) + "\n"


def _figure_title(config: CompareConfig) -> str:
    """What a comparison ran: the scenario, its trials' length and the seeds."""
    seconds = config.duration_s or scenario_mod.load(config.scenario).timing.duration_s
    last = config.first_seed + config.seeds - 1
    return (
        f"skillsim compare · {config.scenario} · trials of {seconds:g} s · seeds "
        f"{config.first_seed}–{last} ({config.seeds} per policy and hand, paired across policies)"
    )


def write(rows: list[dict[str, Any]], config: CompareConfig, out: Path) -> list[Path]:
    """``results.csv``, ``summary.md`` and ``compare.png`` in the folder ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    fields = [
        "policy",
        "hand",
        "seed",
        "status",
        "diverged",
        "error",
        "mean_novice_prob",
        *MEASURES,
        *SCORES,
        *OBJECTIVE,
    ]
    with writing(out / "results.csv") as path, path.open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=fields)
        writer.writeheader()
        writer.writerows(rows)
    with writing(out / "summary.md") as path:
        path.write_text(markdown(rows, config))
    summary_table = table(rows)
    if not summary_table:  # interrupted before any run finished: no figure to draw
        return [out / "results.csv", out / "summary.md"]
    shown = ("tracking_rmse_mm", "path_rmse_mm", "tremor_energy", "expert_prob", "mean_force_n")
    plots.compare_figure(
        summary_table, {m: LABELS[m] for m in shown}, out / "compare.png", _figure_title(config)
    )
    return [out / "results.csv", out / "summary.md", out / "compare.png"]
