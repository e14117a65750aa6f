"""Runtime ECDFs over several Delta targets, pooled over cases (the COCO / BBOB way).

For each run and each target Delta* in TARGETS (1e-2 down to 1e-12), the cost to reach it is
the nfev at the first stored history point whose best Delta is <= Delta*, infinite if the run
never got there. A method's curve is the share of all its (run, target) pairs reached within a
cost, so it rises in steps as easy targets, then hard ones, are hit; its final height is the
share of pairs reached at all. The history keeps at most a few dozen log-spaced points per run,
so a hit is dated at the first kept point at or after it (a slight overestimate).

Time to a target is not stored: it is estimated as the run's wall time scaled by the fraction of
its evaluations spent when the target was hit (nfev at the hit / the run's nfev), which assumes
evaluations cost the same all along the run.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from benchmarks.report.base import Section, finish_share_axes, history_points, method_order, new_figure
from benchmarks.report.styles import method_styles

#: the Delta targets, one per decade
TARGETS = tuple(10.0**-k for k in range(2, 13))


def evaluations_to_targets(history: np.ndarray, targets: tuple[float, ...] = TARGETS) -> np.ndarray:
    """nfev at which each target was first reached (inf where never), from a (k, 3) history
    of [iteration, nfev, best Delta]."""
    out = np.full(len(targets), np.inf)
    if history.size == 0:
        return out
    for i, target in enumerate(targets):
        hit = np.flatnonzero(history[:, 2] <= target)
        if hit.size:
            out[i] = history[hit[0], 1]
    return out


def costs_to_targets(runs: pd.DataFrame, targets: tuple[float, ...] = TARGETS) -> tuple[np.ndarray, np.ndarray]:
    """(runs, targets) arrays of evaluations and estimated seconds to each target (inf: not reached).

    Parameters
    ----------
    runs : pandas.DataFrame
        Rows with ``history``, ``nfev`` and ``wall_time``.
    targets : tuple of float
        The Delta targets.

    Returns
    -------
    tuple of numpy.ndarray
        Evaluations to each target and the wall time scaled by the share of the run's nfev spent
        by then (the whole wall time when the run's nfev is unknown or zero).
    """
    evaluations = np.array([evaluations_to_targets(history_points(h), targets) for h in runs["history"]])
    evaluations = evaluations.reshape(len(runs), len(targets))
    total = runs["nfev"].astype(float).to_numpy()[:, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        share = np.where(total > 0, np.minimum(evaluations / total, 1.0), 1.0)
    seconds = np.where(np.isfinite(evaluations), share * runs["wall_time"].astype(float).to_numpy()[:, None], np.inf)
    return evaluations, seconds


def pooled_ecdf(costs: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """Share of all entries of ``costs`` (any shape, inf = never) that are <= each grid value."""
    flat = np.sort(np.asarray(costs, dtype=float).ravel())
    if flat.size == 0:
        return np.zeros(grid.size)
    return np.searchsorted(flat, grid, side="right") / flat.size


def _plot(ax: Any, runs: pd.DataFrame, costs: np.ndarray, xlabel: str) -> None:
    finite = costs[np.isfinite(costs) & (costs > 0)]
    low, high = (finite.min() / 2, finite.max() * 2) if finite.size else (1e-3, 1.0)
    grid = np.geomspace(low, high, 400)
    methods = method_order(runs)
    styles = method_styles(methods)
    for method in methods:
        mine = costs[(runs["method"] == method).to_numpy()]
        ax.step(grid, pooled_ecdf(mine, grid), where="post", label=method, **styles[method])
    finish_share_axes(ax, xlabel, "share of (run, target) pairs reached", "")
    if ax.get_legend() is not None:
        ax.get_legend().remove()  # one legend for both panels, outside the right one


def build(runs: pd.DataFrame, meta: dict) -> Section | None:
    if runs.empty:
        return None
    evaluations, seconds = costs_to_targets(runs)
    fig, (left, right) = new_figure(11.0, 4.5, ncols=2)
    _plot(left, runs, evaluations, "function evaluations (nfev)")
    _plot(right, runs, seconds, "estimated wall time (s)")
    right.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0)
    fig.suptitle(f"Runtime ECDF over {len(TARGETS)} Delta targets 1e-2 ... 1e-12, pooled over cases")
    text = (
        f"For each run and each of the {len(TARGETS)} targets Delta* = 1e-2, 1e-3, ..., 1e-12, the cost at which the "
        "run's best Delta first fell to Delta* or below; each curve is the share of the method's (run, target) pairs "
        "reached within the cost on the x axis, pooled over all cases (as COCO does). Left: evaluations, read from "
        "the run's stored history (at most a few dozen log-spaced points, so a hit is dated at the next stored "
        "point). Right: time, not recorded per target but estimated as the run's wall time times the share of its "
        "evaluations spent at the hit (evaluations assumed to cost the same all along the run). A Delta target is "
        "about the equations, not the pose: a run can reach it in the wrong basin."
    )
    return Section("target_ecdf", "Runtime ECDF over Delta targets", text, figure=fig)
