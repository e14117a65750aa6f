"""The oracle on sagging cables (issue 23 item 4): straight cables' equilibria followed out to the
cables' weight, their labels, the ``equilibria`` command and the ``homotopy`` method.

The truths are independent of the oracle: the sagging model written out in tests/test_sagging.py
(``_model_error``: the issue's catenary formulas and the balance), the poses ``generate_poses``
writes (a solve of the whole residual from the straight cables' statics, not the oracle), the
elastic model (its generated poses and residual) as the weight goes to 0, and the catenary formulas for the hanging
cable's start.

The robot is the paper's with sagging Dyneema cables (EA 2e5 N, 6 g/m), whose straight twin has
shipped start systems: its cables weigh 0.18 N each against the platform's 2.9 N, so they sag
visibly and the generating pose of seed 3 comes from a slack equilibrium of straight cables.
"""

from __future__ import annotations

import dataclasses
import json
import tomllib
from importlib import resources

import numpy as np
import pytest

from benchmarks.cli import main
from benchmarks.commands.equilibria import record
from benchmarks.harness import labels
from methods import Budget, make_method
from problem import cables, model, scoring
from problem.cables import CableModel
from problem.dk import DKProblem
from problem.equilibria import all_equilibria
from problem.equilibria.cable_models import polynomial_model, weightless_model
from problem.equilibria.sagging import hanging_forces
from problem.ops import NumpyOps
from problem.poses import generate_poses
from problem.robot import robot_from_dict
from tests.test_sagging import _model_error


def _paper_data(weight: float) -> dict:
    data = tomllib.loads(resources.files("problem").joinpath("robots/paper.toml").read_text())
    data["name"] = f"paper-sagging-{weight:g}"
    data["cables"] = {"model": "sagging", "stiffness": 2.0e5, "weight": weight}
    return data


def _paper_sagging(weight: float = 0.006):
    """The paper robot with sagging cables of ``weight`` kg/m."""
    return robot_from_dict(_paper_data(weight))


@pytest.fixture(scope="module")
def sagging_case():
    """The sagging paper robot, a case ``poses`` generated for it, and the oracle's equilibria."""
    robot = _paper_sagging()
    case = generate_poses(robot, 1, seed=3)[0]
    return robot, case, all_equilibria(robot, case.lengths)


def _nearest(found, z):
    return min(found.solutions, key=lambda root: np.linalg.norm(root.z[:3] - z[:3]))


def test_every_followed_equilibrium_satisfies_the_sagging_model(sagging_case):
    robot, case, found = sagging_case
    assert len(found.solutions) >= 2
    n = robot.n_cables
    for root in found.solutions:
        assert root.z.shape == (6 + 2 * n,) and all(root.taut)
        assert _model_error(robot, root.z[:6], root.z[6:6 + n], root.z[6 + n:], case.lengths) < 1e-8
        assert root.residual < 1e-8
        assert root.feasible == bool(np.all(root.z[6:6 + n] >= 0))


def test_the_generating_pose_is_among_the_equilibria(sagging_case):
    robot, case, found = sagging_case
    nearest = _nearest(found, case.truth)
    np.testing.assert_allclose(nearest.z[:3], case.truth[:3], atol=1e-8)
    assert scoring.orientation_error(nearest.z, case.truth) < 1e-8
    np.testing.assert_allclose(nearest.z[6:], case.truth[6:], atol=1e-7)
    assert nearest.physical
    # the all-taut straight cables alone miss it: it comes from a slack equilibrium, a cable that now hangs
    taut_only = all_equilibria(robot, case.lengths, slack=False)
    assert all(np.linalg.norm(root.z[:3] - case.truth[:3]) > 1e-3 for root in taut_only.solutions)


def test_a_sagging_robot_is_never_certified_and_says_why(sagging_case, capsys):
    robot, case, found = sagging_case
    assert not found.complete
    assert "sagging cables are not polynomial" in found.uncertified_reason
    assert "continuation" in found.uncertified_reason
    data = json.loads(json.dumps(record(robot, found)))
    assert data["certified"] is False and data["uncertified_reason"] == found.uncertified_reason
    n = robot.n_cables
    for entry, root in zip(data["solutions"], found.solutions, strict=True):
        np.testing.assert_allclose(entry["horizontal"], root.z[6:6 + n], rtol=0, atol=0)
        attached = np.hypot(root.z[6:6 + n], root.z[6 + n:] - robot.cable_weights * case.lengths)
        np.testing.assert_allclose(entry["tensions"], attached, rtol=1e-12)


def test_as_the_weight_vanishes_the_equilibria_become_the_elastic_ones():
    """For the lengths of an equilibrium of straight elastic cables (same EA), the sagging robot's
    equilibria at 1e-5 and 1e-6 kg/m: one per feasible root of straight inextensible cables, and
    the one nearest the elastic pose approaches it like the weight (10 times closer at a tenth),
    as every equilibrium's residual in the elastic model (with the attachment tensions) does."""
    straight = weightless_model(_paper_sagging())
    elastic = dataclasses.replace(straight, name="paper-elastic",
                                  cables=CableModel("elastic", np.full(4, 2.0e5)))
    case = generate_poses(elastic, 1, seed=2)[0]
    roots = all_equilibria(straight, case.lengths, slack=False)
    gaps, residuals = [], []
    for weight in (1e-5, 1e-6):
        robot = _paper_sagging(weight)
        found = all_equilibria(robot, case.lengths, slack=False)
        assert len(found.solutions) == sum(root.feasible for root in roots.solutions) > 0
        gaps.append(min(np.max(np.abs(root.z[:6] - case.truth[:6])) for root in found.solutions))
        residuals.append(max(np.max(np.abs(model.residual_at(
            elastic, np.r_[root.z[:6], model.attachment_tensions(robot, root.z, case.lengths)], case.lengths)))
            for root in found.solutions))
    assert gaps[1] < 1e-5 and 5 < gaps[0] / gaps[1] < 20
    assert residuals[1] < 1e-4 and 5 < residuals[0] / residuals[1] < 20


@pytest.mark.parametrize("chord", [[1.5, -0.4, 0.8], [0.3, 0.2, -0.5], [2.0, 0.0, 0.01]])
def test_a_hanging_cable_spans_its_chord(chord):
    """The start of a slack cable: the catenary formulas at (H, V), with a stiffness so high that
    the cable does not stretch, reach the chord."""
    chord = np.array(chord)
    length, weight = 1.05 * np.linalg.norm(chord), 0.06
    horizontal, vertical = hanging_forces(chord, length, weight)
    assert horizontal > 0
    h, v = cables.catenary_span(NumpyOps, horizontal, vertical, length, 1e15, weight)
    np.testing.assert_allclose([h, v], [np.hypot(*chord[:2]), chord[2]], atol=1e-9)
    assert hanging_forces(chord, 0.99 * np.linalg.norm(chord), weight) is None  # too short to hang


def test_labels_work_on_a_sagging_robot(sagging_case):
    robot, case, _ = sagging_case
    assert polynomial_model(robot) is weightless_model(robot)
    assert labels.unjudgeable_robot(robot) is None
    table, why = labels.case_roots(robot, tuple(case.lengths))
    assert why == "" and table is not None
    assert labels.classify_answer(table, case.truth, case.truth) == "generating"


def test_the_homotopy_method_finds_the_generating_pose(sagging_case):
    robot, case, _ = sagging_case
    problem = DKProblem(robot, case.lengths)
    solution = make_method("homotopy").solve(problem, seed=0, budget=Budget(max_iterations=100_000, time_limit=60))
    assert solution.converged, solution.message
    np.testing.assert_allclose(solution.z[:3], case.truth[:3], atol=1e-8)
    assert _model_error(robot, solution.z[:6], solution.z[6:10], solution.z[10:], case.lengths) < 1e-8


def test_the_equilibria_command_on_a_sagging_robot_file(sagging_case, tmp_path, capsys):
    robot, case, _ = sagging_case
    path = tmp_path / "paper-sagging.toml"
    data = _paper_data(0.006)
    path.write_text("\n".join(_toml_lines(data)))
    lengths = case.lengths.tolist()
    assert main(["equilibria", "--robot", str(path), "--lengths", *map(repr, lengths), "--no-slack", "--json"]) == 0
    answer = json.loads(capsys.readouterr().out)
    assert answer["certified"] is False and "sagging" in answer["uncertified_reason"]
    assert len(answer["solutions"]) == len(all_equilibria(robot, case.lengths, slack=False).solutions) > 0
    for entry in answer["solutions"]:
        pose = np.array(entry["position"] + entry["euler"])
        assert _model_error(robot, pose, entry["horizontal"], entry["vertical"], case.lengths) < 1e-8


def _toml_lines(data: dict, prefix: str = "") -> list[str]:
    """A flat TOML writing of a robot's dictionary (numbers, strings, lists and tables)."""
    plain = [f"{key} = {json.dumps(value)}" for key, value in data.items() if not isinstance(value, dict)]
    tables = [line for key, value in data.items() if isinstance(value, dict)
              for line in [f"[{prefix}{key}]", *_toml_lines(value, f"{prefix}{key}.")]]
    return plain + tables
