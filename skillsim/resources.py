"""Locate the data shipped with the package (the MJCF model, the scenario and protocol
files), and digest it with the source.

In a wheel they live under ``skillsim/_data/`` (``pyproject.toml`` force-includes the
top-level ``models/``, ``scenarios/`` and ``protocols/`` there); in a source checkout or an
editable install they are the top-level folders themselves.
"""

from __future__ import annotations

import hashlib
from importlib.resources import files
from pathlib import Path


def data_dir(name: str) -> Path:
    """Folder ``models``, ``scenarios`` or ``protocols`` of the installed package or of the
    source tree."""
    packaged = Path(str(files("skillsim") / "_data" / name))
    if packaged.is_dir():
        return packaged
    return Path(__file__).resolve().parent.parent / name


def model_path() -> Path:
    """The Phantom Premium MJCF file."""
    return data_dir("models") / "phantom_premium.xml"


def scene_path() -> Path:
    """The scene MJCF: the Phantom on its base plate, a floor and a light (for drawing)."""
    return data_dir("models") / "scene.xml"


def scenarios_dir() -> Path:
    """Folder of the built-in scenario TOML files."""
    return data_dir("scenarios")


def protocols_dir() -> Path:
    """Folder of the shipped training protocols (``protocols/*.toml``)."""
    return data_dir("protocols")


def digest(paths: list[Path]) -> str:
    """SHA-256 (hex) of the contents of ``paths``, in order."""
    hasher = hashlib.sha256()
    for path in paths:
        hasher.update(path.read_bytes())
    return hasher.hexdigest()


def source_digest() -> str:
    """:func:`digest` of the package's source and shipped data (model, scenarios, weights):
    what decides a sweep's results besides its config."""
    package = Path(__file__).resolve().parent
    paths = sorted(package.rglob("*.py")) + sorted((package / "weights").iterdir())
    paths += sorted(data_dir("models").iterdir()) + sorted(scenarios_dir().glob("*.toml"))
    paths += sorted(protocols_dir().rglob("*.toml"))
    return digest([p for p in paths if p.is_file()])
