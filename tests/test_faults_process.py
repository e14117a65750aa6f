"""Process-level faults of a benchmark: SIGKILL of the runner at several points leaves no helper
process alive (run workers, the equilibrium-label helper, a Dask LocalCluster), Ctrl-C ends with
one line saying how to resume, two runs started into one new folder never share it, and bad
output folders or plans are refused before anything is created. Every wait is bounded."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from benchmarks.cli import main
from benchmarks.formats.storage import load_runs
from benchmarks.suites.loading import suites_folder
from tests.processes import kill_group, wait_until

ROOT = Path(__file__).resolve().parents[1]
#: seconds a killed runner's helpers get to notice (the lifeline watchdog polls every 0.5 s, but a
#: worker caught starting up on a loaded machine reaches its watchdog only after its imports: 3
#: helpers were still alive after 6 s at load 9); the wait ends as soon as they are gone
GRACE = 30.0
BENCHMARK = textwrap.dedent(
    """
    import dataclasses, sys
    from benchmarks.harness.executors import make_executor
    from benchmarks.harness.runner import method_entries, run_benchmark
    from benchmarks.suites.loading import load_suite
    from tests.toy_methods import Midpoint

    if __name__ == "__main__":
        out, executor, labels = sys.argv[1], sys.argv[2], sys.argv[3] == "labels"
        suite = load_suite("quick")
        suite = dataclasses.replace(suite, cases=suite.cases[:3])
        entries = method_entries(suite, [Midpoint], repeats=20)
        entries = [dataclasses.replace(e, budget=dataclasses.replace(e.budget, params={"pause": 0.2})) for e in entries]
        kind = make_executor("local", jobs=2) if executor == "local" else make_executor("dask", workers=2)
        run_benchmark(suite, entries, out, executor=kind, progress=False, label_equilibria=labels)
    """
)


def _session_members(session: int) -> list[int]:
    """Pids of the live processes of a session (a killed leader's children keep its session id)."""
    members = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if fields[0] != "Z" and int(fields[3]) == session:
            members.append(int(entry.name))
    return members


def _rows(path: Path) -> int:
    try:
        return max(0, len(path.read_text().splitlines()) - 1)
    except OSError:
        return -1


def _environment() -> dict[str, str]:
    """This environment with the checkout importable (scripts run from a temporary folder)."""
    return {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}


def _start(script: Path, *args: str) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, str(script), *args],
        cwd=ROOT,
        start_new_session=True,
        env=_environment(),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )


def _kill_and_count_survivors(runner: subprocess.Popen) -> tuple[list[int], list[int]]:
    """SIGKILL the runner; (processes of its session still alive after GRACE, its helpers before)."""
    try:
        helpers = [pid for pid in _session_members(runner.pid) if pid != runner.pid]
        runner.kill()
        runner.wait(timeout=10)
        wait_until(lambda: not _session_members(runner.pid), GRACE)
        return _session_members(runner.pid), helpers
    finally:
        try:
            os.killpg(runner.pid, signal.SIGKILL)  # whatever survived must not outlive the test
        except ProcessLookupError:
            pass


needs_linux = pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads sessions from /proc")


@needs_linux
@pytest.mark.parametrize(
    "executor, labels, rows_before_kill",
    [("local", "no-labels", 0), ("local", "no-labels", 3), ("local", "labels", 2), ("dask", "no-labels", 2)],
    ids=["local-at-start", "local-mid-run", "local-while-labelling", "dask-local-cluster"],
)
def test_sigkill_of_the_runner_leaves_no_helper_process(tmp_path, executor, labels, rows_before_kill):
    if executor == "dask":
        pytest.importorskip("distributed")
    script = tmp_path / "bench.py"
    script.write_text(BENCHMARK)
    out = tmp_path / "out"
    runner = _start(script, str(out), executor, labels)
    csv = out / "runs.csv"
    started = wait_until(lambda: _rows(csv) >= rows_before_kill or runner.poll() is not None, 90)
    assert started and runner.poll() is None, runner.stderr.read() if runner.poll() is not None else "no rows"
    if rows_before_kill == 0:  # workers are being started: catch them while they exist
        wait_until(lambda: len(_session_members(runner.pid)) > 2, 30)
    survivors, helpers = _kill_and_count_survivors(runner)
    assert helpers, "the runner had no helper processes when it was killed"
    assert survivors == [], f"processes left alive after SIGKILL of the runner: {survivors}"


#: an external program that answers its warm-up (iteration cap 1), then, asked to solve, starts
#: a child (its pid appended to children.txt) and never answers
HANGING_PROGRAM = textwrap.dedent(
    """
    import json, subprocess, sys, time
    for line in sys.stdin:
        if json.loads(line)["max_iterations"] == 1:
            print(json.dumps({"z": [1.5] * 10, "iterations": 1, "status": "failed"}), flush=True)
            continue
        child = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(120)"])
        with open("children.txt", "a") as out:
            out.write(f"{child.pid}\\n")
        time.sleep(120)
    """
)


@needs_linux
def test_sigkill_of_a_run_waiting_for_external_programs_leaves_no_process(tmp_path):
    """Both workers wait for an answer from their program, whose child also runs: after SIGKILL
    of the runner, the forkserver, the resource tracker, the workers, the programs and their
    children all end."""
    (tmp_path / "hang.py").write_text(HANGING_PROGRAM)
    method_file = tmp_path / "hang.toml"
    method_file.write_text(
        f'name = "hang"\nsummary = "s"\niteration_meaning = "i"\ncommand = ["{sys.executable}", "hang.py"]\n'
    )
    suite, out = str(_suite_file(tmp_path, 2)), str(tmp_path / "out")
    argv = _cli("run", "--suite", suite, "--method-file", str(method_file), "--methods", "hang", "--time-limit", "60",
                "--jobs", "2", "--no-labels", "--no-progress", "--out", out)
    runner = subprocess.Popen(argv, cwd=ROOT, start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                              text=True)
    children = tmp_path / "children.txt"
    both = wait_until(lambda: _rows(children) >= 1 or runner.poll() is not None, 90)
    assert both and runner.poll() is None, runner.stderr.read() if runner.poll() is not None else "no program asked"
    survivors, helpers = _kill_and_count_survivors(runner)
    assert len(helpers) >= 8, helpers  # forkserver, tracker, 2 workers, 2 guards, 2 programs (and the children)
    assert survivors == [], f"processes left alive after SIGKILL of the runner: {survivors}"


def _suite_file(tmp_path: Path, cases: int) -> Path:
    lines = (suites_folder() / "quick.csv").read_text().splitlines(keepends=True)
    path = tmp_path / "cases.csv"
    path.write_text("".join(lines[: cases + 1]))
    return path


def _cli(*args: str) -> list[str]:
    return [sys.executable, "-m", "benchmarks.cli", *args]


@needs_linux
@pytest.mark.parametrize("executor", ["local", "dask"])
def test_ctrl_c_ends_a_run_with_one_line_saying_how_to_resume(tmp_path, executor):
    if executor == "dask":
        pytest.importorskip("distributed")
    out = tmp_path / "out"
    # paper-ga's runs stop at the 2 s time limit (the file suite's budget sets no generation cap)
    argv = _cli(
        "run",
        "--suite",
        str(_suite_file(tmp_path, 3)),
        "--methods",
        "paper-ga",
        "--repeats",
        "30",
        "--time-limit",
        "2",
        "--no-progress",
        "--executor",
        executor,
        "--out",
        str(out),
    )
    runner = subprocess.Popen(
        argv, cwd=ROOT, start_new_session=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    try:
        assert wait_until(lambda: _rows(out / "runs.csv") >= 1 or runner.poll() is not None, 120)
        assert runner.poll() is None
        os.killpg(runner.pid, signal.SIGINT)  # as a terminal sends it: to the whole process group
        _, err = runner.communicate(timeout=60)
        assert runner.returncode == 130
        assert wait_until(lambda: not _session_members(runner.pid), GRACE)
    finally:
        kill_group(runner.pid)
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and "Traceback" not in err, err
    assert "interrupted" in lines[0] and f"--out {out} --resume" in lines[0]
    stored = _rows(out / "runs.csv")
    assert f"with {stored} of 90 runs stored" in lines[0]


#: starts one worker of the local executor (and so its forkserver, which imports the workers'
#: libraries) and says "interrupted" on Ctrl-C, as the runner does
FIRST_WORKER = textwrap.dedent(
    """
    import sys
    from benchmarks.harness.executors.local import IsolatedWorker
    try:
        print("starting", flush=True)
        IsolatedWorker().stop()
        print("started", flush=True)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        sys.exit(130)
    """
)


@needs_linux
def test_ctrl_c_while_the_forkserver_imports_prints_only_the_runners_line(tmp_path):
    script = tmp_path / "first_worker.py"
    script.write_text(FIRST_WORKER)
    runner = subprocess.Popen([sys.executable, str(script)], cwd=ROOT, env=_environment(), start_new_session=True,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert runner.stdout.readline().strip() == "starting"
        time.sleep(0.3)  # the forkserver has started and is importing numpy and the methods
        os.killpg(runner.pid, signal.SIGINT)  # as a terminal sends it: to the whole process group
        _, err = runner.communicate(timeout=60)
        assert wait_until(lambda: not _session_members(runner.pid), GRACE)
    finally:
        kill_group(runner.pid)
    assert (runner.returncode, err.strip()) == (130, "interrupted")


def test_two_runs_into_one_new_folder_never_share_it(tmp_path):
    out = tmp_path / "shared"
    suite = str(_suite_file(tmp_path, 1))
    argv = _cli("run", "--suite", suite, "--methods", "scipy-lsq", "--repeats", "2", "--no-progress", "--out", str(out))
    runs = [
        subprocess.Popen(argv, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for _ in range(2)
    ]
    results = [(run.wait(timeout=180), run.stderr.read()) for run in runs]
    assert sorted(code for code, _ in results) == [0, 2], results
    refused = next(err for code, err in results if code == 2)
    assert len(refused.strip().splitlines()) == 1 and "Traceback" not in refused
    rows = load_runs(out)
    assert sorted(rows["repeat"]) == [0, 1]


def _refused(argv: list[str], capsys) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    return err


@pytest.mark.parametrize(
    "out, expected",
    [
        ("/dev/null", "is not a folder"),
        ("/dev/full", "is not a folder"),
        ("", "output folder name is empty"),
        ("{file}/below", "part of its path is a file"),
    ],
    ids=["dev-null", "dev-full", "empty", "below-a-file"],
)
def test_a_bad_output_folder_is_one_line_and_exit_2(tmp_path, capsys, out, expected):
    regular = tmp_path / "file"
    regular.write_text("x")
    suite = str(_suite_file(tmp_path, 1))
    argv = ["run", "--suite", suite, "--methods", "scipy-lsq", "--out", out.format(file=regular)]
    assert expected in _refused(argv, capsys)


def test_a_read_only_output_folder_is_one_line_and_exit_2(tmp_path, capsys, monkeypatch):
    """A read-only file system, simulated: creating the folder fails with EROFS."""
    import errno

    def read_only(path, *args, **kwargs):
        raise OSError(errno.EROFS, os.strerror(errno.EROFS), str(path))

    suite = str(_suite_file(tmp_path, 1))
    monkeypatch.setattr(os, "mkdir", read_only)
    err = _refused(["run", "--suite", suite, "--methods", "scipy-lsq", "--out", str(tmp_path / "new")], capsys)
    assert "Read-only file system" in err


@pytest.mark.parametrize(
    "extra, expected",
    [
        (["--time-limit", "inf"], "--time-limit must be a positive, finite number"),
        (["--repeats", "1000000000000"], "would plan 1,000,000,000,000 runs, more than the limit of 1,000,000"),
    ],
    ids=["infinite-time-limit", "huge-plan"],
)
def test_a_bad_budget_is_refused_before_the_folder_is_created(tmp_path, capsys, extra, expected):
    out = tmp_path / "out"
    suite = str(_suite_file(tmp_path, 1))
    assert expected in _refused(["run", "--suite", suite, "--methods", "scipy-lsq", *extra, "--out", str(out)], capsys)
    assert not out.exists()


def test_resuming_a_finished_folder_says_there_was_nothing_left_to_do(tmp_path, capsys):
    out = tmp_path / "out"
    suite = str(_suite_file(tmp_path, 1))
    argv = ["run", "--suite", suite, "--methods", "scipy-lsq", "--no-progress", "--out", str(out)]
    assert main(argv) == 0
    capsys.readouterr()
    assert main([*argv, "--resume"]) == 0
    assert "nothing left to do: all 1 planned runs are already recorded" in capsys.readouterr().err
    assert len(load_runs(out)) == 1


def test_a_script_without_the_main_guard_is_refused_before_any_run(tmp_path):
    out = tmp_path / "out"
    script = tmp_path / "unguarded.py"
    script.write_text(
        textwrap.dedent(f"""
        from benchmarks.harness.runner import run_suite
        run_suite({str(_suite_file(tmp_path, 1))!r}, methods=["scipy-lsq"], out={str(out)!r}, progress=False)
    """)
    )
    done = subprocess.run(
        [sys.executable, str(script)], cwd=ROOT, env=_environment(), capture_output=True, text=True, timeout=120
    )
    assert done.returncode != 0
    assert 'must do it under `if __name__ == "__main__":`' in done.stderr and "line 3" in done.stderr
    assert not out.exists()
    guarded = tmp_path / "guarded.py"
    guarded.write_text(
        textwrap.dedent("""
        from benchmarks.harness.runner import check_main_guard

        def main():  # the check run_suite makes first, from a function called under the guard
            check_main_guard()
            print("accepted")

        if __name__ == "__main__":
            main()
    """)
    )
    done = subprocess.run(
        [sys.executable, str(guarded)], cwd=ROOT, env=_environment(), capture_output=True, text=True, timeout=120
    )
    assert (done.returncode, done.stdout.strip()) == (0, "accepted"), done.stderr


LIFELINE_PARENT = textwrap.dedent(
    """
    import subprocess, sys, time
    child = subprocess.Popen([sys.executable, "-c", sys.argv[1]])
    print(child.pid, flush=True)
    time.sleep(600)
    """
)
LIFELINE_CHILD = textwrap.dedent(
    """
    import sys, time
    from benchmarks.harness import lifeline
    if {watchdog_only}:
        lifeline._parent_death_signal = lambda: False  # as where the kernel offers no parent-death signal
    lifeline.die_with_parent()
    print("bound", flush=True)
    time.sleep(600)
    """
)


@needs_linux
@pytest.mark.parametrize("watchdog_only", [False, True], ids=["parent-death-signal", "watchdog"])
def test_a_bound_helper_dies_with_its_sigkilled_parent(watchdog_only):
    child_code = LIFELINE_CHILD.format(watchdog_only=watchdog_only)
    parent = subprocess.Popen(
        [sys.executable, "-c", LIFELINE_PARENT, child_code],
        cwd=ROOT,
        env=_environment(),
        start_new_session=True,
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        child = int(parent.stdout.readline())
        assert parent.stdout.readline().strip() == "bound"  # the child shares its parent's stdout
        parent.kill()
        parent.wait(timeout=10)
        assert wait_until(lambda: not Path(f"/proc/{child}").exists() or _session_members(parent.pid) == [], GRACE)
    finally:
        try:
            os.killpg(parent.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass


@needs_linux  # the kernel's parent-death signal is Linux's
@pytest.mark.parametrize("kernel, threads", [(True, 1), (False, 2)], ids=["parent-death-signal", "no-signal"])
def test_a_forking_helper_gets_a_watchdog_thread_only_without_the_kernels_signal(kernel, threads):
    """die_with_parent(watchdog=False), as the forkserver calls it: no thread to fork beside,
    unless the watchdog is the only lifeline."""
    code = textwrap.dedent(f"""
        import threading
        from benchmarks.harness import lifeline
        if not {kernel}:
            lifeline._parent_death_signal = lambda: False
        lifeline.die_with_parent(watchdog=False)
        print(threading.active_count())
    """)
    done = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=_environment(), capture_output=True, text=True,
                          timeout=60)
    assert done.stdout.strip() == str(threads), done.stderr
