"""Convergence curves: best Delta against function evaluations, median and inter-quartile band
over a method's runs. Each run's stored history is read as a step function of nfev (the best
Delta so far), held at its last value after the run stopped."""

from __future__ import annotations

import numpy as np
import pandas as pd

from benchmarks.report.base import Section, history_points, method_order, new_figure, outside_legend
from benchmarks.report.delta_axes import best_delta_on_grid, finish_delta_axes

GRID_POINTS = 120


def build(runs: pd.DataFrame, meta: dict) -> Section:
    fig, ax = new_figure()
    plotted = []
    for method in method_order(runs):
        histories = [h for h in map(history_points, runs.loc[runs["method"] == method, "history"]) if h.size]
        if not histories:
            continue
        nfev = np.concatenate([h[:, 1] for h in histories])
        grid = np.geomspace(
            max(1.0, nfev[nfev > 0].min() if (nfev > 0).any() else 1.0), max(2.0, nfev.max()), GRID_POINTS
        )
        values = best_delta_on_grid(histories, grid)
        enough = np.sum(np.isfinite(values), axis=0) >= max(1, len(histories) // 2)
        if not enough.any():
            continue
        with np.errstate(all="ignore"):
            q1, med, q3 = np.nanpercentile(values[:, enough], [25, 50, 75], axis=0)
        line = ax.plot(grid[enough], med, label=f"{method} ({len(histories)} runs)")[0]
        ax.fill_between(grid[enough], q1, q3, color=line.get_color(), alpha=0.2)
        plotted.append(method)
    finish_delta_axes(ax, "function evaluations (nfev)")
    if plotted:
        # outside the axes: inside, it covered the low-Delta curves (memetic-ga's)
        outside_legend(ax)
    ax.set_title("Convergence: best Delta vs nfev (median, IQR band)")
    text = (
        "Median over runs of the best Delta reached after a given number of residual evaluations, "
        "with the 25-75 % band; shown where at least half of the method's runs have started. "
        "The dotted line is the paper's stop rule Delta = 1e-4."
    )
    return Section("convergence", "Convergence curves", text, figure=fig)
