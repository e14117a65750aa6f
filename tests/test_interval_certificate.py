"""Interval certificates per root (problem.equilibria.interval_certificate): every root of the paper case
is proven, its box holds the root computed to 50 digits in exact rational arithmetic from the physics
written out here (not from the module's forms), a box moved off the root fails, a double root fails, and
the interval arithmetic encloses exact sums and products (fractions.Fraction)."""

from __future__ import annotations

import json
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from benchmarks.cli import main
from benchmarks.commands.equilibria import record
from benchmarks.formats.instances import certified_roots
from problem.equilibria import all_equilibria
from problem.equilibria import interval_certificate as ic
from problem.equilibria.polynomial import quadratic_system
from problem.poses import PAPER_LENGTHS, generate_poses
from problem.robot import load_robot


@pytest.fixture(scope="module")
def paper_case():
    """The paper case's equilibria and their certificates."""
    robot = load_robot("paper")
    found = all_equilibria(robot, PAPER_LENGTHS)
    return robot, found, ic.certify_equilibria(robot, found.lengths, found.solutions)


def _cross(a, b):
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def _dot(a, b):
    return sum(u * v for u, v in zip(a, b, strict=True))


def _physics(robot, lengths, taut, x):
    """The equilibrium equations of a platform with attachments in its z = 0 plane, in the
    order of the polynomial system (rotation, one row per cable, force, moment about the
    origin), for any number type; x = (X, r1, r2, t), R = [r1, r2, r1 x r2], t_i = f_i / (l_i m g)."""
    position, r1, r2, t = x[0:3], x[3:6], x[6:9], x[9:]
    r3 = _cross(r1, r2)
    exact = [[Fraction(float(v)) for v in row] for row in robot.anchors]
    rotate = lambda b: [Fraction(float(b[0])) * r1[a] + Fraction(float(b[1])) * r2[a]  # noqa: E731
                        + Fraction(float(b[2])) * r3[a] for a in range(3)]
    points = [[position[a] + rotate(b)[a] for a in range(3)] for b in robot.attachments]
    cables = [[p[a] - q[a] for a in range(3)] for p, q in zip(exact, points, strict=True)]
    rows = [_dot(r1, r1) - 1, _dot(r2, r2) - 1, _dot(r1, r2)]
    rows += [_dot(v, v) - Fraction(float(length)) ** 2 if on else ti
             for v, length, on, ti in zip(cables, lengths, taut, t, strict=True)]
    rows += [sum(ti * v[a] for ti, v in zip(t, cables, strict=True)) - (1 if a == 2 else 0) for a in range(3)]
    centre = [position[a] + rotate(robot.center_of_gravity)[a] for a in range(3)]
    moments = [_cross(q, p) for q, p in zip(points, exact, strict=True)]
    weight = _cross(centre, [0, 0, -1])
    rows += [sum(ti * mo[a] for ti, mo in zip(t, moments, strict=True)) + weight[a] for a in range(3)]
    return rows


def exact_root(robot, lengths, root, centre):
    """The root near ``centre`` to 50 digits: simplified Newton in exact rationals on :func:`_physics`,
    with the float inverse Jacobian of the polynomial system at the centre as its fixed matrix."""
    system = quadratic_system(robot, tuple(i for i, on in enumerate(root.taut) if on))
    _, jacobian = system.evaluate(np.append(centre, 1.0)[None].astype(complex), (np.asarray(lengths) ** 2)[None])
    inverse = np.linalg.inv(jacobian[0, :, :-1].real)
    x = [Fraction(float(v)) for v in centre]
    for _ in range(12):
        residual = _physics(robot, lengths, root.taut, x)
        step = inverse @ np.array([float(r) for r in residual])
        x = [xi - Fraction(float(si)) for xi, si in zip(x, step, strict=True)]
        if np.max(np.abs(step)) < 1e-60:
            break
    assert max(abs(r) for r in _physics(robot, lengths, root.taut, x)) < Fraction(1, 10**50)
    return x


def _inside(point, certificate) -> bool:
    """Every exact coordinate lies in the certificate's float box."""
    return all(Fraction(float(lo)) <= v <= Fraction(float(hi))
               for v, lo, hi in zip(point, certificate.lo, certificate.hi, strict=True))


def test_every_root_of_the_paper_case_is_certified_in_a_small_box_around_it(paper_case):
    robot, found, certificates = paper_case
    assert len(found.solutions) == len(certificates) > 4
    assert any(not all(root.taut) for root in found.solutions)  # slack-subset roots are certified too
    for root, certificate in zip(found.solutions, certificates, strict=True):
        assert certificate.test == ic.KRAWCZYK and certificate.unique, certificate.reason
        _, centre = ic.centre_of(robot, root, found.lengths)
        assert np.all(certificate.lo <= centre) and np.all(centre <= certificate.hi)
        assert 0 < certificate.radius < 1e-9
    assert ic.distinct(found.solutions, certificates)
    assert not ic.distinct(found.solutions + found.solutions[:1], certificates + certificates[:1])  # one root twice


def test_every_root_of_a_spatial_robot_is_certified():
    """camera4's attachments lie on two levels: its system has r3 and its three rows."""
    robot = load_robot("camera4")
    (case,) = generate_poses(robot, 1, seed=7)
    found = all_equilibria(robot, case.lengths)
    certificates = ic.certify_equilibria(robot, found.lengths, found.solutions)
    assert found.solutions and all(c.unique for c in certificates), [c.reason for c in certificates]
    assert all(len(c.lo) == 12 + robot.n_cables for c in certificates)
    assert ic.distinct(found.solutions, certificates)


@pytest.mark.parametrize("taut", ["all", "slack"])
def test_the_box_holds_the_root_computed_to_50_digits_from_the_physics(paper_case, taut):
    robot, found, certificates = paper_case
    index = next(k for k, root in enumerate(found.solutions) if all(root.taut) == (taut == "all"))
    root = found.solutions[index]
    _, centre = ic.centre_of(robot, root, found.lengths)
    assert _inside(exact_root(robot, found.lengths, root, centre), certificates[index])


def test_a_box_moved_off_the_root_is_not_certified_and_a_moved_centre_finds_the_root_again(paper_case):
    robot, found, certificates = paper_case
    root, certificate = found.solutions[0], certificates[0]
    cables, centre = ic.centre_of(robot, root, found.lengths)
    exact = exact_root(robot, found.lengths, root, centre)
    forms = ic.affine_forms(robot, cables, found.lengths)
    batch = ic.Interval(forms.lo[None], forms.hi[None])
    half = (certificate.hi - certificate.lo) / 2
    moved = centre + 10 * np.max(half)
    jacobian = np.linalg.inv(ic._midpoint_jacobians(batch, moved[None])[0])
    passed, box, _ = ic.krawczyk(batch, moved[None], half[None], jacobian)
    nearest = np.array([float(v) for v in exact])
    assert not np.all((box.lo[0] <= nearest) & (nearest <= box.hi[0]))  # the moved box misses the root
    assert not passed[0]
    again = ic.certify_points(batch, (centre + 1e-8)[None])[0]
    assert again.unique and again.radius > 1e-8 and _inside(exact, again)
    far = ic.certify_points(batch, (centre + 1e-2)[None])[0]
    assert not far.unique and far.test is None and "outgrew" in far.reason


def _forms(*rows) -> ic.Interval:
    """One system of point forms (m rows of (m + 1, m + 1)) as a batch of one."""
    forms = np.array(rows, dtype=float)[None]
    return ic.Interval.point(forms)


def test_a_double_root_is_not_certified_and_a_simple_one_is():
    double = _forms([[1.0, -1.0], [-1.0, 1.0]])  # (x - 1)^2
    for centre in (1.0, 1.0 + 1e-9, 1.0 - 1e-6):
        assert not ic.certify_points(double, np.array([[centre]]))[0].unique
    tangent = _forms(np.diag([1.0, 1.0, -1.0]), [[0, 0, 0], [0, 0, 0.5], [0, 0.5, -1.0]])  # circle and tangent y = 1
    for centre in ([0.0, 1.0], [1e-8, 1.0]):
        failed = ic.certify_points(tangent, np.array([centre]))[0]
        assert not failed.unique and failed.reason
    simple = ic.certify_points(_forms([[1.0, 0.0], [0.0, -2.0]]), np.array([[np.sqrt(2.0)]]))[0]  # x^2 - 2
    assert simple.unique
    lo, hi = Fraction(float(simple.lo[0])), Fraction(float(simple.hi[0]))
    assert 0 < lo and lo * lo < 2 < hi * hi


finite = st.floats(min_value=-1e150, max_value=1e150, allow_nan=False, allow_infinity=False)


@given(st.lists(st.tuples(finite, finite), min_size=2, max_size=6))
def test_interval_sums_and_products_enclose_the_exact_ones(pairs):
    intervals = [ic.Interval(np.array(min(p)), np.array(max(p))) for p in pairs]
    a, b = intervals[0], intervals[1]
    corners = [Fraction(float(u)) * Fraction(float(v)) for u in (a.lo, a.hi) for v in (b.lo, b.hi)]
    product = a * b
    assert Fraction(float(product.lo)) <= min(corners) and max(corners) <= Fraction(float(product.hi))
    stacked = ic.Interval(np.array([float(i.lo) for i in intervals]), np.array([float(i.hi) for i in intervals]))
    total = stacked.sum(0)
    assert Fraction(float(total.lo)) <= sum(Fraction(float(i.lo)) for i in intervals)
    assert sum(Fraction(float(i.hi)) for i in intervals) <= Fraction(float(total.hi))
    difference = a - b
    assert Fraction(float(difference.lo)) <= Fraction(float(a.lo)) - Fraction(float(b.hi))
    assert Fraction(float(a.hi)) - Fraction(float(b.lo)) <= Fraction(float(difference.hi))


def test_the_exact_forms_enclose_the_robots_coefficients_within_an_ulp():
    robot = load_robot("paper")
    lower, upper = ic.exact_forms(robot)
    floats = quadratic_system(robot).forms
    assert np.all(lower.forms <= upper.forms)
    assert np.all(upper.forms - lower.forms <= np.spacing(np.abs(floats)) * 2 + 1e-320)
    for i, row in enumerate(lower.length_rows):  # the (h, h) coefficient of cable i's row is |P_i|^2
        exact = sum(Fraction(float(p)) ** 2 for p in robot.anchors[i])
        assert Fraction(float(lower.forms[row, -1, -1])) <= exact <= Fraction(float(upper.forms[row, -1, -1]))


def test_equilibria_certify_prints_each_roots_certificate(paper_case, capsys):
    robot, found, _ = paper_case
    assert "certificate" not in record(robot, found)["solutions"][0]  # only --certify adds it
    lengths = [str(v) for v in PAPER_LENGTHS]
    assert main(["equilibria", "--lengths", *lengths, "--certify", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["roots_certified"] == len(data["solutions"]) and data["roots_distinct"] is True
    for solution in data["solutions"]:
        certificate = solution["certificate"]
        assert certificate["test"] == "krawczyk" and certificate["unique"] and certificate["reason"] == ""
        assert 0 < certificate["position_radius"] <= certificate["radius"] < 1e-9
    assert certified_roots({"equilibria": data["solutions"]}) == len(data["solutions"])
    assert certified_roots({"equilibria": [{"position": [0, 0, 0]}]}) is None
    assert main(["equilibria", "--lengths", *lengths, "--certify"]) == 0
    text = capsys.readouterr().out
    assert text.count("certified (krawczyk)") == len(data["solutions"])
    assert f"{len(data['solutions'])} of {len(data['solutions'])} roots proven" in text
