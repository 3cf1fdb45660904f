"""Independent jobs in a local process pool: results in job order whatever the order they
finish in, and an interruption that keeps the finished ones and stops only our own workers."""

from __future__ import annotations

import contextlib
import multiprocessing
from collections.abc import Callable, Iterator
from contextlib import AbstractContextManager
from typing import Any

from skillsim import interrupts

#: ``tracker(label, unit, total)``: a context manager that gives ``update(done, status="")``
#: for a job of ``total`` units (the CLI passes ``skillsim.terminal.progress``)
Tracker = Callable[[str, str, int], AbstractContextManager[Callable[..., None]]]


@contextlib.contextmanager
def untracked(label: str, unit: str, total: int) -> Iterator[Callable[..., None]]:
    """The :data:`Tracker` that shows nothing."""
    yield lambda *args, **kwargs: None


class SweepInterrupted(KeyboardInterrupt):
    """Ctrl-C or SIGTERM stopped :func:`map_jobs`; ``results`` (one per job, in job order)
    holds the outputs of the jobs that finished and None for the others; ``__cause__`` is the
    interrupt."""

    def __init__(self, results: list[Any]) -> None:
        finished = sum(r is not None for r in results)
        super().__init__(f"{finished} of {len(results)} jobs finished")
        self.results = results


def _indexed(task: tuple[Callable[[Any], Any], int, Any]) -> tuple[int, Any]:
    function, index, job = task
    return index, function(job)


def map_jobs(
    function: Callable[[Any], Any],
    jobs: list,
    workers: int,
    progress: Callable[[int, int], None] | None = None,
    chunksize: int = 1,
    sizes: list[int] | None = None,
) -> list:
    """``function(job)`` of every job, in job order, in ``workers`` processes (in this one if
    1); ``progress(done, total)`` after each, counting jobs, or the units of ``sizes`` (one
    per job: a batch of trials counts its trials). ``function`` must be picklable (a
    module-level function) and return something other than None. Raises
    :class:`SweepInterrupted` on an interrupt, after terminating the pool's workers (and
    nothing else)."""
    done: dict[int, Any] = {}
    sizes = sizes if sizes is not None else [1] * len(jobs)
    total, units = sum(sizes), 0

    def finished(index: int, output: Any) -> None:
        nonlocal units
        done[index] = output
        units += sizes[index]
        if progress is not None:
            progress(units, total)

    try:
        if workers > 1 and len(jobs) > 1:
            tasks = [(function, k, job) for k, job in enumerate(jobs)]
            processes = min(workers, len(jobs))
            # leaving the block terminates the workers (on success they are idle by then)
            with multiprocessing.Pool(processes, initializer=interrupts.ignore_in_worker) as pool:
                for index, output in pool.imap_unordered(_indexed, tasks, chunksize):
                    finished(index, output)
        else:
            for index, job in enumerate(jobs):
                finished(index, function(job))
    except KeyboardInterrupt as exc:
        raise SweepInterrupted([done.get(k) for k in range(len(jobs))]) from exc
    return [done[k] for k in range(len(jobs))]
