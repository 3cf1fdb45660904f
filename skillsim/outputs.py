"""Output files: written whole or not at all, and never replacing what is not ours.

Every writer (JSON, CSV, markdown, PNG, ``.rrd``, checkpoints) goes through :func:`atomic`,
which treats the destination by what it is:

* a regular file or a new path: written to a temporary file beside it, which then replaces it
  atomically (the mode of a replaced file is kept);
* a symlink: followed to its final target, which is written as above; the link stays;
* a character device, FIFO or socket (``/dev/null``, a named pipe) or an open file
  descriptor (``/dev/stdout``, ``/dev/fd/N``): written to directly (appended to, where the
  descriptor is a file), never replaced;
* ``-`` (where an option allows it, e.g. ``--json -``): standard output.

A failed write (a full disk, an I/O error, a permission lost mid-run) raises
:class:`OutputError`, a one-line message naming the file and the reason, and leaves nothing
under the final name. JSON never holds NaN or infinity: they are written as ``null``.
"""

from __future__ import annotations

import contextlib
import errno
import json
import math
import os
import shutil
import stat
import sys
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np

from skillsim.config import SkillsimError

#: the path that means standard output
STDOUT = "-"


class OutputError(SkillsimError):
    """An output could not be written; the message names the file and the reason."""


def _reason(exc: OSError) -> str:
    return exc.strerror or str(exc)


def is_stdout(path: Path | str) -> bool:
    """Whether ``path`` is ``-`` (standard output)."""
    return str(path) == STDOUT


#: where a symlink names an open file descriptor (``/dev/stdout -> /proc/self/fd/1``)
FD_FOLDERS = ("/proc/", "/dev/fd/")
#: how many symlinks a chain may have (as the kernel's MAXSYMLINKS)
MAX_LINKS = 40


def _chain(path: Path) -> tuple[Path, bool]:
    """The end of ``path``'s symlink chain, and whether the chain reaches an open file
    descriptor (``/dev/stdout -> /proc/self/fd/1``), where it is not followed further."""
    current = path
    for _ in range(MAX_LINKS):
        if str(current).startswith(FD_FOLDERS):
            return current, True
        if not current.is_symlink():
            return current, False
        link = Path(os.readlink(current))
        current = link if link.is_absolute() else current.parent / link
    raise OutputError(f"{path}: cannot follow the symlink (more than {MAX_LINKS} links)")


def destination(path: Path) -> tuple[Path, bool]:
    """Where writing ``path`` lands, and whether it is written there in place (never
    replaced). The target is the end of a symlink chain, or ``path`` itself for a chain to an
    open file descriptor (``/dev/stdout``); in place are descriptors and character devices,
    FIFOs and sockets (``/dev/null``, a named pipe)."""
    path = Path(path)
    end, descriptor = _chain(path)
    if descriptor:
        return path, True
    try:
        mode = os.stat(end).st_mode
    except OSError:
        return end, False
    return end, stat.S_ISCHR(mode) or stat.S_ISFIFO(mode) or stat.S_ISSOCK(mode)


def reaches_stdout(path: Path | str) -> bool:
    """Whether writing ``path`` lands on this process's standard output: ``-``, or a path to
    the same open file (``/dev/stdout``, ``/dev/fd/1``, a pipe or terminal it names)."""
    if is_stdout(path):
        return True
    try:
        here, there = os.stat(path), os.fstat(sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):  # no such path, or stdout is not a file
        return False
    return (here.st_dev, here.st_ino) == (there.st_dev, there.st_ino)


def check_writable(path: Path, option: str, allow_stdout: bool = False) -> None:
    """Fail now, before any work, if ``path`` cannot be written (the message names
    ``option``). A stream is checked with ``access`` (opening a FIFO would wait for a
    reader); a file by creating and removing a temporary file beside its target."""
    if is_stdout(path):
        if allow_stdout:
            return
        raise OutputError(f"{option} -: standard output is only for --json")
    target, direct = destination(path)
    if target.is_dir():
        raise OutputError(f"{option} {path}: is a directory; expected a file path")
    if direct:
        if not os.access(target, os.W_OK):
            raise OutputError(f"{option} {path}: cannot write there (permission denied)")
        return
    parent = target.parent
    if not parent.is_dir():
        raise OutputError(f"{option} {path}: folder {parent} does not exist")
    try:
        with tempfile.NamedTemporaryFile(dir=parent, prefix=f".{target.name}.", delete=True):
            pass
    except OSError as exc:
        raise OutputError(f"{option} {path}: cannot write there ({_reason(exc)})") from None


def check_outputs(named: dict[str, Path | None], allow_stdout: tuple[str, ...] = ()) -> None:
    """Check every output of one command before any work: each is writable and no two are the
    same file (streams such as ``/dev/null`` may be shared). ``named``: option -> path (None:
    not asked for); ``allow_stdout``: the options that may be ``-``."""
    given = {option: path for option, path in named.items() if path is not None}
    seen: dict[Path, str] = {}
    for option, path in given.items():
        target, direct = destination(path)
        if is_stdout(path) or direct:
            continue
        target = target.resolve()
        if target in seen:
            raise OutputError(f"{option} {path}: the same file as {seen[target]}")
        seen[target] = option
    for option, path in given.items():
        check_writable(path, option.split(" ")[0], allow_stdout=option in allow_stdout)


def publish(source: Path, path: Path) -> None:
    """Put the complete file ``source`` at ``path`` as described in the module docstring;
    ``source`` is moved (a file) or copied (a stream). Raises :class:`OutputError`."""
    target, direct = destination(path)
    try:
        if direct:
            with open(source, "rb") as src, open(target, "ab") as dst:  # no truncation
                shutil.copyfileobj(src, dst)
            return
        try:
            mode = stat.S_IMODE(os.stat(target).st_mode)
        except FileNotFoundError:
            umask = os.umask(0)
            os.umask(umask)
            mode = 0o666 & ~umask
        os.chmod(source, mode)
        try:
            os.replace(source, target)
        except OSError as exc:
            if exc.errno != errno.EXDEV:
                raise
            with atomic(target) as beside:  # another file system: copy beside, then replace
                shutil.copyfile(source, beside)
    except OSError as exc:
        raise OutputError(f"{path}: cannot write ({_reason(exc)})") from None


@contextlib.contextmanager
def atomic(path: Path) -> Iterator[Path]:
    """Yield a temporary path to write the whole output to; on success it is published at
    ``path`` (:func:`publish`), on any error it is removed, so a half-written file never
    appears under the final name. An ``OSError`` while writing becomes :class:`OutputError`."""
    path = Path(path)
    target, direct = destination(path)
    folder = None if direct else target.parent
    try:
        fd, name = tempfile.mkstemp(dir=folder, prefix=f".{target.name}.", suffix=".part")
    except OSError as exc:
        raise OutputError(f"{path}: cannot write ({_reason(exc)})") from None
    os.close(fd)
    tmp = Path(name)
    try:
        try:
            yield tmp
            with open(tmp, "rb+") as fh:  # errors a file system reports only on sync
                os.fsync(fh.fileno())
        except OSError as exc:
            raise OutputError(f"{path}: cannot write ({_reason(exc)})") from None
        publish(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


@contextlib.contextmanager
def writing(path: Path) -> Iterator[Path]:
    """Yield ``path``; an ``OSError`` raised in the block that names no file is given
    ``path`` as its file, so that :func:`write_folder` can say which output failed."""
    try:
        yield path
    except OSError as exc:
        if exc.filename is None:
            exc.filename = str(path)
        raise


def write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` (``-``: standard output), whole or not at all."""
    if is_stdout(path):
        try:
            sys.stdout.flush()
            sys.stdout.buffer.write(data)
            sys.stdout.buffer.flush()
        except OSError as exc:
            raise OutputError(f"standard output: cannot write ({_reason(exc)})") from None
        return
    with atomic(path) as tmp:
        tmp.write_bytes(data)


def write_text(path: Path, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path``, whole or not at all."""
    write_bytes(path, text.encode())


def json_safe(data: object) -> object:
    """``data`` with NumPy scalars and arrays as Python values, tuples as lists and every
    non-finite float (NaN, infinity) as None."""
    if isinstance(data, dict):
        return {str(k): json_safe(v) for k, v in data.items()}
    if isinstance(data, list | tuple):
        return [json_safe(v) for v in data]
    if isinstance(data, np.ndarray):
        return json_safe(data.tolist())
    if isinstance(data, np.generic):
        data = data.item()
    if isinstance(data, float) and not math.isfinite(data):
        return None
    return data


def to_json(data: object) -> str:
    """Indented, strictly valid JSON of ``data`` (see :func:`json_safe`)."""
    return json.dumps(json_safe(data), indent=2, allow_nan=False) + "\n"


def write_json(path: Path, data: object) -> None:
    """Write ``data`` as strictly valid, indented JSON to ``path`` (``-``: standard output)."""
    write_text(path, to_json(data))


def check_folder(out: Path, option: str = "--out") -> None:
    """Fail now, before any work, if ``out`` cannot be an output folder (it may not exist
    yet; nothing is created)."""
    if out.exists() and not out.is_dir():
        raise OutputError(f"{option} {out}: exists and is not a folder")
    existing = out
    while not existing.exists():
        existing = existing.parent
    if not existing.is_dir():
        raise OutputError(f"{option} {out}: {existing} is not a folder")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise OutputError(f"{option} {out}: cannot write in {existing} (permission denied)")


def write_folder(out: Path, writer: Callable[[Path], list[Path]]) -> list[Path]:
    """Let ``writer`` fill a temporary folder, then publish its complete files in ``out``
    (created if needed): an error leaves no partial file under a final name."""
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"{out}: cannot create the folder ({_reason(exc)})") from None
    try:
        tmp = tempfile.TemporaryDirectory(dir=out, prefix=".skillsim-")
    except OSError as exc:
        raise OutputError(f"{out}: cannot write there ({_reason(exc)})") from None
    with tmp as folder:
        try:
            written = writer(Path(folder))
        except OSError as exc:
            name = Path(exc.filename).name if exc.filename else "its files"
            raise OutputError(f"{out / name}: cannot write ({_reason(exc)})") from None
        for path in written:
            publish(path, out / path.name)
    return [out / path.name for path in written]
