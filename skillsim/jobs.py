"""The job runner of every sweep (``compare``, ``course``, ``reproduce``, the cohort
generator): independent jobs on a local process pool or on Ray, with the same results.

* A job is a picklable module-level function and its argument; it carries its seeds, so
  nothing depends on where, when or in which order it runs. Results come back in job order.
* A job that raises, or whose worker dies (a lost node), is run once more; a second failure
  gives a :class:`JobFailed` in its place and the sweep goes on. (With one local worker the
  jobs run in this process: a job that kills its process ends the sweep.) A job that raises
  a :class:`~skillsim.config.SkillsimError` (bad input: a file that cannot be read, a value
  out of range) is not run again: every job would fail the same way, so the sweep stops with
  that error once its workers are stopped (the finished jobs are in the journal).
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
import socket
from collections import deque
from collections.abc import Callable, Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from contextlib import AbstractContextManager
from pathlib import Path
from typing import Any, Literal, NoReturn

from skillsim import interrupts
from skillsim.config import ConfigError, SkillsimError, to_dict
from skillsim.journal import Journal
from skillsim.outputs import write_folder
from skillsim.resources import digest, source_digest
from skillsim.session import SimulationDiverged

#: how often a job runs at most (the first try and one retry)
ATTEMPTS = 2

#: what became of a job: it finished, it failed (charged an attempt), it was lost with
#: others when a worker died and whose job killed it is unknown (not charged), or it raised
#: an input error that stops the sweep
DONE, FAILED, LOST, STOP = "done", "failed", "lost", "stop"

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
        if self.kind == "ray":
            if importlib.util.find_spec("ray") is None:
                raise ConfigError(f"--backend ray: Ray is not installed; {RAY_EXTRA}")
            try:
                import ray  # noqa: F401  (a broken install fails here, not in the first job)
            except Exception as exc:
                raise ConfigError(
                    f"--backend ray: Ray is installed but cannot be imported ({_one_line(exc)}); "
                    f"reinstall it: {RAY_EXTRA}"
                ) from None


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


def _failure(exc: Exception) -> tuple[str, Any]:
    """What a job that raised ``exc`` comes to: an input error stops the sweep (``STOP``,
    the error), anything else is a failure (``FAILED``, its line)."""
    if isinstance(exc, SkillsimError) and not isinstance(exc, SimulationDiverged):
        return STOP, exc
    return FAILED, _one_line(exc)


def _stopped(error: SkillsimError) -> SkillsimError:
    """The error that stops a sweep when a job raised the input error ``error``."""
    return SkillsimError(
        f"{error} (the sweep stopped: every job would fail the same way; the finished ones "
        "are kept)"
    )


class _InProcess:
    """Jobs run one after another in this process."""

    capacity = 1

    def __init__(self) -> None:
        self._outcomes: dict[int, tuple[str, Any]] = {}
        self._handles = itertools.count()

    def submit(self, function: Callable[[Any], Any], job: Any) -> int:
        handle = next(self._handles)
        try:
            self._outcomes[handle] = (DONE, function(job))
        except Exception as exc:
            self._outcomes[handle] = _failure(exc)
        return handle

    def finished(self, handles: list[int]) -> list[int]:
        return handles

    def outcome(self, handle: int) -> tuple[str, Any]:
        return self._outcomes.pop(handle)

    def close(self, abandoned: bool, pending: list[int]) -> None:
        pass


class _Pool:
    """Jobs in ``workers`` processes of a ``ProcessPoolExecutor``, at most one per worker at
    a time. A worker that dies breaks the pool, which fails every job in flight without
    saying whose worker died: those are :data:`LOST`, and the pool starts again."""

    def __init__(self, backend: Backend) -> None:
        self.capacity = backend.workers
        self._executor = self._start()

    def _start(self) -> ProcessPoolExecutor:
        return ProcessPoolExecutor(self.capacity, initializer=interrupts.ignore_in_worker)

    def submit(self, function: Callable[[Any], Any], job: Any) -> Future:
        try:
            return self._executor.submit(function, job)
        except BrokenProcessPool:  # a worker died: its jobs in flight come back lost
            self._executor.shutdown(wait=True)
            self._executor = self._start()
            return self._executor.submit(function, job)

    def finished(self, handles: list[Future]) -> list[Future]:
        done, _ = wait(handles, return_when=FIRST_COMPLETED)
        return [h for h in handles if h in done]

    def outcome(self, handle: Future) -> tuple[str, Any]:
        try:
            return DONE, handle.result()
        except BrokenProcessPool:
            return LOST, "its worker process died (killed, or out of memory)"
        except Exception as exc:
            return _failure(exc)

    def close(self, abandoned: bool, pending: list[Future]) -> None:
        if abandoned:
            # Python 3.14's ProcessPoolExecutor.terminate_workers; before it, its processes
            for process in list((self._executor._processes or {}).values()):
                process.terminate()
        self._executor.shutdown(wait=True, cancel_futures=True)


#: how long the driver waits for a Ray address to answer before it gives up, s (Ray itself
#: would retry for minutes)
PROBE_TIMEOUT_S = 10.0


def _unreachable(address: str) -> str | None:
    """Why no TCP connection opens to a Ray ``address`` (``host:port`` or
    ``ray://host:port``) within :data:`PROBE_TIMEOUT_S`; None if one does, or if the address
    is not of that form (``auto``: Ray finds the cluster, or says it found none, at once)."""
    host, colon, port = address.split("://", 1)[-1].rpartition(":")
    if not colon or not port.isdigit():
        return None
    try:
        socket.create_connection((host or "127.0.0.1", int(port)), PROBE_TIMEOUT_S).close()
    except OSError as exc:
        return exc.strerror or type(exc).__name__
    return None


def _start_ray(backend: Backend) -> None:
    """``ray.init`` for ``backend``: its cluster's address (or ``$RAY_ADDRESS``'s), else a
    local Ray of ``backend.workers`` CPUs. An address where nothing answers is an error within
    :data:`PROBE_TIMEOUT_S`. Our SIGTERM handler stays (``ray.init`` would replace it with
    ``sys.exit``); a failed start leaves no Ray behind."""
    import ray

    address = backend.address or os.environ.get("RAY_ADDRESS") or None
    where = {"address": address} if address else {}
    if not address:
        where = {"address": "local", "num_cpus": backend.workers, "include_dashboard": False}
    elif (reason := _unreachable(address)) is not None:
        source = "--ray-address" if backend.address else "$RAY_ADDRESS"
        raise ConfigError(
            f"{source} {address}: nothing answers there ({reason}; waited at most "
            f"{PROBE_TIMEOUT_S:g} s); start Ray there (ray start --head) or check the address"
        )
    sigterm = signal.getsignal(signal.SIGTERM)
    try:
        ray.init(
            **where, runtime_env=backend.runtime_env, logging_level="ERROR", log_to_driver=False
        )
    except SystemExit as exc:  # SIGTERM arrived while Ray's handler was in force
        ray.shutdown()
        raise interrupts.Terminated() from exc
    except BaseException as exc:
        ray.shutdown()
        if not isinstance(exc, Exception):
            raise
        what = f"the Ray at {address}" if address else "a local Ray"
        raise ConfigError(f"--backend ray: cannot start {what} ({_one_line(exc)})") from None
    finally:
        signal.signal(signal.SIGTERM, sigterm)


@contextlib.contextmanager
def started(backend: Backend) -> Iterator[None]:
    """Within the block, the Ray of a ``ray`` back-end is up (started here unless this process
    already joined one, and then shut down at the end, whatever ends the block), so that every
    :func:`run_jobs` of one command shares it. Nothing for the local back-end."""
    if backend.kind != "ray":
        yield
        return
    import ray

    if ray.is_initialized():
        yield
        return
    _start_ray(backend)
    try:
        yield
    finally:
        with interrupts.held():
            ray.shutdown()


class _Ray:
    """Jobs as Ray tasks of one CPU each, on the Ray this process joined, or on one started
    here (:func:`started`, ended by :meth:`close`). Ray does not retry them itself:
    :func:`run_jobs` does, the same way for every back-end. A worker or node that Ray lost
    fails only the task it ran."""

    capacity = 1 << 30  # every job at once: Ray queues them

    def __init__(self, backend: Backend) -> None:
        import ray

        self._ray = ray
        self._up = contextlib.ExitStack()
        self._up.enter_context(started(backend))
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

    def outcome(self, handle: Any) -> tuple[str, Any]:
        from ray import exceptions

        try:
            return DONE, self._ray.get(handle)
        except KeyboardInterrupt:  # as in finished
            raise interrupts.recovered() from None
        except exceptions.RayTaskError as exc:  # the job raised: its own exception
            cause = exc.cause if isinstance(exc.cause, Exception) else exc
            return _failure(cause)
        except exceptions.RayError as exc:  # its worker or node lost, an object lost
            return FAILED, f"Ray lost the job ({_one_line(exc)})"

    def close(self, abandoned: bool, pending: list[Any]) -> None:
        for handle in pending:
            with contextlib.suppress(Exception):
                self._ray.cancel(handle, force=True)
        self._up.close()  # shuts down the Ray started here, and only that one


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
    processes); a job that fails twice gives a :class:`JobFailed`, and a job that raises a
    :class:`SkillsimError` stops the sweep with it. ``progress(done, total)`` once at the start
    and after each finished job, counting jobs, or the units of ``sizes`` (one per job: a batch of
    trials counts its trials). With a ``journal``, jobs are known by ``keys`` (default: their
    index): those it has are taken from it, and each finished one is recorded. ``function``
    must be a module-level function. Raises :class:`SweepInterrupted` on an interrupt."""
    sweep = _Sweep(jobs, sizes, keys, journal, progress)
    sweep.started()
    if sweep.queue:
        sweep.run(function, backend or Backend())
    return [sweep.done[k] for k in range(len(jobs))]


class _Sweep:
    """The bookkeeping of :func:`run_jobs`: which jobs are done (from the journal, or run),
    queued, pending on the runner or lost with a dead worker, and the progress in units."""

    def __init__(
        self,
        jobs: list,
        sizes: list[int] | None,
        keys: list[str] | None,
        journal: Journal | None,
        progress: Callable[[int, int], None] | None,
    ) -> None:
        self.jobs, self.journal, self.progress = jobs, journal, progress
        self.sizes = sizes if sizes is not None else [1] * len(jobs)
        self.keys = keys if keys is not None else [str(k) for k in range(len(jobs))]
        self.done: dict[int, Any] = {}
        self.total, self.units = sum(self.sizes), 0
        for index, key in enumerate(self.keys):
            if journal is not None and key in journal.finished:
                self.done[index] = journal.finished[key]
                self.units += self.sizes[index]
        self.queue = deque(k for k in range(len(jobs)) if k not in self.done)
        self.attempts = dict.fromkeys(self.queue, 0)
        self.pending: dict[Any, int] = {}
        self.lost: set[int] = set()  # lost with others when a worker died: rerun one at a time
        self.alone: set[int] = set()  # submitted while the lost ones run one at a time

    def partial(self) -> list:
        """Each job's output so far, in job order; None for those not finished."""
        return [self.done.get(k) for k in range(len(self.jobs))]

    def started(self) -> None:
        """The sweep starts: progress with what the journal had."""
        if self.progress is not None:
            try:
                self.progress(self.units, self.total)
            except KeyboardInterrupt as exc:
                raise SweepInterrupted(self.partial()) from exc

    def finished(self, index: int, output: Any) -> None:
        """Job ``index`` ended with ``output`` (its result or a :class:`JobFailed`)."""
        self.done[index] = output
        self.units += self.sizes[index]
        if self.journal is not None and not isinstance(output, JobFailed):
            self.journal.record(self.keys[index], output)
        if self.progress is not None:
            self.progress(self.units, self.total)

    def run(self, function: Callable[[Any], Any], backend: Backend) -> None:
        """Every queued job on ``backend``'s runner, which is closed at the end, also on an
        error; raises :class:`SweepInterrupted` on an interrupt."""
        runner: _InProcess | _Pool | _Ray | None = None
        failure: BaseException | None = None
        try:
            if backend.kind == "ray":
                runner = _Ray(backend)
            elif backend.workers > 1:
                runner = _Pool(backend)
            else:
                runner = _InProcess()
            while self.queue or self.pending:
                self._submit(runner, function)
                for handle in runner.finished(list(self.pending)):
                    self._settle(runner, handle)
        except BaseException as exc:  # an interrupt, or an error of ours: stop the workers first
            failure = exc
        if runner is not None:
            try:
                with interrupts.held():
                    runner.close(failure is not None, list(self.pending))
            except KeyboardInterrupt as exc:
                failure = failure or exc
        if isinstance(failure, KeyboardInterrupt):
            raise SweepInterrupted(self.partial()) from failure
        if failure is not None:
            raise failure

    def _submit(self, runner: _InProcess | _Pool | _Ray, function: Callable[[Any], Any]) -> None:
        """Queued jobs onto ``runner`` up to its capacity (one at a time while some are lost)."""
        while self.queue and len(self.pending) < (1 if self.lost else runner.capacity):
            index = self.queue.popleft()
            self.attempts[index] += 1
            if self.lost:
                self.alone.add(index)
            else:
                self.alone.discard(index)
            self.pending[runner.submit(function, self.jobs[index])] = index

    def _settle(self, runner: _InProcess | _Pool | _Ray, handle: Any) -> None:
        """The finished job of ``handle``: done, retried, requeued if lost, or failed."""
        index = self.pending.pop(handle)
        status, output = runner.outcome(handle)
        if status == LOST and index not in self.alone:  # whose worker died is unknown
            self.attempts[index] -= 1
            self.lost.add(index)
            self.queue.appendleft(index)
        elif status == DONE:
            self.lost.discard(index)
            self.finished(index, output)
        elif status == STOP:
            raise _stopped(output) from output
        elif self.attempts[index] < ATTEMPTS:
            self.queue.appendleft(index)  # retried next (alone, if it was lost)
        else:
            self.lost.discard(index)
            self.finished(index, JobFailed(output, self.attempts[index]))


def _named_files(data: Any) -> list[str]:
    """The strings in ``data`` (a config as data) that name existing files."""
    if isinstance(data, dict):
        return [name for value in data.values() for name in _named_files(value)]
    if isinstance(data, list):
        return [name for value in data for name in _named_files(value)]
    return [data] if isinstance(data, str) and data and Path(data).is_file() else []


def identity(command: str, config: Any) -> dict[str, Any]:
    """What a sweep's journal must match to be resumed: the command, its config as data, the
    digests of the files it names (a scenario, weights, a mentor), the skillsim version and
    the digest of its source and data. Where it runs is not part of it: a sweep begun on one
    back-end may be resumed on another."""
    data = to_dict(config)
    return {
        "command": command,
        "config": data,
        "files": {name: digest([Path(name)]) for name in dict.fromkeys(_named_files(data))},
        "skillsim": importlib.metadata.version("skillsim"),
        "source": source_digest(),
    }


def journal_for(
    out: Path | None, sweep: dict[str, Any], resume: bool
) -> AbstractContextManager[Journal | None]:
    """The :class:`Journal` of the sweep ``sweep`` (its :func:`identity`) whose outputs go to
    the folder ``out`` (``out/journal.jsonl``), or none without ``out`` (then ``resume`` is
    an error)."""
    if out is None:
        if resume:
            raise ConfigError("--resume: needs --out, the folder that holds the sweep's journal")
        return contextlib.nullcontext(None)
    return Journal(out / Journal.NAME, sweep, resume)


def keep_interrupted(
    exc: SweepInterrupted,
    head: str,
    writes: list[tuple[Path, Callable[[Path], list[Path]], str]],
    journal: Journal | None,
) -> NoReturn:
    """Write what the interrupted sweep ``exc`` kept and raise the ``KeyboardInterrupt`` that
    says so: ``head`` ("3 of 8 runs finished"), then each of ``writes`` (folder, writer, what
    it keeps) written with the interrupts held, then the ``journal`` that resumes it (when it
    has a finished job: an empty one is removed as it closes)."""
    kept = []
    with interrupts.held():
        for folder, writer, note in writes:
            write_folder(folder, writer)
            kept.append(note)
    if journal is not None and journal.finished:
        kept.append(f"{journal.path} has every finished job: --resume goes on from there")
    message = "; ".join([head, *(kept or ["nothing written"])])
    raise KeyboardInterrupt(message) from exc.__cause__


def publish(out: Path, writer: Callable[[Path], list[Path]], journal: Journal | None) -> list[Path]:
    """Write a finished sweep's files into the folder ``out`` (:func:`write_folder`, the
    interrupts held), then mark its ``journal`` complete. Returns the files."""
    with interrupts.held():
        written = write_folder(out, writer)
        if journal is not None:
            journal.complete()
    return written
