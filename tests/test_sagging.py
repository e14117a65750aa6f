"""Sagging cables (Irvine's elastic catenary, problem/cables.py and problem/sagging.py) and each
cable model's own stability (problem/scoring.py).

The catenary is checked against an independent numerical integration of a hanging elastic
cable written here from its equilibrium (scipy.integrate), not from the module's closed form;
stability against finite differences of each model's potential energy, written out here.
"""

from __future__ import annotations

import csv
import json
import math
import tomllib
from importlib import resources

import numpy as np
import pytest
from scipy.integrate import quad, solve_ivp
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

from benchmarks.cli import main
from methods import Budget, available_methods, make_method
from methods.newton import NewtonSolver
from problem import model, scoring
from problem.cables import catenary_span
from problem.dk import DKProblem
from problem.errors import CdprError, RobotFileError
from problem.ops import NumpyOps
from problem.poses import generate_poses
from problem.robot import load_robot, robot_from_dict
from problem.trajectory import equilibrium_path

G = 9.81
SAGGING = ("irma4u-sagging", "grab3-sagging")


def _integrated_span(horizontal, vertical, length, stiffness, weight):
    """Where the anchor end of a hanging elastic cable lies, by integrating its equilibrium from
    the attachment (s = 0) to the anchor (s = L0), s the unstrained arc length: the tension's
    horizontal part is constant, its vertical part grows by the weight w ds of each element, and
    each element stretches along its tension, d(x, y)/ds = (1 + T / EA) (T_h, T_v) / T."""
    def rhs(_, y):
        t = math.hypot(y[2], y[3])
        return [(1 + t / stiffness) * y[2] / t, (1 + t / stiffness) * y[3] / t, 0.0, weight]

    sol = solve_ivp(rhs, (0, length), [0, 0, horizontal, vertical - weight * length], rtol=1e-13, atol=1e-14,
                    method="DOP853")
    return sol.y[0, -1], sol.y[1, -1], sol.y[3, -1]


@pytest.fixture(scope="module")
def cases():
    """A generated case of each bundled sagging robot."""
    return {name: generate_poses(load_robot(name), 1, 3) for name in SAGGING}


def test_catenary_span_matches_an_integrated_hanging_cable():
    rng = np.random.default_rng(7)
    for _ in range(6):
        horizontal, vertical, length = rng.uniform(5, 300), rng.uniform(-50, 300), rng.uniform(0.3, 3)
        stiffness, weight = rng.uniform(1e4, 3e5), rng.uniform(0.001, 0.1) * G
        h, v = catenary_span(NumpyOps, horizontal, vertical, length, stiffness, weight)
        h_ode, v_ode, top = _integrated_span(horizontal, vertical, length, stiffness, weight)
        assert abs(top - vertical) < 1e-9  # the anchor's vertical force is the attachment's plus the weight
        assert abs(h - h_ode) < 1e-9 and abs(v - v_ode) < 1e-9, (h - h_ode, v - v_ode)


def test_weightless_cables_are_elastic():
    """As w -> 0 the catenary becomes the straight elastic cable, and a sagging robot's residual at
    an elastic equilibrium (mapped to H and V) vanishes: the sag's effect is first order in w."""
    horizontal, low, length, stiffness = 80.0, 60.0, 1.5, 2e5
    tension = math.hypot(horizontal, low)
    stretched = length * (1 + tension / stiffness)
    for weight in (1e-2, 1e-4, 1e-6):
        h, v = catenary_span(NumpyOps, horizontal, low + weight * length, length, stiffness, weight)
        assert abs(h - stretched * horizontal / tension) < weight and abs(v - stretched * low / tension) < weight
    text = resources.files("problem").joinpath("robots/irma4u-sagging.toml").read_text()
    elastic = robot_from_dict({**tomllib.loads(text), "cables": dict(model="elastic", stiffness=2.0e5)})
    case = generate_poses(elastic, 1, 2)[0]
    # below about 1e-6 kg/m the closed form's difference of two asinh loses the digits it gains
    for mass_per_metre, bound in ((1e-4, 1e-4), (1e-6, 1e-6)):
        data = tomllib.loads(text)
        data["cables"]["weight"] = mass_per_metre
        robot = robot_from_dict(data)
        chord = robot.anchors - model.attachment_world(robot, case.truth[:6])
        unit = chord / np.linalg.norm(chord, axis=1)[:, None]
        f = case.truth[6:]
        z = np.concatenate([case.truth[:6], f * np.hypot(unit[:, 0], unit[:, 1]),
                            f * unit[:, 2] + robot.cable_weights * case.lengths])
        assert np.max(np.abs(model.residual_at(robot, z, case.lengths))) < bound


@pytest.mark.parametrize("name", SAGGING)
def test_sagging_cases_are_equilibria_with_consistent_lengths(name, cases):
    robot = load_robot(name)
    n = robot.n_cables
    assert robot.n_unknowns == 6 + 2 * n
    for case in cases[name]:
        z, lengths = case.truth, case.lengths
        assert np.max(np.abs(model.residual_at(robot, z, lengths))) < 1e-10
        np.testing.assert_allclose(model.residuals(robot, z, lengths), model.residual_at(robot, z, lengths), atol=1e-12)
        # the lengths regenerated from the pose and H, V alone are the case's
        np.testing.assert_allclose(model.given_lengths(robot, z), lengths, rtol=0, atol=1e-10)
        # the anchors' positions from the integrated cable: h, v are |L_xy| and L_z
        chord = robot.anchors - model.attachment_world(robot, z[:6])
        for i in range(n):
            h, v, _ = _integrated_span(z[6 + i], z[6 + n + i], lengths[i], robot.cables.stiffness[i],
                                       robot.cable_weights[i])
            assert abs(h - math.hypot(*chord[i, :2])) < 1e-9 and abs(v - chord[i, 2]) < 1e-9
        tensions = model.attachment_tensions(robot, z, lengths)
        np.testing.assert_allclose(tensions, np.hypot(z[6 : 6 + n], z[6 + n :] - robot.cable_weights * lengths))
        assert np.all((tensions > robot.tension_min) & (tensions < robot.tension_max))


@pytest.mark.parametrize("name", SAGGING)
def test_sagging_jacobians_match_finite_differences(name, cases):
    robot = load_robot(name)
    case = cases[name][0]
    problem = DKProblem(robot, case.lengths)
    z = case.truth
    steps = 1e-6 * np.maximum(1.0, np.abs(z))
    numeric = np.stack([(problem.residual(z + e) - problem.residual(z - e)) / (2 * s)
                        for e, s in zip(np.diag(steps), steps, strict=True)], axis=1)
    analytic = problem.jacobian(z)
    assert analytic.shape == (robot.n_unknowns, robot.n_unknowns)
    np.testing.assert_allclose(analytic, numeric, rtol=0, atol=1e-6 * max(1.0, np.max(np.abs(analytic))))
    np.testing.assert_allclose(problem.batch_jacobian(z[None])[0], analytic, atol=1e-9)


def _energy_hessian_by_differences(energy, q: np.ndarray, step: float) -> np.ndarray:
    """Central second differences of ``energy`` at ``q``, (6, 6), the upper triangle mirrored."""
    eye = np.eye(6) * step
    hess = np.zeros((6, 6))
    for i, j in zip(*np.triu_indices(6), strict=True):
        a, b = eye[i], eye[j]
        hess[i, j] = hess[j, i] = (energy(q + a + b) - energy(q + a - b) - energy(q - a + b)
                                   + energy(q - a - b)) / (4 * step**2)
    return hess


def _platform_energy(robot, q):
    """m g times the height of the centre of gravity."""
    return robot.weight * (q[2] + (model.rotation_matrix(q[3:6]) @ robot.center_of_gravity)[2])


def test_elastic_stability_is_the_hessian_of_the_elastic_energy():
    """U(q) = m g z_G + sum EA / (2 L0) (l_i(q) - L0_i)^2 at fixed unstrained lengths L0."""
    robot = load_robot("irma4u-elastic")
    case = generate_poses(robot, 1, 5)[0]

    def energy(q):
        stretched = model.inverse_kinematics(robot, q)
        return _platform_energy(robot, q) + np.sum(robot.cables.stiffness / (2 * case.lengths)
                                                   * (stretched - case.lengths) ** 2)

    numeric = _energy_hessian_by_differences(energy, case.truth[:6], 1e-5)
    analytic = scoring.energy_hessian(robot, case.truth, case.lengths)
    np.testing.assert_allclose(analytic, numeric, rtol=0, atol=1e-7 * np.max(np.abs(analytic)))
    stab = scoring.stability(robot, case.truth)
    assert stab.stable and math.isclose(stab.min_eigenvalue, np.min(np.linalg.eigvalsh(numeric)), rel_tol=1e-4)


def _cable_energy(horizontal, vertical, length, stiffness, weight, bottom):
    """Elastic plus gravitational energy of one catenary whose attachment end is at height ``bottom``:
    the integrals over the unstrained arc of T^2 / (2 EA) and of w times the height y(s), written by
    parts as the integral of (L0 - s) y'(s), y' = (1 + T / EA) T_v / T the slope of the stretched
    element (independent of the closed form)."""
    low = vertical - weight * length

    def tension(s):
        return math.hypot(horizontal, low + weight * s)

    def rise(s):
        return (length - s) * (1 + tension(s) / stiffness) * (low + weight * s) / tension(s)

    elastic = quad(lambda s: tension(s) ** 2 / (2 * stiffness), 0, length, epsabs=1e-14, epsrel=1e-14)[0]
    return elastic + weight * (length * bottom + quad(rise, 0, length, epsabs=1e-14, epsrel=1e-14)[0])


def test_sagging_stability_is_the_hessian_of_the_catenaries_energy(cases):
    """U(q) = m g z_G + the cables' energy, each cable's (H, V) solved for its chord at q."""
    robot = load_robot("grab3-sagging")
    case = cases["grab3-sagging"][0]
    n = robot.n_cables
    z, lengths = case.truth, case.lengths

    def energy(q):
        attached = model.attachment_world(robot, q)
        chord = robot.anchors - attached
        total = _platform_energy(robot, q)
        for i in range(n):
            args = (lengths[i], robot.cables.stiffness[i], robot.cable_weights[i])
            target = (math.hypot(*chord[i, :2]), chord[i, 2])
            fit = least_squares(lambda p, a=args, t=target: np.subtract(catenary_span(NumpyOps, *p, *a), t),
                                [z[6 + i], z[6 + n + i]], xtol=1e-15, ftol=1e-15, gtol=1e-15, method="lm")
            total += _cable_energy(*fit.x, *args, attached[i, 2])
        return total

    numeric = _energy_hessian_by_differences(energy, z[:6], 5e-5)
    analytic = scoring.energy_hessian(robot, z, lengths)
    np.testing.assert_allclose(analytic, numeric, rtol=0, atol=2e-4 * np.max(np.abs(analytic)))
    assert scoring.stability(robot, z).stable


def _bad(data, match):
    with pytest.raises(RobotFileError, match=match) as info:
        robot_from_dict(data)
    assert "\n" not in str(info.value)


def test_bad_sagging_cables_are_refused_naming_the_field():
    text = resources.files("problem").joinpath("robots/paper.toml").read_text()
    for cables, match in (
        (dict(model="sagging", stiffness=2.0e5, weight=-0.01), "'weight' must be > 0 \\(a mass per metre in kg/m\\)"),
        (dict(model="sagging", stiffness=2.0e5, weight=0), "'weight' must be > 0"),
        (dict(model="sagging", stiffness=2.0e5, weight=[0.01, 0.02]), "'weight' must be a list of 4 numbers"),
        (dict(model="sagging", stiffness=2.0e5, weight="light"), "'weight' must be a finite number"),
        (dict(model="sagging", stiffness=2.0e5), "field 'weight' is missing"),
        (dict(model="sagging", weight=0.01), "field 'stiffness' is missing"),
        (dict(model="elastic", stiffness=2.0e5, weight=0.01), "'weight' needs model = \"sagging\""),
        (dict(model="sagging", stiffness=2.0e5, wieght=0.01), "unknown key 'wieght' \\(did you mean 'weight'\\?\\)"),
    ):
        _bad({**tomllib.loads(text), "cables": cables}, match)
    pulleys = tomllib.loads(resources.files("problem").joinpath("robots/irma4u.toml").read_text())
    _bad({**pulleys, "cables": dict(model="sagging", stiffness=2.0e5, weight=0.01)}, "sagging cables run to point")


def test_a_bad_weight_is_one_line_from_the_command_line(tmp_path, capsys):
    text = resources.files("problem").joinpath("robots/irma4u-sagging.toml").read_text()
    path = tmp_path / "bad.toml"
    path.write_text(text.replace("weight = 0.006", "weight = -0.006"))
    assert main(["lengths", "--robot", str(path), "--pose", "0", "0", "0.9", "0", "0", "0", "--json"]) == 2
    err = capsys.readouterr().err.strip()
    assert "'weight' must be > 0" in err and "\n" not in err and "Traceback" not in err


def _issue_spans(horizontal, vertical, length, stiffness, weight):
    """h and v of the issue's catenary, written out here."""
    low = vertical - weight * length
    h = horizontal * length / stiffness + horizontal / weight * (math.asinh(vertical / horizontal)
                                                                 - math.asinh(low / horizontal))
    v = (vertical * length - weight * length**2 / 2) / stiffness + (math.hypot(horizontal, vertical)
                                                                    - math.hypot(horizontal, low)) / weight
    return h, v


def _model_error(robot, pose, horizontal, vertical, lengths) -> float:
    """Largest violation of the sagging model by an answer: each cable's spans against the
    chord from its attachment (R = Rx Ry Rz) to its anchor, and the platform's force and moment
    balance with each cable pulling H towards its anchor horizontally and V - w L0 upwards."""
    rot = Rotation.from_euler("XYZ", pose[3:6]).as_matrix()
    arms = robot.attachments @ rot.T
    chords = robot.anchors - (pose[:3] + arms)
    errors, force, moment = [], np.array([0.0, 0.0, -robot.weight]), np.cross(rot @ robot.center_of_gravity,
                                                                              [0.0, 0.0, -robot.weight])
    for i in range(robot.n_cables):
        w = robot.cables.weight[i] * robot.gravity
        h, v = _issue_spans(horizontal[i], vertical[i], lengths[i], robot.cables.stiffness[i], w)
        reach = math.hypot(*chords[i, :2])
        errors += [h - reach, v - chords[i, 2]]
        pull = np.array([horizontal[i] * chords[i, 0] / reach, horizontal[i] * chords[i, 1] / reach,
                         vertical[i] - w * lengths[i]])
        force, moment = force + pull, moment + np.cross(arms[i], pull)
    return float(np.max(np.abs([*errors, *force, *moment])))


def _cells(values) -> list[str]:
    """Numbers as command-line arguments, in their shortest round-trip form."""
    return [repr(float(v)) for v in values]


def test_poses_lengths_and_solve_agree_on_the_command_line(tmp_path, capsys):
    """poses -> lengths (with and without tensions) -> solve on a sagging robot, all to 1e-8."""
    robot = load_robot("grab3-sagging")
    out = tmp_path / "cases.csv"
    assert main(["poses", "--robot", "grab3-sagging", "--count", "1", "--seed", "2", "--out", str(out)]) == 0
    capsys.readouterr()
    row = next(csv.DictReader(out.open()))
    n = robot.n_cables
    pick = lambda prefix: np.array([float(row[f"{prefix}{i}"]) for i in range(1, n + 1)])  # noqa: E731
    lengths, f, horizontal, vertical = pick("l"), pick("f"), pick("h"), pick("v")
    pose = np.array([float(row[k]) for k in ("x", "y", "z", "theta", "phi", "psi")])
    assert _model_error(robot, pose, horizontal, vertical, lengths) < 1e-8
    np.testing.assert_allclose(f, np.hypot(horizontal, vertical - robot.cables.weight * robot.gravity * lengths),
                               rtol=0, atol=1e-9)
    for extra in ([], ["--tensions", *_cells(f)]):
        assert main(["lengths", "--robot", "grab3-sagging", "--pose", *_cells(pose), *extra, "--json"]) == 0
        record = json.loads(capsys.readouterr().out)
        np.testing.assert_allclose(record["lengths"], lengths, rtol=0, atol=1e-8)
        np.testing.assert_allclose(record["horizontal"], horizontal, rtol=0, atol=1e-8)
        np.testing.assert_allclose(record["vertical"], vertical, rtol=0, atol=1e-8)
    for method in ("scipy-lsq", "newton", "casadi-ipopt"):
        assert main(["solve", "--robot", "grab3-sagging", "--lengths", *_cells(lengths), "--method", method,
                     "--json"]) == 0
        answer = json.loads(capsys.readouterr().out)
        assert answer["converged"] and answer["stable"], (method, answer["message"])
        found = np.array(answer["position"] + answer["euler"])
        assert _model_error(robot, found, answer["horizontal"], answer["vertical"], lengths) < 1e-8, method
        np.testing.assert_allclose(found, pose, rtol=0, atol=1e-8)
        np.testing.assert_allclose(answer["tensions"], f, rtol=0, atol=1e-7)


#: methods left out of the next test: importing cma and nevergrad takes seconds, and they see the
#: problem only through the batched Delta, as scipy-de and the GAs do
SLOW_IMPORTS = {"cma-es", "nevergrad"}


def test_every_method_runs_on_a_sagging_robot_or_refuses_in_one_line(cases):
    robot = load_robot("grab3-sagging")
    case = cases["grab3-sagging"][0]
    refused = {}
    for name in sorted(set(available_methods()) - SLOW_IMPORTS):
        try:
            solution = make_method(name).solve(DKProblem(robot, case.lengths), seed=0, budget=Budget(max_iterations=3))
        except CdprError as exc:
            refused[name] = str(exc)
            continue
        assert solution.z.shape == (robot.n_unknowns,), name
    # homotopy follows the straight cables' stored roots to the weight: it refuses only while they are not stored
    assert set(refused) <= {"homotopy"}, refused
    assert "no stored start roots" in refused.get("homotopy", "no stored start roots")
    assert all("\n" not in message and "sagging" in message or "elastic" in message for message in refused.values())


def test_scores_judge_stability_at_the_given_lengths(cases, monkeypatch):
    """score() hands the case's lengths to the energy test, so it never has to recover them from
    the answer (for sagging cables, a root search per cable that a wild answer can defeat)."""
    robot = load_robot("grab3-sagging")
    case = cases["grab3-sagging"][0]

    def refuse(*_):
        raise ValueError("the lengths were recovered from the answer")

    monkeypatch.setattr(model, "given_lengths", refuse)
    scored = scoring.score(robot, case.truth, case.truth, case.lengths)
    assert scored["stable"] and scored["feasible"] and scored["delta"] < 1e-20


def test_an_equilibrium_path_of_a_sagging_robot_uses_its_jacobian_at_the_lengths(cases):
    """The path's Newton steps need the sagging Jacobian, which depends on the given lengths."""
    robot = load_robot("grab3-sagging")
    case = cases["grab3-sagging"][0]
    start = case.truth + np.r_[1e-6, -1e-6, 1e-6, np.zeros(3 + 2 * robot.n_cables)]
    path = equilibrium_path(robot, np.array([0.0, 0.001]), np.array([case.lengths, case.lengths]), start, case.truth)
    np.testing.assert_allclose(path.truth[-1], case.truth, rtol=0, atol=1e-9)


def test_the_tension_eliminating_newton_solver_refuses_sagging_robots_in_one_line():
    with pytest.raises(CdprError, match="sagging cables") as info:
        NewtonSolver(load_robot("grab3-sagging"))
    assert "\n" not in str(info.value)
