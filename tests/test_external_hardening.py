"""External programs that misbehave at the protocol boundary: counters that are not finite
integers within the cap, answers nested too deeply or too long, a stdout closed by a program that
stays alive, a warm-up that never comes, multi-line stderr, and the program's own children, which
must end with it. Each program is a few lines of Python written to a temporary folder; every wait
is bounded by a small time limit."""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from benchmarks.cli import main
from benchmarks.formats.storage import load_runs
from benchmarks.harness.executors.local import LocalExecutor
from benchmarks.harness.plan import method_entries
from benchmarks.harness.runner import run_benchmark
from benchmarks.suites.loading import load_suite
from methods.core import registry
from methods.core.base import Budget, MethodError
from methods.core.external_method import MAX_MESSAGE_CHARS, MAX_NFEV, STARTUP_GRACE, parse_answer
from methods.core.external_protocol import (
    CRASHED,
    ERROR,
    EXIT_POLL,
    GUARD,
    MAX_ANSWER_BYTES,
    MAX_STDERR_BYTES,
    TIMEOUT,
    ExternalProgram,
    ProgramFailure,
)
from methods.core.method_files import METHODS_PATH_VARIABLE
from problem.dk import DKProblem
from tests.paper_reference import PAPER_LENGTHS
from tests.processes import alive, kill_group, wait_until

ROOT = Path(__file__).resolve().parents[1]
N_UNKNOWNS = 10  # the paper robot's 6 + 4
#: a valid answer for the paper robot, but for the field a test replaces
ANSWER = {"z": [1.5] * N_UNKNOWNS, "iterations": 3, "status": "failed", "nfev": 4, "history": [1.0, 0.5, 0.25]}
#: answers every request with ANSWER_LINE (a JSON text, so it may spell Infinity or 1e999),
#: the warm-up (iteration cap 1) with a valid answer of one iteration
ANSWERING = """
import json, sys
for line in sys.stdin:
    if json.loads(line)["max_iterations"] == 1:
        print(json.dumps({{"z": [1.5] * {n}, "iterations": 1, "status": "failed"}}), flush=True)
    else:
        print({line!r}, flush=True)
"""


def _program(tmp_path: Path, code: str) -> ExternalProgram:
    script = tmp_path / "program.py"
    script.write_text(textwrap.dedent(code), encoding="utf-8")
    return ExternalProgram([sys.executable, str(script)], tmp_path)


@pytest.fixture
def method_file(tmp_path, monkeypatch):
    """Write a program and its method file (name ``misfit``), register it for this test only;
    returns the method file's path."""
    monkeypatch.setattr(registry, "_from_files", {})
    monkeypatch.delenv(METHODS_PATH_VARIABLE, raising=False)
    registry.available_methods.cache_clear()

    def write(code: str) -> Path:
        (tmp_path / "misfit.py").write_text(textwrap.dedent(code), encoding="utf-8")
        path = tmp_path / "misfit.toml"
        command = json.dumps([sys.executable, "misfit.py"])
        path.write_text(f'name = "misfit"\nsummary = "s"\niteration_meaning = "i"\ncommand = {command}\n')
        registry.register_method_files([path])
        return path

    yield write
    registry.available_methods.cache_clear()


def _answering(answer_line: str) -> str:
    return ANSWERING.format(n=N_UNKNOWNS, line=answer_line)


def _with(**fields) -> str:
    return json.dumps({**ANSWER, **fields})


@pytest.mark.parametrize(
    "line, field",
    [
        (_with(iterations=None).replace("null", "Infinity"), "iterations"),
        (_with(iterations=None).replace("null", "1e999"), "iterations"),
        (_with(iterations=None).replace("null", "NaN"), "iterations"),
        (_with(nfev=None).replace("null", "Infinity"), "nfev"),
        (_with(iterations=None).replace("null", "1" + "0" * 300), "iterations"),
        (_with(iterations=10**6), "iterations"),
        (_with(iterations=-1), "iterations"),
        (_with(iterations=2.5), "iterations"),
        (_with(iterations=True), "iterations"),
        (_with(nfev=MAX_NFEV + 1), "nfev"),
        (_with(solve_time=None).replace("null", "Infinity"), "solve_time"),
        (_with(solve_time=None).replace("null", "NaN"), "solve_time"),
        (_with(history=None).replace("null", "[1.0, NaN]"), "history"),
        # integers beyond a float's range (JSON has them): math.isfinite and float() raised OverflowError
        (_with(iterations=None).replace("null", "1" + "0" * 400), "iterations"),
        (_with(solve_time=None).replace("null", "1" + "0" * 400), "solve_time"),
        (_with(history=None).replace("null", "[1" + "0" * 400 + "]"), "history"),
        (_with(z=[None] * N_UNKNOWNS).replace("null", "1" + "0" * 400, 1), "z"),
    ],
    ids=["inf", "1e999", "nan", "nfev-inf", "1e300-int", "above-the-cap", "negative", "fraction", "bool",
         "nfev-above-its-cap", "solve-time-inf", "solve-time-nan", "history-nan", "1e400-int",
         "solve-time-1e400-int", "history-1e400-int", "z-1e400-int"],
)
def test_a_counter_that_is_not_a_finite_integer_within_its_cap_is_a_protocol_error(line, field):
    with pytest.raises(ProgramFailure, match=f"answer field '{field}'") as caught:
        parse_answer(json.loads(line), N_UNKNOWNS, max_iterations=60)
    assert caught.value.status == ERROR


def test_counters_at_their_caps_are_accepted():
    parsed = parse_answer({**ANSWER, "iterations": 60.0, "nfev": MAX_NFEV}, N_UNKNOWNS, max_iterations=60)
    assert (parsed["iterations"], parsed["nfev"]) == (60, MAX_NFEV)
    assert type(parsed["iterations"]) is int and parsed["history"] == ANSWER["history"]


def test_an_infinite_iteration_count_is_one_line_from_solve(method_file, capsys):
    path = method_file(_answering(_with(iterations=None).replace("null", "Infinity")))
    argv = ["solve", "--method-file", str(path), "--method", "misfit", "--max-iterations", "60", "--lengths"]
    assert main([*argv, *(str(v) for v in PAPER_LENGTHS)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "answer field 'iterations' must be" in err, err


def test_a_benchmark_records_huge_counters_as_errors_and_stores_its_results(method_file, tmp_path):
    method_file(_answering(_with(iterations=None).replace("null", "1" + "0" * 300)))
    suite = load_suite("quick")
    suite = dataclasses.replace(suite, cases=suite.cases[:2])
    entries = method_entries(suite, ["misfit"], time_limit=10.0)
    run_benchmark(suite, entries, tmp_path / "out", executor=LocalExecutor(1), progress=False, command=["test"])
    rows = load_runs(tmp_path / "out")
    assert (tmp_path / "out" / "runs.parquet").exists()
    assert list(rows["status"]) == [ERROR, ERROR]
    assert rows["message"].str.contains(r"field 'iterations' must be an integer from 0 to \d+, got 10{100}").all()


def test_iterations_above_the_requests_cap_fail_the_run(method_file, paper):
    method_file(_answering(_with(iterations=10**6)))
    method = registry.make_method("misfit")
    with pytest.raises(ProgramFailure, match="'iterations' must be an integer from 0 to 60, got 1000000") as caught:
        method.solve(DKProblem(paper, PAPER_LENGTHS), seed=0, budget=Budget(max_iterations=60))
    assert caught.value.status == ERROR
    method._program.stop()


def test_a_long_message_is_trimmed_to_its_cap_on_one_line(method_file, paper):
    method_file(_answering(_with(message="word\n" * 1_000_000)))
    method = registry.make_method("misfit")
    solution = method.solve(DKProblem(paper, PAPER_LENGTHS), seed=0, budget=Budget(max_iterations=60))
    method._program.stop()
    assert len(solution.message) <= MAX_MESSAGE_CHARS + 200  # the cap, and the verdict's own words
    assert "\n" not in solution.message and "trimmed: the message had 5000000 characters" in solution.message


@pytest.mark.parametrize("depth", [200_000, 900])
def test_a_deeply_nested_answer_is_a_protocol_error(tmp_path, depth):
    z = "[" * depth + "]" * depth
    line = json.dumps({**ANSWER, "z": None}).replace("null", z)
    program = _program(tmp_path, f"import sys\nfor _ in sys.stdin:\n    print({line!r}, flush=True)\n")
    try:
        with pytest.raises(ProgramFailure) as caught:
            parse_answer(program.ask({}, timeout=30), N_UNKNOWNS, max_iterations=60)
    finally:
        program.stop()
    assert caught.value.status == ERROR and ("nested" in str(caught.value) or "'z'" in str(caught.value))


def test_an_answer_longer_than_the_cap_is_refused_and_the_program_stopped(tmp_path):
    program = _program(tmp_path, f"""
        import sys
        sys.stdin.readline()
        sys.stdout.write("x" * {MAX_ANSWER_BYTES + 1})
        sys.stdout.flush()
        sys.stdin.readline()
    """)
    with pytest.raises(ProgramFailure, match="longer than") as caught:
        program.ask({}, timeout=30)
    assert caught.value.status == ERROR and not program.running


def test_a_program_that_closes_stdout_and_stays_alive_is_a_crash_not_a_hang(tmp_path):
    program = _program(tmp_path, """
        import os, sys, time
        sys.stdin.readline()
        os.close(1)
        time.sleep(60)
    """)
    began = time.monotonic()
    with pytest.raises(ProgramFailure, match="closed its stdout") as caught:
        program.ask({}, timeout=30)
    assert caught.value.status == CRASHED and not program.running
    assert time.monotonic() - began < 10


def test_a_warm_up_that_never_comes_ends_at_the_time_limit_plus_the_startup_grace(method_file, paper):
    method_file("import time\ntime.sleep(60)\n")
    method = registry.make_method("misfit")
    began = time.monotonic()
    with pytest.raises(ProgramFailure, match="no answer in time") as caught:
        method.solve(DKProblem(paper, PAPER_LENGTHS), seed=0, budget=Budget(time_limit=0.2))
    assert caught.value.status == TIMEOUT and not method._program.running
    assert time.monotonic() - began < 0.2 + STARTUP_GRACE + 5


def test_stderr_is_quoted_on_one_line(tmp_path):
    program = _program(tmp_path, """
        import sys
        sys.stdin.readline()
        sys.stderr.write("Traceback:\\n  line 1\\n\\tboom\\x1b[0m\\n")
        sys.exit(3)
    """)
    with pytest.raises(ProgramFailure) as caught:
        program.ask({}, timeout=30)
    message = str(caught.value)
    assert "\n" not in message and "\x1b" not in message
    assert message.endswith("stderr: Traceback:\\n  line 1\\n\\tboom\\x1b[0m"), message


def test_a_flood_of_stderr_is_bounded_on_disk_and_its_end_quoted(tmp_path):
    """The program writes 8 MiB to stderr, then its last words, then reports its stderr file's
    size (the file is shared with the client) as its answer."""
    program = _program(tmp_path, """
        import json, os, sys, time
        sys.stdin.readline()
        for _ in range(128):
            os.write(2, b"noise " * 10922 + b"\\n")
            time.sleep(0.002)
        time.sleep(2 * EXIT_POLL)
        os.write(2, b"last words\\n")
        print(json.dumps({"size": os.fstat(2).st_size}), flush=True)
        sys.stdin.readline()
    """.replace("EXIT_POLL", repr(EXIT_POLL)))
    try:
        size = program.ask({}, timeout=30)["size"]
        assert size <= MAX_STDERR_BYTES
        assert program.last_stderr().endswith("noise \\nlast words")
    finally:
        program.stop()


#: starts a child that sleeps (its pid written to child.pid) and shares the program's stdout,
#: then answers each request, or exits with code 5 when the request is {"exit": true}
PARENT = """
    import json, subprocess, sys
    child = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    open("child.pid", "w").write(str(child.pid))
    for line in sys.stdin:
        if json.loads(line).get("exit"):
            sys.exit(5)
        print("{}", flush=True)
"""


def _child(tmp_path: Path) -> int:
    assert wait_until(lambda: (tmp_path / "child.pid").exists() and (tmp_path / "child.pid").read_text(), 30)
    return int((tmp_path / "child.pid").read_text())


def test_the_programs_own_child_ends_with_it_after_a_normal_stop(tmp_path):
    program = _program(tmp_path, PARENT)
    assert program.ask({}, timeout=30) == {}
    child = _child(tmp_path)
    assert alive(child)
    program.stop()
    assert wait_until(lambda: not alive(child), 5), "the program's child outlived it"


def test_a_program_that_exits_while_its_child_holds_stdout_is_a_crash_and_the_child_ends(tmp_path):
    program = _program(tmp_path, PARENT)
    assert program.ask({}, timeout=30) == {}
    child = _child(tmp_path)
    began = time.monotonic()
    with pytest.raises(ProgramFailure, match="exited with code 5") as caught:
        program.ask({"exit": True}, timeout=20)
    assert caught.value.status == CRASHED and time.monotonic() - began < 10
    assert wait_until(lambda: not alive(child), 5), "the program's child outlived it"


def test_the_programs_own_child_ends_with_a_normal_solve_command(method_file, tmp_path):
    examples = str(Path(registry.__file__).parents[1] / "external")
    path = method_file(f"""
        import json, subprocess, sys
        sys.path.insert(0, {examples!r})
        import python_lm
        child = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
        open("child.pid", "w").write(str(child.pid))
        for line in sys.stdin:
            print(json.dumps(python_lm.solve(json.loads(line))), flush=True)
    """)
    argv = [sys.executable, "-m", "benchmarks.cli", "solve", "--method-file", str(path), "--method", "misfit",
            "--lengths", *(str(v) for v in PAPER_LENGTHS)]
    done = subprocess.run(argv, cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0 and "converged" in done.stdout, done.stderr
    child = _child(tmp_path)
    assert wait_until(lambda: not alive(child), 5), "the program's child outlived the command"


def test_sigkill_of_solve_ends_the_program_and_its_child(method_file, tmp_path):
    """The program answers its warm-up, then, asked to solve, starts a child and hangs."""
    path = method_file("""
        import json, subprocess, sys, time
        for line in sys.stdin:
            if json.loads(line)["max_iterations"] == 1:
                print(json.dumps({"z": [1.5] * 10, "iterations": 1, "status": "failed"}), flush=True)
                continue
            child = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
            open("child.pid", "w").write(str(child.pid))
            time.sleep(60)
    """)
    argv = [sys.executable, "-m", "benchmarks.cli", "solve", "--method-file", str(path), "--method", "misfit",
            "--lengths", *(str(v) for v in PAPER_LENGTHS)]
    solve = subprocess.Popen(argv, cwd=ROOT, start_new_session=True, stdout=subprocess.DEVNULL,
                             stderr=subprocess.DEVNULL)
    child = _child(tmp_path)
    try:
        solve.kill()
        solve.wait(timeout=10)
        assert wait_until(lambda: not alive(child), 5), "the program's child outlived the killed command"
    finally:  # whatever survived must not outlive the test
        kill_group(solve.pid)
        if alive(child):
            kill_group(os.getpgid(child))



def _guards() -> list[int]:
    """Pids of this process's live children that are process-group guards."""
    found = []
    for entry in Path("/proc").iterdir():
        try:
            parent = int((entry / "stat").read_text().rsplit(")", 1)[1].split()[1])
            command = (entry / "cmdline").read_bytes().split(b"\0")
        except (OSError, ValueError, IndexError):
            continue
        if parent == os.getpid() and alive(int(entry.name)) and GUARD[-1].encode() in command:
            found.append(int(entry.name))
    return found


def test_a_program_that_cannot_start_leaves_no_guard(tmp_path):
    program = ExternalProgram([str(tmp_path / "missing")], tmp_path)
    with pytest.raises(MethodError, match="cannot start .*missing"):
        program.start()
    assert not program.running and _guards() == []
    working = _program(tmp_path, PARENT)
    assert working.ask({}, timeout=30) == {} and len(_guards()) == 1  # what _guards finds, while one runs
    working.stop()
    assert _guards() == []
