"""Faults of the results store: a damaged last row, a full disk, a read-only folder, a path that
is not a folder, two benchmarks claiming one folder. Each ends in a result or a one-line
:class:`~benchmarks.formats.storage.ResultsError` with the rows already written intact; none needs root."""

from __future__ import annotations

import csv
import errno
import io
import logging
import math
import os
import re
import resource
import signal
import subprocess
import sys
import textwrap
import threading
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import benchmarks.formats.storage as storage
from benchmarks.formats.casefile import write_cases
from benchmarks.formats.columns import KEY_COLUMNS, RECORD_COLUMNS
from benchmarks.formats.storage import (
    DROPPED_CSV,
    OutputError,
    ResultsError,
    RunStore,
    load_runs,
    read_csv,
    read_meta,
    write_meta,
)
from benchmarks.harness.plan import method_entries, plan_runs
from benchmarks.harness.records import failure_row
from benchmarks.suites.loading import load_suite
from tests.store_kit import bench, small_suite, toy_entries
from tests.toy_methods import Midpoint, comparable_rows

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def small_benchmark():
    suite = small_suite(3)
    return suite, toy_entries(suite, repeats=2)


def _bench(suite_entries, out: Path, resume: bool = False) -> Path:
    return bench(*suite_entries, out, resume=resume)


def _specs(n: int = 3):
    suite = load_suite("quick")
    return plan_runs(suite, method_entries(suite, [Midpoint], repeats=n))[:n]


def _data_lines(path: Path) -> list[bytes]:
    return path.read_bytes().splitlines(keepends=True)[1:]


@pytest.mark.parametrize(
    "damage",
    [
        lambda line: b'case,scipy-lsq,{},zz\x00garbage"\n',  # the row of the defect report, after a whole one
        lambda line: line[: len(line) // 2] + b'\x00garbage"\n',  # the last run's row itself damaged
        lambda line: line[:-1] + b",extra\n",
        lambda line: b"\n",
    ],
    ids=["garbage-row", "damaged-row", "extra-field", "empty-line"],
)
def test_a_damaged_last_row_is_dropped_with_a_warning_and_rerun_on_resume(tmp_path, small_benchmark, damage, caplog):
    fresh = load_runs(_bench(small_benchmark, tmp_path / "fresh"))
    folder = _bench(small_benchmark, tmp_path / "damaged")
    lines = _data_lines(folder / "runs.csv")
    header = (folder / "runs.csv").read_bytes().splitlines(keepends=True)[0]
    damaged = damage(lines[-1])
    keep = lines if damaged.startswith(b"case,") else lines[:-1]
    (folder / "runs.csv").write_bytes(header + b"".join(keep) + damaged)
    with caplog.at_level(logging.WARNING, logger="benchmarks.formats.storage"):
        _bench(small_benchmark, folder, resume=True)
    assert any("dropped its damaged last row" in r.getMessage() for r in caplog.records)
    assert damaged.rstrip(b"\r\n") in (folder / DROPPED_CSV).read_bytes(), "the dropped row is kept aside"
    resumed = load_runs(folder)
    keys = [tuple(k) for k in resumed[list(KEY_COLUMNS)].itertuples(index=False)]
    assert len(keys) == len(set(keys)) == len(fresh)
    pd.testing.assert_frame_equal(
        comparable_rows(resumed).sort_values(list(KEY_COLUMNS)).reset_index(drop=True),
        comparable_rows(fresh).sort_values(list(KEY_COLUMNS)).reset_index(drop=True),
    )


def test_a_damaged_row_before_the_last_is_a_clean_error(tmp_path):
    store = RunStore.create(tmp_path / "out")
    first, second, third = _specs()
    for spec in (first, second, third):
        store.append(failure_row(spec, "error", "row", 0.1))
    lines = _data_lines(store.csv_path)
    header = store.csv_path.read_bytes().splitlines(keepends=True)[0]
    store.csv_path.write_bytes(header + lines[0] + b"x,y,\x00\n" + lines[2])
    with pytest.raises(ResultsError, match="row 2 is damaged"):
        RunStore.open(tmp_path / "out")


def test_a_full_disk_keeps_every_row_written_before_it(tmp_path, monkeypatch):
    """ENOSPC in the middle of a row: the row is cut off again, the earlier rows stay whole."""
    store = RunStore.create(tmp_path / "out")
    first, second, _ = _specs()
    store.append(failure_row(first, "error", "before the disk filled", 0.1))
    real_write = os.write

    def half_then_full(fd, data):
        if len(data) > 8:
            real_write(fd, bytes(data[: len(data) // 2]))
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(storage.os, "write", half_then_full)
    with pytest.raises(OutputError, match="No space left on device"):
        store.append(failure_row(second, "error", "lost to the full disk", 0.1))
    with pytest.raises(OutputError, match="No space left on device"):
        write_meta(tmp_path / "out", {"k": 1})
    monkeypatch.undo()
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["runs.csv"], "no temporary file left behind"
    assert list(load_runs(tmp_path / "out")["message"]) == ["before the disk filled"]
    reopened = RunStore.open(tmp_path / "out")  # after space is freed the folder resumes
    assert reopened.completed_keys() == {first.key}


def test_dev_full_as_runs_csv_is_a_clean_error(tmp_path):
    """/dev/full answers every write with ENOSPC, as a full disk does."""
    store = RunStore.create(tmp_path / "out")
    store.csv_path.unlink()
    store.csv_path.symlink_to("/dev/full")
    with pytest.raises(OutputError, match="No space left on device"):
        store.append(failure_row(_specs()[0], "error", "row", 0.1))


def test_meta_json_is_replaced_atomically(tmp_path, monkeypatch):
    write_meta(tmp_path, {"version": 1})

    def fail(*args):
        raise OSError(errno.EIO, os.strerror(errno.EIO))

    monkeypatch.setattr(storage.os, "replace", fail)
    with pytest.raises(OutputError, match="Input/output error"):
        write_meta(tmp_path, {"version": 2})
    monkeypatch.undo()
    assert read_meta(tmp_path) == {"version": 1}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["meta.json"]


@pytest.mark.parametrize("code", [errno.EROFS, errno.EACCES, errno.EPERM])
def test_a_read_only_or_forbidden_folder_is_a_clean_error(tmp_path, monkeypatch, code):
    """Simulated (the tests may run as root, who may write anywhere): every store entry point."""
    store = RunStore.create(tmp_path / "out")
    store.append(failure_row(_specs()[0], "error", "written before", 0.1))
    real_open = os.open

    def refuse(path, flags, *args):
        if flags & (os.O_WRONLY | os.O_RDWR):
            raise OSError(code, os.strerror(code))
        return real_open(path, flags, *args)

    monkeypatch.setattr(storage.os, "open", refuse)
    monkeypatch.setattr(storage.os, "mkdir", lambda *a: (_ for _ in ()).throw(OSError(code, os.strerror(code))))
    for action in (
        lambda: RunStore.create(tmp_path / "new"),
        lambda: store.append(failure_row(_specs()[1], "error", "refused", 0.1)),
        lambda: write_meta(tmp_path / "out", {}),
        lambda: store.write_parquet(),
    ):
        with pytest.raises(OutputError, match=os.strerror(code)):
            action()
    monkeypatch.undo()
    assert list(load_runs(tmp_path / "out")["message"]) == ["written before"]


@pytest.mark.parametrize(
    "out, error, message",
    [
        (lambda tmp: tmp / "file.txt" / "sub", OutputError, "part of its path is a file"),
        (lambda tmp: tmp / "file.txt", ResultsError, "exists and is not a folder"),
        (lambda tmp: Path("/dev/null"), ResultsError, "exists and is not a folder"),
        (lambda tmp: Path("/dev/full"), ResultsError, "exists and is not a folder"),
        (lambda tmp: tmp, ResultsError, "already exists"),
    ],
    ids=["below-a-file", "a-file", "dev-null", "dev-full", "not-empty"],
)
def test_an_output_that_is_not_a_new_folder_is_refused(tmp_path, out, error, message):
    (tmp_path / "file.txt").write_text("x")
    with pytest.raises(error, match=message):
        RunStore.create(out(tmp_path))
    assert (tmp_path / "file.txt").read_text() == "x"


def test_two_benchmarks_never_share_a_new_folder(tmp_path):
    """runs.csv is created exclusively: of simultaneous claims, exactly one wins."""

    def claim(folder: Path, barrier: threading.Barrier, outcomes: list[str]) -> None:
        barrier.wait()
        try:
            RunStore.create(folder)
            outcomes.append("won")
        except ResultsError:
            outcomes.append("refused")

    for attempt in range(20):
        folder, barrier, outcomes = tmp_path / f"out{attempt}", threading.Barrier(4), []
        threads = [threading.Thread(target=claim, args=(folder, barrier, outcomes)) for _ in range(4)]
        for thread in threads:
            thread.start()
        for thread in threads:
            thread.join(timeout=10)
        assert sorted(outcomes) == ["refused", "refused", "refused", "won"]


def test_a_file_size_limit_is_a_clean_error_in_a_real_process(tmp_path):
    """RLIMIT_FSIZE makes the kernel refuse writes past a size (EFBIG), like a full disk."""
    script = textwrap.dedent(
        """
        import resource, signal, sys
        from benchmarks.harness.records import failure_row
        from benchmarks.harness.runner import method_entries, plan_runs
        from benchmarks.formats.storage import OutputError, RunStore
        from benchmarks.suites.loading import load_suite
        from tests.toy_methods import Midpoint

        suite = load_suite("quick")
        specs = plan_runs(suite, method_entries(suite, [Midpoint], repeats=50))
        store = RunStore.create(sys.argv[1])
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (4096, 4096))
        try:
            for spec in specs:
                store.append(failure_row(spec, "error", "x" * 100, 0.1))
        except OutputError as exc:
            print(exc, file=sys.stderr)
            sys.exit(2)
        """
    )
    out = tmp_path / "out"
    env = dict(os.environ, PYTHONPATH=f"{ROOT}{os.pathsep}{os.environ.get('PYTHONPATH', '')}")
    done = subprocess.run([sys.executable, "-c", script, str(out)], capture_output=True, text=True, env=env,
                          cwd=ROOT, timeout=120)
    assert done.returncode == 2, done.stderr
    assert done.stderr.count("\n") == 1 and "File too large" in done.stderr
    rows = load_runs(out)
    assert 0 < len(rows) and set(rows["message"]) == {"x" * 100}
    assert (out / "runs.csv").stat().st_size <= 4096


def _limit_file_size(limit: int):
    def apply() -> None:
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # EFBIG instead of the kernel's kill
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    return apply


def test_a_run_that_fills_the_disk_ends_in_one_line_and_resumes_after(tmp_path):
    """`cdpr-bench run` with runs.csv capped at 3000 bytes: exit 2, one line, whole rows; once the
    space is back, --resume completes exactly the planned runs."""
    suite = load_suite("quick")
    write_cases(suite.cases[:3], tmp_path / "three.csv")
    out = tmp_path / "out"
    command = [sys.executable, "-m", "benchmarks.cli", "run", "--suite", str(tmp_path / "three.csv"),
               "--methods", "newton,scipy-lsq", "--repeats", "1", "--no-progress", "--out", str(out)]
    env = dict(os.environ, PYTHONPATH=f"{ROOT}{os.pathsep}{os.environ.get('PYTHONPATH', '')}", PYTHONWARNINGS="ignore")
    full = subprocess.run(command, capture_output=True, text=True, env=env, cwd=ROOT, timeout=300,
                          preexec_fn=_limit_file_size(3000))
    assert full.returncode == 2, full.stderr
    # one error line (a cache that cannot be written either may warn on its own line before it)
    errors = [line for line in full.stderr.splitlines() if "error" in line]
    assert "Traceback" not in full.stderr and len(errors) == 1 and "File too large" in errors[0], full.stderr
    written = load_runs(out)
    assert 0 < len(written) < 6 and set(written["status"]) <= {"converged", "max-iterations", "failed"}
    resumed = subprocess.run([*command, "--resume"], capture_output=True, text=True, env=env, cwd=ROOT, timeout=300)
    assert resumed.returncode == 0, resumed.stderr
    keys = [tuple(k) for k in load_runs(out)[list(KEY_COLUMNS)].itertuples(index=False)]
    assert len(keys) == len(set(keys)) == 6


def _store_of(tmp_path: Path, rows: list[dict]) -> RunStore:
    """A new store holding ``rows`` (failure rows of the first planned runs, updated by each dict)."""
    store = RunStore.create(tmp_path / "out")
    for spec, extra in zip(_specs(len(rows)), rows, strict=True):
        store.append(failure_row(spec, "error", "row", 0.1) | extra)
    return store


def test_a_counter_beyond_int64_is_stored_and_read_back_as_a_float(tmp_path):
    """iterations = 10**300 (an external program's counter) used to end the benchmark in an
    OverflowError when runs.parquet was written: no parquet, no report."""
    store = _store_of(tmp_path, [{"iterations": 10**300, "nfev": -(10**400)}, {"iterations": 7, "nfev": 3}])
    store.write_parquet()
    rows = load_runs(tmp_path / "out")
    assert rows["iterations"].tolist() == pytest.approx([1e300, 7.0], rel=1e-12)
    assert rows["nfev"].tolist() == [-math.inf, 3.0], "beyond the floats: infinite, with its sign"
    assert RunStore.open(tmp_path / "out").completed_keys() == {spec.key for spec in _specs(2)}


@pytest.mark.parametrize(
    "extra, column, read_back",
    [
        ({"message": "before\x00after"}, "message", "before\\x00after"),
        ({"message": "bad \udcff byte"}, "message", "bad \\udcff byte"),
        ({"iterations": "many"}, "iterations", None),
        ({"iterations": "12"}, "iterations", 12.0),
        ({"nfev": np.int64(5)}, "nfev", 5),
        ({"delta": np.float32(0.5)}, "delta", 0.5),
        ({"converged": np.bool_(True)}, "converged", True),
    ],
    ids=["nul", "lone-surrogate", "text-counter", "numeric-text", "numpy-int", "numpy-float", "numpy-bool"],
)
def test_any_value_a_row_holds_is_written_so_that_the_folder_resumes(tmp_path, extra, column, read_back):
    """A row is written as cells its reader accepts: the folder resumes and reads back, the value
    as close as a CSV cell holds it (text a number column cannot hold is a missing number)."""
    _store_of(tmp_path, [{}, extra])
    assert RunStore.open(tmp_path / "out").completed_keys() == {spec.key for spec in _specs(2)}
    value = load_runs(tmp_path / "out")[column].iloc[1]
    assert pd.isna(value) if read_back is None else value == read_back


def test_a_bare_cr_in_the_header_is_a_clean_error(tmp_path):
    """A carriage return alone inside the header line made csv raise _csv.Error on resume."""
    store = _store_of(tmp_path, [{}])
    data = store.csv_path.read_bytes()
    store.csv_path.write_bytes(data.replace(b"case_id,method", b"case_id\r,method", 1))
    for action in (lambda: RunStore.open(tmp_path / "out"), lambda: load_runs(tmp_path / "out")):
        with pytest.raises(ResultsError, match="damaged header line"):
            action()


@pytest.mark.parametrize(
    "column, cell, problem",
    [
        ("params", '{"pause": 0.', "params is not valid JSON"),
        ("params", "[1, 2]", "params is not a JSON object"),
        ("z", '["x"]', "z is not a list of numbers"),
        ("z", "[" * 100_000, "z is not valid JSON"),
        ("history", "[[1, 2]]", "history is not a list of"),
        ("delta", "abc", "delta 'abc' is not a number"),
        ("success", "maybe", "success 'maybe' is not True or False"),
    ],
    ids=["params-cut", "params-list", "z-text", "z-deep", "history-pairs", "delta-text", "success-text"],
)
def test_a_damaged_cell_in_a_middle_row_is_named_on_resume_and_report(tmp_path, column, cell, problem):
    """A damaged params cell in a middle row went unseen: resume found nothing left to do, then
    the report crashed in JSONDecodeError. Now resume and every reader name the row and cell."""
    store = _store_of(tmp_path, [{}, {}, {}])
    lines = store.csv_path.read_bytes().splitlines(keepends=True)
    cells = next(csv.reader([lines[2].decode()]))
    cells[RECORD_COLUMNS.index(column)] = cell
    buffer = io.StringIO()
    csv.writer(buffer).writerow(cells)
    store.csv_path.write_bytes(lines[0] + lines[1] + buffer.getvalue().encode() + lines[3])
    for action in (lambda: RunStore.open(tmp_path / "out"), lambda: load_runs(tmp_path / "out")):
        with pytest.raises(ResultsError, match=rf"row 2 is damaged \({re.escape(problem)}"):
            action()
    done = subprocess.run([sys.executable, "-m", "benchmarks.cli", "report", str(tmp_path / "out")],
                          capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert done.returncode == 2 and done.stderr.count("\n") == 1 and "row 2 is damaged" in done.stderr, done.stderr


def test_a_cell_longer_than_csvs_field_limit_reads_back(tmp_path):
    """A 5 MB message (an external program's) made a folder cdpr-bench wrote unresumable:
    'row 1 is damaged (0 fields instead of 41)'."""
    limit = csv.field_size_limit()
    message = "m" * 5_000_000
    store = _store_of(tmp_path, [{"message": message}, {}])
    reopened = RunStore.open(tmp_path / "out")
    assert reopened.completed_keys() == {spec.key for spec in _specs(2)}
    assert store.csv_path.read_bytes().count(b"\n") == 3, "nothing was cut"
    assert load_runs(tmp_path / "out")["message"].str.len().tolist() == [len(message), 3]
    assert csv.field_size_limit() == limit, "csv's limit is raised only while a runs.csv is read"


def test_a_killed_folder_reads_back_its_whole_rows_only_and_stays_as_it_is(tmp_path, caplog):
    """The report of a folder whose benchmark was killed: a half-written last line is left out
    (pandas read it as a row of empty cells), a damaged last row with a warning; nothing is cut."""
    store = _store_of(tmp_path, [{}, {}])
    data = store.csv_path.read_bytes()
    half = data.splitlines(keepends=True)[1][:60]
    for tail in (half, half + b"\r\n"):
        store.csv_path.write_bytes(data + tail)
        with caplog.at_level(logging.WARNING, logger="benchmarks.formats.storage"):
            rows = read_csv(store.csv_path)
        assert [tuple(k) for k in rows[list(KEY_COLUMNS)].itertuples(index=False)] == [s.key for s in _specs(2)]
        assert store.csv_path.read_bytes() == data + tail
    assert [r.getMessage() for r in caplog.records if "left out its damaged last row 3" in r.getMessage()]
