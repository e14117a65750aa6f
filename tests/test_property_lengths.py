"""Property: any cable lengths given to any bundled robot are validated or refused cleanly, and
accepted lengths give finite residuals and Deltas (via DKProblem) at points in the bounds."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from problem import model
from problem.dk import DKProblem
from problem.errors import LengthsError
from problem.robot import bundled_robot_names, load_robot
from tests.property_kit import bounded, examples, outcome

ROBOTS = {name: load_robot(name) for name in bundled_robot_names()}

any_float = st.floats(allow_nan=True, allow_infinity=True) | st.sampled_from([0.0, -0.0, 1e-300, 1e300, -1.0])
plausible = st.floats(0.01, 12.0)


@st.composite
def robot_and_lengths(draw):
    robot = ROBOTS[draw(st.sampled_from(sorted(ROBOTS)))]
    n = robot.n_cables
    kind = draw(st.sampled_from(["true pose", "plausible", "anything", "wrong count", "not numbers"]))
    if kind == "true pose":
        t = draw(st.lists(st.floats(0, 1), min_size=6, max_size=6))
        lo, hi = robot.bounds.lower[:6], robot.bounds.upper[:6]
        pose = lo + (hi - lo) * np.array(t)
        lengths = model.inverse_kinematics(robot, pose)
        noise = draw(st.floats(-1e-3, 1e-3))
        return robot, list(lengths + noise)
    if kind == "plausible":
        return robot, draw(st.lists(plausible, min_size=n, max_size=n))
    if kind == "anything":
        return robot, draw(st.lists(any_float | plausible, min_size=n, max_size=n))
    if kind == "wrong count":
        return robot, draw(st.lists(plausible, max_size=8).filter(lambda xs: len(xs) != n))
    junk = st.one_of(st.text(max_size=3), st.none(), st.lists(plausible, max_size=2))
    return robot, draw(st.lists(junk, min_size=n, max_size=n))


@settings(max_examples=examples(900))
# a point of the box per unknown: up to 6 + 2 n = 18 of a sagging 6-cable robot
@given(robot_and_lengths(), st.lists(st.floats(0, 1), min_size=18, max_size=18))
def test_lengths_are_validated_or_refused_cleanly(case, where):
    robot, lengths = case
    with bounded(10):
        problem = outcome("lengths", lambda: DKProblem(robot, lengths))
        if isinstance(problem, LengthsError):
            return
        assert not isinstance(problem, Exception), f"only LengthsError may refuse lengths, got {problem!r}"
        lo, hi = problem.bounds.lower, problem.bounds.upper
        z = lo + (hi - lo) * np.array(where[: robot.n_unknowns])
        assert np.all(np.isfinite(problem.lengths)) and np.all(problem.lengths > 0)
        residual = problem.residual(z)
        assert np.all(np.isfinite(residual))
        delta = problem.batch_delta(z[None])[0]
        assert np.isfinite(delta) and delta == np.float64(residual @ residual) or np.isclose(delta, residual @ residual)
