"""What the oracle's completeness certificate rests on: the linear trace test passes on complete
start systems and fails as soon as one root is missing, roots removed on purpose are found
again from msolve, and the 2-cable root count above the published one is explained root by
root (the extra roots hang from one cable alone)."""

import sys
from dataclasses import replace

import numpy as np
import pytest

from problem import model
from problem.equilibria import msolve
from problem.equilibria.monodromy import certified, dehomogenise, homogenise, nonsingular_roots, trace_test
from problem.equilibria.msolve import msolve_binary
from problem.equilibria.polynomial import rotation_from_columns
from problem.equilibria.startdata import (
    deformation_source,
    deformed_start_system,
    degenerate_reason,
    fill_from_msolve,
    start_system,
)
from problem.equilibria.tracker import normalised, track
from problem.robot import load_robot

#: published complex root count for 2 taut cables of a general geometry (Abbasnejad & Carricato)
PUBLISHED_TWO_CABLE_COUNT = 24


@pytest.mark.parametrize(("name", "cables"), [("paper", (0, 1, 2, 3)), ("hall6", (1, 3, 4, 5))])
def test_trace_test_passes_on_complete_roots_and_fails_with_one_removed(name, cables):
    start = start_system(load_robot(name), cables)
    verdict = trace_test(start.system, start.solutions, start.parameters, np.random.default_rng(1))
    assert verdict.passed_where_finite and start.trace_passed, verdict
    rng = np.random.default_rng(2)
    for k in rng.choice(len(start.solutions), size=2, replace=False):
        partial = np.delete(start.solutions, k, axis=0)
        assert not trace_test(start.system, partial, start.parameters, np.random.default_rng(1)).passed_where_finite


def test_trace_test_leaves_out_the_paper_robots_escaping_coordinates(paper):
    """The paper's attachment square is similar to its anchor square: the position runs off to
    infinity along an isotropic direction (x, y) with a complex rotation about the vertical
    (r1x, r2y), so those traces have poles; every other coordinate's trace is affine."""
    start = start_system(paper, (0, 1, 2, 3))
    verdict = trace_test(start.system, start.solutions, start.parameters, np.random.default_rng(3))
    assert verdict.passed_where_finite and not verdict.passed and verdict.escaping == (0, 1, 3, 7)
    assert start.verified_count == len(start.solutions)  # so the verdict stands, with msolve's count
    hall = start_system(load_robot("hall6"), (1, 3, 4, 5))
    assert trace_test(hall.system, hall.solutions, hall.parameters, np.random.default_rng(3)).passed


def test_a_count_that_disagrees_overrules_the_trace_test():
    """Roots of a whole component missing (the 8 of one hanging cable of a 2-cable subset) leave
    every trace affine; msolve's count shows them missing."""
    start = start_system(load_robot("gantry3"), (0, 1))
    system = start.system
    hanging_from_2 = np.abs(start.solutions[:, system.tension_columns[0]]) < 1e-9
    assert np.sum(hanging_from_2) == 8
    partial = replace(start, solutions=start.solutions[~hanging_from_2], verified_count=-1)
    assert certified(partial, np.random.default_rng(5)).trace_passed  # no trace test sees a whole component
    assert not certified(replace(partial, verified_count=40), np.random.default_rng(5)).trace_passed


@pytest.mark.parametrize("name", ["paper", "gantry3"])
def test_two_cable_roots_beyond_the_published_count_hang_from_one_cable(name):
    """40 roots, not 24: the 16 others have one tension 0, the platform hanging from the other
    cable alone, so that cable is vertical and the centre of gravity lies on its line."""
    robot = load_robot(name)
    start = start_system(robot, (0, 1))
    system = start.system
    tensions = start.solutions[:, system.tension_columns[:2]]
    zero = np.abs(tensions) < 1e-9
    assert len(start.solutions) == 40 and start.trace_passed
    assert np.sum(~zero.any(axis=1)) == PUBLISHED_TWO_CABLE_COUNT
    for root, idle in zip(start.solutions[zero.any(axis=1)], zero[zero.any(axis=1)], strict=True):
        hanging = int(np.flatnonzero(~idle)[0])
        rot = rotation_from_columns(root[3:6], root[6:9])
        arm = rot @ (robot.center_of_gravity - robot.attachments[hanging])
        cable = robot.anchors[hanging] - root[:3] - rot @ robot.attachments[hanging]
        assert np.allclose(arm[:2], 0.0, atol=1e-9) and np.allclose(cable[:2], 0.0, atol=1e-9)


def test_degenerate_subset_says_why(paper):
    """Diagonal cables of the paper robot: their attachments' line passes through the centre of
    gravity, so the platform may turn about it."""
    assert start_system(paper, (0, 2)).degenerate
    assert "centre of gravity lies on the line through the attachments of cables 1 and 3" in degenerate_reason(
        paper, (0, 2))


@pytest.mark.skipif(msolve_binary() is None, reason="msolve not installed (see problem/equilibria/msolve.py)")
def test_removed_roots_are_found_again_from_msolves_parametrisation():
    robot = load_robot("gantry3")
    start = start_system(robot, (0, 1))
    partial = replace(start, solutions=start.solutions[3:], trace=float("nan"))
    assert not certified(partial, np.random.default_rng(4)).trace_passed
    completed = fill_from_msolve(robot, partial, np.random.default_rng(4))
    assert completed.trace_passed and len(completed.solutions) == len(start.solutions)
    for root in start.solutions[:3]:
        assert np.min(np.linalg.norm(completed.solutions - root, axis=1)) < 1e-8


def test_msolve_output_with_integers_of_thousands_of_digits_is_read_exactly():
    # msolve's parametrisation of a large system prints coefficients beyond Python's default
    # 4300-digit limit on decimal conversion
    big = 7 * 10**5000 + 3
    with_limit = sys.get_int_max_str_digits()
    sys.set_int_max_str_digits(0)
    text = f"[0, [1, 2, ['x', 'y'], [[1, [{big}, -{big}]]], 1 / 2^3]]:"
    sys.set_int_max_str_digits(with_limit)
    data = msolve._read(text)
    assert data[1][3][0][1] == [big, -big]
    assert data[1][4] == 0.125
    assert sys.get_int_max_str_digits() == with_limit


def test_standard_monomials_of_a_leading_ideal_are_counted():
    # <x^2, y^2>: 1, x, y, xy; <x^2, xy, y^3>: 1, x, y, y^2; no pure power of y: infinitely many
    assert msolve.standard_monomial_count([(2, 0), (0, 2)], 2) == 4
    assert msolve.standard_monomial_count([(2, 0), (1, 1), (0, 3)], 2) == 4
    assert msolve.standard_monomial_count([(2, 0), (1, 1)], 2) is None
    assert msolve.standard_monomial_count([(0, 0)], 2) == 0  # the ideal (1): no root


@pytest.mark.skipif(msolve_binary() is None, reason="msolve not installed (see problem/equilibria/msolve.py)")
@pytest.mark.parametrize(("name", "cables"), [("gantry3", (0, 1)), ("paper", (0, 1, 2))])
def test_modular_root_count_equals_the_rational_parametrisations_degree(name, cables):
    """Over the prime field (seconds) and over the rationals (msolve's parametrisation, whose
    degree is the number of roots) the count is the same; a positive-dimensional system has none."""
    robot = load_robot(name)
    system = start_system(robot, cables).system
    lengths = np.round(model.inverse_kinematics(robot, np.array([1.3, 1.6, 1.2, 0.1, -0.2, 0.3])), 3)
    exact = msolve.solve_with_msolve(system, lengths, count=True, timeout=300.0)
    assert msolve.root_count(system, lengths) == exact.complex_count > 0
    paper = load_robot("paper")
    diagonal = start_system(paper, (0, 2)).system  # the centre of gravity on the attachment line
    level = np.round(model.inverse_kinematics(paper, np.r_[1.5, 1.5, 1.5, 0, 0, 0]), 3)
    assert msolve.root_count(diagonal, level) is None


def test_loop_endpoints_near_infinity_are_not_taken_for_roots():
    """A path that ends near a solution at infinity has a finite h but is no root: one affine
    Newton step throws it far; the true roots stay."""
    start = start_system(load_robot("gantry3"), (0, 1, 2))
    roots = start.solutions[:5]
    far = homogenise(roots[:1] * 1e7)  # a point of size 1e7, no root
    points = normalised(np.vstack([homogenise(roots), far]))
    kept = nonsingular_roots(start.system, points, np.ones(len(points), bool), start.parameters)
    assert len(kept) == len(roots)
    assert np.allclose(kept, roots, rtol=1e-9, atol=1e-9)


def test_a_deformation_from_another_robot_finds_every_root_of_a_certified_start_system():
    """camera4's start system of cables {1, 2, 3} (certified by the trace test and msolve's count)
    found again by carrying another robot's certified 3-cable roots along paths of geometry."""
    robot = load_robot("camera4")
    stored = start_system(robot, (0, 1, 2))
    placed, source = deformation_source(robot, (0, 1, 2))
    assert source.trace_passed and len(source.solutions) == len(stored.solutions) == 156
    assert not np.allclose(placed.anchors[:3], robot.anchors[:3])  # another geometry
    deformed = deformed_start_system(robot, (0, 1, 2), np.random.default_rng(6))
    assert len(deformed.solutions) == len(stored.solutions)
    ends = track(stored.system, homogenise(stored.solutions), stored.parameters, deformed.parameters)
    assert ends.success.all()
    moved = dehomogenise(ends.points)
    for root in moved:
        scale = max(1.0, float(np.linalg.norm(root)))
        assert np.min(np.linalg.norm(deformed.solutions - root, axis=1)) < 1e-6 * scale
