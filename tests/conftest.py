"""Shared helpers: small real runs of the simulator (no fakes)."""

from __future__ import annotations

import numpy as np
import pytest

from skillsim.device import DeviceConfig
from skillsim.session import SessionConfig, trial_config
from skillsim.skillnet.model import SkillNetConfig

#: the device's force limit, N
MAX_FORCE_N = DeviceConfig().max_force_n
#: samples of a SkillNet window
WINDOW = SkillNetConfig.window


def session_config(
    name: str = "squiggly", hand: str = "right", seed: int = 0, duration: float | None = 10.0, **kw
) -> SessionConfig:
    """A run of ``duration`` s of the built-in scenario ``name`` with the hand profile ``hand``."""
    return trial_config(name, hand, seed=seed, duration_s=duration, **kw)


@pytest.fixture(autouse=True)
def _no_rerun_analytics(monkeypatch):
    monkeypatch.setenv("RERUN_ANALYTICS", "0")


@pytest.fixture(scope="session", autouse=True)
def _cohort_cache(tmp_path_factory):
    """Generated cohorts go to a cache private to this test session."""
    import os

    previous = os.environ.get("SKILLSIM_CACHE")
    os.environ["SKILLSIM_CACHE"] = str(tmp_path_factory.mktemp("cohort-cache"))
    yield
    if previous is None:
        os.environ.pop("SKILLSIM_CACHE")
    else:
        os.environ["SKILLSIM_CACHE"] = previous


def strict_json(path_or_text) -> object:
    """Parse JSON as strict parsers (jq, JavaScript) do: NaN and Infinity are errors."""
    import json
    from pathlib import Path

    text = path_or_text.read_text() if isinstance(path_or_text, Path) else path_or_text

    def reject(constant: str) -> None:
        raise ValueError(f"not valid JSON: {constant}")

    return json.loads(text, parse_constant=reject)


@pytest.fixture
def full_disk(tmp_path):
    """A real, tiny tmpfs (256 KiB) with ``free_kib(n)`` to fill it up to n KiB free; skipped
    where mounting is not allowed (not root)."""
    import subprocess

    mount = tmp_path / "disk"
    mount.mkdir()
    result = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", "size=256k", "tmpfs", str(mount)], capture_output=True
    )
    if result.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here ({result.stderr.decode().strip()})")

    def free_kib(kib: int):
        (mount / "filler").write_bytes(b"\0" * ((256 - kib) * 1024))
        return mount

    try:
        yield free_kib
    finally:
        subprocess.run(["umount", "-l", str(mount)], check=False)


def run_cli(args: list[str], capsys) -> tuple[int, str, str]:
    """Run ``skillsim args`` in this process: exit code, stdout, stderr."""
    from skillsim.cli import main

    try:
        main(args)
        code = 0
    except SystemExit as exc:
        code = exc.code if isinstance(exc.code, int) else 1
    out = capsys.readouterr()
    return code, out.out, out.err


def entity_rows(path) -> dict[str, dict[bool, int]]:
    """Entity path -> {static: rows} from Rerun's own reader."""
    import re

    from rerun.chunk import RrdReader

    rows: dict[str, dict[bool, int]] = {}
    for line in str(RrdReader(str(path)).store().summary()).splitlines():
        match = re.match(r"(\S+) rows=(\d+) static=(\w+)", line)
        if match:
            rows.setdefault(match[1], {})[match[3] == "True"] = int(match[2])
    return rows


def random_valid_angles(rng: np.random.Generator, count: int) -> np.ndarray:
    """``count`` Phantom joint configurations (count, 3) rad inside every joint limit."""
    from skillsim import kinematics

    found = []
    while len(found) < count:
        q = rng.uniform(kinematics.Q_MIN, kinematics.Q_MAX)
        if kinematics.within_limits(q):
            found.append(q)
    return np.array(found)
