"""The README's commands and the documentation's examples run as written."""

from __future__ import annotations

import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from tests.conftest import run_cli, strict_json

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"
DOCS = ROOT / "docs"


def _blocks(path: Path, language: str) -> list[str]:
    return re.findall(rf"```{language}\n(.*?)```", path.read_text(), flags=re.S)


def _commands(path: Path, program: str) -> list[str]:
    """The lines of ``path``'s bash blocks that run ``program``, each once, in order
    (continuation lines joined, comments dropped)."""
    lines = []
    for block in _blocks(path, "bash"):
        for line in block.replace("\\\n", " ").splitlines():
            line = line.split(" #", 1)[0].strip()
            if line.startswith(f"{program} ") and line not in lines:
                lines.append(line)
    return lines


def test_the_readme_is_a_quickstart():
    assert len(README.read_text().splitlines()) <= 250


@pytest.mark.slow
def test_the_readmes_commands_run_as_written(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    commands = _commands(README, "skillsim")
    assert len(commands) >= 5  # the main job, the tour's runs, compare and course
    for command in commands:
        code, _, err = run_cli(shlex.split(command)[1:], capsys)
        assert code == 0, f"{command}: {err}"
    assert strict_json(tmp_path / "left.json")["hand"] == "left"
    assert {"summary.md", "compare.png", "results.csv"} <= {
        p.name for p in (tmp_path / "cmp").iterdir()
    }
    assert (tmp_path / "course" / "learning_curves.png").is_file()
    rerun = shutil.which("rerun", path=str(Path(sys.executable).parent))
    (verify,) = _commands(README, "rerun")
    result = subprocess.run([rerun, *shlex.split(verify)[1:]], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr


def _run_page(page: Path) -> None:
    """Every Python block of ``page``, in one namespace (a page's blocks are one tour)."""
    blocks = _blocks(page, "python")
    assert blocks, f"{page.name}: no Python blocks"
    namespace: dict = {}
    for block in blocks:
        exec(compile(block, str(page), "exec"), namespace)


def test_the_python_tour_runs(capsys):
    _run_page(DOCS / "python.md")
    printed = capsys.readouterr().out.strip().splitlines()
    assert float(printed[0]) > 0  # the tremor energy
    assert any("torch.Size([3, 32])" in line for line in printed)
    assert any(line.startswith("transfer ") for line in printed)


def test_the_envs_examples_run(capsys):
    _run_page(DOCS / "envs.md")
    assert capsys.readouterr().out.startswith("episode ")


def _toml_block(page: Path, marker: str) -> str:
    (block,) = [b for b in _blocks(page, "toml") if marker in b]
    return block


def test_the_scenario_example_loads(tmp_path):
    from skillsim import scenario

    path = tmp_path / "my_task.toml"
    path.write_text(_toml_block(DOCS / "command-line.md", "[path]"))
    assert scenario.load(path).path.radius == 0.03


def test_the_protocol_example_loads(tmp_path):
    from skillsim import protocol

    path = tmp_path / "study.toml"
    path.write_text(_toml_block(DOCS / "studies.md", "[[groups]]"))
    study = protocol.load(path)
    assert [g.name for g in study.groups] == ["guided", "unguided"]
    assert study.contrasts[0].smallest_effect == 0.05 and study.learner.rate_spread == 0.3


def test_the_arm_picture_renders_headless(tmp_path):
    import matplotlib.image

    out = tmp_path / "arm.png"
    args = ["--out", str(out), "--seconds", "8", "--width", "320", "--height", "240"]
    script = ROOT / "examples" / "render_arm.py"
    result = subprocess.run([sys.executable, str(script), *args], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    frame = (255 * matplotlib.image.imread(out)[..., :3]).astype(int)
    assert frame.shape == (240, 320, 3)
    r, g, b = (frame[..., k] for k in range(3))
    assert ((g > 150) & (r < 120)).sum() > 20  # the path, green
    assert ((r > 100) & (r > 2.5 * g) & (r > 2.5 * b)).sum() > 10  # the tip's, red (not orange)
