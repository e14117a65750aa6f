"""The oracle on real cables (issue 23 item 4): pulleys by continuation from the point-anchor
model, elastic cables as a polynomial system of their own, and labels on every model.

The truths are independent of the oracle: the model's own residual (problem.model), the poses
``generate_poses`` writes for the pulley robot (found by statics, not by the oracle), the
point-anchor robot's equilibria as the radius goes to 0, and the elastic system's rows evaluated
at an equilibrium of the elastic model.
"""

from __future__ import annotations

import dataclasses
import json
import tomllib
from importlib import resources

import numpy as np
import pytest

from benchmarks.commands.equilibria import record
from benchmarks.harness import labels
from problem import model, scoring
from problem.cables import CableModel
from problem.equilibria import all_equilibria
from problem.equilibria.cable_models import elastic_system, point_anchor_model
from problem.equilibria.monodromy import homogenise
from problem.poses import generate_poses
from problem.robot import load_robot, robot_from_dict

RADIUS = 0.03


def _paper_on_pulleys(radius: float):
    """The paper robot with a swivel pulley of ``radius`` at each anchor (vertical swivel axes)."""
    data = tomllib.loads(resources.files("problem").joinpath("robots/paper.toml").read_text())
    anchors = data.pop("anchors")
    data["name"] = f"paper-pulleys-{radius:g}"
    data["pulleys"] = [dict(point=a, axis=[0.0, 0.0, -1.0], reference=[1.0, 0.0, 0.0], radius=radius)
                       for a in anchors]
    return robot_from_dict(data)


def _taut_residual(robot, root, lengths) -> float:
    """max |r| of the model's residual over the root's taut cables' rows and the balance rows."""
    rows = np.r_[np.flatnonzero(root.taut), robot.n_cables + np.arange(6)]
    return float(np.max(np.abs(model.residual_at(robot, root.z, lengths)[rows])))


@pytest.fixture(scope="module")
def pulley_case():
    """A pulley robot, one case ``poses`` generated for it, and the oracle's equilibria of its lengths."""
    robot = _paper_on_pulleys(RADIUS)
    case = generate_poses(robot, 1, seed=5)[0]
    return robot, case, all_equilibria(robot, case.lengths)


def test_pulley_equilibria_satisfy_the_pulley_model_and_hold_the_generating_pose(pulley_case):
    robot, case, found = pulley_case
    assert len(found.solutions) >= 2
    for root in found.solutions:
        assert _taut_residual(robot, root, case.lengths) < 1e-9
        assert root.residual < 1e-9
        if not all(root.taut):
            assert np.all(root.tensions[~np.array(root.taut)] == 0.0)
    nearest = min(found.solutions, key=lambda root: np.linalg.norm(root.z[:3] - case.truth[:3]))
    np.testing.assert_allclose(nearest.z[:3], case.truth[:3], atol=1e-8)
    assert scoring.orientation_error(nearest.z, case.truth) < 1e-8
    np.testing.assert_allclose(nearest.tensions, case.truth[6:], rtol=1e-7, atol=1e-7)
    assert nearest.physical


def test_a_pulley_robot_is_never_certified_and_says_why(pulley_case):
    robot, case, found = pulley_case
    assert not found.complete
    assert "continuation" in found.uncertified_reason and "not polynomial" in found.uncertified_reason
    data = json.loads(json.dumps(record(robot, found)))
    assert data["certified"] is False and data["complete"] is False
    assert data["uncertified_reason"] == found.uncertified_reason
    assert len(data["subsets"]) == len(found.certificates)  # the point-anchor model's certificates


def test_ideal_robots_stay_certified_with_no_reason():
    robot = load_robot("gantry3")
    case = generate_poses(robot, 1, seed=2)[0]
    found = all_equilibria(robot, case.lengths, slack=False)
    data = record(robot, found)
    assert found.uncertified_reason == "" and data["uncertified_reason"] == ""
    assert data["certified"] is found.complete is True


def test_small_radii_reduce_to_the_point_anchor_equilibria():
    radius = 1e-6
    robot = _paper_on_pulleys(radius)
    anchored = point_anchor_model(robot)
    case = generate_poses(anchored, 1, seed=8)[0]
    pulleys = all_equilibria(robot, case.lengths, slack=False)
    points = all_equilibria(anchored, case.lengths, slack=False)
    assert len(pulleys.solutions) == len(points.solutions) > 0
    for root in pulleys.solutions:
        assert _taut_residual(robot, root, case.lengths) < 1e-9
        gaps = [np.max(np.abs(root.z[:6] - other.z[:6])) for other in points.solutions]
        assert min(gaps) < 100 * radius  # the equilibria move by O(r), here 1e-6 m


def test_labels_work_on_a_pulley_robot(pulley_case):
    robot, case, found = pulley_case
    assert labels.unjudgeable_robot(robot) is None
    table, why = labels.case_roots(robot, tuple(case.lengths))
    assert why == "" and table is not None
    assert labels.classify_answer(table, case.truth, case.truth) == "generating"
    assert labels.suite_digest(robot, [tuple(case.lengths)]) != labels.suite_digest(
        point_anchor_model(robot), [tuple(case.lengths)])


def test_the_elastic_system_holds_an_elastic_equilibrium():
    base = load_robot("gantry3")
    robot = dataclasses.replace(base, name="gantry3-elastic", cables=CableModel("elastic", np.full(3, 2.0e4)))
    case = generate_poses(robot, 1, seed=4)[0]
    z, lengths = case.truth, case.lengths
    system = elastic_system(robot)
    stretched = model.inverse_kinematics(robot, z[:6])
    forces = z[6:] / robot.weight
    columns = model.rotation_matrix(z[3:6]).T[:2].ravel()
    x = np.concatenate([z[:3], columns, forces / stretched, lengths, stretched, forces])
    values, _ = system.evaluate(homogenise(x[None].astype(complex)), lengths[None].astype(complex))
    assert np.max(np.abs(values)) < 1e-12
    assert np.max(stretched / lengths - 1) > 1e-4  # the cables do stretch: the ideal rows would not vanish


def test_elastic_cables_over_pulleys_start_from_inextensible_point_anchors_and_reach_the_generating_pose():
    # the stretch is followed with the radii (EA / sigma), so no elastic start system is computed
    ideal = _paper_on_pulleys(RADIUS)
    robot = dataclasses.replace(ideal, name="paper-pulleys-elastic", cables=CableModel("elastic", np.full(4, 3.0e3)))
    assert not point_anchor_model(robot).cables.elastic and point_anchor_model(robot).pulleys is None
    case = generate_poses(robot, 1, seed=5)[0]
    found = all_equilibria(robot, case.lengths)
    assert not found.complete and "pulleys are not polynomial" in found.uncertified_reason
    for root in found.solutions:
        assert _taut_residual(robot, root, case.lengths) < 1e-9
    nearest = min(found.solutions, key=lambda root: np.linalg.norm(root.z[:3] - case.truth[:3]))
    np.testing.assert_allclose(nearest.z[:3], case.truth[:3], atol=1e-8)
    np.testing.assert_allclose(nearest.tensions, case.truth[6:], rtol=1e-7, atol=1e-7)
    stretch = case.truth[6:] / 3.0e3  # f / EA: the elastic model differs from the ideal one by this much
    assert stretch.max() > 1e-4


@pytest.mark.parametrize("stiffness", [None, 3.0e3])
def test_the_homotopy_method_solves_a_pulley_robot_from_its_point_anchor_start_roots(stiffness):
    from methods.core.registry import make_method
    from problem.dk import DKProblem

    robot = _paper_on_pulleys(RADIUS)
    if stiffness is not None:
        robot = dataclasses.replace(robot, name="paper-pulleys-elastic",
                                    cables=CableModel("elastic", np.full(4, stiffness)))
    case = generate_poses(robot, 1, seed=5)[0]
    solution = make_method("homotopy").solve(DKProblem(robot, case.lengths), seed=0)
    assert solution.converged and "certificate incomplete" in solution.message
    np.testing.assert_allclose(solution.z[:3], case.truth[:3], atol=1e-8)
