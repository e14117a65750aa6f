"""External methods: method files, the JSON-lines protocol, and the bundled examples run through
the protocol like any method (the judge, the conformance kit, the harness's worker processes).

The Python example runs everywhere; the Octave example's tests need ``octave-cli``."""

from __future__ import annotations

import dataclasses
import importlib.util
import json
import pickle
import re
import shutil
import subprocess
import sys
import time
import tomllib
from importlib import resources
from pathlib import Path

import numpy as np
import pytest

from benchmarks.cli import main
from benchmarks.formats.storage import load_runs
from benchmarks.harness.executors.local import LocalExecutor
from benchmarks.harness.plan import method_entries
from benchmarks.harness.runner import run_benchmark
from benchmarks.suites.loading import load_suite
from methods.core import registry
from methods.core.base import CONVERGED, MAX_ITERATIONS, Budget, MethodError
from methods.core.external_method import ANSWER_GRACE, robot_request
from methods.core.external_protocol import CRASHED, ERROR, TIMEOUT, ExternalProgram, ProgramFailure
from methods.core.method_files import METHODS_PATH_VARIABLE, read_method_file
from problem import model
from problem.dk import DKProblem
from problem.robot import ideal_robot_names, load_robot
from tests import conformance
from tests.paper_reference import EXACT_EQUILIBRIUM, PAPER_LENGTHS

#: the fields of a method file but name and command
HEAD = 'summary = "s"\niteration_meaning = "i"'
EXAMPLES = Path(registry.__file__).parents[1] / "external"
PYTHON_LM = EXAMPLES / "python_lm.toml"
OCTAVE_LM = EXAMPLES / "octave_lm.toml"
needs_octave = pytest.mark.skipif(
    shutil.which("octave-cli") is None,
    reason="octave-cli is not installed (GNU Octave >= 7, Debian package 'octave'): the Octave example cannot run",
)

#: a stand-in external program: answers like python_lm.py, except that it crashes, hangs or
#: prints garbage when the request's iteration cap is 7, 8 or 9 (the warm-up request has cap 1)
FLAKY = """
import json, sys, time
sys.path.insert(0, {examples!r})
import python_lm
for line in sys.stdin:
    request = json.loads(line)
    cap = request["max_iterations"]
    if cap == 7:
        sys.stderr.write("flaky: giving up\\n")
        sys.exit(3)
    if cap == 8:
        time.sleep(60)
    if cap == 9:
        print("not an answer", flush=True)
        continue
    print(json.dumps(python_lm.solve(request)), flush=True)
"""


@pytest.fixture
def registered(monkeypatch):
    """register_method_files with a registry that forgets these files after the test."""
    monkeypatch.setattr(registry, "_from_files", {})
    monkeypatch.delenv(METHODS_PATH_VARIABLE, raising=False)
    registry.available_methods.cache_clear()
    yield registry.register_method_files
    registry.available_methods.cache_clear()


def _method_file(folder: Path, name: str, command: list[str]) -> Path:
    path = folder / f"{name}.toml"
    path.write_text(f'name = "{name}"\n{HEAD}\ncommand = {json.dumps(command)}\n', encoding="utf-8")
    return path


@pytest.fixture
def flaky(tmp_path, registered):
    """The registered name of the FLAKY program's method."""
    script = tmp_path / "flaky.py"
    script.write_text(FLAKY.format(examples=str(EXAMPLES)), encoding="utf-8")
    registered([_method_file(tmp_path, "flaky", [sys.executable, "flaky.py"])])
    return "flaky"


def test_the_bundled_method_files_declare_their_programs():
    octave = read_method_file(OCTAVE_LM)
    assert (octave.name, dict(octave.params)) == ("octave-lm", {"tol": 1e-10})
    assert octave.command[:3] == ("octave-cli", "--no-gui", "--quiet")
    assert Path(octave.command[3]) == EXAMPLES / "octave_lm.m"  # resolved against the file's folder
    python = read_method_file(PYTHON_LM)
    assert python.command == ("python3", str(EXAMPLES / "python_lm.py"))


@pytest.mark.parametrize(
    "text, field",
    [
        (f'{HEAD}\ncommand = ["x"]', "'name' is missing"),
        (f'name = "a b"\n{HEAD}\ncommand = ["x"]', "'name' may hold only"),
        ('name = "a"\nsummary = ""\niteration_meaning = "i"\ncommand = ["x"]', "'summary' must be a non-empty string"),
        (f'name = "a"\n{HEAD}\ncommand = []', "'command' must be a non-empty list"),
        (f'name = "a"\n{HEAD}\ncommand = "x"', "'command' must be a non-empty list"),
        (f'name = "a"\n{HEAD}\ncomand = ["x"]', "'command' is missing \\(unknown key 'comand' beside it"),
        (f'name = "a"\n{HEAD}\ncommand = ["x"]\nparams = 3', "'params' must be a table"),
        (f'name = "a"\n{HEAD}\ncommand = ["x"]\n[params]\nw = [1]', "'params.w' must be"),
        (f'name = "a"\n{HEAD}\ncommand = ["x"]\n[params]\nrestarts = 2', "'params.restarts' is reserved"),
        ('name = "a\nsummary = "s"', "not valid TOML"),
    ],
)
def test_a_bad_method_file_is_refused_naming_the_file_and_the_field(tmp_path, registered, text, field):
    path = tmp_path / "bad.toml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(MethodError, match=field) as caught:
        registered([path])
    assert str(path) in str(caught.value)
    with pytest.raises(MethodError, match="cannot be read"):
        registered([tmp_path / "missing.toml"])


def test_a_method_file_may_not_take_a_registered_name(tmp_path, registered):
    with pytest.raises(MethodError, match="name 'newton' is already taken by module methods.newton"):
        registered([_method_file(tmp_path, "newton", ["x"])])


def test_registered_files_are_listed_and_pickle_as_their_content(registered):
    registered([PYTHON_LM, PYTHON_LM])  # twice: the same method, no clash
    cls = registry.method_class("python-lm")
    assert set(cls.params) == {"start", "restarts", "tol"} and cls.params["tol"].default == 1e-20
    # a fresh interpreter that never saw the file (a benchmark worker) rebuilds the class
    probe = "import pickle, sys; cls = pickle.load(sys.stdin.buffer); print(cls.name, cls(tol=1e-12).config['tol'])"
    out = subprocess.run([sys.executable, "-c", probe], input=pickle.dumps(cls), capture_output=True, timeout=60)
    assert out.stdout.decode().split() == ["python-lm", "1e-12"]


def test_files_in_the_methods_path_folders_are_registered(tmp_path, registered, monkeypatch):
    shutil.copy(PYTHON_LM, tmp_path / "python_lm.toml")
    shutil.copy(EXAMPLES / "python_lm.py", tmp_path / "python_lm.py")
    monkeypatch.setenv(METHODS_PATH_VARIABLE, str(tmp_path))
    registry.available_methods.cache_clear()
    assert registry.method_class("python-lm").method_file.folder == tmp_path.resolve()
    monkeypatch.setenv(METHODS_PATH_VARIABLE, str(tmp_path / "nowhere"))
    registry.available_methods.cache_clear()
    with pytest.raises(MethodError, match=f"{METHODS_PATH_VARIABLE}: .* is not a folder"):
        registry.available_methods()


#: echoes every request, but exits with code 4 (saying "bye" on stderr) on the request {}
ECHO_OR_EXIT = """
import sys
for line in sys.stdin:
    if line == "{}\\n":
        print("bye", file=sys.stderr)
        sys.exit(4)
    print(line, end="", flush=True)
"""
#: echoes every request on stdout and on stderr
ECHO_TWICE = """
import sys
for line in sys.stdin:
    print(line.strip(), file=sys.stderr, flush=True)
    print(line, end="", flush=True)
"""
#: reads a request, says "thinking" on stderr and never answers
SILENT = """
import sys, time
sys.stdin.readline()
print("thinking", file=sys.stderr, flush=True)
time.sleep(60)
"""


def _program(code: str) -> ExternalProgram:
    return ExternalProgram([sys.executable, "-c", code], Path.cwd())


def test_the_protocol_client_reports_a_crash_with_stderr_and_restarts():
    program = _program(ECHO_OR_EXIT)
    assert program.ask({"x": 1}, timeout=30) == {"x": 1}
    with pytest.raises(ProgramFailure, match="exited with code 4.*stderr: bye") as caught:
        program.ask({}, timeout=30)
    assert caught.value.status == CRASHED and not program.running
    assert program.ask({"x": 2}, timeout=30) == {"x": 2}  # started again
    program.stop()


def test_the_protocol_client_kills_a_program_that_does_not_answer_in_time():
    program = _program(SILENT)
    began = time.monotonic()
    with pytest.raises(ProgramFailure, match="no answer in time.*stderr: thinking") as caught:
        program.ask({}, timeout=0.5)
    assert caught.value.status == TIMEOUT and not program.running
    assert time.monotonic() - began < 10


@pytest.mark.parametrize(
    "reply, what",
    [("print('hello', flush=True)", "not JSON"), ("print('[1]', flush=True)", "not a JSON object"),
     ("print('{}\\n{}', flush=True)", None)],
)
def test_the_protocol_client_refuses_what_is_not_one_answer_object(reply, what):
    program = _program(f"import sys\nfor line in sys.stdin:\n    {reply}")
    if what is None:  # two lines for one request: the second is refused at the next request
        assert program.ask({}, timeout=30) == {}
        time.sleep(0.2)
        what = "more than one line"
    with pytest.raises(ProgramFailure, match=what) as caught:
        program.ask({}, timeout=30)
    assert caught.value.status == ERROR
    program.stop()


def test_the_protocol_client_keeps_only_the_last_requests_stderr():
    program = _program(ECHO_TWICE)
    for number in range(3):
        assert program.ask({"n": number}, timeout=30) == {"n": number}
    assert program.last_stderr() == '{"n": 2}'  # a long benchmark does not pile up a chatty program's stderr
    program.stop()


def _python_example():
    spec = importlib.util.spec_from_file_location("python_lm_example", EXAMPLES / "python_lm.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


# the ideal robots only: the example writes ideal cables to point anchors and refuses the other
# models the request names (the test after this one)
@pytest.mark.parametrize("robot_name", ideal_robot_names())
def test_the_python_example_writes_the_same_equations_as_the_model(robot_name):
    example, robot = _python_example(), load_robot(robot_name)
    rng = np.random.default_rng(5)
    for _ in range(3):
        z = robot.bounds.lower + rng.random(robot.n_unknowns) * robot.bounds.width
        lengths = model.inverse_kinematics(robot, z[:6]) * rng.uniform(0.9, 1.1, robot.n_cables)
        residual, jacobian = example.equations(z, robot_request(robot, robot.bounds), lengths)
        np.testing.assert_allclose(residual, model.residual_at(robot, z, lengths), atol=1e-12)
        np.testing.assert_allclose(jacobian, model.jacobian_at(robot, z), atol=1e-12)


@pytest.mark.parametrize("robot_name", ["irma4u", "grab3-elastic"])
def test_the_request_carries_the_robot_files_cable_model_and_pulleys(robot_name):
    """The request's cables and pulleys are the robot file's own tables (read here with tomllib),
    so a program sees the physics it is asked to solve."""
    robot = load_robot(robot_name)
    request = json.loads(json.dumps(robot_request(robot, robot.bounds)))  # what the pipe carries
    text = tomllib.loads(resources.files("problem").joinpath("robots", f"{robot_name}.toml").read_text())

    def flat(pulleys: list[dict]) -> list[list[float]]:
        return [[*p["point"], *p["axis"], *p["reference"], p["radius"]] for p in pulleys]

    np.testing.assert_allclose(flat(request["pulleys"]), flat(text["pulleys"]), rtol=1e-12)
    cables = text.get("cables", {"model": "ideal"})
    assert request["cables"]["model"] == cables["model"]
    stiffness = request["cables"]["stiffness"]
    if cables["model"] == "ideal":
        assert stiffness is None
    else:
        np.testing.assert_allclose(stiffness, np.broadcast_to(cables["stiffness"], robot.n_cables))


def test_the_python_example_refuses_a_model_it_does_not_know():
    robot = load_robot("irma4u")
    start = robot.bounds.lower + robot.bounds.width / 2
    answer = _python_example().solve({"robot": robot_request(robot, robot.bounds), "lengths": [1.5] * 4,
                                      "start": start.tolist(), "seed": 1, "max_iterations": 10,
                                      "time_limit": None, "params": {}})
    assert (answer["status"], answer["iterations"]) == ("failed", 0)
    assert "ideal cables to point anchors only" in answer["message"]


def _solves_the_paper_case(name: str, paper) -> None:
    method = registry.make_method(name)
    first = method.solve(DKProblem(paper, PAPER_LENGTHS), seed=1)
    again = method.solve(DKProblem(paper, PAPER_LENGTHS), seed=1)
    for solution in (first, again):
        assert solution.status == CONVERGED and solution.verdict.solved
        np.testing.assert_allclose(solution.z, EXACT_EQUILIBRIUM, atol=2e-7)  # the notes' 7 digits
        assert 0 < solution.solve_time <= solution.wall_time
    assert first.setup_time > 0 and again.setup_time == 0  # the program started once, before the first run


def test_the_python_example_solves_the_paper_case_through_the_protocol(registered, paper):
    registered([PYTHON_LM])
    _solves_the_paper_case("python-lm", paper)


@pytest.mark.parametrize("check", conformance.ALL_CHECKS, ids=lambda check: check.__name__)
def test_the_python_example_conforms(registered, paper, check):
    registered([PYTHON_LM])
    check("python-lm", paper, PAPER_LENGTHS)


@needs_octave
def test_the_octave_example_solves_the_paper_case_through_the_protocol(registered, paper):
    registered([OCTAVE_LM])
    _solves_the_paper_case("octave-lm", paper)


@needs_octave
@pytest.mark.parametrize("check", conformance.ALL_CHECKS, ids=lambda check: check.__name__)
def test_the_octave_example_conforms(registered, paper, check):
    registered([OCTAVE_LM])
    check("octave-lm", paper, PAPER_LENGTHS)


def test_a_failing_program_fails_its_run_only(flaky, paper):
    method = registry.make_method("flaky")
    problem = DKProblem(paper, PAPER_LENGTHS)
    assert method.solve(problem, seed=0, budget=Budget(max_iterations=1)).status == MAX_ITERATIONS
    with pytest.raises(ProgramFailure, match="exited with code 3.*stderr: flaky: giving up") as crash:
        method.solve(problem, seed=0, budget=Budget(max_iterations=7))
    with pytest.raises(ProgramFailure, match="not JSON") as garbage:
        method.solve(problem, seed=0, budget=Budget(max_iterations=9))
    began = time.monotonic()
    with pytest.raises(ProgramFailure, match="no answer in time") as hang:
        method.solve(problem, seed=0, budget=Budget(max_iterations=8, time_limit=0.2))
    assert time.monotonic() - began < 0.2 + ANSWER_GRACE + 5
    assert (crash.value.status, garbage.value.status, hang.value.status) == (CRASHED, ERROR, TIMEOUT)
    restarted = method.solve(problem, seed=0)  # a fresh program, its start-up counted as setup
    assert restarted.status == CONVERGED and restarted.setup_time > 0


@needs_octave
def test_the_docs_octave_example_solves_and_conforms(tmp_path, registered, paper):
    doc = (Path(__file__).resolve().parents[1] / "docs" / "adding-a-method.md").read_text(encoding="utf-8")
    (tmp_path / "minimal.m").write_text(re.search(r"```octave\n(.*?)```", doc, re.S).group(1), encoding="utf-8")
    manifest = re.search(r"## A method in another language.*?```toml\n(.*?)```", doc, re.S).group(1)
    (tmp_path / "minimal.toml").write_text(manifest, encoding="utf-8")
    registered([tmp_path / "minimal.toml"])
    solution = registry.make_method("octave-minimal").solve(DKProblem(paper, PAPER_LENGTHS), seed=0)
    np.testing.assert_allclose(solution.z, EXACT_EQUILIBRIUM, atol=2e-7)
    for check in conformance.ALL_CHECKS:
        check("octave-minimal", paper, PAPER_LENGTHS)


def test_the_cli_registers_method_files_and_refuses_a_bad_one(registered, tmp_path, capsys):
    solve = ["solve", "--method-file", str(PYTHON_LM), "--method", "python-lm", "--json", "--lengths"]
    assert main([*solve, *(str(v) for v in PAPER_LENGTHS)]) == 0
    record = json.loads(capsys.readouterr().out)
    assert (record["method"], record["status"], record["success"]) == ("python-lm", CONVERGED, True)
    np.testing.assert_allclose(record["position"], EXACT_EQUILIBRIUM[:3], atol=2e-7)
    bad = tmp_path / "bad.toml"
    bad.write_text(f'name = "x"\n{HEAD}\n', encoding="utf-8")
    assert main(["methods", "--method-file", str(bad)]) == 2
    expected = f"cdpr-bench methods: error: method file {bad}: field 'command' is missing"
    assert capsys.readouterr().err.strip() == expected


def test_the_benchmark_records_a_crashed_program_and_goes_on(flaky, registered, tmp_path):
    registered([PYTHON_LM])
    suite = load_suite("quick")
    suite = dataclasses.replace(suite, cases=suite.cases[:2])
    entries = [dataclasses.replace(e, budget=dataclasses.replace(e.budget, max_iterations=7))
               for e in method_entries(suite, ["flaky"], time_limit=10.0)]
    entries += method_entries(suite, ["python-lm"], time_limit=10.0)
    run_benchmark(suite, entries, tmp_path / "out", executor=LocalExecutor(1), progress=False, command=["test"])
    rows = load_runs(tmp_path / "out").set_index(["method", "case_id"]).sort_index()
    # both runs crashed: the second in a program started again after the first crash
    assert rows.loc["flaky", "message"].str.contains("exited with code 3 before answering; stderr: flaky: giving").all()
    assert list(rows.loc["flaky", "status"]) == [CRASHED, CRASHED]
    python = rows.loc["python-lm"]
    assert python["success"].all() and (python["solve_time"] <= python["wall_time"]).all()
