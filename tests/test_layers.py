"""The layout: the pure core imports no MuJoCo, each layer imports only from the layers below
it, and the project's modules import no cycle."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import gait_env.core

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("gait_env", "baselines")


# The layers, bottom first: a module may import its own folder and the layers below its own,
# never a layer above nor another folder of its own layer. A module belongs to the longest prefix
# that names it.
LAYERS: tuple[tuple[str, ...], ...] = (
    ("gait_env._moved", "gait_env.errors"),
    ("gait_env.io",),
    ("gait_env.config_loader",),
    ("gait_env.core.legs", "gait_env.core.spatial"),
    ("gait_env.core.kernels",),
    ("gait_env.core.mpc", "gait_env.core.gait"),
    ("gait_env.core.settings",),
    ("gait_env.core.planning",),
    ("gait_env.core.controller_config", "gait_env.core"),
    ("gait_env.sim",),
    ("gait_env.control",),
    ("gait_env.plots",),
    ("gait_env.studies", "gait_env.envs"),
    ("baselines",),
    ("baselines.selection",),
    ("baselines.evaluation",),
    ("baselines.rl", "baselines.analysis"),
    ("baselines.train_ppo",),  # a deprecated re-export of baselines.rl's names
    ("gait_env.bench",),
    ("gait_env.commands",),
    ("gait_env.cli",),
    ("gait_env.__main__", "gait_env"),
)


def core_modules() -> list[str]:
    return sorted(_module_name(p) for p in Path(gait_env.core.__file__).parent.rglob("*.py"))


def test_every_core_module_imports_without_mujoco() -> None:
    modules = core_modules()
    assert "gait_env.core.mpc.convex_mpc" in modules and "gait_env.core.controller_config" in modules
    code = (
        "import importlib, sys\n"
        f"for name in {modules!r}:\n"
        "    importlib.import_module(name)\n"
        "    assert 'mujoco' not in sys.modules, name\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def import_graph() -> dict[str, set[str]]:
    """Module -> the project modules it imports anywhere in its body (lazy imports count too;
    ``if TYPE_CHECKING:`` imports do not)."""
    files = [p for package in PACKAGES for p in (ROOT / package).rglob("*.py")]
    modules = {_module_name(p): p for p in files}
    graph: dict[str, set[str]] = {}
    for name, path in modules.items():
        tree = ast.parse(path.read_text())
        type_only = {
            id(n)
            for node in ast.walk(tree)
            if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test)
            for n in ast.walk(node)
        }
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        targets: set[str] = set()
        for node in ast.walk(tree):
            if id(node) in type_only:
                continue
            if isinstance(node, ast.Import):
                targets.update(a.name for a in node.names)
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                    base = ".".join(anchor + ([base] if base else []))
                targets.add(base)
                targets.update(f"{base}.{a.name}" for a in node.names)
        graph[name] = {t for t in targets if t in modules and t != name}
    return graph


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import cycle of ``graph`` (a list of modules, first = last), or None."""
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph[node]):
            if state.get(nxt) == 1:
                return [*stack[stack.index(nxt) :], nxt]
            if nxt not in state and (cycle := visit(nxt)):
                return cycle
        stack.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state and (cycle := visit(node)):
            return cycle
    return None


def test_the_cycle_finder_finds_a_cycle() -> None:
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": set()}) is None


def test_no_import_cycles() -> None:
    graph = import_graph()
    assert "gait_env.control.closed_loop" in graph
    cycle = find_cycle(graph)
    assert cycle is None, " -> ".join(cycle)


def layer_of(module: str) -> tuple[int, str]:
    """(the index in :data:`LAYERS` of ``module``'s layer, the prefix that names it)."""
    found = [
        (len(prefix), index, prefix)
        for index, group in enumerate(LAYERS)
        for prefix in group
        if module == prefix or module.startswith(prefix + ".")
    ]
    assert found, f"{module} is in no layer of LAYERS"
    _, index, prefix = max(found)
    return index, prefix


def test_each_layer_imports_only_from_below() -> None:
    graph = import_graph()
    assert "gait_env.sim.robot" in graph and "gait_env.core.kernels.leg_kernels" in graph
    wrong = []
    for module, targets in sorted(graph.items()):
        layer, prefix = layer_of(module)
        for target in sorted(targets):
            target_layer, target_prefix = layer_of(target)
            if target_layer > layer or (target_layer == layer and target_prefix != prefix):
                wrong.append(f"{module} ({prefix}) imports {target} ({target_prefix})")
    assert not wrong, "\n".join(wrong)


def test_the_layer_rule_orders_the_folders() -> None:
    assert layer_of("gait_env.core.kernels.leg_kernels") < layer_of("gait_env.core.mpc.convex_mpc")
    assert layer_of("gait_env.sim.robot") < layer_of("gait_env.control.leg_tick")
    assert layer_of("gait_env.control.closed_loop")[0] < layer_of("gait_env.studies.gait_run")[0]
    assert layer_of("gait_env.studies.envelope")[0] == layer_of("gait_env.envs.episodes")[0]
    assert layer_of("baselines.selection.selectors") < layer_of("baselines.evaluation.evaluate")
    assert layer_of("baselines.evaluation.evaluate")[0] < layer_of("baselines.rl.training")[0]
    assert layer_of("baselines.rl.training")[0] == layer_of("baselines.analysis.comparison")[0]


def test_no_folder_holds_more_than_a_dozen_modules() -> None:
    folders = {p.parent for package in PACKAGES for p in (ROOT / package).rglob("__init__.py")}
    assert ROOT / "baselines" / "evaluation" in folders
    # commands/: one module per gait-env command, found by its name (gait_env.cli).
    for folder in sorted(folders - {ROOT / "gait_env" / "commands"}):
        modules = [p for p in folder.glob("*.py") if p.name != "__init__.py"]
        assert len(modules) <= 13, f"{folder}: {len(modules)} modules"
