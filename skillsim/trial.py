"""One trial as `skillsim run` makes it: run a :class:`~skillsim.session.Session` to its end or
to an early stop (a divergence, a failing user policy, Ctrl-C or SIGTERM), keep what it had,
and write the recording, its config and the JSON figures."""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable
from pathlib import Path
from typing import Any

from skillsim.outputs import write_json
from skillsim.session import RunInterrupted, Session, SimulationDiverged, config_dict
from skillsim.trace import Trace, summary


def sidecar(path: Path) -> Path:
    """Where the resolved config of the recording ``path`` is saved: ``NAME.config.json``."""
    return path.with_name(f"{path.stem}.config.json")


@dataclasses.dataclass
class Outcome:
    """A trial's trace (all samples, or those before an early stop) and what stopped it
    (None: it ran to its end)."""

    trace: Trace
    stop: SimulationDiverged | RunInterrupted | None = None

    @functools.cached_property
    def figures(self) -> dict[str, Any]:
        """The summary figures, with ``diverged``, ``interrupted`` and the stop's ``message``."""
        return {
            **summary(self.trace),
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
