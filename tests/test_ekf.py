"""The ekf method (methods/ekf.py) and tracking with sensors (benchmarks/harness/tracking.py,
issue 24 item 5): the filter follows a noise-free move and settles on the truth when it stops,
filters noisy readings better than per-step estimation, and is wls on a single case."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from benchmarks.cli import main
from benchmarks.formats.trajectory_file import load_trajectory, write_trajectory
from benchmarks.harness.tracking import SUMMARY_KEYS, step_readings, track
from methods.core.base import CONVERGED
from methods.ekf import ExtendedKalmanFilter
from methods.wls import WeightedLeastSquares
from problem import scoring, sensors
from problem.dk import DKProblem
from problem.sensor_cases import SensorCase
from problem.trajectory import Trajectory
from tests.test_sensor_methods import SIGMAS

SENSOR_SET = ("lengths", "inclinometer", "yaw")
MOVE = "benchmarks/suites/tracking/paper-track-s2026-0to1.csv"


@pytest.fixture(scope="module")
def move():
    """The first 30 steps of a bundled paper move (it starts at rest and speeds up to 0.8 mm per
    step), then 15 steps held at the last of them."""
    robot, path = load_trajectory(MOVE, None)
    index = [*range(30), *[29] * 15]
    return robot, Trajectory(path.t[: len(index)], path.lengths[index], path.truth[index])


def exact_readings(robot, path):
    """Each step's exact readings of SENSOR_SET, weighted by SIGMAS."""
    out = []
    for k, truth in enumerate(path.truth):
        values = sensors.measure(robot, truth, SENSOR_SET)
        measurements = sensors.make_measurements(robot, SENSOR_SET, values, SIGMAS)
        out.append(SensorCase(f"step-{k}", values["lengths"], truth, measurements=measurements, noise_free=values))
    return out


def test_follows_a_noise_free_move(move):
    """From exact readings the filter stays within 1 mm and 1 mrad of the moving truth (lagging
    behind it by less than a step's motion), never jumps, and once the truth stops it settles on it
    (1e-6 m and rad after 15 steps at rest); step 0, with no prior, is the truth itself."""
    robot, path = move
    records = track(robot, path, ExtendedKalmanFilter(), readings=exact_readings(robot, path))
    position = np.array([r.position_error for r in records])
    orientation = np.array([r.orientation_error for r in records])
    assert len(records) == len(path.t) and not any(r.jump for r in records)
    assert position[0] < 1e-9 and orientation[0] < 1e-9
    assert position.max() < 1e-3 and orientation.max() < 1e-3
    motion = np.linalg.norm(np.diff(path.truth[:30, :3], axis=0), axis=1)
    assert position[29] < motion[-1]
    assert position[-1] < 1e-6 and orientation[-1] < 1e-6


def test_filters_noise_better_than_per_step_estimation(move):
    """With IRMA-LAB's noise on the lengths, inclinometer and yaw (seeded), the filter's RMS
    position and orientation errors over the moving 30 steps are below 0.8 times those of wls
    solving each step alone from the previous answer (measured with seeds 3-5: 0.66-0.70 for the
    position, 0.50-0.56 for the orientation; the default process noise of 1 cm per step is about
    ten times the steps' motion)."""
    robot, whole = move
    path = Trajectory(whole.t[:30], whole.lengths[:30], whole.truth[:30])
    noise = {s: sensors.Noise(SIGMAS[sensors.QUANTITIES[s][0]]) for s in SENSOR_SET}
    readings = step_readings(robot, path, SENSOR_SET, noise, seed=3)
    rms = {}
    for method in (ExtendedKalmanFilter(), WeightedLeastSquares()):
        records = track(robot, path, method, readings=readings)
        errors = np.array([[r.position_error, r.orientation_error] for r in records])
        rms[method.name] = np.sqrt(np.mean(errors**2, axis=0))
    assert np.all(rms["ekf"] < 0.8 * rms["wls"]), rms


def test_a_single_case_is_wls(move):
    """Without a previous estimate the prior is uninformative: on one noisy case ekf's answer is
    wls's (1e-10 m and rad), converged."""
    robot, path = move
    truth = path.truth[10]
    values = sensors.noisy_readings(sensors.measure(robot, truth, SENSOR_SET),
                                    {s: sensors.Noise(SIGMAS[sensors.QUANTITIES[s][0]]) for s in SENSOR_SET},
                                    np.random.default_rng(5))
    problem = DKProblem(robot, values["lengths"], measurements=sensors.make_measurements(
        robot, SENSOR_SET, values, SIGMAS))
    ekf, wls = (m.solve(problem, seed=0) for m in (ExtendedKalmanFilter(), WeightedLeastSquares()))
    assert ekf.status == wls.status == CONVERGED
    assert scoring.position_error(ekf.z, wls.z) < 1e-10 and scoring.orientation_error(ekf.z, wls.z) < 1e-10
    assert math.isfinite(ekf.verdict.judged_delta)


def test_cli_track_with_sensors(move, tmp_path, capsys):
    """``cdpr-bench track --sensors SET --noise FILE`` reads each step with the file's noise (seeded:
    two runs print the same errors) and prints the usual JSON keys; --sensors without --noise, an
    unknown sensor (with the nearest name) and a sensor the robot cannot carry are one line and
    exit 2."""
    robot, path = move
    trajectory = write_trajectory(Trajectory(path.t[:12], path.lengths[:12], path.truth[:12]),
                                  tmp_path / "move.csv", robot, "paper")
    noise = tmp_path / "noise.toml"
    noise.write_text("[lengths]\nsigma = 0.01\n[inclinometer]\nsigma = 1.0\n[swivel]\nsigma = 3.0\n")
    argv = ["track", "--trajectory", str(trajectory), "--method", "ekf", "--sensors", "lengths,inclinometer",
            "--noise", str(noise), "--seed", "4", "--json"]
    results = []
    for _ in range(2):
        assert main(argv) == 0
        results.append(json.loads(capsys.readouterr().out.splitlines()[-1]))
    assert set(results[0]) == set(SUMMARY_KEYS) and results[0]["steps"] == 12 and results[0]["jumps"] == 0
    assert results[0]["max_position_error"] == pytest.approx(results[1]["max_position_error"], rel=1e-9)
    assert 1e-4 < results[0]["max_position_error"] < 0.1
    base = ["track", "--trajectory", str(trajectory), "--method", "ekf"]
    for extra, expected in [(["--sensors", "lengths"], "--noise"), (["--sensors", "lengths,inclinometr", "--noise",
                            str(noise)], "did you mean 'inclinometer'"),
                            (["--sensors", "lengths,swivel", "--noise", str(noise)], "no pulleys")]:
        assert main(base + extra) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and expected in err, err
