"""How far encoder noise moves each method's answer (cases of ``cdpr-bench poses --scenario noisy``).

A noisy case's truth is the equilibrium of its noisy lengths; the row also records the answer's
errors against the noise-free pose (``nominal_position_error``, ``nominal_orientation_error``).
The first says whether the method solved the lengths it was given, the second what a user of a
real encoder would see: the pose error that the noise alone causes (the sensitivity).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from benchmarks.report.base import Section, median_iqr, method_order

TEXT = (
    "Cases whose lengths carry encoder noise of standard deviation sigma (`cdpr-bench poses --scenario noisy`). "
    "`vs truth`: the answer's error against the equilibrium of the noisy lengths (did the method solve what it "
    "was given), over every run that left an answer; `vs noise-free`: against the pose before the noise, over "
    "the successful runs (what the noise alone does to a correct answer: the sensitivity). Median [IQR]."
)


def sensitivity_table(runs: pd.DataFrame) -> pd.DataFrame:
    """One row per method and sigma over the noisy runs: success, the errors vs truth (every answer) and vs
    noise-free (the successful answers)."""
    rows = []
    for method in method_order(runs):
        mine = runs[runs["method"] == method]
        for sigma in sorted(mine["noise_sigma"].unique()):
            these = mine[mine["noise_sigma"] == sigma]
            solved = these[these["success"].astype(bool)]
            rows.append(
                {
                    "method": method,
                    "sigma (mm)": f"{sigma * 1e3:g}",
                    "runs": len(these),
                    "success": f"{these['success'].astype(bool).mean():.0%}",
                    "position vs truth (m)": median_iqr(these["position_error"], "{:.2g}"),
                    "position vs noise-free (m)": median_iqr(solved["nominal_position_error"], "{:.2g}"),
                    "orientation vs truth (rad)": median_iqr(these["orientation_error"], "{:.2g}"),
                    "orientation vs noise-free (rad)": median_iqr(solved["nominal_orientation_error"], "{:.2g}"),
                }
            )
    return pd.DataFrame(rows)


def build(runs: pd.DataFrame, meta: dict) -> Section | None:
    noisy = runs[np.isfinite(runs["noise_sigma"].astype(float))]
    if noisy.empty:
        return None
    return Section("sensitivity", "Sensitivity to encoder noise", TEXT, table=sensitivity_table(noisy))
