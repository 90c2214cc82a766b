"""The layering: no import cycles among the project's modules, and evaluation never imports the
experiments layer (training, CLI)."""

import ast
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("pointing_task", "rsl_amp", "motions", "moglow", "experiments")


def import_graph() -> dict[str, set[str]]:
    """{module: project modules it imports}, top-level and function-level imports alike (a lazy
    import is still a dependency). A module's own parent packages are not counted."""
    modules = {}
    for pkg in PACKAGES:
        for f in (ROOT / pkg).rglob("*.py"):
            parts = f.relative_to(ROOT).with_suffix("").parts
            modules[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = f

    def resolve(name: str) -> str | None:
        while name and name not in modules:
            name = name.rpartition(".")[0]
        return name or None

    graph = {m: set() for m in modules}
    for m, f in modules.items():
        for node in ast.walk(ast.parse(f.read_text())):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                names = [node.module] + [f"{node.module}.{a.name}" for a in node.names]
            for name in names:
                target = resolve(name)
                if target and target != m and not m.startswith(target + "."):
                    graph[m].add(target)
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on, found, counter = {}, {}, [], set(), [], [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                found.append(sorted(comp))

    for v in graph:
        if v not in index:
            visit(v)
    return found


def test_no_import_cycles_among_the_projects_modules():
    graph = import_graph()
    assert "experiments.errors" in graph and "moglow.checkpoint" in graph  # the walk sees the packages
    assert cycles(graph) == []
    # the detector finds a cycle when there is one
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_lower_layers_import_nothing_above_them():
    graph = import_graph()
    for m, deps in graph.items():
        if m.startswith(("pointing_task", "rsl_amp", "motions", "moglow")):
            assert not any(d.startswith("experiments") for d in deps), (m, deps)
        if m.startswith(("motions", "moglow", "rsl_amp")):
            assert not any(d.startswith("pointing_task") for d in deps), (m, deps)
        if m.startswith("motions"):
            assert not any(d.startswith("moglow") for d in deps), (m, deps)


def test_importing_the_evaluation_does_not_import_experiments():
    code = "import sys, pointing_task.evaluation; print(sorted(m for m in sys.modules if m.startswith('experiments')))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, check=True)
    assert out.stdout.strip() == "[]"


def test_importing_the_package_does_no_work():
    code = ("import sys, pointing_task, pointing_task.study.store; "
            "print(sorted(m for m in ('mujoco', 'numba', 'scipy', 'mink', 'sklearn', 'gymnasium', 'torch') "
            "if m in sys.modules)); print(pointing_task.registry.__name__ if 'pointing_task.registry' in sys.modules "
            "else 'no registry')")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, check=True)
    assert out.stdout.split("\n")[:2] == ["[]", "no registry"]  # no physics, no tasks read from disk
