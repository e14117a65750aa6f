"""Box plots of a run's errors and cost per method (log scale; failed runs without an answer are
left out and counted in the caption; a panel with nothing to draw says so)."""

from __future__ import annotations

import numpy as np
import pandas as pd

from benchmarks.report.base import Section, method_order, new_figure

PANELS = (
    ("position_error", "position error (m)"),
    ("orientation_error", "orientation error (rad)"),
    ("delta", "Delta"),
    ("wall_time", "wall time (s)"),
)


def build(runs: pd.DataFrame, meta: dict) -> Section:
    methods = method_order(runs)
    fig, axes = new_figure(11.0, 7.5, nrows=2, ncols=2)
    for ax, (column, label) in zip(axes.ravel(), PANELS, strict=True):
        data = []
        for method in methods:
            values = runs.loc[runs["method"] == method, column].astype(float).to_numpy()
            values = values[np.isfinite(values) & (values > 0)]
            data.append(values if values.size else np.array([np.nan]))
        ax.set_title(label)
        if not any(np.isfinite(values).any() for values in data):
            ax.text(0.5, 0.5, "no run left a value", ha="center", va="center", transform=ax.transAxes)
            continue
        ax.boxplot(data, showfliers=True)
        ax.set_xticks(range(1, len(methods) + 1), methods, rotation=15)
        ax.set_yscale("log")
        ax.grid(True, axis="y", which="both", alpha=0.3)
    fig.tight_layout()
    missing = int(runs["position_error"].isna().sum())
    text = (
        "Per method, over all its runs. Values of exactly 0 and runs without an answer "
        f"({missing} here) cannot be drawn on a log scale and are left out."
    )
    return Section("boxplots", "Errors and times", text, figure=fig)
