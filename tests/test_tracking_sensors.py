"""The tracking suite with sensors (issue 24 item 5): a suite row naming a sensor set, a noise
file and a seed makes its run track the seeded readings of every step (ekf and per-step wls),
its row records the set and the errors' RMS, the report compares the methods in a table whose
rows are the runs' figures, and a bad or changed noise file is refused before any run."""

from __future__ import annotations

import dataclasses
import hashlib
import re

import numpy as np
import pytest

from benchmarks.formats.casefile import SensorTrajectory, TrackingCase, write_cases
from benchmarks.formats.cells import CaseFileError
from benchmarks.formats.storage import load_runs
from benchmarks.formats.trajectory_file import write_trajectory
from benchmarks.harness.plan import method_entries
from benchmarks.harness.tracking import SENSOR_POSITION_TOLERANCE, step_readings
from benchmarks.report import SECTIONS
from benchmarks.report.render import markdown_table
from benchmarks.report.sections import tracking, tracking_sensors
from benchmarks.suites.generate_tracking import NOISE_FILE, SENSOR_SET
from benchmarks.suites.loading import SUITE_SEED, load_suite, suites_folder
from problem import scoring
from problem.sensors import read_noise
from tests.store_kit import bench

#: steps of the move tracked end to end: wls and ekf take tenths of a second a step
STEPS = 2


def _short_suite(folder, steps=STEPS):
    """A suite file of the first ``steps`` steps of the bundled tracking-sensors suite's first move,
    read as that suite reads it (its noise file and seed)."""
    bundled = load_suite("tracking-sensors")
    case = bundled.cases[0]
    robot = bundled.robot_of(case.case_id)
    whole = case.trajectory
    noise = str(suites_folder() / whole.source)
    short = dataclasses.replace(whole, t=whole.t[:steps], lengths=whole.lengths[:steps], truth=whole.truth[:steps],
                                source=noise)
    digest = hashlib.sha256(write_trajectory(short, folder / "move.csv", robot, robot.name).read_bytes()).hexdigest()
    row = TrackingCase(case.case_id, case.lengths, case.truth, trajectory=short, source="move.csv", digest=digest)
    return write_cases([row], folder / "tracks.csv", robot, robot.name, scenario="tracking-sensors"), short, robot


@pytest.fixture(scope="module")
def tracked(tmp_path_factory):
    """(trajectory, robot, rows by method, results folder) of ekf and wls tracking a short move."""
    folder = tmp_path_factory.mktemp("tracking-sensors")
    suite_file, short, robot = _short_suite(folder)
    suite = load_suite(str(suite_file))
    out = bench(suite, method_entries(suite, ["ekf", "wls"]), folder / "out")
    return short, robot, load_runs(out).set_index("method"), out


def test_the_bundled_suite_reads_its_trajectories_by_its_sensors():
    suite = load_suite("tracking-sensors")
    noise = read_noise(suites_folder() / NOISE_FILE, SENSOR_SET.split("+"))
    assert len(suite.cases) == 2
    for case in suite.cases:
        path = case.trajectory
        assert isinstance(path, SensorTrajectory) and path.label == SENSOR_SET
        assert path.noise == noise and path.seed == SUITE_SEED and path.truth is not None


def test_a_run_tracks_the_readings_and_records_its_sensors(tracked):
    short, robot, runs, _ = tracked
    readings = step_readings(robot, short, short.sensor_set, short.noise, short.seed)
    assert not np.allclose(readings[1].lengths, short.lengths[1], rtol=0, atol=1e-6)  # noisy, so read
    for method in ("ekf", "wls"):
        row = runs.loc[method]
        assert row["sensors"] == SENSOR_SET and row["steps"] == STEPS and row["jumps"] == 0
        assert row["status"] == "converged" and "read by " + SENSOR_SET in row["message"]
        answer = np.fromstring(row["z"].strip("[]"), sep=",")
        last = (scoring.position_error(answer, short.truth[-1]), scoring.orientation_error(answer, short.truth[-1]))
        # the largest error is at least the last step's; the RMS lies between last / sqrt(steps) and the largest
        assert row["position_error"] >= last[0] and row["orientation_error"] >= last[1]
        assert last[0] / np.sqrt(STEPS) <= row["rms_position_error"] <= row["position_error"]
        assert last[1] / np.sqrt(STEPS) <= row["rms_orientation_error"] <= row["orientation_error"]
        assert 1e-4 < row["position_error"] < SENSOR_POSITION_TOLERANCE  # about the noise (1 cm lengths)


def test_the_report_compares_the_methods_with_the_runs_figures(tracked):
    _, _, runs, out = tracked
    stored = load_runs(out)
    assert tracking_sensors in SECTIONS and tracking.build(stored, {}) is None  # only in their own section
    table = markdown_table(tracking_sensors.build(stored, {}).table)
    for method, kind in (("ekf", "filter"), ("wls", "per step")):
        row = runs.loc[method]
        cells = re.search(rf"^\| {re.escape(SENSOR_SET)} \| {method} \| (.*) \|$", table, re.M).group(1).split(" | ")
        assert cells[:3] == [kind, "1", str(STEPS)]
        figures = [float(c) for c in cells[3:7]]
        expected = [row[c] * 1e3 for c in ("rms_position_error", "position_error", "rms_orientation_error",
                                           "orientation_error")]
        assert figures == pytest.approx(expected, rel=5e-3)  # printed to 3 significant digits
        assert cells[7] == "0"


def test_a_changed_or_missing_noise_file_is_refused(tmp_path):
    suite_file, _, _ = _short_suite(tmp_path)
    text = suite_file.read_text()
    noise = tmp_path / "noise.toml"
    noise.write_text((suites_folder() / NOISE_FILE).read_text())
    moved = text.replace(str(suites_folder() / NOISE_FILE), "noise.toml")
    suite_file.write_text(moved)
    assert load_suite(str(suite_file)).cases[0].trajectory.source == "noise.toml"
    noise.write_text(noise.read_text().replace("sigma = 0.01", "sigma = 0.02"))
    with pytest.raises(CaseFileError, match="column 'noise_file': noise file .* changed since"):
        load_suite(str(suite_file))
    header, row = moved.splitlines()
    cells = row.split(",")
    cells[header.split(",").index("noise_file")] = ""
    suite_file.write_text(f"{header}\n{','.join(cells)}\n")
    with pytest.raises(CaseFileError, match="column 'noise_file': empty or missing"):
        load_suite(str(suite_file))


def test_an_unknown_sensor_in_a_tracking_row_is_refused_naming_the_nearest(tmp_path):
    suite_file, _, _ = _short_suite(tmp_path)
    suite_file.write_text(suite_file.read_text().replace(SENSOR_SET, "lengths+swivl"))
    with pytest.raises(CaseFileError, match="column 'sensors': unknown sensor 'swivl'.*swivel"):
        load_suite(str(suite_file))

