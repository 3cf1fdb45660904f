"""Output files: atomic for files, written through for symlinks, written to for streams, '-'
for standard output; full disks and I/O errors are one line with nothing partial; JSON is
always strictly valid."""

from __future__ import annotations

import contextlib
import errno
import json
import os
import stat
import threading

import numpy as np
import pytest

from skillsim import outputs
from skillsim.outputs import OutputError, write_json
from tests.conftest import run_cli, strict_json

RUN = ["run", "--duration", "2", "--guidance", "none"]


def leftovers(folder) -> list[str]:
    """Temporary files that a write left behind."""
    return sorted(p.name for p in folder.rglob("*") if p.name.startswith("."))


def test_a_new_and_an_existing_file_are_written_whole_and_keep_their_mode(tmp_path):
    path = tmp_path / "a.json"
    write_json(path, {"x": 1})
    assert strict_json(path) == {"x": 1}
    path.chmod(0o640)
    write_json(path, {"x": 2})
    assert strict_json(path) == {"x": 2}
    assert stat.S_IMODE(path.stat().st_mode) == 0o640
    assert leftovers(tmp_path) == []


def test_a_symlink_is_written_through_and_stays_a_link(tmp_path, capsys):
    target = tmp_path / "run-17.json"
    target.write_text("{}")
    link = tmp_path / "latest.json"
    link.symlink_to(target.name)
    assert run_cli([*RUN, "--json", str(link)], capsys)[0] == 0
    assert link.is_symlink() and os.readlink(link) == target.name
    assert strict_json(target)["samples"] == 60
    dangling = tmp_path / "next.json"
    dangling.symlink_to("run-18.json")
    assert run_cli([*RUN, "--json", str(dangling)], capsys)[0] == 0
    assert dangling.is_symlink() and strict_json(tmp_path / "run-18.json")["samples"] == 60
    assert leftovers(tmp_path) == []


def read_fifo(path, into: list[bytes]) -> threading.Thread:
    def reader() -> None:
        with open(path, "rb") as fh:
            into.append(fh.read())

    thread = threading.Thread(target=reader, daemon=True)
    thread.start()
    return thread


@pytest.mark.parametrize("option", ["--json", "--record"])
def test_a_fifo_is_written_to_and_never_replaced(tmp_path, capsys, option):
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    received: list[bytes] = []
    thread = read_fifo(fifo, received)
    assert run_cli([*RUN, option, str(fifo)], capsys)[0] == 0
    thread.join(timeout=30)
    assert stat.S_ISFIFO(fifo.lstat().st_mode)  # still the FIFO
    if option == "--json":
        assert strict_json(received[0].decode())["samples"] == 60
    else:
        assert received[0][:4] == b"RRF2"  # a Rerun recording came through
        assert strict_json(tmp_path / "pipe.config.json")["n_samples"] == 60
    assert leftovers(tmp_path) == []


def test_dash_is_standard_output_and_the_table_moves_to_stderr(capsys):
    code, out, err = run_cli([*RUN, "--json", "-"], capsys)
    assert code == 0
    assert strict_json(out)["samples"] == 60
    assert "tracking RMSE" in err


def test_dash_is_only_for_json(tmp_path, capsys):
    code, _, err = run_cli([*RUN, "--record", "-"], capsys)
    assert code == 2 and "standard output is only for --json" in err


def test_two_outputs_through_a_symlink_to_one_file_clash(tmp_path, capsys):
    (tmp_path / "alias.json").symlink_to("x.rrd")
    args = [*RUN, "--record", str(tmp_path / "x.rrd"), "--json", str(tmp_path / "alias.json")]
    code, _, err = run_cli(args, capsys)
    assert code == 2 and "the same file as --record" in err


def test_an_error_at_sync_leaves_no_file_under_the_final_name(tmp_path, monkeypatch):
    def failing_fsync(fd: int) -> None:
        raise OSError(errno.EIO, os.strerror(errno.EIO))

    monkeypatch.setattr(outputs.os, "fsync", failing_fsync)
    path = tmp_path / "a.json"
    with pytest.raises(OutputError, match=r"a\.json: cannot write \(Input/output error\)"):
        write_json(path, {"x": 1})
    assert list(tmp_path.iterdir()) == []


def test_json_never_holds_nan_or_infinity(tmp_path):
    path = tmp_path / "a.json"
    data = {"a": np.nan, "b": [np.float32(np.inf), -np.inf, 1.5], "c": (np.int64(3),)}
    write_json(path, data)
    assert strict_json(path) == {"a": None, "b": [None, None, 1.5], "c": [3]}


def one_error_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


@pytest.mark.parametrize(
    ("option", "name"), [("--json", "x.json"), ("--record", "x.rrd")], ids=["json", "rrd"]
)
def test_a_full_disk_is_one_line_exit_2_and_nothing_partial(full_disk, capsys, option, name):
    disk = full_disk(0)
    code, _, err = run_cli([*RUN, option, str(disk / name)], capsys)
    assert code == 2
    line = one_error_line(err.split("samples\n")[-1])
    assert line.startswith("skillsim: error:") and "No space left on device" in line
    assert name.split(".")[0] in line
    assert sorted(p.name for p in disk.iterdir()) == ["filler"]


@pytest.mark.parametrize(
    ("free", "name", "kept"),
    [(0, "journal.jsonl", []), (16, "compare.png", ["journal.jsonl"])],
    ids=["journal", "png"],
)
def test_compare_on_a_full_disk_names_the_file_and_leaves_nothing_partial(
    full_disk, capsys, free, name, kept
):
    """No room for the journal: nothing is run and nothing left; room for the journal but
    not the figure: none of the results is published, and the journal keeps the runs for
    ``--resume``."""
    disk = full_disk(free)
    out = disk / "out"
    args = ["compare", "--policies", "none", "--hands", "left", "--seeds", "1",
            "--duration", "2", "--workers", "1", "--out", str(out)]  # fmt: skip
    code, _, err = run_cli(args, capsys)
    assert code == 2
    line = one_error_line(err.split("runs\n")[-1])
    assert f"{name}: cannot write (No space left on device)" in line
    assert sorted(p.name for p in out.iterdir()) == kept  # what fitted was not published
    if kept:
        records = [json.loads(line) for line in (out / "journal.jsonl").read_text().splitlines()]
        assert [r.get("job") for r in records[1:]] == ["0"]  # the run, not yet complete


def test_an_open_file_descriptor_is_written_in_place(tmp_path, capsys):
    """``/dev/stdout`` is a link to ``/proc/self/fd/1``: here the same path kind, ``/dev/fd/N``,
    for a pipe and for a file already holding output; the file is appended to, not replaced."""
    read_end, write_end = os.pipe()
    try:
        assert run_cli([*RUN, "--json", f"/dev/fd/{write_end}"], capsys)[0] == 0
        os.close(write_end)
        with os.fdopen(read_end, "rb") as pipe:
            assert strict_json(pipe.read().decode())["samples"] == 60
    finally:
        for fd in (read_end, write_end):
            with contextlib.suppress(OSError):
                os.close(fd)
    log = tmp_path / "log.txt"
    with log.open("w") as fh:
        fh.write("earlier output\n")
        fh.flush()
        inode = os.fstat(fh.fileno()).st_ino
        assert run_cli([*RUN, "--json", f"/dev/fd/{fh.fileno()}"], capsys)[0] == 0
    text = log.read_text()
    assert text.startswith("earlier output\n") and '"samples": 60' in text
    assert log.stat().st_ino == inode
