"""Robot files: the bundled robots load, and malformed files fail with errors naming the field."""

import tomllib
from importlib import resources

import numpy as np
import pytest

from problem.errors import RobotFileError
from problem.robot import bundled_robot_names, load_robot, robot_from_dict


def _paper_data() -> dict:
    return tomllib.loads(resources.files("problem").joinpath("robots").joinpath("paper.toml").read_text())


def test_paper_robot_is_the_default_and_matches_the_paper(paper):
    default = load_robot()
    assert default.name == "paper" and default.n_cables == 4
    np.testing.assert_array_equal(paper.anchors, [[0, 3, 3], [3, 3, 3], [3, 0, 3], [0, 0, 3]])
    np.testing.assert_array_equal(paper.attachments[:, :2], 0.15 * np.array([[-1, 1], [1, 1], [1, -1], [-1, -1]]))
    assert paper.weight == pytest.approx(0.3 * 9.8)
    np.testing.assert_array_equal(paper.bounds.lower, [0, 0, 0, -1.0472, -1.0472, -1.0472, 0, 0, 0, 0])
    np.testing.assert_array_equal(paper.bounds.upper, [3, 3, 3, 1.0472, 1.0472, 1.0472, 10, 10, 10, 10])


def test_other_bundled_robots_differ_from_the_paper():
    names = bundled_robot_names()
    assert {"paper", "gantry3", "hall6"} <= set(names)
    for name in ("gantry3", "hall6"):
        robot = load_robot(name)
        assert robot.n_cables != 4
        assert robot.center_of_gravity[2] < 0, "centre of gravity below the attachments"
        assert robot.mass != 0.3


def test_a_robot_file_path_loads(tmp_path):
    path = tmp_path / "copy.toml"
    path.write_text(resources.files("problem").joinpath("robots").joinpath("paper.toml").read_text())
    assert load_robot(path).n_cables == 4


@pytest.mark.parametrize(
    "mutate, field",
    [
        (lambda d: d.pop("mass"), "'mass' is missing"),
        (lambda d: d.update(mass=-1.0), "'mass' must be > 0"),
        (lambda d: d.update(mass="heavy"), "'mass' must be a finite number"),
        (lambda d: d["anchors"].pop(), "'attachments' has 4 rows but 'anchors' has 3"),
        (lambda d: d["anchors"][1].pop(), "'anchors' row 2 must be 3 numbers"),
        (lambda d: d.update(anchors=d["anchors"][:2], attachments=d["attachments"][:2]), "3 to 6 cables"),
        (lambda d: d["bounds"].update(tension_min=-1.0), "'tension_min' must be >= 0"),
        (lambda d: d["bounds"].update(position_min=[0, 0]), "'position_min' must be a list of 3"),
        (lambda d: d["bounds"].update(angle_max=[-2.0, 1.0, 1.0]), "'angle_min' must be below 'angle_max'"),
        (lambda d: d.pop("bounds"), "table 'bounds' is missing"),
        (lambda d: d.update(name=""), "'name' must be a non-empty string"),
    ],
)
def test_malformed_robot_names_the_field(mutate, field):
    data = _paper_data()
    mutate(data)
    with pytest.raises(RobotFileError, match=field.replace("(", r"\(").replace(")", r"\)")):
        robot_from_dict(data, "test robot")


def test_invalid_toml_and_missing_file(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("name = [unclosed")
    with pytest.raises(RobotFileError, match="not valid TOML"):
        load_robot(bad)
    with pytest.raises(RobotFileError, match="does not exist"):
        load_robot(tmp_path / "none.toml")
