"""Killing a benchmark midway (SIGKILL, no clean-up) and resuming it: the final rows are exactly
the planned runs, none lost, none duplicated, and equal to those of an uninterrupted benchmark."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pandas as pd

from benchmarks.formats.columns import KEY_COLUMNS
from benchmarks.formats.storage import RunStore, load_runs, read_csv
from benchmarks.harness.plan import method_entries, plan_runs
from benchmarks.harness.records import failure_row
from benchmarks.suites.loading import load_suite
from tests.toy_methods import Midpoint, comparable_rows

ROOT = Path(__file__).resolve().parents[1]
CASES = 3
REPEATS = 2
SCRIPT = textwrap.dedent(
    f"""
    import dataclasses, sys
    from benchmarks.harness.executors.local import LocalExecutor
    from benchmarks.harness.runner import method_entries, run_benchmark
    from benchmarks.suites.loading import load_suite
    from tests.toy_methods import Midpoint, SecondMidpoint

    def benchmark(out, jobs, resume=False):
        suite = load_suite("quick")
        suite = dataclasses.replace(suite, cases=suite.cases[:{CASES}])
        entries = method_entries(suite, [Midpoint, SecondMidpoint], repeats={REPEATS})
        pause = {{"pause": 0.15}}
        entries = [dataclasses.replace(e, budget=dataclasses.replace(e.budget, params=pause)) for e in entries]
        run_benchmark(suite, entries, out, executor=LocalExecutor(jobs), resume=resume, progress=False)
        return suite, entries

    if __name__ == "__main__":
        benchmark(sys.argv[1], 1)
    """
)


def _data_rows(folder: Path) -> int:
    path = folder / "runs.csv"
    return max(0, path.read_text().count("\n") - 1) if path.is_file() else 0


def test_sigkill_midway_then_resume_gives_exactly_the_planned_rows(tmp_path):
    script = tmp_path / "bench.py"
    script.write_text(SCRIPT)
    env = dict(os.environ, PYTHONPATH=f"{ROOT}{os.pathsep}{os.environ.get('PYTHONPATH', '')}")
    killed = tmp_path / "killed"
    process = subprocess.Popen([sys.executable, str(script), str(killed)], env=env, cwd=ROOT, start_new_session=True)
    try:
        deadline = time.monotonic() + 60
        while _data_rows(killed) < 3 and process.poll() is None and time.monotonic() < deadline:
            time.sleep(0.02)
        assert process.poll() is None, "the benchmark ended before it could be killed"
        os.killpg(process.pid, signal.SIGKILL)
    finally:
        process.wait()
    before = _data_rows(killed)
    planned_runs = CASES * 2 * REPEATS
    assert 3 <= before < planned_runs

    sys.path.insert(0, str(tmp_path))
    try:
        import bench  # the same benchmark definition the killed process ran
    finally:
        sys.path.remove(str(tmp_path))
    suite, entries = bench.benchmark(killed, 2, resume=True)
    resumed = load_runs(killed)
    planned = {spec.key for spec in plan_runs(suite, entries)}
    keys = [tuple(k) for k in resumed[list(KEY_COLUMNS)].itertuples(index=False)]
    assert len(keys) == len(set(keys)) == planned_runs
    assert set(keys) == planned

    fresh = tmp_path / "fresh"
    bench.benchmark(fresh, 2)
    pd.testing.assert_frame_equal(comparable_rows(resumed), comparable_rows(load_runs(fresh)))


def test_a_half_written_last_line_is_cut_on_resume(tmp_path):
    suite = load_suite("quick")
    first, second = plan_runs(suite, method_entries(suite, [Midpoint]))[:2]
    store = RunStore.create(tmp_path / "out")
    store.append(failure_row(first, "error", "a complete row", 0.1))
    with open(store.csv_path, "a") as handle:
        handle.write(f"{second.case_id},{second.method},{{}},0,12")  # killed mid-write
    reopened = RunStore.open(tmp_path / "out")
    assert reopened.completed_keys() == {first.key}
    reopened.append(failure_row(second, "error", "written after the resume", 0.1))
    assert list(load_runs(tmp_path / "out")["message"]) == ["a complete row", "written after the resume"]


def test_text_columns_read_back_as_strings(tmp_path):
    """Labels such as ``n/a`` and empty messages stay text through runs.csv and runs.parquet."""
    suite = load_suite("quick")
    first, second = plan_runs(suite, method_entries(suite, [Midpoint]))[:2]
    store = RunStore.create(tmp_path / "out")
    store.append(failure_row(first, "error", "", 0.1) | {"equilibrium": "n/a", "stability": "NA", "nfev": None})
    store.append(failure_row(second, "error", "null", 0.1) | {"equilibrium": "none", "stability": "nan", "nfev": None})
    for frame in (read_csv(store.csv_path), load_runs(tmp_path / "out")):
        assert list(frame["message"]) == ["", "null"]
        assert list(frame["equilibrium"]) == ["n/a", "none"]
        assert list(frame["stability"]) == ["NA", "nan"]
        assert frame["nfev"].isna().all(), "empty numeric cells stay missing values"
