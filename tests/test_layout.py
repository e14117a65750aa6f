"""The layout's one-way imports (docs/layout.md): no import cycle among our modules, not even one
written inside a function or a ``TYPE_CHECKING`` block, and every import goes down the layers:
``problem`` imports nothing of ours, ``methods`` only ``problem``, and the sub-packages of
``benchmarks`` only the ones below them, in the order formats <- suites <- harness <- report <-
studies <- commands and cli; nothing imports ``benchmarks.perf``. The imports are read from the
source with :mod:`ast`, so a lazy import counts as much as one at the top of a module."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("problem", "methods", "benchmarks")
#: each layer's module prefixes, lowest first; a module may import its own layer's and lower ones'
LAYERS = (
    ("problem",),
    ("methods",),
    ("benchmarks.formats",),
    ("benchmarks.suites",),
    ("benchmarks.harness",),
    ("benchmarks.report",),
    ("benchmarks.studies",),
    ("benchmarks.commands", "benchmarks.cli", "benchmarks"),
)
#: measured apart: it may import any layer, and no other module imports it
APART = "benchmarks.perf"


def module_name(path: Path) -> str:
    """The dotted name of a source file (a package's ``__init__.py`` is the package)."""
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def source_files() -> dict[str, Path]:
    """Every module of our packages by dotted name."""
    return {module_name(p): p for package in PACKAGES for p in sorted((ROOT / package).rglob("*.py"))}


def _absolute(node: ast.ImportFrom, name: str, path: Path) -> str:
    """The absolute module a ``from`` import names (a relative one resolved against ``name``'s package)."""
    if not node.level:
        return node.module or ""
    package = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
    base = package[: len(package) - node.level + 1]
    return ".".join(base + ([node.module] if node.module else []))


def imported(name: str, path: Path, modules: set[str]) -> set[str]:
    """Our modules that ``name`` imports anywhere in its source (an imported submodule counts as itself)."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            found |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom):
            source = _absolute(node, name, path)
            found |= {f"{source}.{a.name}" if f"{source}.{a.name}" in modules else source for a in node.names}
    return {target for target in found if target in modules and target != name}


def import_graph() -> dict[str, set[str]]:
    """Each of our modules and the modules of ours it imports."""
    files = source_files()
    return {name: imported(name, path, set(files)) for name, path in files.items()}


def layer(name: str) -> int | None:
    """The layer of a module (the longest matching prefix), None for ``benchmarks.perf``."""
    if name == APART or name.startswith(APART + "."):
        return None
    matches = [
        (len(prefix), index)
        for index, prefixes in enumerate(LAYERS)
        for prefix in prefixes
        if name == prefix or name.startswith(prefix + ".")
    ]
    return max(matches)[1]


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import cycle of ``graph`` as the list of its modules (the first repeated at the end), or None."""
    state: dict[str, str] = {}
    stack: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = "open"
        stack.append(node)
        for target in sorted(graph[node]):
            if state.get(target) == "open":
                return stack[stack.index(target) :] + [target]
            if target not in state and (cycle := visit(target)):
                return cycle
        state[node] = "done"
        stack.pop()
        return None

    for node in sorted(graph):
        if node not in state and (cycle := visit(node)):
            return cycle
    return None


def wrong_way(graph: dict[str, set[str]]) -> list[str]:
    """Every import that goes up the layers or into ``benchmarks.perf``, as 'importer -> imported'."""
    wrong = []
    for name, targets in sorted(graph.items()):
        for target in sorted(targets):
            own, other = layer(name), layer(target)
            if own is not None and (other is None or other > own):
                wrong.append(f"{name} -> {target}")
    return wrong


def test_no_import_cycle():
    cycle = find_cycle(import_graph())
    assert cycle is None, "import cycle: " + " -> ".join(cycle)


def test_every_import_goes_down_the_layers():
    assert wrong_way(import_graph()) == []


def test_a_report_section_imports_no_other_section():
    """What two sections share is a helper at the top of report/, so a section is one module to read."""
    graph = import_graph()
    sections = {name for name in graph if name.startswith("benchmarks.report.sections.")}
    assert sections, "no report section found"
    assert {name: sorted(graph[name] & sections) for name in sorted(sections) if graph[name] & sections} == {}


@pytest.mark.parametrize(
    ("files", "expected"),
    [
        ({"problem/a.py": "def f():\n    from methods import b\n", "methods/b.py": ""}, ["problem.a -> methods.b"]),
        ({"benchmarks/formats/a.py": "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n"
          "    from ..harness import b\n", "benchmarks/harness/b.py": ""},
         ["benchmarks.formats.a -> benchmarks.harness.b"]),
        ({"benchmarks/harness/a.py": "from benchmarks.perf import b\n", "benchmarks/perf/b.py": ""},
         ["benchmarks.harness.a -> benchmarks.perf.b"]),
        ({"benchmarks/report/a.py": "from benchmarks.harness import b\n", "benchmarks/harness/b.py": ""}, []),
    ],
)
def test_the_checks_see_lazy_type_only_and_relative_imports(tmp_path, monkeypatch, files, expected):
    """The checks themselves, on small trees: an import inside a function or a TYPE_CHECKING block,
    or written relative, is an edge, and one going up the layers is named."""
    for relative, text in files.items():
        (tmp_path / relative).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / relative).write_text(text)
    monkeypatch.setitem(globals(), "ROOT", tmp_path)
    assert wrong_way(import_graph()) == expected


def test_find_cycle_names_a_cycle_written_inside_a_function():
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert find_cycle(graph) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": set()}) is None


def test_every_status_is_defined_in_one_module():
    """Issue 25: a status string (``"converged"``, ..., ``"crashed"``) is assigned to a name in
    methods/core/status.py only; every other module imports it from there. The example programs of
    methods/external/ are apart: they speak the protocol and import nothing of ours."""
    from methods.core import status

    spelled = set(status.RUN_STATUSES)
    owners = set()
    for name, path in source_files().items():
        if name.startswith("methods.external."):
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Assign) and isinstance(node.value, ast.Constant) and node.value.value in spelled:
                owners.add(name)
    assert owners == {"methods.core.status"}
