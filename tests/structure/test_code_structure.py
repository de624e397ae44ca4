"""The shape of the code: no import cycles among the project's modules, no overlong files.

Both checks read the sources (with ``ast``), so they need neither ROS nor an import.
"""
from __future__ import annotations

import ast
from collections.abc import Iterator
from pathlib import Path

SOURCE_ROOT = Path(__file__).resolve().parents[2] / "ros_ws" / "src"
#: The project's Python packages: (import name, directory).
PACKAGES = {
    "slung_sim": SOURCE_ROOT / "slung_sim" / "slung_sim",
    "slung_vision": SOURCE_ROOT / "slung_vision" / "slung_vision",
}

#: The guide's limit: a module longer than this is usually several.
MAX_SOURCE_LINES = 600


def module_files() -> Iterator[tuple[str, Path]]:
    """Every module of the project's packages: (dotted name, path)."""
    for package, directory in PACKAGES.items():
        for path in sorted(directory.rglob("*.py")):
            parts = list(path.relative_to(directory).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            yield ".".join([package, *parts]), path


def imported_names(path: Path, module: str) -> Iterator[str]:
    """Every name an ``import`` statement of the file asks for, anywhere in it: at module
    level, in functions, under ``if TYPE_CHECKING:`` (a type-only cycle is still one)."""
    is_package = path.name == "__init__.py"
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            yield from (alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                anchor = module.split(".")
                anchor = anchor[:len(anchor) - node.level + (1 if is_package else 0)]
                base = ".".join(anchor + ([node.module] if node.module else []))
            else:
                base = node.module or ""
            yield base
            # ``from package import module`` imports that module.
            yield from (f"{base}.{alias.name}" for alias in node.names)


def import_graph() -> dict[str, set[str]]:
    """Module -> the project modules it imports (the most specific module named)."""
    files = dict(module_files())
    graph: dict[str, set[str]] = {}
    for module, path in files.items():
        targets = set()
        for name in imported_names(path, module):
            if name in files and name != module:
                targets.add(name)
        # ``from a.b import c`` where c is a module: the edge goes to a.b.c, not to a.b.
        graph[module] = {t for t in targets
                         if not any(other.startswith(t + ".") for other in targets)}
    return graph


def find_cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    components: list[list[str]] = []

    def visit(node: str) -> None:
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for target in sorted(graph.get(node, ())):
            if target not in index:
                visit(target)
                low[node] = min(low[node], low[target])
            elif target in on_stack:
                low[node] = min(low[node], index[target])
        if low[node] == index[node]:
            component = []
            while True:
                member = stack.pop()
                on_stack.discard(member)
                component.append(member)
                if member == node:
                    break
            if len(component) > 1:
                components.append(sorted(component))

    for node in sorted(graph):
        if node not in index:
            visit(node)
    return components


def test_the_graph_sees_the_known_dependencies():
    # The walk must find what is there, or the cycle test below proves nothing.
    graph = import_graph()
    assert "slung_sim.physics.walls.base" in graph["slung_sim.physics.presets"]
    integrate = graph["slung_sim.physics.pendulum.integrate"]
    assert "slung_sim.physics.pendulum.forcing" in integrate
    assert "slung_sim.physics.analysis" in integrate  # in a function
    assert "slung_sim.physics.batch.pendulum_kernel" in graph["slung_sim.physics.batch.pendulum"]
    assert any(target.startswith("slung_sim.") for target in graph["slung_vision.tools.render_cli"])


def test_the_cycle_finder_finds_cycles():
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}, "e": {"e"}}
    assert find_cycles(graph) == [["a", "b", "c"]]


def test_no_import_cycle_among_the_project_modules():
    cycles = find_cycles(import_graph())
    assert not cycles, "import cycles (each a set of modules that import each other): " + \
        "; ".join(" <-> ".join(cycle) for cycle in cycles)


def test_forcing_is_a_leaf_of_physics():
    # Making a stepper must not be able to run a simulation through forcing.py.
    graph = import_graph()
    assert not {t for t in graph["slung_sim.physics.pendulum.forcing"]
                if t.startswith("slung_sim.physics.")} - {"slung_sim.physics.presets"}
    runtime = {t for t in graph["slung_sim.physics.pendulum.forcing"]
               if t != "slung_sim.physics.presets"}
    assert runtime <= {"slung_sim.errors"}


def source_line_counts() -> dict[str, int]:
    """Lines of every non-test Python source under ros_ws/src, by path from there."""
    return {str(path.relative_to(SOURCE_ROOT)): len(path.read_text().splitlines())
            for path in sorted(SOURCE_ROOT.rglob("*.py"))
            if "test" not in path.relative_to(SOURCE_ROOT).parts}


def test_no_source_file_is_over_600_lines():
    counts = source_line_counts()
    assert len(counts) > 30, counts   # the walk found the packages
    over = {path: lines for path, lines in counts.items()
            if lines > MAX_SOURCE_LINES}
    assert not over, f"over {MAX_SOURCE_LINES} lines (split them by job): {over}"


def imports_rclpy(path: Path, module: str) -> bool:
    """Whether the file itself imports rclpy (or a ROS message package)."""
    return any(name.split(".")[0] in {"rclpy", "slung_interfaces", "sensor_msgs",
                                      "diagnostic_msgs", "std_msgs"}
               for name in imported_names(path, module))


def test_the_pure_vision_packages_never_reach_rclpy():
    # Frame analysis, pose, camera and rendering stand apart from the node, as
    # camera_calibration's calibrator.py from its node: not even through an import.
    files = dict(module_files())
    graph = import_graph()
    pure = [m for m in files if m.startswith(("slung_vision.pose", "slung_vision.camera",
                                              "slung_vision.render", "slung_vision.tracking",
                                              "slung_vision.stabilise"))]
    assert "slung_vision.pose.session" in pure and "slung_vision.camera.calibrate" in pure
    for module in pure:
        seen, todo = set(), [module]
        while todo:
            current = todo.pop()
            if current in seen:
                continue
            seen.add(current)
            assert not imports_rclpy(files[current], current), \
                f"{module} reaches ROS through {current}"
            todo.extend(graph.get(current, ()))
    # The check sees an import where there is one.
    assert imports_rclpy(files["slung_vision.nodes.vision_node"], "slung_vision.nodes.vision_node")
