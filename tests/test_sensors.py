"""The sensors' measurement models (problem/sensors.py) against independent geometry, their noise,
and the weighted estimation problem of DKProblem (docs/sensors.md)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.optimize import brentq
from scipy.spatial.transform import Rotation

from benchmarks.cli import main
from benchmarks.formats.casefile import read_suite_cases
from benchmarks.formats.cells import CaseFileError
from benchmarks.harness.plan import method_entries, plan_runs
from benchmarks.harness.worker import execute
from benchmarks.suites.loading import load_suite
from problem import model, sensors
from problem.dk import DKProblem
from problem.poses import Case, generate_poses
from problem.robot import load_robot
from problem.sensor_cases import SensorCase, sensor_cases

ALL = ("lengths", "swivel", "wrap", "inclinometer", "yaw", "loads")
SIGMAS = {"lengths": 0.01, "swivel": math.radians(3), "wrap": math.radians(3), "roll": math.radians(1),
          "pitch": math.radians(1), "yaw": math.radians(3), "loads": 2.0}


@pytest.fixture(scope="module")
def irma():
    """IRMA4U (pulleys) and two of its seeded equilibria."""
    robot = load_robot("irma4u")
    return robot, generate_poses(robot, 2, 5)


def _measurements(robot, z, sensor_set, values=None):
    values = sensors.measure(robot, z, sensor_set) if values is None else values
    return sensors.make_measurements(robot, sensor_set, values, SIGMAS)


def test_roll_pitch_yaw_are_the_zyx_angles_of_r():
    """The inclinometer and AHRS readings are scipy's intrinsic ZYX Euler angles (yaw, pitch, roll)
    of the model's R, at random orientations of a robot."""
    robot = load_robot("paper")
    rng = np.random.default_rng(3)
    for angles in rng.uniform(-1.0, 1.0, (6, 3)):
        z = np.concatenate([[1.5, 1.5, 1.5], angles, np.ones(4)])
        read = sensors.measure(robot, z, ("lengths", "inclinometer", "yaw"))
        yaw, pitch, roll = Rotation.from_matrix(model.rotation_matrix(angles)).as_euler("ZYX")
        assert np.allclose([read["roll"], read["pitch"], read["yaw"]], [roll, pitch, yaw], atol=1e-12)


def _wrap_by_tangent(point, axis, reference, radius, attached):
    """Swivel and wrap angles and the paid-out length of one cable from explicit geometry: the
    pulley turns about its axis to face the attachment; the cable enters at D running along the
    axis, winds round the circle of centre C = D + r u in that plane and leaves at the tangent
    point T whose tangent runs on towards the attachment (found by root finding on the circle)."""
    normal = np.cross(axis, reference)
    p = attached - point
    swivel = math.atan2(p @ normal, p @ reference)
    u = math.cos(swivel) * reference + math.sin(swivel) * normal
    centre = point + radius * u

    def on_circle(g):
        return centre + radius * (-math.cos(g) * u + math.sin(g) * axis)

    def tangency(g):
        return (attached - on_circle(g)) @ (on_circle(g) - centre)

    grid = np.linspace(1e-6, 2 * math.pi - 1e-6, 721)
    values = [tangency(g) for g in grid]
    for a, b, fa, fb in zip(grid, grid[1:], values, values[1:], strict=False):
        if fa * fb < 0:
            g = brentq(tangency, a, b, xtol=1e-15)
            forward = radius * (math.sin(g) * u + math.cos(g) * axis)  # d(on_circle)/dg
            if (attached - on_circle(g)) @ forward > 0:
                return swivel, g, np.linalg.norm(attached - on_circle(g)) + radius * g
    raise AssertionError("no tangent point")


def test_swivel_wrap_and_length_from_explicit_pulley_geometry(irma):
    """Each pulley's swivel and wrap angles, and the cable's length, match the tangent construction."""
    robot, cases = irma
    for case in cases:
        read = sensors.measure(robot, case.truth, ALL)
        attached = model.rotation_matrix(case.truth[3:6]) @ robot.attachments.T + case.truth[:3, None]
        for i in range(robot.n_cables):
            p = robot.pulleys
            swivel, wrap, length = _wrap_by_tangent(p.points[i], p.axes[i], p.references[i], p.radii[i], attached[:, i])
            assert read["swivel"][i] == pytest.approx(swivel, abs=1e-10)
            assert read["wrap"][i] == pytest.approx(wrap, abs=1e-9)
            assert read["lengths"][i] == pytest.approx(length, abs=1e-9)
        assert np.array_equal(read["loads"], case.truth[6:])
        assert np.allclose(read["lengths"], case.lengths, atol=1e-9)


def test_refusals_name_the_problem():
    """Unknown, repeated or lengths-less sensor sets, and pulley sensors on a robot without
    pulleys, are refused with one line naming them."""
    with pytest.raises(sensors.SensorError, match=r"unknown sensor 'swivl' \(did you mean 'swivel'\?\)"):
        sensors.parse_sensors("lengths,swivl")
    with pytest.raises(sensors.SensorError, match="must include 'lengths'"):
        sensors.parse_sensors("inclinometer")
    with pytest.raises(sensors.SensorError, match="'yaw' is named twice"):
        sensors.parse_sensors("lengths,yaw,yaw")
    assert sensors.parse_sensors("yaw, lengths,inclinometer") == ("lengths", "inclinometer", "yaw")
    assert sensors.label(sensors.parse_sensors("swivel,lengths")) == "lengths+swivel"
    paper = load_robot("paper")
    with pytest.raises(sensors.SensorError, match="robot 'paper' has no pulleys, so no swivel angles"):
        sensors.measure(paper, np.zeros(10), ("lengths", "swivel"))


def test_noise_file_schema(tmp_path):
    """A noise file's tables and keys are checked with the nearest known name; angles are given
    in degrees and read in radians; sigma is required, and a table for every sensor of the set."""
    good = {"lengths": {"sigma": 0.01}, "swivel": {"sigma": 3, "bias": -0.5, "step": 0.1}}
    noise = sensors.parse_noise(good, ("lengths", "swivel"))
    assert noise["swivel"].sigma == pytest.approx(math.radians(3))
    assert noise["swivel"].bias == pytest.approx(math.radians(-0.5))
    assert noise["swivel"].effective_sigma == pytest.approx(math.radians(math.sqrt(9 + 0.01 / 12)))
    assert noise["lengths"] == sensors.Noise(0.01)
    bad = [
        ({"lengths": {"sigma": 0.01}, "inclinometre": {"sigma": 1}}, r"unknown table 'inclinometre' \(did you mean "
                                                                     r"'inclinometer'\?\)"),
        ({"lengths": {"sigm": 0.01}}, r"\[lengths\]: unknown key 'sigm' \(did you mean 'sigma'\?\)"),
        ({"lengths": {"bias": 0.01}}, r"\[lengths\]: field 'sigma' is missing"),
        ({"lengths": {"sigma": -1}}, "sigma must not be negative"),
        ({"lengths": {"sigma": "big"}}, "sigma must be a finite number"),
        ({"lengths": {"sigma": 0}}, "sigma and step are both 0"),
        ({"swivel": {"sigma": 1}}, "table 'lengths' is missing"),
    ]
    for data, message in bad:
        with pytest.raises(sensors.SensorError, match=message):
            sensors.parse_noise(data, ("lengths",))
    path = tmp_path / "noise.toml"
    path.write_text("[lengths]\nsigma = 0.01\n[yaw]\nsigma = 3\n")
    assert sensors.read_noise(path, ("lengths", "yaw"))["yaw"].sigma == pytest.approx(math.radians(3))
    path.write_text("[lengths\nsigma = 0.01\n")
    with pytest.raises(sensors.SensorError, match="is not valid TOML"):
        sensors.read_noise(path, ("lengths",))


def test_noise_is_seeded_has_its_sigma_bias_and_step():
    """Readings depend on the seed only; the spread is sigma and the mean offset the bias (loose
    statistical bounds on 20,000 draws); a quantised reading is a whole number of steps."""
    true = {"lengths": np.full(20_000, 2.0), "yaw": np.asarray(0.3)}
    noise = {"lengths": sensors.Noise(0.01, bias=0.002), "yaw": sensors.Noise(0.0, step=0.05)}
    first = sensors.noisy_readings(true, noise, np.random.default_rng(9))
    again = sensors.noisy_readings(true, noise, np.random.default_rng(9))
    other = sensors.noisy_readings(true, noise, np.random.default_rng(10))
    assert np.array_equal(first["lengths"], again["lengths"]) and not np.array_equal(first["lengths"], other["lengths"])
    errors = first["lengths"] - 2.0
    assert np.std(errors) == pytest.approx(0.01, rel=0.05)
    assert np.mean(errors) == pytest.approx(0.002, abs=0.0005)
    assert first["yaw"] == pytest.approx(0.3, abs=1e-12)  # 0.3 is 6 steps of 0.05: rounding keeps it
    steps = sensors.noisy_readings({"loads": np.linspace(0, 1, 101)}, {"loads": sensors.Noise(0.01, step=0.25)},
                                   np.random.default_rng(1))["loads"] / 0.25
    assert np.allclose(steps, np.round(steps), atol=1e-12)


def _finite_differences(function, z, h=1e-6):
    return np.stack([(function(z + h * e) - function(z - h * e)) / (2 * h) for e in np.eye(len(z))], axis=1)


def test_weighted_jacobian_matches_finite_differences(irma):
    """DKProblem's weighted Jacobian (AD) is the derivative of its weighted residual, for every
    sensor on IRMA4U and for the pulley-free sensors on the paper robot, away from the truth."""
    robot, cases = irma
    paper = load_robot("paper")
    paper_z = np.array([1.4, 1.6, 1.2, 0.2, -0.3, 0.4, 1.0, 0.5, 0.7, 1.8])
    for bot, z, sensor_set in ((robot, cases[0].truth, ALL), (paper, paper_z, ("lengths", "inclinometer", "yaw",
                                                                                "loads"))):
        problem = DKProblem(bot, model.given_lengths(bot, z) + 0.01, measurements=_measurements(bot, z, sensor_set))
        trial = z + np.concatenate([np.full(6, 0.01), np.full(bot.n_cables, 0.5)])
        jac = problem.jacobian(trial)
        assert jac.shape == (problem.residual_size, bot.n_unknowns)
        fd = _finite_differences(problem.residual, trial)
        assert np.allclose(jac, fd, rtol=1e-6, atol=1e-5 * np.abs(jac).max())
        batch = problem.batch_jacobian(np.vstack([trial, z]))
        assert np.allclose(batch[0], jac, rtol=1e-12, atol=1e-9)
        assert np.allclose(problem.batch_residual(trial[None])[0], problem.residual(trial), rtol=1e-12, atol=1e-12)


def test_weighted_residual_rows_and_angle_wrap(irma):
    """The weighted residual is every reading's difference over its sigma, angles wrapped across
    +-pi, and the balance over BALANCE_TOLERANCE m g; its chi-square dof is M - n."""
    robot, cases = irma
    z = cases[0].truth
    values = sensors.measure(robot, z, ALL)
    shifted = {**values, "yaw": np.asarray(values["yaw"] + 2 * math.pi - 0.02), "loads": values["loads"] + 1.0}
    measurements = _measurements(robot, z, ALL, shifted)
    r = DKProblem(robot, cases[0].lengths, measurements=measurements).residual(z)
    n = robot.n_cables
    assert r.shape == (4 * n + 3 + 6,) and measurements.dof(n) == 3 * n + 3
    assert r[3 * n + 2] == pytest.approx(0.02 / SIGMAS["yaw"], rel=1e-9)  # wrapped, not 2 pi - 0.02
    assert np.allclose(r[3 * n + 3 : 4 * n + 3], -1.0 / SIGMAS["loads"], rtol=1e-12)
    balance = model.residual_at(robot, z, cases[0].lengths)[n:]
    assert np.allclose(r[-6:], balance / (sensors.BALANCE_TOLERANCE * robot.weight), rtol=1e-9, atol=1e-9)


def test_without_sensors_the_problem_is_todays(irma):
    """No measurements: the residual, Jacobian and Delta of the square problem, from the same code;
    with the lengths alone as a sensor: the same rows scaled by their weights."""
    robot, cases = irma
    case = cases[1]
    z = case.truth + 0.01
    plain = DKProblem(robot, case.lengths)
    assert plain.measurements is None and plain.residual_size == robot.n_cables + 6
    assert np.array_equal(plain.residual(z), model.residual_at(robot, z, case.lengths))
    assert np.array_equal(plain.batch_delta(z[None]), model.compiled_deltas(robot, z[None], case.lengths))
    lengths_only = DKProblem(robot, case.lengths, measurements=sensors.make_measurements(robot, ("lengths",), {},
                                                                                        SIGMAS))
    weights = np.concatenate([np.full(robot.n_cables, 100.0), np.full(6, 1 / (sensors.BALANCE_TOLERANCE *
                                                                               robot.weight))])
    assert np.allclose(lengths_only.residual(z), plain.residual(z) * weights, rtol=1e-10, atol=1e-12)
    assert np.allclose(lengths_only.jacobian(z), plain.jacobian(z) * weights[:, None], rtol=1e-8, atol=1e-6)


NOISE_FILE = """[lengths]
sigma = 0.01
[swivel]
sigma = 3.0
[inclinometer]
sigma = 1.0
[yaw]
sigma = 3.0
[loads]
sigma = 2.0
step = 0.5
"""


@pytest.fixture(scope="module")
def sensor_file(tmp_path_factory):
    """``cdpr-bench poses --sensors ... --noise`` on IRMA4U: the file, its noise file and the robot."""
    folder = tmp_path_factory.mktemp("sensors")
    noise, out = folder / "noise.toml", folder / "cases.csv"
    noise.write_text(NOISE_FILE)
    args = ["poses", "--count", "1", "--seed", "3", "--robot", "irma4u", "--sensors",
            "lengths,swivel,inclinometer,yaw,loads", "--noise", str(noise)]
    assert main([*args, "--out", str(out)]) == 0
    return out, noise


def test_poses_writes_sensor_readings_beside_their_noise_free_values(sensor_file):
    """The readings' columns, the noise-free values (the models at the truth) and each quantity's
    sigma (SI) are written; they read back as SensorCases whose measured lengths differ from the
    noise-free ones the truth solves; loads are whole steps; the seed gives the same readings again."""
    out, noise = sensor_file
    robot = load_robot("irma4u")
    header = out.read_text().splitlines()[0].split(",")
    for column in ("sensors", "swivel4", "roll", "pitch", "yaw", "load4", "nominal_l1", "nominal_swivel1",
                   "nominal_roll", "nominal_load4", "sigma_lengths", "sigma_swivel", "sigma_roll", "sigma_loads"):
        assert column in header, column
    assert not any(h.startswith("wrap") for h in header)
    cases = [entry.case for entry in read_suite_cases(out)]
    sensor_set = sensors.parse_sensors("lengths,swivel,inclinometer,yaw,loads")
    plain = [Case(c.case_id, c.nominal_lengths, c.truth) for c in cases]
    twins = sensor_cases(robot, plain, sensor_set, sensors.read_noise(noise, sensor_set), seed=3)
    for case, twin in zip(cases, twins, strict=True):
        assert isinstance(case, SensorCase) and case.measurements.label == "lengths+swivel+inclinometer+yaw+loads"
        exact = sensors.measure(robot, case.truth, case.measurements.sensors)
        for q, values in exact.items():
            assert np.allclose(case.noise_free[q], values, rtol=1e-12, atol=1e-12), q
        assert 0 < np.max(np.abs(case.lengths - case.nominal_lengths)) < 0.05
        assert np.allclose(case.measurements.values["loads"] / 0.5, np.round(case.measurements.values["loads"] / 0.5))
        assert case.measurements.sigmas["swivel"] == pytest.approx(math.radians(3))
        assert case.measurements.sigmas["loads"] == pytest.approx(math.sqrt(4 + 0.25 / 12))
        assert twin.case_id == case.case_id
        assert np.allclose(twin.measurements.vector(twin.lengths), case.measurements.vector(case.lengths), rtol=1e-9)


def test_a_sensor_case_runs_on_the_weighted_problem_and_records_its_consistency(sensor_file):
    """A run of a sensor case solves the weighted problem: its row names the sensor set and
    records the chi-square with its dof (M - n = 4 + 4 + 3 + 4 - 4) and the predicted standard
    deviations, which match the consistency of the answer."""
    out, _ = sensor_file
    suite = load_suite(str(out))
    spec = plan_runs(suite, method_entries(suite, ["wls"]))[0]
    row = execute(spec)
    assert row["status"] == "converged" and row["sensors"] == "lengths+swivel+inclinometer+yaw+loads"
    z = np.array(json.loads(row["z"]))
    stats = sensors.consistency(spec.robot, z, np.asarray(spec.lengths), spec.measurements)
    assert row["chi_square_dof"] == 11 and row["chi_square"] == pytest.approx(stats.chi_square, rel=1e-9)
    assert row["predicted_position_sd"] == pytest.approx(stats.position_sd) and 0 < stats.position_sd < 0.05
    assert 0 < row["predicted_orientation_sd"] < 0.1
    assert row["position_error"] < 0.1


def test_solve_reads_a_case_row_with_its_sensors(sensor_file, capsys):
    """``cdpr-bench solve --case FILE`` solves the row's weighted problem and reports its sensor set
    and consistency; the same lengths alone are a square problem with the sensors ``lengths``."""
    out, _ = sensor_file
    assert main(["solve", "--case", str(out), "--method", "wls", "--json"]) == 0
    record = json.loads(capsys.readouterr().out)
    case = read_suite_cases(out)[0].case
    answer = np.array(record["position"] + record["euler"] + record["tensions"])
    stats = sensors.consistency(load_robot("irma4u"), answer, case.lengths, case.measurements)
    assert record["sensors"] == case.measurements.label and record["chi_square_dof"] == 11
    assert record["chi_square"] == pytest.approx(stats.chi_square, rel=1e-6)
    lengths = [str(v) for v in case.lengths]
    assert main(["solve", "--robot", "irma4u", "--lengths", *lengths, "--method", "wls", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["sensors"] == "lengths"
    assert main(["solve", "--case", str(out), "--case-id", "nope"]) == 2
    assert "has no case 'nope' (its first: irma4u-s3-0000)" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--robot", "irma4u", "--sensors", "lengths,swivl"], "unknown sensor 'swivl' (did you mean 'swivel'?)"),
        (["--robot", "irma4u", "--sensors", "lengths,yaw"], "--sensors needs --noise"),
        (["--sensors", "lengths,swivel", "--noise", "NOISE"], "robot 'paper' has no pulleys"),
        (["--sensors", "lengths,yaw", "--noise", "NOISE"], "table 'yaw' is missing"),
        (["--sensors", "lengths", "--noise", "NOISE", "--scenario", "noisy"], "not those of the noisy scenario"),
        (["--noise", "NOISE"], "--noise needs --sensors"),
    ],
)
def test_bad_sensor_input_is_one_line_and_exit_2(tmp_path, capsys, args, message):
    """Bad sensor sets and noise files end ``poses`` with one line naming them and exit 2."""
    noise = tmp_path / "noise.toml"
    noise.write_text("[lengths]\nsigma = 0.01\n")
    args = [str(noise) if a == "NOISE" else a for a in args]
    assert main(["poses", "--count", "1", "--seed", "0", *args, "--out", str(tmp_path / "x.csv")]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert not (tmp_path / "x.csv").exists()


def test_a_bad_sensor_row_is_refused_naming_row_and_column(sensor_file, tmp_path):
    """A misspelled sensor set or a missing sigma in a case file is refused with its row and column."""
    out, _ = sensor_file
    text = out.read_text()
    (tmp_path / "typo.csv").write_text(text.replace("lengths+swivel+", "lengths+swivl+", 1))
    with pytest.raises(CaseFileError, match=r"row 1, column 'sensors': unknown sensor 'swivl' \(did you mean"):
        read_suite_cases(tmp_path / "typo.csv")
    lines = text.splitlines()
    at = lines[0].split(",").index("sigma_yaw")
    cells = lines[1].split(",")
    cells[at] = ""
    (tmp_path / "nosigma.csv").write_text("\n".join([lines[0], ",".join(cells), *lines[2:]]) + "\n")
    with pytest.raises(CaseFileError, match="row 1, column 'sigma_yaw': missing or empty"):
        read_suite_cases(tmp_path / "nosigma.csv")
