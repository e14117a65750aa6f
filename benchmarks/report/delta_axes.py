"""The best Delta against evaluations: each run's history on a common grid and the log-log axes with
the paper's stop rule, shared by the convergence and equal-budget sections."""

from __future__ import annotations

from typing import Any

import numpy as np


def best_delta_on_grid(histories: list[np.ndarray], grid: np.ndarray) -> np.ndarray:
    """(runs, grid) array of each run's best Delta at each nfev (NaN before its first point)."""
    out = np.full((len(histories), grid.size), np.nan)
    for row, points in enumerate(histories):
        if points.size == 0:
            continue
        index = np.searchsorted(points[:, 1], grid, side="right") - 1
        valid = index >= 0
        out[row, valid] = points[index[valid], 2]
    return out


def finish_delta_axes(ax: Any, xlabel: str) -> None:
    """Log-log axes of the best Delta against evaluations, with the paper's stop rule Delta = 1e-4
    as a dotted line."""
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(xlabel)
    ax.set_ylabel("best Delta so far")
    ax.axhline(1e-4, color="grey", linestyle=":", linewidth=1)
    ax.grid(True, which="both", alpha=0.3)
