"""The job runner of every sweep (``compare``, ``course``, ``reproduce``, the cohort
generator): independent jobs on a local process pool or on Ray, with the same results.

* A job is a picklable module-level function and its argument; it carries its seeds, so
  nothing depends on where, when or in which order it runs. Results come back in job order.
* A job that raises, or whose worker dies (a lost node), is run once more; a second failure
  gives a :class:`JobFailed` in its place and the sweep goes on.
* With a :class:`~skillsim.journal.Journal`, every finished job is recorded as it finishes
  and jobs the journal already has are not run again (``--resume``).
* An interrupt (Ctrl-C, SIGTERM) stops our own workers and nothing else: the local pool's
  processes are terminated; on Ray our tasks are cancelled. :class:`SweepInterrupted` holds
  what finished. A Ray that the run started is always shut down; a cluster is left running.
"""

from __future__ import annotations

import contextlib
import dataclasses
import importlib.metadata
import importlib.util
import itertools
import os
import signal
from collections import deque
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from contextlib import AbstractContextManager
from pathlib import Path
from typing import Any, Literal, NoReturn

from skillsim import interrupts
from skillsim.config import ConfigError, to_dict
from skillsim.journal import Journal
from skillsim.outputs import write_folder
from skillsim.resources import source_digest

#: how often a job runs at most (the first try and one retry)
ATTEMPTS = 2

#: the command that installs the Ray back-end
RAY_EXTRA = "pip install 'skillsim[cluster]'"


@dataclasses.dataclass(frozen=True)
class Backend:
    """Where a sweep's jobs run. ``kind`` "local": ``workers`` processes of this machine (1:
    this process). ``kind`` "ray": the Ray cluster at ``address`` (else ``$RAY_ADDRESS``),
    or, with neither, a local Ray of ``workers`` CPUs started for the run (a cluster runs as
    many jobs at once as it has CPUs); ``runtime_env`` is Ray's runtime environment for the
    run's tasks (e.g. ``{"pip": ["skillsim"]}``). A Ray this process already joined is used
    as it is, and left running."""

    kind: Literal["local", "ray"] = "local"
    workers: int = 2
    address: str | None = None
    runtime_env: dict[str, Any] | None = None

    def __post_init__(self) -> None:
        if self.kind not in ("local", "ray"):
            raise ConfigError(f"backend: expected 'local' or 'ray', got {self.kind!r}")
        if self.workers < 1:
            raise ConfigError(f"workers: expected at least 1, got {self.workers}")
        if self.kind == "local" and (self.address or self.runtime_env):
            raise ConfigError("backend local: a Ray address or runtime_env needs --backend ray")
        if self.kind == "ray" and importlib.util.find_spec("ray") is None:
            raise ConfigError(f"--backend ray: Ray is not installed; {RAY_EXTRA}")


@dataclasses.dataclass(frozen=True)
class JobFailed:
    """A job that failed every attempt: ``error`` is the last failure, one line."""

    error: str
    attempts: int = ATTEMPTS


class SweepInterrupted(KeyboardInterrupt):
    """Ctrl-C or SIGTERM stopped :func:`run_jobs`; ``results`` (one per job, in job order)
    holds the outputs of the jobs that finished (or failed) and None for the others;
    ``__cause__`` is the interrupt."""

    def __init__(self, results: list[Any]) -> None:
        finished = sum(r is not None for r in results)
        super().__init__(f"{finished} of {len(results)} jobs finished")
        self.results = results


def _one_line(exc: BaseException) -> str:
    """``Type: message`` of ``exc``, on one line."""
    text = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


class _InProcess:
    """Jobs run one after another in this process."""

    capacity = 1

    def __init__(self) -> None:
        self._outcomes: dict[int, tuple[bool, Any]] = {}
        self._handles = itertools.count()

    def submit(self, function: Callable[[Any], Any], job: Any) -> int:
        handle = next(self._handles)
        try:
            self._outcomes[handle] = (True, function(job))
        except Exception as exc:
            self._outcomes[handle] = (False, _one_line(exc))
        return handle

    def finished(self, handles: list[int]) -> list[int]:
        return handles

    def outcome(self, handle: int) -> tuple[bool, Any]:
        return self._outcomes.pop(handle)

    def close(self, interrupted: bool, pending: list[int]) -> None:
        pass


class _Pool:
    """Jobs in ``workers`` processes of a ``ProcessPoolExecutor``, at most one per worker at
    a time. A worker that dies breaks the pool, which fails every job in flight and cannot
    say whose worker died; the pool is started again and those jobs are retried one at a
    time, so a job that kills its worker fails alone and the others are not charged twice."""

    def __init__(self, backend: Backend) -> None:
        self._workers = backend.workers
        self._executor = self._start()
        self._broken = False
        self._suspects = 0  # jobs in flight when the pool broke, not yet rerun to an end
        self._alone: set[Future] = set()  # their reruns

    @property
    def capacity(self) -> int:
        return 1 if self._suspects else self._workers

    def _start(self) -> ProcessPoolExecutor:
        return ProcessPoolExecutor(self._workers, initializer=interrupts.ignore_in_worker)

    def submit(self, function: Callable[[Any], Any], job: Any) -> Future:
        if self._broken:
            self._executor.shutdown(wait=True)
            self._executor, self._broken = self._start(), False
        future = self._executor.submit(function, job)
        if self._suspects:
            self._alone.add(future)
        return future

    def finished(self, handles: list[Future]) -> list[Future]:
        done, _ = wait(handles, return_when=FIRST_COMPLETED)
        return [h for h in handles if h in done]

    def outcome(self, handle: Future) -> tuple[bool, Any]:
        alone = handle in self._alone
        if alone:
            self._alone.discard(handle)
            self._suspects -= 1
        try:
            return True, handle.result()
        except BrokenProcessPool:
            self._broken = True
            if not alone:
                self._suspects += 1
            return False, "its worker process died (killed, or out of memory)"
        except Exception as exc:
            return False, _one_line(exc)

    def close(self, interrupted: bool, pending: list[Future]) -> None:
        if interrupted:
            # Python 3.14's ProcessPoolExecutor.terminate_workers; before it, its processes
            for process in list((self._executor._processes or {}).values()):
                process.terminate()
        self._executor.shutdown(wait=True, cancel_futures=True)


class _Ray:
    """Jobs as Ray tasks of one CPU each, on the cluster at the backend's address or on a
    local Ray started here (and shut down by :meth:`close`). Ray does not retry them itself:
    :func:`run_jobs` does, the same way for every back-end."""

    capacity = 1 << 30  # every job at once: Ray queues them

    def __init__(self, backend: Backend) -> None:
        import ray

        self._ray = ray
        address = backend.address or os.environ.get("RAY_ADDRESS") or None
        self._ours = not ray.is_initialized()
        if self._ours:
            where = (
                {"address": address}
                if address
                else {
                    "address": "local",
                    "num_cpus": backend.workers,
                    "include_dashboard": False,
                }
            )
            sigterm = signal.getsignal(signal.SIGTERM)  # ray.init replaces it with sys.exit
            try:
                ray.init(
                    **where,
                    runtime_env=backend.runtime_env,
                    logging_level="ERROR",
                    log_to_driver=False,
                )
            except Exception as exc:
                what = f"--ray-address {address}" if address else "--backend ray (a local Ray)"
                raise ConfigError(f"{what}: cannot start ({_one_line(exc)})") from None
            finally:
                signal.signal(signal.SIGTERM, sigterm)
        self._remotes: dict[Callable, Any] = {}

    def submit(self, function: Callable[[Any], Any], job: Any) -> Any:
        if function not in self._remotes:
            options = {"num_cpus": 1, "max_retries": 0, "retry_exceptions": False}
            self._remotes[function] = self._ray.remote(**options)(function)
        return self._remotes[function].remote(job)

    def finished(self, handles: list[Any]) -> list[Any]:
        try:
            done, _ = self._ray.wait(handles, num_returns=1)
        except KeyboardInterrupt:  # Ray's wait makes SIGTERM one too
            raise interrupts.recovered() from None
        return done

    def outcome(self, handle: Any) -> tuple[bool, Any]:
        from ray import exceptions

        try:
            return True, self._ray.get(handle)
        except exceptions.RayTaskError as exc:  # the job raised: its own exception
            cause = exc.cause if isinstance(exc.cause, BaseException) else exc
            return False, _one_line(cause)
        except exceptions.RayError as exc:  # a worker or node lost, an object lost
            return False, f"Ray lost the job ({_one_line(exc)})"

    def close(self, interrupted: bool, pending: list[Any]) -> None:
        for handle in pending:
            with contextlib.suppress(Exception):
                self._ray.cancel(handle, force=True)
        if self._ours:
            self._ray.shutdown()


def run_jobs(
    function: Callable[[Any], Any],
    jobs: list,
    backend: Backend | None = None,
    progress: Callable[[int, int], None] | None = None,
    sizes: list[int] | None = None,
    journal: Journal | None = None,
    keys: list[str] | None = None,
) -> list:
    """``function(job)`` of every job, in job order, on ``backend`` (default: 2 local
    processes); a job that fails twice gives a :class:`JobFailed`. ``progress(done, total)``
    after each finished job, counting jobs, or the units of ``sizes`` (one per job: a batch of
    trials counts its trials). With a ``journal``, jobs are known by ``keys`` (default: their
    index): those it has are taken from it, and each finished one is recorded. ``function``
    must be a module-level function. Raises :class:`SweepInterrupted` on an interrupt."""
    backend = backend or Backend()
    sizes = sizes if sizes is not None else [1] * len(jobs)
    keys = keys if keys is not None else [str(k) for k in range(len(jobs))]
    done: dict[int, Any] = {}
    total, units = sum(sizes), 0

    def finished(index: int, output: Any) -> None:
        nonlocal units
        done[index] = output
        units += sizes[index]
        if journal is not None and not isinstance(output, JobFailed):
            journal.record(keys[index], output)
        if progress is not None:
            progress(units, total)

    for index, key in enumerate(keys):
        if journal is not None and key in journal.finished:
            done[index] = journal.finished[key]
            units += sizes[index]
    if done and progress is not None:
        progress(units, total)
    queue = deque(k for k in range(len(jobs)) if k not in done)
    if not queue:
        return [done[k] for k in range(len(jobs))]
    if backend.kind == "ray":
        runner: _InProcess | _Pool | _Ray = _Ray(backend)
    elif backend.workers > 1 and len(queue) > 1:
        runner = _Pool(backend)
    else:
        runner = _InProcess()
    attempts = dict.fromkeys(queue, 0)
    pending: dict[Any, int] = {}
    failure: BaseException | None = None
    try:
        while queue or pending:
            while queue and len(pending) < runner.capacity:
                index = queue.popleft()
                attempts[index] += 1
                pending[runner.submit(function, jobs[index])] = index
            for handle in runner.finished(list(pending)):
                index = pending.pop(handle)
                ok, output = runner.outcome(handle)
                if ok:
                    finished(index, output)
                elif attempts[index] < ATTEMPTS:
                    queue.appendleft(index)  # retried next (the pool's suspects run alone)
                else:
                    finished(index, JobFailed(output, attempts[index]))
    except BaseException as exc:  # an interrupt, or an error of ours: stop the workers first
        failure = exc
    try:
        with interrupts.held():
            runner.close(failure is not None, list(pending))
    except KeyboardInterrupt as exc:
        failure = failure or exc
    if isinstance(failure, KeyboardInterrupt):
        raise SweepInterrupted([done.get(k) for k in range(len(jobs))]) from failure
    if failure is not None:
        raise failure
    return [done[k] for k in range(len(jobs))]


def identity(command: str, config: Any) -> dict[str, Any]:
    """What a sweep's journal must match to be resumed: the command, its config as data, the
    skillsim version and the digest of its source and data (where to run it is not part of
    it: a sweep begun on one back-end may be resumed on another)."""
    return {
        "command": command,
        "config": to_dict(config),
        "skillsim": importlib.metadata.version("skillsim"),
        "source": source_digest(),
    }


def journal_for(
    out: Path | None, identity: dict[str, Any], resume: bool
) -> AbstractContextManager[Journal | None]:
    """The :class:`Journal` of a sweep whose outputs go to the folder ``out``
    (``out/journal.jsonl``), or none without ``out`` (then ``resume`` is an error)."""
    if out is None:
        if resume:
            raise ConfigError("--resume: needs --out, the folder that holds the sweep's journal")
        return contextlib.nullcontext(None)
    return Journal(out / Journal.NAME, identity, resume)


def keep_interrupted(
    exc: SweepInterrupted,
    finished: str,
    writes: list[tuple[Path, Callable[[Path], list[Path]], str]],
    journal: Journal | None,
) -> NoReturn:
    """Write what the interrupted sweep ``exc`` kept and raise the ``KeyboardInterrupt`` that
    says so: ``finished`` ("3 of 8 runs finished"), then each of ``writes`` (folder, writer,
    what it keeps) written with the interrupts held, then the ``journal`` that resumes it."""
    kept = []
    with interrupts.held():
        for folder, writer, note in writes:
            write_folder(folder, writer)
            kept.append(note)
    if journal is not None:
        kept.append(
            f"{journal.path} has every finished job: the same command with --resume goes on"
        )
    raise KeyboardInterrupt(
        "; ".join([finished, *(kept or ["nothing written"])])
    ) from exc.__cause__


def publish(out: Path, writer: Callable[[Path], list[Path]], journal: Journal | None) -> list[Path]:
    """Write a finished sweep's files into the folder ``out`` (:func:`write_folder`, the
    interrupts held), then mark its ``journal`` complete. Returns the files."""
    with interrupts.held():
        written = write_folder(out, writer)
        if journal is not None:
            journal.complete()
    return written
