"""One trial as `skillsim run` makes it: run a :class:`~skillsim.session.Session` to its end or
to an early stop (a divergence, a failing user policy, Ctrl-C or SIGTERM), keep what it had,
and write the recording, its config and the JSON figures. Also the trainee window that
`skillsim transfer` enhances, and its outputs."""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from skillsim import interrupts, outputs, scoring
from skillsim.config import ConfigError
from skillsim.outputs import write_json
from skillsim.scenario import Scenario
from skillsim.session import (
    RunInterrupted,
    Session,
    SessionConfig,
    SimulationDiverged,
    config_dict,
    trial_config,
)
from skillsim.session import run as run_session
from skillsim.trace import Trace, summary


def sidecar(path: Path) -> Path:
    """Where the resolved config of the recording ``path`` is saved: ``NAME.config.json``."""
    return path.with_name(f"{path.stem}.config.json")


def check_outputs(record: Path | None, json_path: Path | None) -> None:
    """Fail before any work if the recording, its config or the JSON (``-``: standard output)
    cannot be written or two of them share a file."""
    outputs.check_outputs(
        {
            "--record": record,
            "--record (its config)": None if record is None else sidecar(record),
            "--json": json_path,
        },
        allow_stdout=("--json",),
    )


@dataclasses.dataclass
class Outcome:
    """A trial's trace (all samples, or those before an early stop) and what stopped it
    (None: it ran to its end)."""

    trace: Trace
    stop: SimulationDiverged | RunInterrupted | None = None

    @functools.cached_property
    def figures(self) -> dict[str, Any]:
        """The summary figures with SkillNet's and the graded score's assessment
        (``skillsim.scoring``), ``diverged``, ``interrupted`` and the stop's ``message``."""
        return {
            **summary(self.trace),
            **scoring.assess(self.trace, self.trace.config.guidance_config.weights),
            "diverged": isinstance(self.stop, SimulationDiverged),
            "interrupted": isinstance(self.stop, RunInterrupted),
            "message": None if self.stop is None else str(self.stop),
        }

    def raise_stop(self, written: list[Path]) -> None:
        """Raise what stopped the trial, if anything: the divergence as it is; an interrupt as
        a ``KeyboardInterrupt`` whose message says what was kept in ``written``."""
        if isinstance(self.stop, RunInterrupted):
            count = len(self.trace.time)
            kept = (
                f"are in {', '.join(map(str, written))}"
                if written
                else "were not asked for (--json)"
            )
            raise KeyboardInterrupt(
                f"stopped at t = {count * self.trace.config.sim.sample_dt:.1f} s; "
                f"the {count} samples before it {kept}"
            ) from self.stop.__cause__
        if self.stop is not None:
            raise self.stop


def run(session: Session, progress: Callable[[int, int], None] | None = None) -> Outcome:
    """Run ``session``; an early stop is kept in the outcome, not raised."""
    try:
        return Outcome(session.run(progress))
    except (SimulationDiverged, RunInterrupted) as exc:
        return Outcome(exc.trace, exc)


def finish(outcome: Outcome, record: Path | None, json_path: Path | None) -> None:
    """:func:`write` what was asked for (Ctrl-C and SIGTERM held until it is complete), then
    raise what stopped the trial, if anything (:meth:`Outcome.raise_stop`)."""
    with interrupts.held():
        written = write(outcome, record, json_path)
    outcome.raise_stop(written)


def write(outcome: Outcome, record: Path | None, json_path: Path | None) -> list[Path]:
    """Write the recording (with its config beside it) and the JSON figures (with the resolved
    config) that were asked for; returns the paths written."""
    resolved = config_dict(outcome.trace.config)
    written = []
    if record is not None:
        from skillsim import viz  # rerun is imported only when a recording is asked for

        viz.record(outcome.trace, record, resolved)
        write_json(sidecar(record), resolved)
        written.append(record)
    if json_path is not None:
        write_json(json_path, {**outcome.figures, "config": resolved})
        written.append(json_path)
    return written


@dataclasses.dataclass(frozen=True)
class TraineeWindow:
    """The trainee window N of `skillsim transfer`: the ``window`` samples from ``start_s`` of
    the unguided trial ``config`` (which ends with them)."""

    config: SessionConfig
    start_s: float
    window: int
    rate_hz: float

    @classmethod
    def of(
        cls, task: Scenario, hand: str, seed: int, start_s: float, window: int, rate_hz: float
    ) -> TraineeWindow:
        """The window of hand profile ``hand`` on ``task``; it must end within the scenario."""
        end_s = start_s + window / rate_hz
        config = trial_config(task, hand, seed=seed, duration_s=max(1.0, end_s))
        if config.n_samples > task.timing.duration_s / config.sim.sample_dt + 1e-9:
            raise ConfigError(
                f"--start {start_s:g}: the window must end within the scenario's "
                f"{task.timing.duration_s:g} s"
            )
        return cls(config, start_s, window, rate_hz)

    def simulate(self, progress: Callable[[int, int], None] | None = None) -> np.ndarray:
        """Run the trial; N, (window, 3) measured positions, m (see :func:`positions`)."""
        first = round(self.start_s * self.rate_hz)
        return positions(self.config, progress)[first : first + self.window]


def positions(
    config: SessionConfig, progress: Callable[[int, int], None] | None = None
) -> np.ndarray:
    """The measured positions (T, 3) m of the whole trial ``config``, for a command that
    keeps nothing of a trial cut short: an interrupt is a plain ``KeyboardInterrupt`` (from
    the run's), which says nothing was written."""
    try:
        return run_session(config, progress=progress).measured
    except RunInterrupted as exc:
        raise KeyboardInterrupt() from exc


def write_windows(
    windows: dict[str, np.ndarray],
    rate_hz: float,
    record: Path | None,
    json_path: Path | None,
    figures: dict[str, Any],
    resolved: dict[str, Any],
) -> None:
    """Write the ``windows`` (name -> (T, 3) m at ``rate_hz``) as a recording with ``resolved``
    beside it, and the ``figures`` with ``resolved`` as JSON, those asked for."""
    if record is not None:
        from skillsim import viz  # rerun is imported only when a recording is asked for

        viz.record_windows(windows, rate_hz, record, resolved)
        write_json(sidecar(record), resolved)
    if json_path is not None:
        write_json(json_path, {**figures, "config": resolved})
