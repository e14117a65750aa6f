"""A user's robot on first use (issue 22 item 3): generated robot files of each layout of
unknowns (3 to 6 cables; attachments on one plane or off it; centre of gravity below or above
the attachments), their start systems computed from nothing in a fresh cache, are certified
complete with msolve's root count (computed here independently, at other lengths), and at the
lengths of a pose every real root msolve finds is found, and no other.

Minutes each (first use of 4 to 16 subsets, msolve's real roots of up to 216 complex ones), so
they run with CDPR_BENCH_GENERATED_ROBOTS=1; issue 22's shop4 is among them. They do not all pass
yet: shop4's all-taut subset reaches 196 of msolve's 198 roots with the double-double paths
(measured 22 Dec 2026), and the generated robots were last measured before those paths existed
(the 3-cable layout then reached 152 of 156); see docs/oracle.md.
"""

import os

import numpy as np
import pytest

from problem import model
from problem.equilibria import all_equilibria, startdata
from problem.equilibria.msolve import msolve_binary, root_count, solve_with_msolve
from problem.equilibria.polynomial import is_spatial, quadratic_system, unknowns_from_z
from problem.robot import load_robot

ALL_LAYOUTS = os.environ.get("CDPR_BENCH_GENERATED_ROBOTS") == "1"
on_request = [pytest.mark.skipif(not ALL_LAYOUTS, reason="minutes; CDPR_BENCH_GENERATED_ROBOTS=1"),
              pytest.mark.timeout(3600)]


def robot_text(n: int, coplanar: bool, cog_height: float, seed: int) -> str:
    """A robot file: n anchors around a 4 x 3 m frame at uneven heights, n attachments around a
    0.5 x 0.4 m plate (on its plane, or up to 8 cm off it), the centre of gravity ``cog_height``
    above the attachment plane; 3 decimals, so that msolve reads it exactly."""
    rng = np.random.default_rng(seed)
    angles = np.sort(rng.uniform(0.0, 2 * np.pi, n))
    anchors = np.c_[2.0 + 2.0 * np.cos(angles), 1.5 + 1.5 * np.sin(angles), rng.uniform(2.3, 2.7, n)]
    heights = np.zeros(n) if coplanar else rng.uniform(-0.08, 0.08, n)
    turned = angles + rng.uniform(-0.3, 0.3, n)
    attachments = np.c_[0.25 * np.cos(turned), 0.2 * np.sin(turned), heights]
    cog = [rng.uniform(-0.03, 0.03), rng.uniform(-0.03, 0.03), cog_height]

    def shown(values) -> str:
        return str(np.round(np.asarray(values, float), 3).tolist())

    return f"""name = "generated-{n}{'p' if coplanar else 's'}-{seed}"
mass = 4.0
gravity = 9.81
center_of_gravity = {shown(cog)}
anchors = {shown(anchors)}
attachments = {shown(attachments)}
[bounds]
position_min = [0.0, 0.0, 0.0]
position_max = [4.0, 3.0, 2.7]
angle_min = [-1.0472, -1.0472, -3.14159]
angle_max = [1.0472, 1.0472, 3.14159]
tension_min = 0.0
tension_max = 300.0
[sampling]
position_min = [1.5, 1.0, 0.8]
position_max = [2.5, 2.0, 1.6]
psi_min = -0.3
psi_max = 0.3
"""


SHOP4 = """name = "shop4"
mass = 5.0
gravity = 9.81
center_of_gravity = [0.02, 0.0, -0.10]
anchors = [[0.0, 0.0, 2.5], [4.0, 0.0, 2.45], [4.0, 3.0, 2.5], [0.0, 3.0, 2.4]]
attachments = [[-0.2, -0.15, 0.0], [0.2, -0.15, 0.0], [0.2, 0.15, 0.0], [-0.2, 0.15, 0.0]]
[bounds]
position_min = [0.0, 0.0, 0.0]
position_max = [4.0, 3.0, 2.5]
angle_min = [-1.0472, -1.0472, -1.0472]
angle_max = [1.0472, 1.0472, 1.0472]
tension_min = 0.0
tension_max = 200.0
[sampling]
position_min = [0.8, 0.6, 0.5]
position_max = [3.2, 2.4, 1.8]
psi_min = -0.4
psi_max = 0.4
"""
#: issue 22's lengths for shop4 (msolve finds 12 real roots there)
SHOP4_LENGTHS = [2.773649955620747, 4.143003528217304, 3.4601169072545304, 1.594695775621331]


needs_msolve = pytest.mark.skipif(msolve_binary() is None,
                                  reason="msolve not installed (see problem/equilibria/msolve.py)")


@needs_msolve
@pytest.mark.slow
@pytest.mark.parametrize(
    ("n", "coplanar", "cog_height"),
    [pytest.param(*layout, marks=on_request)
     for layout in ((3, True, -0.1), (4, True, -0.1), (4, False, 0.05), (5, False, -0.1), (6, True, 0.1))],
)
def test_a_generated_robot_is_certified_on_first_use_and_has_msolves_real_roots(tmp_path, monkeypatch, n, coplanar,
                                                                                  cog_height):
    robot = _first_use(tmp_path, monkeypatch, robot_text(n, coplanar, cog_height, seed=1))
    assert is_spatial(robot) == (not coplanar)
    pose = np.r_[2.1, 1.6, 1.2, 0.05, -0.05, 0.1]
    _has_msolves_real_roots(robot, np.round(model.inverse_kinematics(robot, pose), 4))


@needs_msolve
@pytest.mark.slow
@pytest.mark.parametrize("name", [pytest.param("shop4", marks=on_request)])
def test_issue_22s_shop4_is_certified_on_first_use_and_has_msolves_real_roots(tmp_path, monkeypatch, name):
    """shop4: a plate similar to its frame, anchors nearly at one height, 198 roots of its 4
    taut cables (not 216), 10 of them of size 1e4 to 1e6 at the start parameters (reached by
    paths in double-double, problem.equilibria.precise)."""
    robot = _first_use(tmp_path, monkeypatch, SHOP4)
    assert startdata.start_system(robot, (0, 1, 2, 3)).verified_count == 198
    _has_msolves_real_roots(robot, np.round(SHOP4_LENGTHS, 4))


def _first_use(tmp_path, monkeypatch, text: str):
    """The robot file ``text`` with its start systems computed in a fresh cache, each certified
    complete and as many as msolve counts (independently, at the lengths of another pose)."""
    monkeypatch.setenv("CDPR_BENCH_MSOLVE", str(msolve_binary()))  # found before its cache folder moves
    monkeypatch.setenv("CDPR_BENCH_CACHE", str(tmp_path / "cache"))
    path = tmp_path / "robot.toml"
    path.write_text(text)
    robot = load_robot(str(path))
    startdata.forget_start_systems()
    subsets = startdata.cable_subsets(robot)
    assert startdata.ensure_start_systems(robot, subsets, progress=False) == subsets  # none shipped or cached
    rng = np.random.default_rng(7)
    for cables in subsets:
        start = startdata.start_system(robot, cables)
        lengths = np.round(model.inverse_kinematics(robot, np.r_[rng.uniform(1.6, 2.4), rng.uniform(1.1, 1.9),
                                                                 rng.uniform(0.9, 1.5), rng.uniform(-0.2, 0.2, 3)]), 3)
        count = root_count(quadratic_system(robot, cables), lengths)
        assert start.trace_passed and len(start.solutions) == count, cables
    return robot


def _has_msolves_real_roots(robot, lengths: np.ndarray) -> None:
    """At ``lengths`` the oracle's all-taut equilibria are msolve's real roots, every one, no other."""
    system = quadratic_system(robot)
    exact = solve_with_msolve(system, lengths, timeout=1800.0)
    found = all_equilibria(robot, lengths, slack=False)
    ours = np.array([unknowns_from_z(system, robot, s.z, lengths) for s in found.solutions])
    ours = ours.reshape(-1, system.n_unknowns)
    assert found.complete and not exact.positive_dimensional
    assert len(ours) == len(exact.real)
    for root in exact.real:
        assert np.min(np.max(np.abs(ours - root), axis=1)) < 1e-8
    startdata.forget_start_systems()
