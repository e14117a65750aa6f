"""Tracking with sensors: a filter (``ekf``) against per-step estimation (wls, newton, ...).

Runs of a tracking suite whose rows name sensors (``--suite tracking-sensors``): every method
tracked the same trajectories on the same seeded readings
(:func:`benchmarks.harness.tracking.tracking_row`), so their errors compare directly.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from benchmarks.report.base import Section, method_order
from benchmarks.report.tracking_rows import read_by_sensors, step_time, tracked_runs
from methods.core.registry import available_methods

TEXT = (
    "Each run tracked one trajectory read at every step by the sensor set with seeded noise (the same "
    "readings for every method), each step warm-started from the previous answer. `estimation`: `filter` "
    "carries its covariance from step to step (a prediction by the previous estimate, an update by the "
    "step's readings), `per step` solves each step's weighted problem alone. `RMS` errors are over all the "
    "steps of the runs, `max` the largest of any step, against the true path (mm, mrad); `jumps`: steps that "
    "left 10 cm / 100 mrad of the truth from within it, summed over the runs; step times: median [IQR] over "
    "the runs of each run's median and 99th percentile."
)


def _filters(label: str) -> bool:
    """Whether the method a row's label names (``ekf`` or a variant ``ekf[...]``) is a filter."""
    method = available_methods().get(label.split("[", 1)[0])
    return bool(getattr(method, "filters", False))


def _pooled_rms(rms: pd.Series, steps: pd.Series) -> float:
    """The RMS over all the steps of the runs, from each run's RMS and number of steps."""
    weights = steps.astype(float)
    return float(np.sqrt(np.sum(weights * rms.astype(float) ** 2) / np.sum(weights)))


def comparison_table(runs: pd.DataFrame) -> pd.DataFrame:
    """One row per sensor set and method over the tracking runs with sensors."""
    rows = []
    for label in dict.fromkeys(runs["sensors"]):
        of_set = runs[runs["sensors"] == label]
        for method in method_order(of_set):
            mine = of_set[of_set["method"] == method]
            rows.append({
                "sensors": label,
                "method": method,
                "estimation": "filter" if _filters(method) else "per step",
                "runs": len(mine),
                "steps": int(mine["steps"].sum()),
                "RMS position (mm)": f"{_pooled_rms(mine['rms_position_error'], mine['steps']) * 1e3:.3g}",
                "max position (mm)": f"{mine['position_error'].astype(float).max() * 1e3:.3g}",
                "RMS orientation (mrad)": f"{_pooled_rms(mine['rms_orientation_error'], mine['steps']) * 1e3:.3g}",
                "max orientation (mrad)": f"{mine['orientation_error'].astype(float).max() * 1e3:.3g}",
                "jumps": int(mine["jumps"].sum()),
                "median step": step_time(mine["median_step_s"]),
                "p99 step": step_time(mine["p99_step_s"]),
            })
    return pd.DataFrame(rows)


def sensor_runs(runs: pd.DataFrame) -> pd.DataFrame:
    """The tracking runs read by sensors beyond the lengths."""
    tracked = tracked_runs(runs)
    return tracked[read_by_sensors(tracked)]


def build(runs: pd.DataFrame, meta: dict) -> Section | None:
    sensed = sensor_runs(runs)
    if sensed.empty:
        return None
    return Section("tracking-sensors", "Tracking with sensors: filter against per-step estimation", TEXT,
                   table=comparison_table(sensed))
