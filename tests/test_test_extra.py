"""Every third-party module a test imports is installed by the ``test`` extra or the runtime
dependencies, so the README's test command passes in a fresh virtual environment (a test that
imported jsonschema, which only this machine happened to have, failed there)."""

from __future__ import annotations

import ast
import re
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: import names that differ from their distribution's name
IMPORT_NAMES = {"yaml": "pyyaml", "distributed": "dask"}
OURS = {"problem", "methods", "benchmarks", "tests"}


def _distributions() -> set[str]:
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    specs = [*project["dependencies"], *project["optional-dependencies"]["test"]]
    return {re.split(r"[\[<>=!~ ;]", spec, maxsplit=1)[0].lower() for spec in specs}


def _imported(paths) -> set[str]:
    names = set()
    for path in paths:
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                names |= {alias.name.split(".")[0] for alias in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names.add(node.module.split(".")[0])
    return names


def test_every_module_the_tests_import_is_installed_by_the_project():
    third_party = _imported([*ROOT.glob("tests/*.py"), *ROOT.glob("benchmarks/perf/*.py")])
    third_party -= OURS | set(sys.stdlib_module_names) | {"python_lm", "bench"}
    installed = _distributions()
    missing = sorted(name for name in third_party if IMPORT_NAMES.get(name, name).lower() not in installed)
    assert not missing, f"imported by the tests but installed by neither the dependencies nor the test extra: {missing}"
