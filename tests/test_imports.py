"""The house's data flow: module-level imports form no circle, skillnet/ and metrics stay
leaves, the transfer sits on SkillNet, and the core never reaches the front ends. Imports are
read from the source, at module level (in ``try`` and ``if`` blocks too, not under
``TYPE_CHECKING`` and not inside functions), and each rule is checked on their transitive
closure."""

from __future__ import annotations

import ast
import graphlib
from pathlib import Path

import skillsim

PACKAGE = Path(skillsim.__file__).parent


def _module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


FILES = {_module_name(path): path for path in PACKAGE.rglob("*.py")}


def _statements(body: list[ast.stmt]):
    """The statements that run when the module is imported."""
    for node in body:
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
            continue
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            yield from _statements(node.orelse)
            continue
        yield node
        for block in ("body", "orelse", "finalbody", "handlers"):
            for child in getattr(node, block, []):
                yield from _statements(getattr(child, "body", None) or [child])


def _imports(path: Path) -> set[str]:
    """What ``path`` imports when it is imported."""
    names = set()
    for node in _statements(ast.parse(path.read_text()).body):
        if isinstance(node, ast.ImportFrom) and node.module:
            submodules = {f"{node.module}.{alias.name}" for alias in node.names}
            modules = submodules & set(FILES)
            # `from skillsim import trial` imports the module trial, not the package's body
            names.update(modules if modules == submodules else {node.module, *modules})
        elif isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
    return names


MODULES = {module: _imports(path) for module, path in FILES.items()}


def _internal(imports: set[str]) -> set[str]:
    return {name for name in imports if name in MODULES}


def _reached(module: str) -> set[str]:
    """Every module and top-level library that importing ``module`` imports."""
    seen, todo = set(), [module]
    while todo:
        for name in MODULES[todo.pop()]:
            top = name if name in MODULES else name.split(".")[0]
            if top not in seen:
                seen.add(top)
                if top in MODULES:
                    todo.append(top)
    return seen


def test_module_level_imports_form_no_circle():
    graph = {module: _internal(imports) - {module} for module, imports in MODULES.items()}
    graphlib.TopologicalSorter(graph).prepare()  # raises CycleError on a circle


def test_skillnet_and_metrics_reach_neither_mujoco_nor_the_simulator():
    allowed = {
        "skillsim.config",
        "skillsim.metrics",
        "skillsim.outputs",
        "skillsim.progress",  # the progress protocol (standard library only)
        "skillsim.interrupts",
    }
    for module in MODULES:
        if module.startswith("skillsim.skillnet") or module == "skillsim.metrics":
            reached = _reached(module)
            assert "mujoco" not in reached, module
            internal = {
                n for n in reached if n in MODULES and not n.startswith("skillsim.skillnet")
            }
            assert internal <= allowed, (module, internal - allowed)


def test_the_core_never_reaches_a_front_end():
    front = {"skillsim.viz", "skillsim.terminal", "skillsim.envs.recording"}
    edges = front | {"skillsim", "skillsim.envs"}
    for module in MODULES:
        if module not in edges and not module.startswith("skillsim.cli"):
            reached = _reached(module)
            assert not reached & front, (module, reached & front)
            assert not any(n.startswith("skillsim.cli") for n in reached), module


def test_the_transfer_sits_on_skillnet_not_on_the_simulator():
    simulator = {"mujoco", "skillsim.session", "skillsim.device", "skillsim.trainee"}
    assert not _reached("skillsim.transfer") & (simulator | {"skillsim.scenario"})
