"""Property: resuming a damaged copy of a finished folder ends in the planned rows or in one line.

One tiny folder (the toy method on two cases) is built once; each example damages a copy of it,
in runs.csv (bytes inserted or deleted, a line repeated, a cell replaced by any text, the file
cut anywhere) or in meta.json (any JSON put anywhere in it, a field removed, the file replaced by
any text), and resumes it. Either the resume succeeds, and then the folder holds every planned
run exactly once, with statuses a run ends with and cells the report reads, every line of the
damaged runs.csv still in runs.csv or runs.dropped.csv; or it is refused with one line (a
:class:`~problem.errors.CdprError`) and the folder is as it was.
"""

from __future__ import annotations

import json
import shutil
import tempfile
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from benchmarks.formats.storage import DROPPED_CSV, META_JSON, RUNS_CSV, load_runs
from benchmarks.harness.plan import plan_runs
from methods.core.status import RUN_STATUSES
from tests.property_kit import bounded, examples, outcome
from tests.store_kit import bench, keys_of, small_suite, toy_entries

SUITE = small_suite(2)
ENTRIES = toy_entries(SUITE, repeats=1)
PLANNED = sorted(spec.key for spec in plan_runs(SUITE, ENTRIES))
#: seconds one resume of the tiny folder may take before it counts as a hang
RESUME_BOUND = 60


@pytest.fixture(scope="module")
def finished(tmp_path_factory) -> Path:
    """The finished folder every example damages a copy of."""
    return bench(SUITE, ENTRIES, tmp_path_factory.mktemp("finished") / "out")


def _insert(data: bytes, at: int, text: bytes) -> bytes:
    at %= len(data) + 1
    return data[:at] + text + data[at:]


def _delete(data: bytes, at: int, length: int) -> bytes:
    at %= len(data) + 1
    return data[:at] + data[at + length:]


def _repeat_line(data: bytes, index: int) -> bytes:
    lines = data.splitlines(keepends=True)
    return b"".join(lines + [lines[index % len(lines)]]) if lines else data


def _replace_cell(data: bytes, index: int, column: int, text: str) -> bytes:
    """Line ``index`` with its ``column``-th comma-separated piece replaced by ``text``."""
    lines = data.splitlines(keepends=True)
    if not lines:
        return data
    line = lines[index % len(lines)]
    pieces = line.rstrip(b"\r\n").split(b",")
    pieces[column % len(pieces)] = text.encode(errors="surrogateescape")
    lines[index % len(lines)] = b",".join(pieces) + line[len(line.rstrip(b"\r\n")):]
    return b"".join(lines)


def _cut(data: bytes, at: int) -> bytes:
    return data[: at % (len(data) + 1)]


_BYTES = st.binary(max_size=12) | st.sampled_from([b"\r", b"\n", b'"', b",", b"\x00", b"\xff", b"\r\n"])
CSV_DAMAGE = st.one_of(
    st.tuples(st.just(_insert), st.integers(0, 10**6), _BYTES),
    st.tuples(st.just(_delete), st.integers(0, 10**6), st.integers(1, 400)),
    st.tuples(st.just(_repeat_line), st.integers(0, 10)),
    st.tuples(st.just(_replace_cell), st.integers(0, 10), st.integers(0, 60), st.text(max_size=20)),
    st.tuples(st.just(_cut), st.integers(0, 10**6)),
)

JSON_VALUES = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats(allow_nan=False) | st.text(max_size=8),
    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=8), inner, max_size=3),
    max_leaves=6,
)
#: places in meta.json (keys from the top) that a damage replaces or removes
META_PLACES = [
    (), ("suite",), ("suite", "name"), ("suite", "hash"), ("suite", "robots"), ("suite", "robots", "paper"),
    ("methods",), ("methods", "toy-midpoint"), ("methods", "toy-midpoint", "repeats"),
    ("methods", "toy-midpoint", "params"), ("resumed",), ("finished",), ("command",), ("executor",),
]
META_DAMAGE = st.one_of(
    st.tuples(st.just("replace"), st.sampled_from(META_PLACES), JSON_VALUES),
    st.tuples(st.just("remove"), st.sampled_from(META_PLACES[1:]), st.none()),
    st.tuples(st.just("text"), st.just(()), st.text(max_size=30)),
)


def _damaged_meta(meta: dict, kind: str, place: tuple[str, ...], value) -> str:
    """meta.json's text with ``value`` put at ``place`` (or the field there removed, or the whole text replaced)."""
    if kind == "text":
        return value
    if not place:
        return json.dumps(value)
    table = meta
    for key in place[:-1]:
        table = table[key]
    if kind == "remove":
        del table[place[-1]]
    else:
        table[place[-1]] = value
    return json.dumps(meta)


def _files(folder: Path) -> dict[str, bytes]:
    return {name: (folder / name).read_bytes() for name in (RUNS_CSV, META_JSON)}


def _resumed(folder: Path) -> object:
    """The resume of ``folder``: its path, or the CdprError that refused it (one line, checked)."""
    with bounded(RESUME_BOUND):
        return outcome("resume of a damaged folder", lambda: bench(SUITE, ENTRIES, folder, resume=True))


def _assert_the_plan_is_complete(folder: Path) -> None:
    assert sorted(keys_of(folder)) == PLANNED, "every planned run exactly once"
    rows = load_runs(folder)
    assert set(rows["status"]) <= set(RUN_STATUSES)
    for z, history in zip(rows["z"], rows["history"], strict=True):
        json.loads(z or "[]"), json.loads(history or "[]")


@settings(max_examples=examples(40))
@given(damages=st.lists(CSV_DAMAGE, min_size=1, max_size=3))
def test_a_resume_of_a_damaged_runs_csv_completes_the_plan_or_refuses_in_one_line(finished, damages):
    with tempfile.TemporaryDirectory() as scratch:
        folder = Path(shutil.copytree(finished, Path(scratch) / "out"))
        data = (folder / RUNS_CSV).read_bytes()
        for damage, *arguments in damages:
            data = damage(data, *arguments)
        (folder / RUNS_CSV).write_bytes(data)
        before = _files(folder)
        if isinstance(_resumed(folder), Path):
            _assert_the_plan_is_complete(folder)
            kept = (folder / RUNS_CSV).read_bytes()
            if (folder / DROPPED_CSV).is_file():
                kept += (folder / DROPPED_CSV).read_bytes()
            lost = [line for line in data.splitlines()[1:] if line.strip(b"\r") and line.strip(b"\r") not in kept]
            assert not lost, f"lines removed without being kept aside: {lost}"
        else:
            assert _files(folder) == before, "a refused resume leaves the folder as it was"


@settings(max_examples=examples(30))
@given(damage=META_DAMAGE)
def test_a_resume_of_a_damaged_meta_json_completes_the_plan_or_refuses_in_one_line(finished, damage):
    with tempfile.TemporaryDirectory() as scratch:
        folder = Path(shutil.copytree(finished, Path(scratch) / "out"))
        meta = json.loads((folder / META_JSON).read_text())
        (folder / META_JSON).write_text(_damaged_meta(meta, *damage))
        before = _files(folder)
        if isinstance(_resumed(folder), Path):
            _assert_the_plan_is_complete(folder)
        else:
            assert _files(folder) == before, "a refused resume leaves the folder as it was"
