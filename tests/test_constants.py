"""Constants are written once and used: no module-level constant of ours that nothing reads (a dead
one reads as a rule the code no longer follows), no second name for a constant of benchmarks/ (one
word for one thing), and the paper's reported numbers typed in one place."""

from __future__ import annotations

import ast
import re
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("problem", "methods", "benchmarks")
#: the generations of the paper's one reported GA run (Job & Biju), which the report and the studies quote
PAPER_GENERATIONS = 11849


def sources(folders: tuple[str, ...]) -> dict[Path, str]:
    """The text of every Python file under ``folders``."""
    paths = [path for folder in folders for path in sorted((ROOT / folder).rglob("*.py"))]
    return {path: path.read_text(encoding="utf-8") for path in paths}


def module_constants(text: str) -> list[str]:
    """The UPPER_CASE names a module assigns at its top level."""
    names = []
    for node in ast.parse(text).body:
        if isinstance(node, ast.Assign):
            targets = node.targets
        else:
            targets = [node.target] if isinstance(node, ast.AnnAssign) else []
        names += [t.id for t in targets if isinstance(t, ast.Name) and re.fullmatch(r"_?[A-Z][A-Z0-9_]+", t.id)]
    return names


def unused_constants(code: dict[Path, str], readers: dict[Path, str]) -> list[tuple[Path, str]]:
    """Constants of ``code`` (file, name) whose name appears nowhere in ``readers`` but in its own assignment."""
    words = Counter(word for text in readers.values() for word in re.findall(r"\w+", text))
    return [(path, name) for path, text in code.items() for name in module_constants(text) if words[name] <= 1]


def test_every_module_constant_is_read_somewhere():
    code = sources(PACKAGES)
    unused = unused_constants(code, code | sources(("tests",)))
    assert [f"{path.relative_to(ROOT)}: {name}" for path, name in unused] == []


def test_a_constant_nothing_reads_is_found(tmp_path):
    """The check itself: a constant assigned and never read is named, one read elsewhere is not."""
    module, reader = tmp_path / "a.py", tmp_path / "b.py"
    module.write_text("USED = 1\nDEAD_QUANTILE = 0.9\n")
    reader.write_text("from a import USED\n")
    texts = {module: module.read_text(), reader: reader.read_text()}
    found = unused_constants({module: texts[module]}, texts)
    assert found == [(module, "DEAD_QUANTILE")]


def aliases(code: dict[Path, str]) -> list[str]:
    """Module-level constants assigned another name (``NOT_AVAILABLE = UNLABELLED``), as 'file: NEW = OLD'."""
    found = []
    for path, text in code.items():
        for node in ast.parse(text).body:
            if isinstance(node, ast.Assign) and isinstance(node.value, (ast.Name, ast.Attribute)):
                found += [f"{path.relative_to(ROOT)}: {t.id} = {ast.unparse(node.value)}" for t in node.targets
                          if isinstance(t, ast.Name) and re.fullmatch(r"_?[A-Z][A-Z0-9_]+", t.id)]
    return found


def test_no_constant_of_benchmarks_is_another_name_for_one():
    assert aliases(sources(("benchmarks",))) == []


def test_the_papers_generation_count_is_typed_in_one_module():
    holders = [
        path.relative_to(ROOT).as_posix()
        for path, text in sources(PACKAGES).items()
        if any(isinstance(n, ast.Constant) and n.value == PAPER_GENERATIONS for n in ast.walk(ast.parse(text)))
    ]
    assert holders == ["benchmarks/report/base.py"]
