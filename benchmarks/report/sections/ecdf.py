"""ECDF of time to success: the share of a method's runs that had found the true pose by time t
(runs that never succeed keep the curve below 1)."""

from __future__ import annotations

import numpy as np
import pandas as pd

from benchmarks.report.base import Section, finish_share_axes, method_order, new_figure, time_to_success


def build(runs: pd.DataFrame, meta: dict) -> Section:
    fig, ax = new_figure()
    times = time_to_success(runs)
    positive = times[np.isfinite(times) & (times > 0)]
    low = float(positive.min()) / 2 if not positive.empty else 1e-3
    high = float(runs["wall_time"].max()) * 2 if runs["wall_time"].notna().any() else 1.0
    for method in method_order(runs):
        mine = np.sort(times[runs["method"] == method].to_numpy())
        reached = mine[np.isfinite(mine)]
        steps = np.concatenate([[low], np.maximum(reached, low), [max(high, low * 2)]])
        share = np.concatenate([[0.0], np.arange(1, reached.size + 1), [reached.size]]) / mine.size
        ax.step(steps, share, where="post", label=f"{method} ({reached.size}/{mine.size})")
    finish_share_axes(ax, "wall time (s)", "share of runs succeeded", "ECDF of time to success")
    text = "Each curve counts, over all runs of a method, those that succeeded within the time on the x axis."
    return Section("ecdf_time_to_success", "Time to success (ECDF)", text, figure=fig)
