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


def _toml_block(marker: str) -> str:
    """The README's one TOML example that contains ``marker``."""
    blocks = re.findall(r"```toml\n(.*?)```", README.read_text(), flags=re.S)
    (block,) = [b for b in blocks if marker in b]
    return block


def test_scenario_example_in_the_readme_loads(tmp_path):
    from skillsim import scenario

    path = tmp_path / "readme.toml"
    path.write_text(_toml_block("[path]"))
    assert scenario.load(path).path.radius == 0.03


def test_protocol_example_in_the_readme_loads(tmp_path):
    from skillsim import protocol

    path = tmp_path / "study.toml"
    path.write_text(_toml_block("[[groups]]"))
    study = protocol.load(path)
    assert [g.name for g in study.groups] == ["guided", "unguided"]
    assert study.contrasts[0].smallest_effect == 0.05 and study.learner.rate_spread == 0.3
