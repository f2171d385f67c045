"""The package's import graph: no cycle, and imports flow one way (foundation -> tracker core ->
io -> bench -> cli). Every import counts, lazy ones inside functions too (README "Where things are")."""

from __future__ import annotations

import ast
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src"
#: the tracker core: the paper's parts, their training and weights, the presets and names
CORE = {"features", "autoencoder", "classifier", "warping", "particle_filter", "fusion", "samples", "tracker",
        "config", "hog", "correlation_filter", "scale_filter", "color_model", "motion", "search_window", "sgd",
        "window_classifiers", "running_average",
        "weights", "training", "training_data", "registry"}


def _graph() -> dict[str, set[str]]:
    mods = {}
    for p in (SRC / "caftrack").rglob("*.py"):
        name = ".".join(p.relative_to(SRC).with_suffix("").parts)
        mods[name.removesuffix(".__init__")] = p
    graph: dict[str, set[str]] = {m: set() for m in mods}
    for m, p in mods.items():
        base = m.split(".") if p.name == "__init__.py" else m.split(".")[:-1]
        for node in ast.walk(ast.parse(p.read_text())):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                mod = ".".join(base[: len(base) - node.level + 1] + [node.module or ""]).strip(".") \
                    if node.level else node.module or ""
                # ``from X import Y``: the module X.Y if there is one, else X (Y is a name in X)
                names = [f"{mod}.{a.name}" if f"{mod}.{a.name}" in mods else mod for a in node.names]
            else:
                continue
            for n in names:
                while n and n not in mods:
                    n = n.rpartition(".")[0]
                if n and n != m:  # edges into the package root count too
                    graph[m].add(n)
    return graph


def test_graph_sees_lazy_imports():
    g = _graph()
    assert "caftrack.io.run_loop" in g["caftrack.bench.runner"]  # imported inside run_job
    assert "caftrack.tracker" in g["caftrack.registry"]  # imported inside a factory


def test_no_import_cycle():
    g = _graph()
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(m: str) -> None:
        state[m] = 1
        stack.append(m)
        for n in sorted(g[m]):
            if state.get(n) == 1:
                raise AssertionError("import cycle: " + " -> ".join(stack[stack.index(n):] + [n]))
            if n not in state:
                visit(n)
        stack.pop()
        state[m] = 2

    for m in sorted(g):
        if m not in state:
            visit(m)


def test_imports_flow_one_way():
    g = _graph()

    def layer(m: str) -> str:
        parts = m.split(".")
        if len(parts) == 1:
            return "package"  # caftrack/__init__.py: the public API
        if parts[1] in ("io", "bench", "cli", "integrations", "baselines"):
            return parts[1]
        return "core" if parts[1] in CORE else "foundation"

    assert layer("caftrack.tracker") == "core" and layer("caftrack.boxes") == "foundation"
    assert layer("caftrack.io.otb") == "io" and layer("caftrack.bench") == "bench"
    allowed = {
        "package": {"foundation", "core"},
        "foundation": {"foundation"},
        "core": {"foundation", "core", "baselines"},
        "baselines": {"foundation", "core", "baselines"},
        "io": {"foundation", "core", "io"},
        "bench": {"package", "foundation", "core", "baselines", "io", "bench"},
        "cli": {"package", "foundation", "core", "baselines", "io", "bench", "cli", "integrations"},
        "integrations": {"package", "foundation", "core", "baselines", "io", "bench", "cli", "integrations"},
    }
    wrong = sorted(f"{m} -> {n}" for m, deps in g.items() for n in deps if layer(n) not in allowed[layer(m)])
    assert not wrong, wrong
