"""The package's import graph: no cycle, and imports flow one way (docs/architecture.md).

One folder, one layer, bottom to top: ``foundation`` (errors, boxes, images, atomic writes, the
settings machinery, the Tracker interface); ``presets`` (the preset data files); ``patches``
(the particle state and patch warping) and ``networks`` (NanoTrack, fHOG) on it;
``classifiers``; the offline ``training`` and the ``tracking`` loop on the classifiers;
``baselines``; the ``registry`` and the ``package`` root (the public API); ``io``; ``bench``;
``integrations``; ``cli``. No module is an exception to its folder. Every import counts, lazy
ones inside functions too."""

from __future__ import annotations

import ast
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src"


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
    assert "caftrack.tracking.tracker" in g["caftrack.registry"]  # imported inside a factory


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


def layer(m: str) -> str:
    parts = m.split(".")
    if len(parts) == 1:
        return "package"  # caftrack/__init__.py: the public API
    return parts[1]


#: the layers, bottom to top; each may import itself and those below it, except where
#: :data:`NOT_BELOW` says a lower one is not its business
ORDER = ("foundation", "presets", "patches", "networks", "classifiers", "training", "tracking", "baselines",
         "registry", "package", "io", "bench", "integrations", "cli")
#: lower layers a layer has no business importing (they are not beneath it in the data flow)
NOT_BELOW = {
    "patches": {"presets"}, "networks": {"presets", "patches"}, "classifiers": {"presets"},
    "training": {"presets", "networks"}, "baselines": {"presets", "patches", "classifiers", "training", "tracking"},
    "io": {"presets", "patches", "networks", "classifiers", "training", "tracking", "baselines", "registry",
           "package"},
    "bench": {"presets", "patches", "tracking", "baselines"},  # it runs trackers through the registry only
}
ALLOWED = {layer: set(ORDER[: i + 1]) - NOT_BELOW.get(layer, set()) for i, layer in enumerate(ORDER)}


def test_layers_name_every_module():
    assert layer("caftrack.tracking.tracker") == "tracking" and layer("caftrack.foundation.boxes") == "foundation"
    assert layer("caftrack.patches.warping") == "patches" and layer("caftrack.networks.hog") == "networks"
    assert layer("caftrack.tracking.config") == "tracking"  # no per-file exception
    assert layer("caftrack.io.otb") == "io" and layer("caftrack.bench") == "bench"
    unknown = sorted(m for m in _graph() if layer(m) not in ALLOWED)
    assert not unknown, unknown


def test_imports_flow_one_way():
    g = _graph()
    wrong = sorted(f"{m} -> {n}" for m, deps in g.items() for n in deps if layer(n) not in ALLOWED[layer(m)])
    assert not wrong, wrong


def test_package_root_holds_only_the_public_api_and_subpackages():
    root = SRC / "caftrack"
    modules = sorted(p.name for p in root.glob("*.py"))
    assert modules == ["__init__.py", "registry.py"], modules
    packages = sorted(p.name for p in root.iterdir() if p.is_dir() and (p / "__init__.py").exists())
    assert packages == ["baselines", "bench", "classifiers", "cli", "foundation", "integrations", "io", "networks",
                        "patches", "presets", "tracking", "training"], packages
