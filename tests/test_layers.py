"""The package's layers import one way: each module imports only its own layer and the ones below it, and
no chain of imports (function-level imports included) comes back to where it started."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "src" / "asvdock"

LAYERS = (
    "util",
    "model",
    "chart",
    "sim",
    "control",
    "safety",
    "envs",
    "agents",
    "evaluation",
    "viz",
    "rl",
    "explain",
    "cli",
)
"""Bottom first. ``cli`` stands for the modules at the package's top (``asvdock``, ``asvdock.cli``)."""


def module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def layer_of(module: str) -> int:
    parts = module.split(".")
    return LAYERS.index(parts[1] if len(parts) > 1 and parts[1] in LAYERS else "cli")


def imported_modules(path: Path, known: set[str]) -> set[str]:
    """The package modules ``path`` imports anywhere in its body (``from a.b import c`` counts ``a.b.c`` where
    that is a module, else ``a.b``)."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [
                f"{node.module}.{alias.name}" if f"{node.module}.{alias.name}" in known else node.module
                for alias in node.names
            ]
        else:
            continue
        found.update(name for name in names if name in known)
    return found


def import_graph() -> dict[str, set[str]]:
    paths = {module_name(path): path for path in PACKAGE.rglob("*.py")}
    known = set(paths)
    return {module: imported_modules(path, known) - {module} for module, path in paths.items()}


def test_every_import_goes_down_or_sideways() -> None:
    upward = [
        f"{module} (layer {LAYERS[layer_of(module)]}) imports {target} (layer {LAYERS[layer_of(target)]})"
        for module, targets in import_graph().items()
        for target in targets
        if layer_of(target) > layer_of(module) and target != "asvdock"
    ]
    assert not upward, "\n".join(upward)


def test_no_import_cycle() -> None:
    graph = {module: {t for t in targets if t != "asvdock"} for module, targets in import_graph().items()}
    state: dict[str, int] = {}  # 1: on the stack, 2: done
    stack: list[str] = []

    def visit(module: str) -> list[str] | None:
        state[module] = 1
        stack.append(module)
        for target in sorted(graph[module]):
            if state.get(target) == 1:
                return [*stack[stack.index(target) :], target]
            if target not in state and (cycle := visit(target)):
                return cycle
        stack.pop()
        state[module] = 2
        return None

    for module in sorted(graph):
        if module not in state and (cycle := visit(module)):
            pytest.fail("import cycle: " + " -> ".join(cycle))


def test_the_graph_sees_the_layers() -> None:
    """The test would pass vacuously if it missed the imports: the simulator's are found."""
    graph = import_graph()
    assert {"asvdock.model.scene", "asvdock.sim.phase", "asvdock.sim.rewards"} <= graph["asvdock.sim.simulator"]
    assert "asvdock.sim.simulator" in graph["asvdock.safety.shield"]


def test_validating_a_config_loads_no_torch(tmp_path: Path) -> None:
    config = tmp_path / "run.toml"
    config.write_text('phase = "LP4"\nsteps = 1000\n')
    code = (
        "import sys\n"
        "from asvdock.rl.config import load_train_config\n"
        f"load_train_config({str(config)!r})\n"
        "heavy = sorted({'torch', 'stable_baselines3'} & set(sys.modules))\n"
        "assert not heavy, heavy\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
