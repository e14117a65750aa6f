"""The bundled sensors suite (benchmarks/suites/generate_sensors.py) and the report's sensors section
(issue 24 item 4): the suite regenerates from its seed, loads with its readings, and a tiny run's
report shows the sensor table with the right columns and numbers."""

from __future__ import annotations

import csv

import numpy as np
import pandas as pd

from benchmarks.formats.casefile import read_suite_cases
from benchmarks.report.sections import sensors as section
from benchmarks.suites import generate_sensors
from benchmarks.suites.loading import suites_folder
from problem import sensors
from problem.sensors import label
from tests.regenerated import assert_same_row

SHIPPED = suites_folder() / "sensors.csv"


def _rows(path) -> dict[str, dict[str, str]]:
    with open(path, newline="") as handle:
        return {row["case_id"]: row for row in csv.DictReader(handle)}


def test_the_suite_regenerates_from_its_seed(tmp_path, monkeypatch):
    """Every cell regenerates as shipped (case ids, robots, hashes, scenarios and sensor labels
    exactly, numbers to the accuracy of regenerated data), and the file holds every robot's poses
    read by each set it can carry: 3 random poses of each pulley robot by all 5 sets, pallet4's
    ambiguous pose by the 4 without swivel angles. The oracle's check that pallet4's pose is still
    ambiguous (seconds) is left to tests/test_wls.py, which asserts its two equilibria."""
    monkeypatch.setattr(generate_sensors, "check_ambiguous", lambda robot, lengths, truth: None)
    made = _rows(generate_sensors.write_sensors_suite(tmp_path))
    shipped = _rows(SHIPPED)
    assert list(made) == list(shipped)
    for case_id, row in made.items():
        assert_same_row(row, shipped[case_id], case_id)
    labels = {label(s) for s in generate_sensors.SENSOR_SETS}
    assert len(shipped) == 3 * 3 * 5 + 4
    assert {row["robot"] for row in shipped.values()} == {*generate_sensors.ROBOTS, "pallet4"}
    assert {row["sensors"] for row in shipped.values() if row["robot"] != "pallet4"} == labels
    assert sum(row["scenario"] == "ambiguous" for row in shipped.values()) == 4
    assert not any("swivel" in row["sensors"] for row in shipped.values() if row["robot"] == "pallet4")


def test_the_suite_loads_with_its_readings():
    """Every row loads as a case with its measurements, and each reading lies within 6 sigma of the
    model's value at the truth (the noise file's sigmas: 1 cm, 3 deg, 1 deg, 3 deg, 2 N)."""
    for item in read_suite_cases(SHIPPED):
        case, robot = item.case, item.robot
        m = case.measurements
        assert m is not None and case.case_id.endswith("-" + m.label)
        exact = sensors.measure(robot, case.truth, m.sensors)
        readings = {"lengths": np.asarray(case.lengths), **m.values}
        for quantity in m.quantities:
            gap = np.abs(np.asarray(readings[quantity]) - exact[quantity])
            gap = np.minimum(gap, 2 * np.pi - gap) if quantity in sensors.ANGLES else gap
            assert np.all(gap <= 6 * m.sigmas[quantity]), (case.case_id, quantity, gap)


def _runs() -> pd.DataFrame:
    """A tiny run table: two methods on one robot's lengths-only and lengths+inclinometer cases, and
    a tracking row and a row of another robot without sensors, which the section leaves out."""
    rows = []
    for sensor_set, errors in (("lengths", (5e-4, 2e-2, np.nan)), ("lengths+inclinometer", (5e-4, 5e-3, 5e-3))):
        for method, error in zip(("wls", "newton", "wls"), errors, strict=True):
            rows.append(dict(robot="irma4u", scenario="random", sensors=sensor_set, method=method,
                             position_error=error, orientation_error=error / 2, wall_time=0.01, chi_square=7.0,
                             chi_square_dof=7, predicted_position_sd=1e-3, predicted_orientation_sd=1e-3,
                             step_budget_s=np.nan))
    rows.append(dict(rows[0], step_budget_s=1e-3))
    rows.append(dict(rows[0], robot="paper"))
    return pd.DataFrame(rows)


def test_the_report_section():
    """The section appears only when a run had sensors beyond the lengths; its table has one row per
    robot, scenario, sensor set and method with the stated columns, shares counted against both
    bounds, a run without an answer infinitely far in the percentiles, and the observed errors' RMS
    over the predicted deviations' RMS counted over the runs within the gross bound."""
    runs = _runs()
    assert section.build(runs[runs["sensors"] == "lengths"], {}) is None
    assert section.build(runs.drop(columns="sensors"), {}) is None
    table = section.build(runs, {}).table
    assert list(table.columns) == ["robot", "scenario", "sensors", "method", "runs", "position (mm)",
                                   "orientation (mrad)", "within 1 mm & 1 mrad", "within 1 cm & 10 mrad",
                                   "within 10 cm & 0.1 rad", "median time (ms)", "chi2/dof",
                                   "predicted sd (mm, mrad)", "observed / predicted"]
    assert list(zip(table["sensors"], table["method"], table["runs"], strict=True)) == [
        ("lengths", "wls", 2), ("lengths", "newton", 1), ("lengths+inclinometer", "wls", 2),
        ("lengths+inclinometer", "newton", 1)]
    first = table.iloc[0]
    assert first["within 1 mm & 1 mrad"] == "50%" and first["within 10 cm & 0.1 rad"] == "50%"
    assert first["position (mm)"] == "0.5 [inf]" and first["chi2/dof"] == "1"
    # wls on lengths: one run within the gross bound, 0.5 mm and 0.25 mrad off against 1 mm and 1 mrad predicted
    assert first["predicted sd (mm, mrad)"] == "1, 1" and first["observed / predicted"] == "0.5, 0.25"
    # wls on lengths+inclinometer: RMS of (0.5, 5) mm over 1 mm
    position, orientation = np.sqrt((0.5**2 + 5**2) / 2), np.sqrt((0.25**2 + 2.5**2) / 2)
    assert table.iloc[2]["observed / predicted"] == f"{position:.2g}, {orientation:.2g}"
    assert table.iloc[1]["within 1 cm & 10 mrad"] == "0%" and table.iloc[1]["within 10 cm & 0.1 rad"] == "100%"
