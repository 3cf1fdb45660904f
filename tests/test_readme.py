"""The README's Python tour runs as written."""

from __future__ import annotations

import re
from pathlib import Path

README = Path(__file__).resolve().parent.parent / "README.md"


def test_python_blocks_in_the_readme_run(capsys):
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)
    assert len(blocks) >= 2
    namespace: dict = {}  # the blocks are one tour: later ones use earlier names
    for block in blocks:
        exec(compile(block, str(README), "exec"), namespace)
    printed = capsys.readouterr().out.strip().splitlines()
    assert float(printed[0]) > 0  # the tremor energy
    assert any("torch.Size([3, 32])" in line for line in printed)
    assert any(line.startswith("transfer ") for line in printed)


def test_scenario_example_in_the_readme_loads(tmp_path):
    from skillsim import scenario

    (toml,) = re.findall(r"```toml\n(.*?)```", README.read_text(), flags=re.S)
    path = tmp_path / "readme.toml"
    path.write_text(toml)
    assert scenario.load(path).path.radius == 0.03
