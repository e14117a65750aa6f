"""``cdpr-bench methods`` and ``cdpr-bench solve``: the JSON contract, the paper case answer,
and bad input as one line with exit code 2."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from benchmarks.cli import main
from methods.registry import available_methods
from problem import scoring
from problem.poses import generate_poses
from problem.robot import load_robot
from tests.paper_reference import EXACT_EQUILIBRIUM, PAPER_LENGTHS

REPO = Path(__file__).resolve().parents[1]
PAPER_ARGS = ["--lengths", *map(str, PAPER_LENGTHS)]
CONTRACT_KEYS = {
    "method", "status", "success", "position", "euler", "tensions", "delta",
    "iterations", "nfev", "njev", "wall_time_s", "stable",
}


def solve_json(capsys, *extra: str) -> dict:
    assert main(["solve", *PAPER_ARGS, *extra, "--json"]) == 0
    out = capsys.readouterr().out
    assert out.count("\n") == 1  # one JSON object on one line
    return json.loads(out)


def assert_paper_answer(record: dict, truth: np.ndarray) -> None:
    assert CONTRACT_KEYS <= set(record)
    assert record["status"] == "converged" and record["success"] is True and record["stable"] is True
    assert len(record["position"]) == 3 and len(record["euler"]) == 3 and len(record["tensions"]) == 4
    z = np.array(record["position"] + record["euler"] + record["tensions"])
    assert record["delta"] < 1e-20
    assert scoring.position_error(z, truth) < 1e-8 and scoring.orientation_error(z, truth) < 1e-8
    np.testing.assert_allclose(z, EXACT_EQUILIBRIUM, atol=5e-8)
    assert record["iterations"] > 0 and record["nfev"] > 0 and record["njev"] > 0 and record["wall_time_s"] > 0


def test_solve_json_prints_the_papers_exact_equilibrium(capsys, the_paper_case):
    record = solve_json(capsys, "--method", "scipy-lsq")
    assert record["method"] == "scipy-lsq"
    assert_paper_answer(record, the_paper_case.truth)


def test_solve_defaults_to_scipy_lsq_and_passes_params(capsys, the_paper_case):
    record = solve_json(capsys, "--param", "restarts=2", "--seed", "4")
    assert record["method"] == "scipy-lsq" and record["params"]["restarts"] == 2
    assert_paper_answer(record, the_paper_case.truth)


def test_solve_json_through_the_installed_entry_point(the_paper_case):
    """The same command as a separate process (python -m benchmarks.cli, what the console
    script runs)."""
    done = subprocess.run(
        [sys.executable, "-m", "benchmarks.cli", "solve", *PAPER_ARGS, "--method", "scipy-lsq", "--json"],
        capture_output=True, text=True, cwd=REPO, timeout=120, check=False,
    )
    assert done.returncode == 0, done.stderr
    assert_paper_answer(json.loads(done.stdout), the_paper_case.truth)


def test_solve_honours_the_iteration_cap(capsys):
    record = solve_json(capsys, "--method", "paper-ga", "--max-iterations", "3", "--param", "population=30")
    assert record["iterations"] == 3 and record["status"] == "max-iterations" and record["success"] is False


def test_params_show_the_cap_applied_and_converged_is_success_without_a_truth(capsys):
    record = solve_json(capsys, "--method", "paper-ga", "--max-iterations", "5", "--param", "population=20")
    assert record["params"]["max_generations"] == 5 and record["params"]["population"] == 20
    assert record["iterations"] == 5 and record["converged"] is False and record["success"] is record["converged"]


@pytest.mark.parametrize("name, default_cap", [("scipy-lsq", 200), ("casadi-ipopt", 500), ("energy-ipopt", 500)])
def test_local_methods_show_their_own_cap_or_the_budgets(capsys, name, default_cap):
    assert solve_json(capsys, "--method", name)["params"]["max_iterations"] == default_cap
    capped = solve_json(capsys, "--method", name, "--max-iterations", "2")
    assert capped["params"]["max_iterations"] == 2 and capped["iterations"] == 2
    assert solve_json(capsys, "--method", name, "--param", "max_iterations=2")["iterations"] == 2


def test_energy_ipopt_with_no_iterations_answers_its_start(capsys):
    record = solve_json(capsys, "--method", "energy-ipopt", "--max-iterations", "0")
    assert record["status"] == "max-iterations" and record["iterations"] == 0 and record["converged"] is False
    assert record["delta"] > 1e-6  # the hanging start, not an answer


def test_solve_other_robot_and_human_summary(capsys):
    case = generate_poses(load_robot("hall6"), 1, seed=1)[0]
    assert main(["solve", "--robot", "hall6", "--lengths", *map(repr, case.lengths.tolist())]) == 0
    out = capsys.readouterr().out
    assert out.startswith("method scipy-lsq: converged (success: True")
    assert len(out.splitlines()) == 5 and "tensions [" in out and "stable True" in out


def test_methods_lists_every_method_with_defaults(capsys):
    assert main(["methods"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == len(available_methods())
    for name, cls in available_methods().items():
        line = next(line for line in lines if line.split()[0] == name)
        for key, spec in cls.params.items():
            assert f"{key}={spec.default}" in line
    assert any("pc=0.7" in line and "pm=0.1" in line and "population=200" in line for line in lines)


@pytest.mark.parametrize(
    "args, words",
    [
        (["--method", "no-such"], ["unknown method 'no-such'", "scipy-lsq", "paper-ga", "pygad", "casadi-ipopt"]),
        (["--param", "nonsense=1"], ["no parameter 'nonsense'", "restarts"]),
        (["--param", "restarts=many"], ["parameter 'restarts'", "int", "many"]),
        (["--param", "algorithm=dogleg"], ["parameter 'algorithm'", "trf", "lm"]),
        (["--param", "restarts"], ["key=value"]),
        (["--method", "paper-ga", "--param", "pc=1.5"], ["parameter 'pc'", "[0, 1]"]),
        (["--max-iterations", "-2"], ["max_iterations", "-2"]),
        (["--param", "restarts=1000000000"], ["parameter 'restarts'", "[0, 1000]"]),
        (["--param", "start=corner"], ["parameter 'start'", "centre", "random"]),
        (["--method", "paper-ga", "--param", "tol=1e300"], ["parameter 'tol'", "0.0001"]),
        (["--method", "pygad", "--param", "tol=0.5"], ["parameter 'tol'", "0.0001"]),
        (["--method", "casadi-ipopt", "--param", "ipopt_tol=0"], ["parameter 'ipopt_tol'"]),
        (["--method", "energy-ipopt", "--param", "ipopt_tol=0"], ["parameter 'ipopt_tol'"]),
        (["--param", "xtol=0", "--param", "ftol=0", "--param", "gtol=0"], ["parameter", "tol", "2.22045e-16"]),
        (["--param", "algorithm=lm", "--param", "ftol=1e-17"], ["parameter 'ftol'", "2.22045e-16"]),
        (["--method", "newton", "--param", "iterations_per_start=100000000"], ["parameter 'iterations_per_start'"]),
        (["--method", "paper-ga", "--param", "population=1000000000"], ["parameter 'population'"]),
        (["--method", "paper-ga", "--param", "population=10001"], ["parameter 'population'", "10000"]),
        (["--method", "memetic-ga", "--param", "polish_count=100000"], ["parameter 'polish_count'", "10000"]),
        (["--method", "pygad", "--param", "population=100000"], ["parameter 'population'", "2000"]),
        (["--method", "paper-ga", "--param", f"elitism={10**400}"], ["parameter 'elitism'", "64 bits"]),
        (["--method", "paper-ga", "--param", f"pc={10**400}"], ["parameter 'pc'", "finite"]),
        (["--seed", "-1"], ["seed", "-1"]),
        (["--seed", str(2**63)], ["seed", str(2**63)]),
        (["--time-limit", "0"], ["time_limit"]),
    ],
)
def test_bad_method_input_is_one_line_exit_2(capsys, args, words):
    assert main(["solve", *PAPER_ARGS, *args]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and err.startswith("cdpr-bench solve: error:")
    for word in words:
        assert word in err


@pytest.mark.parametrize(
    "lengths, words",
    [
        (["2.3", "3.4", "2.9"], ["4 cables", "3 lengths"]),
        (["2.3", "3.4", "-2.9", "1.6"], ["l3", "positive"]),
        (["2.3", "nan", "2.9", "1.6"], ["l2", "finite"]),
        (["2.3", "30", "2.9", "1.6"], ["l2", "unreachable"]),
    ],
)
def test_bad_lengths_surface_the_problems_error(capsys, lengths, words):
    assert main(["solve", "--lengths", *lengths]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0
    for word in words:
        assert word in err
