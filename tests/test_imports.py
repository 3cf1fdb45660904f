"""The house's data flow: module-level imports form no circle, skillnet/ and metrics stay
leaves, and the core never imports the recorder (design.md §4)."""

from __future__ import annotations

import ast
import graphlib
from pathlib import Path

import skillsim

PACKAGE = Path(skillsim.__file__).parent


def _module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports(path: Path) -> set[str]:
    """What ``path`` imports at module level (not under TYPE_CHECKING, not in functions)."""
    names = set()
    for node in ast.parse(path.read_text()).body:
        if isinstance(node, ast.ImportFrom) and node.module:
            submodules = {f"{node.module}.{alias.name}" for alias in node.names}
            modules = submodules & set(FILES)
            # `from skillsim import trial` imports the module trial, not the package's body
            names.update(modules if modules == submodules else {node.module, *modules})
        elif isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
    return names


FILES = {_module_name(path): path for path in PACKAGE.rglob("*.py")}
MODULES = {module: _imports(path) for module, path in FILES.items()}


def _internal(imports: set[str]) -> set[str]:
    return {name for name in imports if name in MODULES}


def test_module_level_imports_form_no_circle():
    graph = {module: _internal(imports) - {module} for module, imports in MODULES.items()}
    graphlib.TopologicalSorter(graph).prepare()  # raises CycleError on a circle


def test_skillnet_and_metrics_are_leaves_without_the_simulator():
    allowed = {"skillsim.config", "skillsim.metrics", "skillsim.outputs"}
    for module, imports in MODULES.items():
        if module.startswith("skillsim.skillnet") or module == "skillsim.metrics":
            assert "mujoco" not in {name.split(".")[0] for name in imports}, module
            others = {n for n in _internal(imports) if not n.startswith("skillsim.skillnet")}
            assert others <= allowed, (module, others - allowed)


def test_the_core_never_imports_the_recorder_or_the_terminal():
    edges = {"skillsim", "skillsim.terminal", "skillsim.viz", "skillsim.envs.recording"}
    for module, imports in MODULES.items():
        if module not in edges and not module.startswith("skillsim.cli"):
            assert not _internal(imports) & {"skillsim.viz", "skillsim.terminal"}, module


def test_the_transfer_sits_on_skillnet_not_on_the_simulator():
    assert not _internal(MODULES["skillsim.transfer"]) & {
        "skillsim.session",
        "skillsim.device",
        "skillsim.trainee",
        "skillsim.scenario",
    }
