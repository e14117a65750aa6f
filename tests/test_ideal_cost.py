"""The ideal-cost study (``cdpr-bench model-cost``, benchmarks/studies/ideal_cost.py): the ideal
model's pose error on full-model equilibria is zero for an ideal robot, grows with the pulley radius
and the load, and home calibration removes it at a symmetric home."""

from __future__ import annotations

import csv
import dataclasses

import numpy as np
import pytest

from benchmarks.cli import main
from benchmarks.studies import ideal_cost
from problem import model
from problem.errors import CdprError
from problem.robot import bundled_robot_names, load_robot

COUNT, SEED = 3, 0


@pytest.fixture(scope="module")
def irma4u():
    return load_robot("irma4u")


def _median_error(rows, calibration="raw"):
    """Median position error (mm) of the random cases' rows of one calibration."""
    return float(np.median([r["position_error_mm"] for r in rows if r["case"] != "home"
                            and r["calibration"] == calibration]))


def _point_anchor_lengths(robot, pose):
    """|D_i - A_i| at ``pose``, computed here from the rotation: the ideal twin's lengths."""
    attached = robot.attachments @ model.rotation_matrix(pose[3:6]).T + pose[:3]
    return np.linalg.norm(robot.pulleys.points - attached, axis=1)


def test_the_twin_anchors_its_cables_at_the_pulley_points(irma4u):
    twin = ideal_cost.ideal_twin(irma4u)
    pose = np.array([0.1, -0.2, 0.8, 0.05, -0.1, 0.2])
    assert np.allclose(model.inverse_kinematics(twin, pose), _point_anchor_lengths(irma4u, pose), rtol=0, atol=1e-12)
    assert twin.pulleys is None and not twin.cables.elastic and twin.mass == irma4u.mass


def test_the_rotation_error_is_the_angle_between_the_orientations():
    truth = np.zeros(10)
    answer = truth.copy()
    answer[:3] = [0.003, 0.0, -0.004]
    answer[5] = 2e-3  # psi alone: a rotation of 2 mrad about one axis
    position, orientation = ideal_cost.pose_error(truth, answer)
    assert position == pytest.approx(5.0, rel=1e-12)
    assert orientation == pytest.approx(2.0, rel=1e-9)


def test_an_ideal_robot_costs_nothing(irma4u):
    """Pulleys of radius 0 are point anchors at D: the ideal twin is the same model."""
    rows = ideal_cost.robot_rows(ideal_cost.with_radius(irma4u, 0.0), COUNT, SEED)
    assert len(rows) == 2 * (COUNT + 1)
    assert max(r["position_error_mm"] for r in rows) < 1e-6
    assert max(r["orientation_error_mrad"] for r in rows) < 1e-6
    assert max(r["residual"] for r in rows) < ideal_cost.ROOT_TOLERANCE


def test_the_error_grows_with_the_pulley_radius(irma4u):
    small, large = (_median_error(ideal_cost.robot_rows(ideal_cost.with_radius(irma4u, r), COUNT, SEED))
                    for r in (0.01, 0.03))
    assert 0.5 < small < large


def test_the_error_of_elastic_cables_grows_with_the_load():
    """Elastic cables to point anchors: the ideal model misses only the stretch, which grows with the tension."""
    elastic = load_robot("irma4u-elastic")
    stretchy = dataclasses.replace(ideal_cost.ideal_twin(elastic), name="stretchy", cables=elastic.cables)
    light, heavy = (_median_error(ideal_cost.robot_rows(stretchy, COUNT, SEED, load)) for load in (0.5, 2.0))
    assert 0 < light < heavy


def test_home_calibration_removes_the_error_at_a_symmetric_home(irma4u):
    """IRMA4U's home (the centre of its sampling box, level) is symmetric: the ideal twin's equilibrium
    with the calibrated lengths is the true home pose; raw lengths miss it by millimetres."""
    home = {r["calibration"]: r for r in ideal_cost.robot_rows(irma4u, 0, SEED) if r["case"] == "home"}
    assert home["raw"]["position_error_mm"] > 1.0
    assert home["home"]["position_error_mm"] < 1e-6 and home["home"]["orientation_error_mrad"] < 1e-6


def test_calibrated_lengths_are_the_twins_lengths_at_home():
    grab = load_robot("grab3-elastic")
    twin = ideal_cost.ideal_twin(grab)
    home = ideal_cost.home_pose(grab)
    assert np.allclose(home[:3], (grab.sampling_position_min + grab.sampling_position_max) / 2, atol=1e-12)
    assert np.abs(model.residual_at(grab, home, model.given_lengths(grab, home))).max() < 1e-10  # an equilibrium
    calibrated = model.given_lengths(grab, home) - ideal_cost.home_offsets(grab, twin, home)
    assert np.allclose(calibrated, _point_anchor_lengths(grab, home), rtol=0, atol=1e-12)


def test_model_cost_command_writes_its_tables(tmp_path, capsys):
    out = tmp_path / "cost"
    assert main(["model-cost", "--robots", "grab3", "--count", "2", "--loads", "1", "--out", str(out)]) == 0
    with open(out / "ideal-cost.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert tuple(rows[0]) == ideal_cost.COLUMNS and len(rows) == 2 * 3
    text = (out / "ideal-cost.md").read_text()
    assert "model-cost --robots grab3" in text and "| grab3 | pulleys | 1 | home | 2 |" in text


@pytest.mark.parametrize("argv, named", [(["--loads", "0"], "load"), (["--robots", "irma4"], "irma4")])
def test_model_cost_refuses_bad_input_in_one_line(argv, named, tmp_path, capsys):
    assert main(["model-cost", "--count", "1", "--out", str(tmp_path), *argv]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and named in err


def test_sagging_robots_are_refused_in_one_line():
    """Their unknowns are each cable's H and V, not the twin's tensions: not compared (yet), and not by default."""
    sagging = [name for name in bundled_robot_names() if load_robot(name).n_unknowns > 6 + load_robot(name).n_cables]
    if not sagging:
        pytest.skip("no bundled sagging robot")
    assert not set(sagging) & set(ideal_cost.real_robot_names())
    with pytest.raises(CdprError, match="sagging"):
        ideal_cost.robot_rows(load_robot(sagging[0]), 1, SEED)
