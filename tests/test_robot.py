"""Robot files: the bundled robots load, and malformed files fail with errors naming the field."""

import math
import tomllib
from importlib import resources

import numpy as np
import pytest

from problem import model, scoring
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


@pytest.mark.parametrize(
    "mutate, field",
    [
        (lambda d: d.update(anchors=[[1.0, 1.0, 3.0]] * 4), "'anchors' rows 1 and 2 are the same point"),
        (lambda d: d["attachments"].__setitem__(3, list(d["attachments"][1])), "'attachments' rows 2 and 4 are"),
        (lambda d: d.update(anchors=[[k, k, 3] for k in range(4)]), "'anchors' has all its points on one line"),
        (lambda d: d.update(attachments=[[x, 0, 0] for x in (-0.15, 0, 0.1, 0.15)]), "'attachments' has all its"),
        (lambda d: d.update(mass=10**400), "'mass' must be a finite number of magnitude at most 1e\\+06"),
        (lambda d: d.update(gravity=1e300), "'gravity' must be a finite number of magnitude at most"),
        (lambda d: d.update(mass=1e-300), "'mass' must be at least 1e-06"),
        (lambda d: d.update(center_of_gravity=[0, 0, math.nan]), "'center_of_gravity': each entry must be a finite"),
        (lambda d: d["anchors"][0].__setitem__(0, 2**1100), "'anchors' row 1: each entry must be a finite number"),
        (lambda d: d["bounds"].update(tension_max=float("inf")), "'tension_max' must be a finite number"),
    ],
)
def test_degenerate_or_overflowing_robot_names_the_field(mutate, field):
    """Repeated or collinear points, and numbers whose squares or m g overflow, are refused."""
    data = _paper_data()
    mutate(data)
    with pytest.raises(RobotFileError, match=field):
        robot_from_dict(data, "test robot")


def test_m_g_of_the_largest_accepted_robot_is_finite():
    data = _paper_data()
    data.update(mass=1e6, gravity=1e6)
    assert np.isfinite(robot_from_dict(data).weight)


@pytest.mark.parametrize(
    "content, message",
    [
        (b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR\xff\xfe", "not UTF-8 text"),
        (b"name = 'x'\n" + b"#" * (2 << 20), "larger than"),
        (b"a = " + b"[" * 5000 + b"]" * 5000, "not valid TOML"),
        (b"mass = 1" + b"0" * 400 + b"\n", "field 'name'"),
    ],
)
def test_binary_oversized_or_absurd_robot_files_are_refused(tmp_path, content, message):
    path = tmp_path / "robot.toml"
    path.write_bytes(content)
    with pytest.raises(RobotFileError, match=message):
        load_robot(path)


def test_huge_toml_integer_is_a_clean_error(tmp_path):
    text = resources.files("problem").joinpath("robots").joinpath("paper.toml").read_text()
    path = tmp_path / "robot.toml"
    path.write_text(text.replace("mass = 0.3", "mass = 3" + "0" * 400))
    with pytest.raises(RobotFileError, match="'mass' must be a finite number"):
        load_robot(path)


def test_unreadable_paths_are_clean_errors(tmp_path):
    with pytest.raises(RobotFileError, match="does not exist"):
        load_robot(tmp_path)  # a folder
    with pytest.raises(RobotFileError, match="does not exist"):
        load_robot("robot\x00.toml")


def test_an_attachment_on_the_platform_z_axis_gives_full_jacobians_and_a_stability_verdict():
    """psi does not move an attachment on the platform's z axis, so dl_4/dpsi is zero whatever z is:
    CasADi leaves that entry out of the symbolic Jacobian, and the compiled Functions must still
    hand out full (n, 6) and (6, 6) matrices (this crashed 'poses', 'solve' and 'equilibria')."""
    data = _paper_data()
    data["attachments"][3] = [0.0, 0.0, 0.05]
    robot = robot_from_dict(data)
    pose = np.array([1.4, 1.6, 2.0, 0.2, -0.1, 0.3])
    z = np.concatenate([pose, np.full(4, robot.weight / 4)])
    (dl_dq,) = model.evaluate_at(robot, "length_jacobian", z)
    step, lengths = 1e-6, model.inverse_kinematics
    numeric = np.column_stack([
        (lengths(robot, pose + step * e) - lengths(robot, pose - step * e)) / (2 * step) for e in np.eye(6)
    ])
    np.testing.assert_allclose(dl_dq, numeric, atol=1e-8)
    assert dl_dq[3, 5] == 0.0
    (hess,) = model.evaluate_at(robot, "lagrangian_hessian", z, z[6:])

    def potential(q):  # m g Z + sum f_i l_i(q), the centre of gravity at the platform origin
        return robot.weight * q[2] + z[6:] @ model.inverse_kinematics(robot, q)

    h, eye = 1e-4, np.eye(6)
    numeric_hess = np.array([
        [(potential(pose + h * a + h * b) - potential(pose + h * a - h * b) - potential(pose - h * a + h * b)
          + potential(pose - h * a - h * b)) / (4 * h * h) for b in eye]
        for a in eye
    ])
    np.testing.assert_allclose(hess, numeric_hess, atol=1e-5)
    assert scoring.stability(robot, z).classification in (scoring.STABLE, scoring.UNSTABLE, scoring.DEGENERATE)
