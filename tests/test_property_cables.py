"""Property: robot files with pulleys and cable models, any values in their tables.

A file built from the bundled IRMA4U prototype with its ``[cables]`` table and any ``[[pulleys]]``
field replaced by arbitrary values is a robot or a one-line RobotFileError. For a robot that
loads, the paid-out length of every cable at a pose of its sampling box obeys what the geometry
alone says, independently of the model's formulas: the cable runs from the pulley's entry point
D over the roller to the attachment A, a curve from D to A, so it is at least |A - D| and at
most |A - D| + r + 2 pi r (a free span no longer than |A - C| <= |A - D| + r plus at most one
turn of the roller); an elastic cable's unstrained length is its stretched length shrunk by
1 + f / EA, so it is never longer.
"""

from __future__ import annotations

import copy
import math
import tomllib
from importlib import resources

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from problem import model
from problem.robot import Robot, robot_from_dict
from tests.property_kit import examples, outcome

BASE = tomllib.loads((resources.files("problem") / "robots" / "irma4u.toml").read_text(encoding="utf-8"))
#: rounding allowed on the geometric bounds (m)
SLACK = 1e-9

numbers = (
    st.floats(allow_nan=True, allow_infinity=True) | st.integers(-(10**30), 10**30)
    | st.sampled_from([0.0, -0.03, 0.03, 1e-12, 1e7])
)
triples = st.lists(st.floats(-2, 2), min_size=3, max_size=3)
vectors = (
    triples | triples.map(lambda v: (np.array(v) / (np.linalg.norm(v) or 1)).tolist())
    | st.lists(numbers, min_size=0, max_size=4)
    | st.sampled_from(["x", None, [[1, 0, 0]], [True, 0, 0]])
)
fields = {"point": vectors, "axis": vectors, "reference": vectors, "radius": numbers | st.sampled_from(["0.03", None])}
cables = st.fixed_dictionaries(
    {},
    optional={
        "model": st.sampled_from(["ideal", "elastic", "sagging", "elastik", ""]),
        "stiffness": numbers | st.lists(numbers, min_size=1, max_size=5),
        "weight": numbers,
        "stifness": numbers,
    },
)


@st.composite
def pulley_robots(draw) -> dict:
    """IRMA4U with some pulley fields and the cables table replaced."""
    data = copy.deepcopy(BASE)
    for k in draw(st.lists(st.sampled_from(range(len(data["pulleys"]))), max_size=2, unique=True)):
        pulley = data["pulleys"][k]
        for key in draw(st.lists(st.sampled_from(sorted(fields)), min_size=1, max_size=2, unique=True)):
            value = draw(fields[key])
            if value is None:
                del pulley[key]
            else:
                pulley[key] = value
    if draw(st.booleans()):
        data["cables"] = draw(cables)
    return data


def _world_attachments(robot: Robot, pose: np.ndarray) -> np.ndarray:
    """A = X + R a, R = Rx(theta) Ry(phi) Rz(psi), written out here rather than taken from the model."""
    t, p, s = pose[3:]
    rx = np.array([[1, 0, 0], [0, math.cos(t), -math.sin(t)], [0, math.sin(t), math.cos(t)]])
    ry = np.array([[math.cos(p), 0, math.sin(p)], [0, 1, 0], [-math.sin(p), 0, math.cos(p)]])
    rz = np.array([[math.cos(s), -math.sin(s), 0], [math.sin(s), math.cos(s), 0], [0, 0, 1]])
    return pose[:3] + robot.attachments @ (rx @ ry @ rz).T


@settings(max_examples=examples(150))
@given(data=pulley_robots(), where=st.lists(st.floats(0, 1), min_size=3, max_size=3), tension=st.floats(0, 200))
def test_a_pulley_robot_loads_with_lengths_the_geometry_allows_or_is_one_line(data, where, tension):
    robot = outcome("cable robots", lambda: robot_from_dict(data))
    if not isinstance(robot, Robot):
        return
    low, high = robot.sampling_position_min, robot.sampling_position_max
    pose = np.concatenate([low + np.array(where) * (high - low), np.zeros(3)])
    z = np.concatenate([pose, np.full(robot.n_cables, tension)])
    with np.errstate(invalid="ignore", divide="ignore"):
        lengths = model.given_lengths(robot, z)
    points = np.array([pulley["point"] for pulley in data["pulleys"]], dtype=float)
    radii = np.array([float(pulley["radius"]) for pulley in data["pulleys"]])
    straight = np.linalg.norm(_world_attachments(robot, pose) - points, axis=1)
    inside = straight <= 2 * radii  # the attachment may lie in or against the roller: no free span
    ok = ~inside & np.isfinite(lengths)
    stretch = 1 + tension / np.asarray(robot.cables.stiffness, dtype=float) if robot.cables.elastic else 1.0
    upper = (straight + radii + 2 * math.pi * radii) / stretch + SLACK
    lower = straight / (stretch if robot.cables.elastic else 1.0) - SLACK
    assert np.all(inside | np.isfinite(lengths)), (lengths, straight, radii)  # a free span has a length
    assert np.all(lengths[ok] <= np.broadcast_to(upper, lengths.shape)[ok]), (lengths, upper)
    assert np.all(lengths[ok] >= np.broadcast_to(lower, lengths.shape)[ok]), (lengths, lower)
