"""The example of docs/adding-a-method.md, saved as one file in a directory of the ``methods``
package, is registered, listed by ``cdpr-bench methods``, solves through ``cdpr-bench solve``
and passes the conformance kit."""

import json
import re
import sys
from pathlib import Path

import pytest

import methods
from benchmarks.cli import main
from methods.core.registry import available_methods
from tests import conformance
from tests.paper_reference import PAPER_LENGTHS

DOC = Path(__file__).resolve().parents[1] / "docs" / "adding-a-method.md"


@pytest.fixture
def example_method(tmp_path):
    """Install the docs' python block as ``methods/gauss_newton.py`` (in a temporary directory
    appended to the package path) and remove it afterwards."""
    code = re.search(r"```python\n(.*?)```", DOC.read_text(), re.S).group(1)
    (tmp_path / "gauss_newton.py").write_text(code)
    methods.__path__.append(str(tmp_path))
    available_methods.cache_clear()
    yield "gauss-newton"
    methods.__path__.remove(str(tmp_path))
    sys.modules.pop("methods.gauss_newton", None)
    available_methods.cache_clear()


def test_the_docs_example_appears_in_the_methods_command(example_method, capsys):
    assert main(["methods"]) == 0
    line = next(line for line in capsys.readouterr().out.splitlines() if line.split()[0] == example_method)
    assert "start=centre" in line and "restarts=0" in line and "ftol=1e-28" in line


def test_the_docs_example_solves_the_paper_case(example_method, capsys, the_paper_case):
    assert main(["solve", "--lengths", *map(str, PAPER_LENGTHS), "--method", example_method, "--json"]) == 0
    record = json.loads(capsys.readouterr().out)
    assert record["converged"] and record["delta"] < 1e-20 and record["stable"]


@pytest.mark.parametrize("check", conformance.ALL_CHECKS, ids=lambda check: check.__name__)
def test_the_docs_example_passes_the_conformance_kit(example_method, check, paper):
    check(example_method, paper, PAPER_LENGTHS)


def test_the_example_is_gone_afterwards():
    assert "gauss-newton" not in available_methods()


def test_an_entry_point_adds_a_method(monkeypatch, capsys):
    """An installed package announces a class in the group cdpr_bench.methods."""
    from importlib.metadata import EntryPoint

    from methods.core import registry

    point = EntryPoint("toy-midpoint", "tests.toy_methods:Midpoint", registry.ENTRY_POINT_GROUP)
    monkeypatch.setattr(registry, "entry_points", lambda group: [point] if group == registry.ENTRY_POINT_GROUP else [])
    available_methods.cache_clear()
    try:
        assert main(["methods"]) == 0
        assert any(line.split()[0] == "toy-midpoint" for line in capsys.readouterr().out.splitlines())
    finally:
        monkeypatch.undo()
        available_methods.cache_clear()
    assert "toy-midpoint" not in available_methods()


def _names_in_section(title: str) -> set[str]:
    """Every identifier inside a backticked span of the guide's section ``title``."""
    section = DOC.read_text().split(f"### {title}\n", 1)[1].split("\n## ", 1)[0]
    return {word for span in re.findall(r"`([^`]+)`", section) for word in re.findall(r"[A-Za-z_]\w*", span)}


def _public(obj) -> set[str]:
    """The public names of an object: its class's attributes and its own instance attributes."""
    return {name for name in {*dir(type(obj)), *vars(obj)} if not name.startswith("_")}


def test_the_guide_names_every_attribute_a_method_meets(paper):
    """Issue 22: a method needed ``progress.best_delta`` and was judged by ``tol``, neither named
    in the guide. Every public name of the method's class and of its meter is listed there."""
    from methods.core.base import Method, Progress
    from methods.core.local import LocalMethod
    from problem.dk import DKProblem

    documented = _names_in_section("Every name a method may use")
    meter = Progress(DKProblem(paper, PAPER_LENGTHS), max_iterations=1)
    used = _public(Method()) | (set(dir(LocalMethod)) - set(dir(Method))) | _public(meter)
    assert used - documented == set()


def test_a_bundled_local_method_is_a_small_file():
    """Issue 25: the contract lets scipy-lsq, a full method with four parameters, fit in 30 statements."""
    import ast

    source = Path(methods.__file__).with_name("scipy_lsq.py").read_text()
    assert sum(isinstance(node, ast.stmt) for node in ast.walk(ast.parse(source))) <= 30


def test_the_guides_earlier_module_paths_still_import():
    """Method files written from the guide before methods/core/ import ``methods.base``,
    ``methods.local`` and ``methods.registry``: they are the modules of methods/core/."""
    from methods.base import Param
    from methods.core import base, local, registry
    from methods.local import LocalMethod
    from methods.registry import register_method_files

    assert Param is base.Param and LocalMethod is local.LocalMethod
    assert register_method_files is registry.register_method_files


def test_no_method_comes_from_the_infrastructure():
    """The registry tells solvers from infrastructure by the layout: every registered bundled
    method is defined in a module directly in methods/, none in methods/core/."""
    bundled = [cls for cls in available_methods().values() if cls.__module__.startswith("methods.")]
    assert bundled and all(cls.__module__.count(".") == 1 for cls in bundled)
