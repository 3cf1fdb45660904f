"""Synthetic subjects: hand profiles sampled per skill class, run through the simulator.

Every subject is a :class:`~skillsim.trainee.HandProfile` drawn from its class's distribution
(below) and kept for all its trials; each trial is a real ``session`` run (Phantom + hand in
MuJoCo, no guidance) on one of the cohort's tasks, recorded at 30 Hz from the encoder. The
result is plain labelled arrays (:class:`skillsim.skillnet.data.Trial`), so ``skillnet/``
never needs the simulator.

Class distributions (per subject; lognormal = median x exp(sigma N(0, 1))). They overlap on
purpose: no single parameter separates the classes.

| parameter | expert | novice |
|---|---|---|
| tremor_amp_m | lognormal 70 um, sigma 0.4 | lognormal 130 um, sigma 0.4 |
| jerk_amp_m (1-4 Hz submovements) | lognormal 150 um, sigma 0.45 | lognormal 450 um, sigma 0.45 |
| wander_amp_m | lognormal 300 um, sigma 0.45 | lognormal 700 um, sigma 0.45 |
| noise_amp_m | lognormal 8 um, sigma 0.4 | lognormal 15 um, sigma 0.4 |
| delay_s | normal 0.14 s, sd 0.025 | normal 0.18 s, sd 0.025 |
| feedforward_gain | normal 0.93, sd 0.06 | normal 0.78, sd 0.06 |
| tremor_hz | normal 10 Hz, sd 1 | the same |
| mass_kg, damping_ns_m, stiffness_n_m | 0.55 +- 0.08, 6.5 +- 1, 135 +- 25 | the same |

``correction_time_s`` is the subject's stability bound plus 0.02-0.15 s (uniform).

``population`` (the dominant hands of ordinary users, e.g. the dominant-hand experiment)
takes the geometric mean of the two medians and the mean of the two means, with the same
spreads.

``graded`` subjects span the continuum between the classes, for the graded skill score
(``skillsim.skillnet.score``): each draws two novice weights uniform in [0, 1] (uniform and
independent: an assumption, so that the score sees every level of each), one for the
traits practice changes (``LEARNABLE``: submovements, wander, the internal model's gain) and
one for those it does not (``FIXED``: tremor, jitter, delay); each parameter's median (or
mean) lies that far from the expert's toward the novice's (0: expert, 1: novice, on a log
scale for the lognormal ones), with the same spreads. The weights are kept with the trials.

Generated cohorts are cached on disk, keyed by their config.
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import json
import math
import os
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import Literal

import numpy as np

from skillsim import scenario
from skillsim.batch import BatchSession
from skillsim.config import SkillsimError, bounded, check_bounds, require, to_dict
from skillsim.jobs import Backend, JobFailed, run_jobs
from skillsim.journal import Journal, JournalLocked
from skillsim.outputs import atomic
from skillsim.progress import Tracker, untracked
from skillsim.resources import digest, model_path, scenarios_dir
from skillsim.session import Session, SessionConfig, SimulationDiverged
from skillsim.skillnet.data import Trial
from skillsim.skillnet.model import EXPERT, NOVICE
from skillsim.trainee import HandProfile, non_dominant

#: bump when the simulator or the sampling changes what a cohort contains
COHORT_FORMAT = 1

#: (expert, novice) medians and log-spread of the lognormal parameters
_LOGNORMAL = {
    "tremor_amp_m": (7e-5, 1.3e-4, 0.4),
    "jerk_amp_m": (1.5e-4, 4.5e-4, 0.45),
    "wander_amp_m": (3e-4, 7e-4, 0.45),
    "noise_amp_m": (8e-6, 1.5e-5, 0.4),
}
#: (expert mean, novice mean, sd, low, high) of the normal parameters
_NORMAL = {
    "delay_s": (0.14, 0.18, 0.025, 0.06, 0.3),
    "feedforward_gain": (0.93, 0.78, 0.06, 0.4, 1.1),
}
#: (mean, sd, low, high), the same for every class
_SHARED = {
    "tremor_hz": (10.0, 1.0, 7.0, 13.0),
    "mass_kg": (0.55, 0.08, 0.35, 0.8),
    "damping_ns_m": (6.5, 1.0, 4.5, 9.0),
    "stiffness_n_m": (135.0, 25.0, 80.0, 200.0),
}
TRAINING_TASKS = ("suturing", "needle_passing", "circle", "figure8")
#: the graded cohort's tasks: every built-in paced task, the practice tasks included
GRADED_TASKS = (*TRAINING_TASKS, "squiggly", "reaching")
#: the traits practice changes (``skillsim.learning``) and those it leaves as they are
LEARNABLE = ("jerk_amp_m", "wander_amp_m", "feedforward_gain")
FIXED = ("tremor_amp_m", "noise_amp_m", "delay_s")
KINDS = ("expert", "novice", "population", "graded")


def sample_profile(kind: str, rng: np.random.Generator) -> HandProfile:
    """A dominant hand drawn from the ``kind`` distribution (module docstring; not
    ``graded``, which :func:`sample_graded` draws)."""
    weight = {"expert": 0.0, "novice": 1.0, "population": 0.5}[kind]
    return _draw(dict.fromkeys((*_LOGNORMAL, *_NORMAL), weight), rng)


def sample_graded(rng: np.random.Generator) -> tuple[HandProfile, tuple[float, float]]:
    """A dominant hand of the ``graded`` cohort and its novice weights (learnable, fixed),
    each uniform in [0, 1] (module docstring)."""
    learnable, fixed = (float(w) for w in rng.uniform(size=2))
    weights = {name: learnable if name in LEARNABLE else fixed for name in (*_LOGNORMAL, *_NORMAL)}
    return _draw(weights, rng), (learnable, fixed)


def learnable_skill(profile: HandProfile) -> float:
    """The skill of ``profile``'s learnable traits as the graded cohort defines it: 1 minus
    the mean novice weight of its ``LEARNABLE`` parameters, each placed between the expert's
    and the novice's median (log scale) or mean; 1 = expert, 0 = novice (beyond either end
    it goes past 1 or below 0). A learner's true state, which a score should track."""
    weights = []
    for name in LEARNABLE:
        value = getattr(profile, name)
        if name in _LOGNORMAL:
            expert, novice, _ = _LOGNORMAL[name]
            weights.append(math.log(value / expert) / math.log(novice / expert))
        else:
            expert, novice, *_ = _NORMAL[name]
            weights.append((value - expert) / (novice - expert))
    return 1.0 - float(np.mean(weights))


def trial_target(trial: Trial) -> np.ndarray:
    """The target (T, 3) m a cohort trial tracked: its task's target at the sample times."""
    times = np.arange(len(trial.positions)) / trial.rate_hz
    return _scenario(trial.task).target(times)


def _draw(weights: dict[str, float], rng: np.random.Generator) -> HandProfile:
    """A hand whose class parameters lie ``weights[name]`` of the way from the expert's to
    the novice's median or mean (log scale for the lognormal ones), drawn with the spreads
    of the module docstring."""
    values: dict[str, float] = {}
    for name, (expert, novice, sigma) in _LOGNORMAL.items():
        weight = weights[name]
        median = np.exp((1 - weight) * np.log(expert) + weight * np.log(novice))
        values[name] = float(median * np.exp(sigma * rng.standard_normal()))
    for name, (expert, novice, sd, low, high) in _NORMAL.items():
        weight = weights[name]
        mean = (1 - weight) * expert + weight * novice
        values[name] = float(np.clip(mean + sd * rng.standard_normal(), low, high))
    for name, (mean, sd, low, high) in _SHARED.items():
        values[name] = float(np.clip(mean + sd * rng.standard_normal(), low, high))
    draft = HandProfile(**{**values, "correction_time_s": 5.0})
    margin = float(rng.uniform(0.02, 0.15))
    return dataclasses.replace(draft, correction_time_s=draft.min_correction_time_s + margin)


@dataclasses.dataclass(frozen=True)
class CohortConfig:
    """A set of synthetic subjects. Different ``split`` names give disjoint seed streams."""

    subjects_per_class: int = bounded(150, 1, math.inf)
    classes: tuple[str, ...] = ("expert", "novice")
    tasks: tuple[str, ...] = TRAINING_TASKS
    #: at least one 20 s window
    trial_s: float = bounded(30.0, 20.0, math.inf, "s")
    trials_per_task: int = bounded(1, 1, math.inf)
    seed: int = 0
    split: str = "train"
    hand: Literal["dominant", "non_dominant"] = "dominant"

    def __post_init__(self) -> None:
        check_bounds(self)
        require(set(self.classes) <= set(KINDS), "classes", f"a subset of {KINDS}", self.classes)
        unknown = sorted(set(self.tasks) - set(scenario.builtin_names()))
        require(not unknown, "tasks", "built-in scenario names", unknown)


def n_trials(config: CohortConfig) -> int:
    """Trials the cohort contains."""
    per_subject = len(config.tasks) * config.trials_per_task
    return config.subjects_per_class * len(config.classes) * per_subject


def _class_seeds(config: CohortConfig, class_index: int) -> list[np.random.SeedSequence]:
    """Seed streams of one class's subjects: disjoint across splits, classes and subjects."""
    tag = int.from_bytes(hashlib.sha256(config.split.encode()).digest()[:4], "little")
    root = np.random.SeedSequence([config.seed, tag, class_index])
    return root.spawn(config.subjects_per_class)


@dataclasses.dataclass(frozen=True)
class Subject:
    """A synthetic subject: ``profile`` is the dominant hand; ``seed`` seeds its trials; a
    ``graded`` subject's novice ``weights`` (learnable, fixed traits)."""

    name: str
    kind: str
    profile: HandProfile
    seed: int
    weights: tuple[float, float] | None = None

    @property
    def label(self) -> int:
        """EXPERT for the expert class (a graded subject: nearer the expert on average),
        NOVICE otherwise."""
        if self.weights is not None:
            return EXPERT if sum(self.weights) < 1.0 else NOVICE
        return EXPERT if self.kind == "expert" else NOVICE


def subjects(config: CohortConfig) -> list[Subject]:
    """Every subject of the cohort, deterministic in ``config``."""
    out = []
    for c, kind in enumerate(config.classes):
        for k, seq in enumerate(_class_seeds(config, c)):
            rng = np.random.default_rng(seq)
            weights = None
            if kind == "graded":
                profile, weights = sample_graded(rng)
            else:
                profile = sample_profile(kind, rng)
            name = f"{config.split}-{kind}-{k:03d}"
            out.append(Subject(name, kind, profile, int(rng.integers(2**31)), weights))
    return out


#: one trial of a cohort: the hand, the scenario, the duration (s) and the seed
Job = tuple[HandProfile, str, float, int]
#: trials of a cohort stepped together in lock-step by one worker (``skillsim.batch``)
BATCH = 16


def _config(job: Job) -> SessionConfig:
    """The session config of one unguided cohort trial (the scenario's hand overrides on the
    subject's hand)."""
    profile, task, duration_s, seed = job
    return SessionConfig(
        scenario=_scenario(task),
        hand_name="synthetic",
        hand=_scenario(task).hand(profile),
        seed=seed,
        duration_s=duration_s,
    )


def simulate(profile: HandProfile, task: str, duration_s: float, seed: int) -> np.ndarray:
    """Encoder positions (T, 3) m at 30 Hz of one unguided trial."""
    return Session(_config((profile, task, duration_s, seed))).run().measured


_SCENARIOS: dict[str, scenario.Scenario] = {}


def _scenario(name: str) -> scenario.Scenario:
    if name not in _SCENARIOS:
        _SCENARIOS[name] = scenario.load(name)
    return _SCENARIOS[name]


def _run_batch(jobs: list[Job]) -> list[np.ndarray]:
    """The float32 encoder positions of trials of one duration, stepped together (each the
    same as :func:`simulate` gives alone); a trial that diverged raises its error."""
    outcomes = BatchSession([_config(job) for job in jobs]).run()
    for outcome in outcomes:
        if isinstance(outcome, SimulationDiverged):
            raise outcome
    return [outcome.measured.astype(np.float32) for outcome in outcomes]


def cache_dir() -> Path:
    """Where generated cohorts are cached: ``$SKILLSIM_CACHE`` or ``~/.cache/skillsim``."""
    base = (
        os.environ.get("SKILLSIM_CACHE")
        or Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "skillsim"
    )
    return Path(base) / "cohorts"


def _simulator_fingerprint() -> str:
    """Hash of everything that decides what a simulated trial contains: the simulator's source,
    the MJCF and the scenario files. A change to any of them invalidates cached cohorts."""
    package = Path(__file__).resolve().parent
    names = (
        "config", "kinematics", "scenario", "device", "trainee", "session", "batch", "kernels",
        "cohort",
    )  # fmt: skip
    files = [package / f"{n}.py" for n in names]
    return digest([*files, model_path(), *sorted(scenarios_dir().glob("*.toml"))])


def cache_key(config: CohortConfig) -> str:
    """Hash of the cohort config, the generator's format and the simulator's fingerprint."""
    data = json.dumps(
        {"format": COHORT_FORMAT, "config": to_dict(config), "simulator": _simulator_fingerprint()},
        sort_keys=True,
    )
    return hashlib.sha256(data.encode()).hexdigest()[:16]


def synthetic_splits(seed: int, subjects: int, test_subjects: int) -> dict[str, CohortConfig]:
    """The cohorts of the default synthetic data set, split name -> config: ``subjects`` and
    ``test_subjects`` per class for training and testing, and a validation cohort a sixth of
    the training one (at least 4). The split names seed the cohorts: renaming one changes its
    subjects."""
    sizes = {"train": subjects, "val": max(4, subjects // 6), "test": test_subjects}
    return {
        split: CohortConfig(subjects_per_class=count, seed=seed, split=split)
        for split, count in sizes.items()
    }


def graded_splits(seed: int, subjects: int, test_subjects: int) -> dict[str, CohortConfig]:
    """The cohorts of the graded data set (:func:`synthetic_splits`' sizes, one ``graded``
    class on every task of ``GRADED_TASKS``); split names ``graded-*``, so their subjects are
    not the expert/novice cohorts'."""
    return {
        split: dataclasses.replace(
            config, classes=("graded",), tasks=GRADED_TASKS, split=f"graded-{split}"
        )
        for split, config in synthetic_splits(seed, subjects, test_subjects).items()
    }


def synthetic_sets(
    seed: int,
    subjects: int,
    test_subjects: int,
    backend: Backend | None = None,
    use_cache: bool = True,
    tracker: Tracker = untracked,
    graded: bool = False,
) -> dict[str, tuple[dict[str, object], list[Trial]]]:
    """The :func:`synthetic_splits` (``graded``: :func:`graded_splits`) simulated on
    ``backend`` (or loaded from the cache): split -> (its cohort's config as data, its
    trials). ``tracker(label, "trials", total)`` gives the ``update(done)`` each cohort
    reports to."""
    sets = {}
    splits = graded_splits if graded else synthetic_splits
    for name, config in splits(seed, subjects, test_subjects).items():
        with tracker(f"simulating {name} cohort", "trials", n_trials(config)) as update:
            trials = generate(config, backend, lambda done, _: update(done), use_cache)
        sets[name] = (to_dict(config), trials)
    return sets


def generate(
    config: CohortConfig,
    backend: Backend | None = None,
    progress: Callable[[int, int], None] | None = None,
    use_cache: bool = True,
) -> list[Trial]:
    """Simulate every trial of the cohort on ``backend`` (default: 2 local processes) or load
    it from the cache. Each subject does ``trials_per_task`` trials of every task, with
    ``config.hand``.

    With the cache, the batches of trials that finish are kept in a journal beside the cache
    file (``KEY.journal.jsonl``) until the cohort is complete, so an interrupted generation
    goes on where it stopped the next time. A batch that fails twice raises
    :class:`SkillsimError` once the others are done (and journaled)."""
    key = cache_key(config)
    path = cache_dir() / f"{key}.npz"
    people = subjects(config)
    plan = []
    for person in people:
        hand = person.profile if config.hand == "dominant" else non_dominant(person.profile)
        rng = np.random.default_rng(person.seed)
        for task in config.tasks:
            for rep in range(1, config.trials_per_task + 1):
                plan.append((person, task, rep, hand, int(rng.integers(2**31))))
    positions: list[np.ndarray] | None = None
    if use_cache and path.is_file():
        try:
            with np.load(path) as stored:
                positions = [stored[f"trial_{i}"] for i in range(len(plan))]
        except (OSError, ValueError, KeyError, zipfile.BadZipFile, EOFError):
            positions = None  # a damaged cache file: simulate again and overwrite it
    if positions is None:
        jobs = [(hand, task, config.trial_s, seed) for _, task, _, hand, seed in plan]
        positions = _simulate(jobs, backend, progress, path if use_cache else None)
    return [
        Trial(
            positions=p.astype(float),
            label=person.label,
            subject=person.name,
            task=task,
            name=f"{person.name}-{task}-{rep}",
            repetition=rep,
            weights=person.weights,
        )
        for p, (person, task, rep, _, _) in zip(positions, plan, strict=True)
    ]


def _simulate(
    jobs: list[Job],
    backend: Backend | None,
    progress: Callable[[int, int], None] | None,
    cache: Path | None,
) -> list[np.ndarray]:
    """The positions of every trial of ``jobs``, simulated in batches; with a ``cache`` path
    (``KEY.npz``), journaled beside it (``KEY.journal.jsonl``) and then saved there."""
    batches = [jobs[k : k + BATCH] for k in range(0, len(jobs), BATCH)]
    sizes = [len(batch) for batch in batches]
    key = None if cache is None else cache.stem
    journal_path = None if cache is None else cache.with_name(f"{key}.journal.jsonl")
    journaled = contextlib.nullcontext(None)
    if journal_path is not None:
        with contextlib.suppress(JournalLocked):  # another run builds it: both simulate
            journaled = Journal(journal_path, {"cohort": key}, resume=True)
    with journaled as journal:
        done = run_jobs(_run_batch, batches, backend, progress, sizes, journal)
        failed = [(k, out) for k, out in enumerate(done) if isinstance(out, JobFailed)]
        if failed:
            k, out = failed[0]
            raise SkillsimError(
                f"cohort: {len(failed)} of {len(batches)} batches of trials failed "
                f"(batch {k}: {out.error}); the others are kept for the next run"
            )
        positions = [trial for batch in done for trial in batch]
        if cache is not None:
            cache.parent.mkdir(parents=True, exist_ok=True)
            with atomic(cache) as tmp, tmp.open("wb") as fh:
                np.savez_compressed(fh, **{f"trial_{i}": p for i, p in enumerate(positions)})
    if journal_path is not None:
        journal_path.unlink(missing_ok=True)  # the cache file holds it all now
    return positions
