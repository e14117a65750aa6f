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
