"""What the tracking sections share: which runs tracked a trajectory, which of them were read by
sensors, and how a step time reads."""

from __future__ import annotations

import numpy as np
import pandas as pd

from benchmarks.report.base import median_iqr


def step_time(seconds: pd.Series) -> str:
    """Median [IQR] of step times, in us below a millisecond, else in ms."""
    finite = seconds.astype(float).dropna()
    if finite.empty:
        return "-"
    scale, unit = (1e6, "us") if finite.median() < 1e-3 else (1e3, "ms")
    return f"{median_iqr(finite * scale, '{:.3g}')} {unit}"


def tracked_runs(runs: pd.DataFrame) -> pd.DataFrame:
    """The runs that tracked a trajectory (they have a step budget)."""
    return runs[np.isfinite(runs["step_budget_s"].astype(float))]


def read_by_sensors(tracked: pd.DataFrame) -> pd.Series:
    """Which tracking runs were read by sensors beyond the lengths (only theirs fill the RMS
    columns): the runs of the tracking-with-sensors section, the others those of plain tracking."""
    if "rms_position_error" not in tracked:
        return pd.Series(False, index=tracked.index)
    return tracked["rms_position_error"].notna()
