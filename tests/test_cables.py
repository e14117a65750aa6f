"""Real cables (problem/cables.py): swivel pulleys and elastic cables, their robot-file schema,
the bundled real prototypes, the ``lengths`` command and round trips through the solvers.

The pulley model is checked against an independent construction written here from the issue's
definitions by plane geometry (the tangent from A to the roller, the wrap measured from D), not
from the module's formulas.
"""

from __future__ import annotations

import dataclasses
import json
import math
import tomllib
from importlib import resources

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from benchmarks.cli import main
from methods.core.registry import make_method
from problem import model
from problem.cables import CableModel
from problem.dk import DKProblem
from problem.equilibria.polynomial import UnsupportedRobotError, check_supported
from problem.errors import RobotFileError
from problem.poses import generate_poses
from problem.robot import load_robot, robot_from_dict
from problem.slack import generate_slack_cases, slack_cable_of
from problem.statics import TensionSolver

REAL = ("irma4u", "grab3", "irma4u-elastic", "grab3-elastic")


def _pulley_reference(point, axis, reference, radius, attached):
    """Length, swivel, wrap and pull direction of one cable by plane geometry (numpy only).

    In the swivel plane spanned by u (towards A) and the axis z, with D at the origin the roller's
    centre is C = (r, 0); the cable arrives at D (angle pi seen from C) running along +z and wraps
    the roller clockwise, so a point of contact at angle a has the running direction
    (sin a, -cos a). It leaves at the tangent point T from which that direction points at A.
    """
    x, z = np.asarray(reference), np.asarray(axis)
    y = np.cross(z, x)
    d = np.asarray(attached) - np.asarray(point)
    swivel = math.atan2(y @ d, x @ d)
    u = (x @ d * x + y @ d * y) / math.hypot(x @ d, y @ d)
    a_plane = np.array([u @ d - radius, z @ d])  # A seen from C, in (u, z)
    dist = np.linalg.norm(a_plane)
    span = math.sqrt(dist**2 - radius**2)
    gamma = math.atan2(a_plane[1], a_plane[0])
    for angle in (gamma + math.acos(radius / dist), gamma - math.acos(radius / dist)):
        contact = radius * np.array([math.cos(angle), math.sin(angle)])
        if (a_plane - contact) @ np.array([math.sin(angle), -math.cos(angle)]) > 0:
            break
    wrap = (math.pi - angle) % (2 * math.pi)
    leave = np.asarray(point) + radius * u + contact[0] * u + contact[1] * z
    return span + radius * wrap, swivel, wrap, (leave - attached) / span


def _attached(robot, pose):
    """A_i = X + R B_i as columns (3, n), R = Rx Ry Rz (scipy's intrinsic 'XYZ')."""
    return pose[:3, None] + Rotation.from_euler("XYZ", pose[3:6]).as_matrix() @ robot.attachments.T


def _random_poses(robot, count, seed):
    rng = np.random.default_rng(seed)
    lo = np.r_[robot.sampling_position_min, [robot.sampling_angles[a][0] for a in ("theta", "phi", "psi")]]
    hi = np.r_[robot.sampling_position_max, [robot.sampling_angles[a][1] for a in ("theta", "phi", "psi")]]
    return lo + rng.random((count, 6)) * (hi - lo)


def _with_tensions(robot, poses, seed):
    rng = np.random.default_rng(seed)
    return np.hstack([poses, rng.uniform(10, 200, (len(poses), robot.n_cables))])


@pytest.mark.parametrize("name", ["irma4u", "grab3"])
def test_pulleys_match_an_independent_construction(name):
    robot = load_robot(name)
    p = robot.pulleys
    for pose in _random_poses(robot, 20, seed=1):
        attached = _attached(robot, pose)
        wrench, _ = model.wrench(robot, pose)
        swivel, wrap = model.pulley_angles(robot, pose)
        lengths = model.inverse_kinematics(robot, pose)
        for i in range(robot.n_cables):
            ref = _pulley_reference(p.points[i], p.axes[i], p.references[i], p.radii[i], attached[:, i])
            assert lengths[i] == pytest.approx(ref[0], rel=1e-12)
            assert swivel[i] == pytest.approx(ref[1], abs=1e-12)
            assert wrap[i] == pytest.approx(ref[2], abs=1e-12)
            np.testing.assert_allclose(wrench[:3, i], ref[3], atol=1e-12)


def _paper_on_pulleys(radius: float) -> dict:
    """The paper's robot file with a pulley of ``radius`` at each anchor."""
    text = resources.files("problem").joinpath("robots/paper.toml").read_text()
    data = tomllib.loads(text)
    anchors = data.pop("anchors")
    axis = [0.0, 0.0, -1.0]
    data["pulleys"] = [dict(point=a, axis=axis, reference=[1.0, 0.0, 0.0], radius=radius) for a in anchors]
    return data


def test_zero_radius_is_the_point_anchor(paper):
    robot = robot_from_dict(_paper_on_pulleys(0.0))
    z = np.r_[_random_poses(paper, 1, seed=2)[0], 1.0, 2.0, 3.0, 4.0]
    lengths = model.inverse_kinematics(paper, z[:6]) * 1.01
    np.testing.assert_allclose(model.residuals(robot, z, lengths), model.residuals(paper, z, lengths), atol=1e-13)
    np.testing.assert_allclose(model.jacobians(robot, z), model.jacobians(paper, z), atol=1e-12)


def test_infinite_stiffness_is_the_ideal_cable(paper):
    stiff = dataclasses.replace(paper, cables=CableModel("elastic", np.full(4, np.inf)))
    z = np.r_[_random_poses(paper, 1, seed=3)[0], 1.0, 2.0, 3.0, 4.0]
    lengths = model.inverse_kinematics(paper, z[:6])
    np.testing.assert_allclose(model.residuals(stiff, z, lengths), model.residuals(paper, z, lengths), atol=1e-15)
    np.testing.assert_allclose(model.jacobian_at(stiff, z), model.jacobians(paper, z), atol=1e-12)


def test_elastic_lengths_are_unstrained():
    robot = load_robot("irma4u-elastic")
    z = _with_tensions(robot, _random_poses(robot, 5, seed=4), seed=4)
    stretched = model.inverse_kinematics(robot, z[:, :6])
    expected = stretched / (1 + z[:, 6:] / robot.cables.stiffness)
    np.testing.assert_allclose(model.given_lengths(robot, z), expected, rtol=1e-14)


@pytest.mark.parametrize("name", REAL)
def test_jacobians_match_finite_differences(name):
    robot = load_robot(name)
    z0 = _with_tensions(robot, _random_poses(robot, 3, seed=5), seed=5)
    lengths = model.inverse_kinematics(robot, z0[0, :6])
    batch = model.jacobians(robot, z0)
    for z, jac in zip(z0, batch, strict=True):
        step = 1e-6 * np.maximum(1.0, np.abs(z))
        numeric = np.column_stack([
            (model.residuals(robot, z + h, lengths) - model.residuals(robot, z - h, lengths)) / (2 * h[k])
            for k, h in enumerate(np.diag(step))
        ])
        np.testing.assert_allclose(jac, numeric, rtol=1e-6, atol=1e-6)
        np.testing.assert_allclose(model.jacobian_at(robot, z), jac, atol=1e-12)


@pytest.mark.parametrize("name", REAL)
def test_generated_poses_are_equilibria_of_the_model(name):
    robot = load_robot(name)
    statics = TensionSolver(robot)
    for case in generate_poses(robot, 3, seed=6):
        assert np.max(np.abs(model.residuals(robot, case.truth, case.lengths))) < 1e-8
        assert statics.solve(case.truth[:6]).certified
        pose, tensions = case.truth[:6], case.truth[6:]
        attached = _attached(robot, pose)
        p = robot.pulleys
        geometric = [_pulley_reference(p.points[i], p.axes[i], p.references[i], p.radii[i], attached[:, i])[0]
                     for i in range(robot.n_cables)]
        stretch = 1 + tensions / robot.cables.stiffness if robot.cables.elastic else 1.0
        np.testing.assert_allclose(case.lengths, np.array(geometric) / stretch, rtol=1e-12)


@pytest.mark.parametrize("name", ["irma4u", "irma4u-elastic", "grab3", "grab3-elastic"])
@pytest.mark.parametrize("method", ["scipy-lsq", "newton"])
def test_round_trip_through_the_solvers(name, method):
    """poses -> lengths -> solve reaches the pose, warm-started 2 cm, 0.02 rad and 10 % of the
    tensions away (from the bounds' centre these methods miss some IRMA4U poses on its
    point-anchor twin too: a property of their start, not of the cable model)."""
    robot = load_robot(name)
    step = make_method(method).stepper(robot)
    rng = np.random.default_rng(8)
    for case in generate_poses(robot, 3, seed=7):
        offset = np.r_[rng.uniform(-0.02, 0.02, 6), rng.uniform(-0.1, 0.1, robot.n_cables) * case.truth[6:]]
        answer, _ = step(case.lengths, case.truth + offset)
        np.testing.assert_allclose(answer[:6], case.truth[:6], atol=1e-8)
        assert np.max(np.abs(model.residuals(robot, answer, case.lengths))) < 1e-8


def test_the_oracle_refuses_real_cables():
    for name in REAL:
        with pytest.raises(UnsupportedRobotError, match="the (polynomial )?oracle (supports|covers) ideal"):
            check_supported(load_robot(name))


def _bad(data: dict, match: str) -> None:
    with pytest.raises(RobotFileError, match=match) as caught:
        robot_from_dict(data)
    assert "\n" not in str(caught.value)


def test_bad_pulleys_are_refused_naming_the_field():
    good = _paper_on_pulleys(0.03)
    robot_from_dict(good)
    for key, value, match in (
        ("axis", [0.0, 0.0, -1.0 + 1e-8], "'axis' must be a unit vector"),
        ("reference", [0.6, 0.0, 0.8], "'reference' must be orthogonal"),
        ("radius", -0.01, "'radius' must be >= 0"),
        ("radius", 1.5, "'radius' 1.5 reaches beyond the frame"),
        ("raduis", 0.03, "unknown key 'raduis' \\(did you mean 'radius'\\?\\)"),
    ):
        data = _paper_on_pulleys(0.03)
        data["pulleys"][1][key] = value
        _bad(data, match)
    data = _paper_on_pulleys(0.03)
    data["pulleys"].pop()
    _bad(data, "3 \\[\\[pulleys\\]\\] tables for 4 cables")
    _bad({**_paper_on_pulleys(0.03), "anchors": good["pulleys"][0]["point"]}, "either 'anchors' or \\[\\[pulleys\\]\\]")


def test_bad_cable_models_are_refused_naming_the_field(paper):
    text = resources.files("problem").joinpath("robots/paper.toml").read_text()
    for cables, match in (
        (dict(model="elastic", stiffness=-2.0e5), "'stiffness' must be > 0"),
        (dict(model="elastic"), "field 'stiffness' is missing"),
        (dict(model="elastc", stiffness=2.0e5), "did you mean 'elastic'"),
        (dict(model="sagging", stiffness=2.0e5), "field 'weight' is missing"),
        (dict(model="elastic", stifness=2.0e5), "unknown key 'stifness' \\(did you mean 'stiffness'\\?\\)"),
        (dict(model="ideal", stiffness=2.0e5), "'stiffness' needs model"),
        (dict(model="elastic", stiffness=[1.0, 2.0]), "'stiffness' must be a list of 4 numbers"),
    ):
        _bad({**tomllib.loads(text), "cables": cables}, match)
    per_cable = robot_from_dict({**tomllib.loads(text), "cables": dict(model="elastic", stiffness=[1, 2, 3, 4.0])})
    np.testing.assert_array_equal(per_cable.cables.stiffness, [1, 2, 3, 4])


def test_lengths_command(capsys):
    pose = ["0.1", "-0.2", "0.9", "0.05", "-0.02", "0.1"]
    assert main(["lengths", "--robot", "irma4u-elastic", "--pose", *pose, "--tensions", "10", "20", "30", "40",
                 "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    robot = load_robot("irma4u-elastic")
    z = np.r_[np.array(pose, float), 10, 20, 30, 40]
    np.testing.assert_allclose(out["lengths"], model.given_lengths(robot, z), rtol=1e-15)
    assert len(out["swivel"]) == len(out["wrap"]) == 4
    assert main(["lengths", "--robot", "paper", "--pose", "1.5", "1.5", "1", "0", "0", "0", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["swivel"] is None and out["wrap"] is None
    np.testing.assert_allclose(out["lengths"], model.inverse_kinematics(load_robot("paper"), [1.5, 1.5, 1, 0, 0, 0]))


@pytest.mark.parametrize("args, message", [
    (["--robot", "irma4u-elastic", "--pose", "0", "0", "0.9", "0.3", "0", "0"], "no equilibrium"),
    (["--robot", "paper", "--pose", "1", "1", "1", "0", "0", "0", "--tensions", "1", "2"], "2 values"),
    (["--robot", "paper", "--pose", "1", "1", "1", "0", "0", "nan"], "6 finite numbers"),
    (["--robot", "paper", "--pose", "1", "1", "1", "0", "0", "0", "--tensions", "1", "2", "-3", "4"], ">= 0"),
    (["--robot", "irma4u", "--pose", "0.99", "-1.08", "1.563", "0", "0", "0"], "inside its pulley's roller"),
])
def test_lengths_command_refuses_bad_input_in_one_line(capsys, args, message):
    assert main(["lengths", *args, "--json"]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and "\n" not in err


def test_reachable_lengths_of_a_stretching_cable_are_accepted():
    """A soft elastic cable near its pulley pays out less than the geometric nearest span (0.21 m
    here): the reach check allows for the stretch (and the pulley's arc) instead of refusing it."""
    text = resources.files("problem").joinpath("robots/irma4u-elastic.toml").read_text()
    data = tomllib.loads(text)
    data["cables"]["stiffness"] = 1000.0
    robot = robot_from_dict(data)
    z = np.r_[0.8, 0.9, 1.5, 0.0, 0.0, 0.0, 500.0, 500.0, 500.0, 500.0]
    lengths = model.given_lengths(robot, z)
    assert lengths[1] < 0.2
    np.testing.assert_array_equal(DKProblem(robot, lengths).lengths, lengths)


@pytest.mark.parametrize("method", ["casadi-ipopt", "casadi-rootfinder", "energy-ipopt"])
def test_a_robot_name_with_a_hyphen_builds_its_solvers(method, the_paper_case):
    """CasADi refuses a Function named 'dk_irma4u-elastic'; the solvers' names go through c_name."""
    text = resources.files("problem").joinpath("robots/paper.toml").read_text()
    robot = robot_from_dict({**tomllib.loads(text), "name": "paper-copy"})
    solution = make_method(method).solve(DKProblem(robot, the_paper_case.lengths), seed=0)
    assert solution.converged


@pytest.mark.parametrize("name", ["irma4u", "irma4u-elastic"])
def test_slack_cases_of_real_cables(name):
    """The taut sub-robot keeps its cables' pulleys and stiffnesses (it crashed on a 3 x 4
    mismatch): the taut cables' lengths satisfy the model, the slack one is longer than its span."""
    robot = load_robot(name)
    for case in generate_slack_cases(robot, 2, seed=1):
        slack = slack_cable_of(case.case_id)
        taut = [i for i in range(robot.n_cables) if i != slack]
        rows = np.r_[taut, robot.n_cables + np.arange(6)]
        assert np.max(np.abs(model.residuals(robot, case.truth, case.lengths)[rows])) < 1e-8
        assert case.lengths[slack] > model.inverse_kinematics(robot, case.truth[:6])[slack]


@pytest.mark.parametrize("name", REAL)
def test_numpy_casadi_and_compiled_paths_agree(name):
    """The one source gives the same residual through numpy batches, the CasADi graph and the
    compiled batched Delta (what the GAs use)."""
    robot = load_robot(name)
    z = _with_tensions(robot, _random_poses(robot, 30, seed=9), seed=9)
    lengths = model.given_lengths(robot, z[0])
    batch = model.residuals(robot, z, lengths)
    for row, expected in zip(z[:5], batch[:5], strict=True):
        np.testing.assert_allclose(model.residual_at(robot, row, lengths), expected, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(model.compiled_deltas(robot, z, lengths), model.deltas(robot, z, lengths), rtol=1e-12)
