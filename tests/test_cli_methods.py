"""``cdpr-bench methods`` and ``cdpr-bench solve``: the JSON contract, the paper case answer,
bad input as one line with exit code 2, and the cached method listing (the same bytes as the
listing built from the registry, rebuilt whenever what it is built from changes)."""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from benchmarks.cli import main
from benchmarks.commands import _methods_listing
from methods.core.registry import available_methods
from problem import scoring
from problem.cache import write_verified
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


#: the registry's own listing, as ``cdpr-bench methods`` printed it before it was cached
REGISTRY_LISTING = """
import sys
from methods.core.registry import available_methods, register_method_files
register_method_files(sys.argv[1:])
for cls in available_methods().values():
    print(cls.describe())
"""
LSQ_SUMMARY = "scipy.optimize.least_squares with the analytic Jacobian"
#: modification time given to the project copy's files (ns): long settled, so that any listing
#: built from them is cached, whatever is being edited in the working tree meanwhile
SETTLED = 1_700_000_000 * 10**9


@pytest.fixture
def project(tmp_path):
    """A copy of the project's packages, where listings run (cwd) and sources can be edited."""
    copy = tmp_path / "project"
    for package in ("benchmarks", "methods", "problem"):
        shutil.copytree(REPO / package, copy / package, ignore=shutil.ignore_patterns("__pycache__"))
    for file in copy.rglob("*"):
        os.utime(file, ns=(SETTLED, SETTLED))
    return copy


@pytest.fixture
def listing_env(tmp_path):
    """The environment of a listing process: an empty cache folder of its own, no method folders."""
    env = {key: value for key, value in os.environ.items() if key != "CDPR_BENCH_METHODS_PATH"}
    env["CDPR_BENCH_CACHE"] = str(tmp_path / "cache")
    return env


def registry_listing(env: dict, cwd: Path, *method_files: Path) -> bytes:
    done = subprocess.run([sys.executable, "-c", REGISTRY_LISTING, *map(str, method_files)],
                          cwd=cwd, env=env, capture_output=True, timeout=120, check=True)
    return done.stdout


def listing(env: dict, cwd: Path, *args: str) -> tuple[subprocess.CompletedProcess, bool]:
    """``cdpr-bench methods ARGS`` as a new process, and whether it imported numpy (built the
    list, rather than read it from the cache)."""
    done = subprocess.run([sys.executable, "-X", "importtime", "-m", "benchmarks.cli", "methods", *args],
                          cwd=cwd, env=env, capture_output=True, timeout=120, check=False)
    imported = {line.split(b"|")[-1].strip() for line in done.stderr.splitlines() if line.startswith(b"import time:")}
    return done, b"numpy" in imported


def edit_keeping_mtime(path: Path, old: str, new: str) -> None:
    """Replace ``old`` by ``new`` in ``path`` and set its modification time back: only the bytes
    can tell the change."""
    before = path.stat()
    text = path.read_text()
    assert old in text
    path.write_text(text.replace(old, new))
    os.utime(path, ns=(before.st_atime_ns, before.st_mtime_ns))


def test_the_cached_listing_is_the_registrys_byte_for_byte(listing_env, project, tmp_path):
    built, built_imports = listing(listing_env, project)
    cached, cached_imports = listing(listing_env, project)
    assert built.returncode == cached.returncode == 0
    assert built_imports and not cached_imports  # the second one read the cache
    assert built.stdout == cached.stdout == registry_listing(listing_env, project)
    folder = tmp_path / "cache" / "listing"
    assert os.stat(folder).st_mode & 0o777 == 0o700
    assert {os.stat(f).st_mode & 0o777 for f in folder.iterdir()} == {0o600}


def test_an_edited_method_module_is_listed_at_once(listing_env, project):
    listing(listing_env, project)
    assert not listing(listing_env, project)[1]
    edit_keeping_mtime(project / "methods" / "scipy_lsq.py", LSQ_SUMMARY, "EDITED least_squares")
    edited, imports = listing(listing_env, project)
    assert imports and b"EDITED least_squares" in edited.stdout and LSQ_SUMMARY.encode() not in edited.stdout
    assert edited.stdout == registry_listing(listing_env, project)
    again, imports = listing(listing_env, project)
    assert not imports and again.stdout == edited.stdout


def test_method_files_are_listed_and_their_edits_seen(listing_env, project, tmp_path):
    example = project / "methods" / "external" / "python_lm.toml"
    given = tmp_path / "lm.toml"
    shutil.copy2(example, given)
    first, _ = listing(listing_env, project, "--method-file", str(given))
    hit, imports = listing(listing_env, project, "--method-file", str(given))
    assert not imports and hit.stdout == first.stdout == registry_listing(listing_env, project, given)
    assert any(line.split()[0] == b"python-lm" for line in hit.stdout.splitlines())
    edit_keeping_mtime(given, 'summary = "', 'summary = "EDITED ')
    edited, imports = listing(listing_env, project, "--method-file", str(given))
    assert imports and b"EDITED Levenberg" in edited.stdout

    folder = tmp_path / "more"
    folder.mkdir()
    shutil.copy2(example, folder / "a.toml")
    env = {**listing_env, "CDPR_BENCH_METHODS_PATH": str(folder)}
    listing(env, project)
    assert not listing(env, project)[1]
    (folder / "b.toml").write_text(example.read_text().replace('name = "python-lm"', 'name = "python-lm-2"'))
    added, imports = listing(env, project)
    assert imports and added.stdout == registry_listing(env, project)
    assert {b"python-lm", b"python-lm-2"} <= {line.split()[0] for line in added.stdout.splitlines()}
    shutil.rmtree(folder)
    gone, _ = listing(env, project)
    refusal = [line for line in gone.stderr.splitlines() if not line.startswith(b"import time:")]
    assert gone.returncode == 2 and len(refusal) == 1 and b"is not a folder" in refusal[0]


def test_a_damaged_or_foreign_cache_entry_is_rebuilt(listing_env, project, tmp_path):
    truth = registry_listing(listing_env, project)
    listing(listing_env, project)
    (entry,) = (tmp_path / "cache" / "listing").glob("*.json")
    good = entry.read_bytes()
    context = json.loads(good)["context"]  # the listing process's, so that its verdict is reproduced here
    assert _methods_listing._cached(entry, context) == truth.decode()

    def rewritten(**changes):
        return lambda: write_verified(entry, json.dumps({**json.loads(good), **changes}).encode())

    damages = {
        "truncated": lambda: entry.write_bytes(good[:-10]),
        "writable by others": lambda: entry.chmod(0o666),
        "another layout": rewritten(format=0),
        "another context": rewritten(context={**context, "python": ["2.7"]}),
        "another digest": rewritten(digest="0" * 64),
        "listing not text": rewritten(listing=["scipy-lsq"]),
        "sources not paths": rewritten(sources=[1]),
        "no digest, a source unreadable": rewritten(digest=None, sources=[str(tmp_path / "nowhere.py")]),
    }
    for name, damage in damages.items():
        write_verified(entry, good)
        damage()
        assert _methods_listing._cached(entry, context) is None, name
    rebuilt, imports = listing(listing_env, project)  # after the last damage
    assert imports and rebuilt.stdout == truth
    done, imports = listing(listing_env, project)
    assert not imports and done.stdout == truth


def test_a_package_installed_later_with_an_entry_point_is_listed(listing_env, project, tmp_path):
    """A distribution appears on the path, announcing a method of its module; then that module
    is edited."""
    site = tmp_path / "site"
    site.mkdir()
    (site / "toy_plugin.py").write_text(
        "from methods.core.base import Method, Param\n\n\n"
        "class Plugin(Method):\n"
        "    name = 'toy-plugin'\n"
        "    summary = 'a method announced by an entry point'\n"
        "    params = {'knob': Param(3, 'a parameter')}\n"
    )
    env = {**listing_env, "PYTHONPATH": str(site)}
    listing(env, project)
    assert not listing(env, project)[1]
    dist = site / "toy_plugin-1.0.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: toy-plugin\nVersion: 1.0\n")
    (dist / "entry_points.txt").write_text("[cdpr_bench.methods]\ntoy-plugin = toy_plugin:Plugin\n")
    installed, imports = listing(env, project)
    assert imports and installed.stdout == registry_listing(env, project)
    assert b"toy-plugin     a method announced by an entry point [knob=3]" in installed.stdout.splitlines()
    edit_keeping_mtime(site / "toy_plugin.py", "Param(3,", "Param(4,")
    edited, imports = listing(env, project)
    assert imports and b"[knob=4]" in edited.stdout
