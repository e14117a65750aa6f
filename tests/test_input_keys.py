"""Input files refuse what they do not understand: an unknown or misspelled key of a robot file,
a suite budgets file or a method file is named with the nearest known key, one line, exit 2;
a missing required key names the unknown keys beside it (issue 22)."""

from __future__ import annotations

import re
import subprocess
import sys
import tomllib
from importlib import resources
from pathlib import Path

import pytest

from benchmarks.suites.loading import SuiteError, load_budgets
from methods.core import external_method
from methods.core.base import Method, MethodError
from methods.core.method_files import read_method_file
from problem.errors import RobotFileError
from problem.robot import load_robot, robot_from_dict

PAPER = resources.files("problem").joinpath("robots").joinpath("paper.toml").read_text()


def _robot_file(tmp_path: Path, old: str, new: str) -> Path:
    """The paper robot's file with one line's start replaced (a user's edit)."""
    assert re.search(f"^{re.escape(old)}", PAPER, flags=re.M), old
    path = tmp_path / "mine.toml"
    path.write_text(re.sub(f"^{re.escape(old)}", new, PAPER, count=1, flags=re.M))
    return path


@pytest.mark.parametrize(
    "old, new, table, nearest",
    [
        ("center_of_gravity", "centre_of_gravity", "", "center_of_gravity"),
        ("gravity", "gravty", "", "gravity"),
        ("description", "descripton", "", "description"),
        ("tension_min", "tensionmin", " [bounds]", "tension_min"),
        ("psi_min", "psi_mn", " [sampling]", "psi_min"),
        ("position_max = [2.6", "positon_max = [2.6", " [sampling]", "position_max"),
    ],
)
def test_a_misspelled_robot_key_is_refused_with_the_file_the_key_and_the_nearest_known_key(
    tmp_path, old, new, table, nearest
):
    """Before, each of these was ignored and its default used (the centre of gravity at the
    origin, the sampling box's default, no lower tension bound)."""
    path = _robot_file(tmp_path, old, new)
    key = new.split(" ")[0]
    message = f"robot file '{path}'{table}: unknown key '{key}' (did you mean '{nearest}'?)"
    with pytest.raises(RobotFileError, match=re.escape(message)):
        load_robot(path)


def test_a_missing_required_key_names_the_unknown_key_beside_it(tmp_path):
    path = _robot_file(tmp_path, "mass = 0.3", "mas = 5.0")
    with pytest.raises(RobotFileError) as caught:
        load_robot(path)
    assert str(caught.value) == (
        f"robot file '{path}': field 'mass' is missing (unknown key 'mas' beside it: did you mean 'mass' for 'mas'?)"
    )
    path = _robot_file(tmp_path, "[bounds]", "[bound]")
    with pytest.raises(RobotFileError, match=r"table 'bounds' is missing \(unknown key 'bound' beside it"):
        load_robot(path)


def test_an_unknown_key_nothing_resembles_lists_the_known_keys():
    data = tomllib.loads(PAPER)
    data["bounds"]["zzz"] = 1.0
    with pytest.raises(RobotFileError) as caught:
        robot_from_dict(data, "robot x")
    assert str(caught.value).startswith("robot x [bounds]: unknown key 'zzz' (known keys: position_min, position_max")
    data = tomllib.loads(PAPER)
    data["sampling"]["line\nbreak"] = 1.0  # a quoted TOML key may hold anything: the message stays one line
    with pytest.raises(RobotFileError) as caught:
        robot_from_dict(data, "robot x")
    assert "\n" not in str(caught.value) and "'line\\nbreak'" in str(caught.value)


def test_every_key_of_the_bundled_robots_is_known():
    """The schema's known keys are the ones the bundled files use (plus the optional ones)."""
    folder = resources.files("problem").joinpath("robots")
    for entry in folder.iterdir():
        if entry.name.endswith(".toml"):
            load_robot(entry.name[: -len(".toml")])


def test_the_cli_prints_one_line_and_exits_2_for_a_misspelled_robot_key(tmp_path):
    path = _robot_file(tmp_path, "center_of_gravity", "centre_of_gravity")
    done = subprocess.run(
        [sys.executable, "-m", "benchmarks.cli", "poses", "--robot", str(path), "--count", "1", "--seed", "1",
         "--out", str(tmp_path / "p.csv")],
        capture_output=True, text=True, timeout=300,
    )
    assert done.returncode == 2 and not (tmp_path / "p.csv").exists()
    assert done.stderr.strip().splitlines() == [
        f"cdpr-bench poses: error: robot file '{path}': unknown key 'centre_of_gravity' "
        "(did you mean 'center_of_gravity'?)"
    ]


METHOD_FILE = """name = "mine"
summary = "a test method"
iteration_meaning = "steps"
command = ["python3", "mine.py"]
"""


def _method_file(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "mine.toml"
    path.write_text(text)
    return path


def test_a_misspelled_method_file_key_is_refused_with_the_nearest_known_key(tmp_path):
    path = _method_file(tmp_path, METHOD_FILE + "[parms]\ntol = 1e-10\n")
    with pytest.raises(MethodError) as caught:
        read_method_file(path)
    assert str(caught.value) == f"method file {path.resolve()}: unknown key 'parms' (did you mean 'params'?)"
    path = _method_file(tmp_path, METHOD_FILE.replace("summary", "sumary"))
    with pytest.raises(MethodError) as caught:
        read_method_file(path)
    assert str(caught.value).endswith(
        "field 'summary' is missing (unknown key 'sumary' beside it: did you mean 'summary' for 'sumary'?)"
    )


def test_an_oversized_method_file_is_refused(tmp_path):
    """A 20 MB summary was read whole and accepted."""
    path = _method_file(tmp_path, METHOD_FILE.replace('"a test method"', '"' + "x" * (2 << 20) + '"'))
    with pytest.raises(MethodError, match=f"method file {re.escape(str(path.resolve()))} is larger than 1048576 bytes"):
        read_method_file(path)


@pytest.mark.parametrize(
    "value, message",
    [
        ("1e10", "must lie in [0, 0.0001], got 10000000000.0"),  # claimed convergence at Delta 3.89
        ("1e-3", "must lie in [0, 0.0001], got 0.001"),  # claimed success 4.7 mm off
        ("-843", "must lie in [0, 0.0001], got -843"),
        ("inf", "must be finite, got inf"),
        ("true", "must be of type float, got True"),
        ('"abc"', "must be of type float, got 'abc'"),  # a ValueError traceback at the first run
    ],
)
def test_a_method_file_tolerance_no_param_could_give_is_refused(tmp_path, value, message):
    path = _method_file(tmp_path, METHOD_FILE + f"[params]\ntol = {value}\n")
    with pytest.raises(MethodError) as caught:
        read_method_file(path)
    assert str(caught.value) == f"method file {path.resolve()}: [params] parameter 'tol' {message}"


def test_every_method_file_default_is_checked_like_a_param_value(tmp_path):
    refused = (("big = 9223372036854775808", "'big' must fit in 64 bits"), ("x = nan", "'x' must be finite"))
    for line, message in refused:
        with pytest.raises(MethodError, match=message):
            read_method_file(_method_file(tmp_path, METHOD_FILE + f"[params]\n{line}\n"))
    declaration = read_method_file(_method_file(tmp_path, METHOD_FILE + "[params]\ntol = 0\nmode = 'fast'\n"))
    params = external_method.method_class(declaration).params
    assert params["tol"].default == 0.0 and type(params["tol"].default) is float
    assert params["tol"].high == Method.tolerance, "no method file may judge more loosely than the bundled methods"
    assert params["mode"].default == "fast"


def test_solve_refuses_a_loose_method_file_tolerance_in_one_line(tmp_path):
    path = _method_file(tmp_path, METHOD_FILE + "[params]\ntol = 1e10\n")
    done = subprocess.run(
        [sys.executable, "-m", "benchmarks.cli", "solve", "--method-file", str(path), "--method", "mine", "--json",
         "--lengths", "2.3523", "3.4806", "2.9890", "1.6611"],
        capture_output=True, text=True, timeout=300,
    )
    assert done.returncode == 2 and done.stdout == ""
    assert done.stderr.strip().splitlines() == [
        f"cdpr-bench solve: error: method file {path.resolve()}: [params] parameter 'tol' must lie in [0, 0.0001], "
        "got 10000000000.0"
    ]


@pytest.mark.parametrize(
    "text, message",
    [
        ("[file.newtn]\nmax_iterations = 5\n", "[file]: unknown key 'newtn' (did you mean 'newton'?)"),
        ("[file]\nrepeat = 2\n", "[file]: unknown key 'repeat' (did you mean 'repeats'?)"),
        ("[file]\nparms = { start = 'random' }\n", "[file]: unknown key 'parms' (did you mean 'params'?)"),
        ("[file.paper-ga]\nmax_iteration = 5\n", "[file.paper-ga]: unknown key 'max_iteration' (did you mean"),
        ("[file.newton]\nparams = { strat = 'random' }\n",
         "[file.newton]: method 'newton': unknown parameter 'strat' (did you mean 'start'?)"),
        ("[file.newton]\nvariants = [{ start = 'rand' }]\n", "parameter 'start' must be one of centre, random"),
        ("[file]\n[standrad]\nrepeats = 2\n", "unknown key 'standrad' (did you mean 'standard'?)"),
        ("[file]\n[file.newton]\n", ""),
    ],
)
def test_a_budgets_file_refuses_what_it_does_not_understand(tmp_path, text, message):
    """A misspelled method table or suite table was ignored and its methods got the default budget."""
    path = tmp_path / "budgets.toml"
    path.write_text(text)
    if not message:
        assert load_budgets("file", path)[0]["newton"].repeats == 1
        return
    with pytest.raises(SuiteError) as caught:
        load_budgets("file", path)
    assert str(caught.value).startswith(f"budget file '{path}'") and message in str(caught.value)


def test_an_oversized_budgets_file_is_refused(tmp_path):
    path = tmp_path / "budgets.toml"
    path.write_text("[file]\n" + "# padding\n" * 200_000)
    with pytest.raises(SuiteError, match="is larger than 1048576 bytes"):
        load_budgets("file", path)


def test_a_misspelled_solve_parameter_names_the_nearest_one():
    from methods.core.registry import method_class

    with pytest.raises(MethodError, match=r"no parameter 'strat' \(did you mean 'start'\?\)"):
        method_class("newton").resolve_params({"strat": "random"})
