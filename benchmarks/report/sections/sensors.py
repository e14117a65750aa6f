"""Which sensors, and which method (runs of cases with sensors beyond the lengths, e.g. ``--suite sensors``).

One row per robot, scenario, sensor set and method over the runs of cases read by that set
(docs/sensors.md), the rows of one robot together: the pose errors against the truth (median and
95th percentile, a run without an answer counting as infinitely far), the shares of runs within
three error targets, the median time, and the consistency of the estimates: chi-square over its
degrees of freedom, and the errors observed against those the estimate's covariance predicts (item
3 of issue 24). Shown only when some run had sensors other than the lengths.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from benchmarks.report.base import Section, method_order

#: the error targets of the table (m, rad): fine, loose, and the gross bound beyond which an answer
#: is another equilibrium rather than a noisy estimate of the truth
TARGETS = ((1e-3, 1e-3, "within 1 mm & 1 mrad"), (1e-2, 1e-2, "within 1 cm & 10 mrad"),
           (0.1, 0.1, "within 10 cm & 0.1 rad"))
TEXT = (
    "Each case was read by one sensor set with its noise (docs/sensors.md) and solved as the weighted "
    "estimation problem. Per robot, scenario, sensor set and method (a robot's rows together): `position` and "
    "`orientation`, the error against the true pose, median [95th percentile] over the runs (a run without an "
    "answer counts as infinitely far); the "
    "share of runs within 1 mm and 1 mrad, within 1 cm and 10 mrad, and within 10 cm and 0.1 rad of it (beyond "
    "that, the answer is another equilibrium, not a noisy estimate of the truth: on an ambiguous case this "
    "column shows which sensor set removes the ambiguity); `median time`; `chi2/dof`, the median chi-square of "
    "the weighted residual at the answer over its degrees of freedom (near 1 for a consistent estimate with "
    "Gaussian noise; 0 dof: the set fixes nothing beyond the lengths); `predicted sd`, the median of the "
    "position (mm) and orientation (mrad) standard deviations that the weighted Jacobian's (J^T J)^-1 predicts "
    "at the answer; `observed / predicted`, the root mean square of the observed errors over that of the "
    "predicted deviations, position and orientation, over the runs within 10 cm and 0.1 rad (near 1 when the "
    "covariance is right, above 1 when it is optimistic; another equilibrium is left out, it is no estimate's "
    "noise)."
)


def _error(values: pd.Series, scale: float) -> str:
    """``median [p95]`` of errors in the table's unit, a missing one infinitely far."""
    errors = np.nan_to_num(values.astype(float).to_numpy(), nan=np.inf) * scale
    if errors.size == 0:
        return "-"
    # percentiles as observed values (no interpolation), well defined with infinite errors
    median, p95 = np.percentile(errors, [50, 95], method="inverted_cdf")
    return f"{median:.3g} [{p95:.3g}]"


def _share(rows: pd.DataFrame, position: float, orientation: float) -> str:
    """The share of runs whose answer lies within both error bounds of the truth."""
    near = rows["position_error"].astype(float) <= position
    inside = near & (rows["orientation_error"].astype(float) <= orientation)
    return f"{inside.mean():.0%}"


def _chi2(rows: pd.DataFrame) -> str:
    """Median chi-square over its degrees of freedom, where both are known and the dof positive."""
    if "chi_square" not in rows or "chi_square_dof" not in rows:
        return "-"
    chi, dof = rows["chi_square"].astype(float), rows["chi_square_dof"].astype(float)
    ratio = (chi / dof)[np.isfinite(chi) & (dof > 0)]
    return f"{ratio.median():.3g}" if not ratio.empty else "-"


def _column(rows: pd.DataFrame, name: str) -> pd.Series:
    """A column as floats, NaN throughout when the runs do not have it."""
    return rows[name].astype(float) if name in rows else pd.Series(np.nan, index=rows.index)


def _predicted(rows: pd.DataFrame) -> str:
    """Median predicted position (mm) and orientation (mrad) standard deviations."""
    position, orientation = _column(rows, "predicted_position_sd"), _column(rows, "predicted_orientation_sd")
    if position.dropna().empty:
        return "-"
    return f"{1e3 * position.median():.3g}, {1e3 * orientation.median():.3g}"


def _observed_over_predicted(rows: pd.DataFrame) -> str:
    """RMS observed error over RMS predicted deviation, position and orientation, over the runs
    with a prediction whose answer lies within the gross bound of the truth."""
    gross_position, gross_orientation, _ = TARGETS[-1]
    position, orientation = _column(rows, "position_error"), _column(rows, "orientation_error")
    sd_position, sd_orientation = _column(rows, "predicted_position_sd"), _column(rows, "predicted_orientation_sd")
    near = (position <= gross_position) & (orientation <= gross_orientation) & np.isfinite(sd_position)
    near &= np.isfinite(sd_orientation) & (sd_position > 0) & (sd_orientation > 0)
    if not near.any():
        return "-"

    def ratio(errors: pd.Series, sds: pd.Series) -> float:
        return float(np.sqrt(np.mean(errors[near] ** 2) / np.mean(sds[near] ** 2)))

    return f"{ratio(position, sd_position):.2g}, {ratio(orientation, sd_orientation):.2g}"


def sensors_table(runs: pd.DataFrame) -> pd.DataFrame:
    """One row per robot, scenario, sensor set and method: robots in the order they first appear in
    the runs, and within each its scenarios, sets and methods in that order."""
    runs = runs.assign(scenario=runs["scenario"].fillna("-") if "scenario" in runs else "-")
    robots = list(dict.fromkeys(runs["robot"]))
    runs = runs.iloc[np.argsort([robots.index(r) for r in runs["robot"]], kind="stable")]
    rows = []
    for (robot, scenario, sensors), group in runs.groupby(["robot", "scenario", "sensors"], sort=False):
        for method in method_order(group):
            mine = group[group["method"] == method]
            rows.append({
                "robot": robot, "scenario": scenario, "sensors": sensors, "method": method, "runs": len(mine),
                "position (mm)": _error(mine["position_error"], 1e3),
                "orientation (mrad)": _error(mine["orientation_error"], 1e3),
                **{name: _share(mine, p, o) for p, o, name in TARGETS},
                "median time (ms)": f"{1e3 * mine['wall_time'].astype(float).median():.3g}",
                "chi2/dof": _chi2(mine),
                "predicted sd (mm, mrad)": _predicted(mine),
                "observed / predicted": _observed_over_predicted(mine),
            })
    return pd.DataFrame(rows)


def build(runs: pd.DataFrame, meta: dict) -> Section | None:
    if "sensors" not in runs:
        return None
    single = runs[~np.isfinite(runs["step_budget_s"].astype(float))] if "step_budget_s" in runs else runs
    read = single[single["sensors"].fillna("lengths").astype(str) != "lengths"]
    if read.empty:
        return None
    chosen = single[single["robot"].isin(set(read["robot"]))].copy()
    chosen["sensors"] = chosen["sensors"].fillna("lengths")
    return Section("sensors", "Which sensors, and which method", TEXT, table=sensors_table(chosen))
