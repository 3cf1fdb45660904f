"""The wheel ships the model and the scenarios, and a non-editable install finds them."""

from __future__ import annotations

import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("wheel")
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q",
         "-w", str(out), str(ROOT)],
        check=True,
        capture_output=True,
    )  # fmt: skip
    (built,) = out.glob("skillsim-*.whl")
    return built


def test_wheel_contains_models_and_scenarios(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    assert "skillsim/_data/models/phantom_premium.xml" in names
    assert "skillsim/_data/models/README.md" in names
    assert "skillsim/weights/skillnet.safetensors" in names
    assert "skillsim/weights/skillnet.json" in names
    for toml in (ROOT / "scenarios").glob("*.toml"):
        assert f"skillsim/_data/scenarios/{toml.name}" in names


def test_installed_package_resolves_its_data_inside_the_install(wheel, tmp_path):
    zipfile.ZipFile(wheel).extractall(tmp_path)
    code = (
        "from skillsim import resources, scenario; "
        "print(resources.model_path()); print(scenario.load('squiggly').source)"
    )
    result = subprocess.run(
        [sys.executable, "-c", code],
        env={"PYTHONPATH": str(tmp_path)},
        cwd=tmp_path,
        capture_output=True,
        text=True,
        check=True,
    )
    model, scenario_file = result.stdout.split()
    assert Path(model).is_file() and Path(model).is_relative_to(tmp_path)
    assert Path(scenario_file).is_relative_to(tmp_path)
