"""What every report section is made of, and the few statistics several sections share.

A section module exposes ``build(runs, meta) -> Section``; :mod:`benchmarks.report.render` turns
the sections into report.md, report.html and figures/*.png.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402  (the backend must be chosen first)
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

#: what ``converged`` means, in the words every section uses (the rule of ``Method._checked_claim``)
CONVERGED_MEANING = (
    "`converged`: the method claimed convergence by its own stop rule and the judge confirmed the answer "
    "(judged Delta below the method's tolerance `tol`, 1e-4 unless the method sets it, inside the bounds, no "
    "negative tension); the judge turns a refused claim into `failed` and never turns a `failed` into `converged`."
)
#: the paper's one reported GA run (Job & Biju): the generations it took to meet its stop rule, and
#: its population (chromosomes per generation, one residual evaluation each)
PAPER_GENERATIONS = 11849
PAPER_POPULATION = 200


@dataclass
class Section:
    """One part of the report: a title, a paragraph (markdown), an optional table and figure.
    ``name`` names the figure file (figures/<name>.png)."""

    name: str
    title: str
    text: str
    table: pd.DataFrame | None = None
    figure: Figure | None = None


def method_order(runs: pd.DataFrame) -> list[str]:
    """Methods in the order they first appear in the runs (the order they were asked for)."""
    return list(dict.fromkeys(runs["method"]))


def median_iqr(values: pd.Series, fmt: str = "{:.3g}") -> str:
    """ "median [q1, q3]" of the finite values, or "-" when there are none."""
    finite = values[np.isfinite(values.astype(float))]
    if finite.empty:
        return "-"
    q1, med, q3 = np.percentile(finite.astype(float), [25, 50, 75])
    return f"{fmt.format(med)} [{fmt.format(q1)}, {fmt.format(q3)}]"


def time_to_success(runs: pd.DataFrame) -> pd.Series:
    """Wall time of each run, infinite for a run that did not succeed (Dolan-More convention)."""
    return runs["wall_time"].where(runs["success"].astype(bool), np.inf).astype(float)


def history_points(history: str) -> np.ndarray:
    """A stored compact history as an (k, 3) array of [iteration, nfev, best Delta]."""
    points = json.loads(history) if isinstance(history, str) and history else []
    return np.asarray(points, dtype=float).reshape(-1, 3)


def new_figure(width: float = 7.0, height: float = 4.5, **kwargs: Any) -> tuple[Figure, Any]:
    """A figure of the report's standard size."""
    fig, axes = plt.subplots(figsize=(width, height), **kwargs)
    return fig, axes


def finish_share_axes(ax: Any, xlabel: str, ylabel: str, title: str, base: float = 10) -> None:
    """Label a plot of shares in [0, 1] over a logarithmic x axis (profiles, ECDFs)."""
    ax.set_xscale("log", base=base)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_ylim(-0.02, 1.02)
    ax.grid(True, which="both", alpha=0.3)
    if ax.get_legend_handles_labels()[0]:
        outside_legend(ax)
    ax.set_title(title)


def outside_legend(ax: Any) -> None:
    """The legend to the right of the axes, where it covers no curve."""
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)


def missing_answers(runs: pd.DataFrame) -> str | None:
    """Why the figures of ``runs`` are empty (no run recorded yet, or none left an answer), or None."""
    if runs.empty:
        return "**Empty:** no run is recorded in this folder yet."
    if runs["position_error"].astype(float).notna().any():
        return None
    counts = ", ".join(f"{n} {status}" for status, n in runs["status"].value_counts().items())
    return f"**Empty:** none of the {len(runs)} runs left an answer (by status: {counts})."


def describe_failures(runs: pd.DataFrame) -> str:
    """One sentence counting the runs that did not succeed, by status."""
    failed = runs[~runs["success"].astype(bool)]
    if failed.empty:
        return "Every run succeeded."
    counts = ", ".join(f"{n} {status}" for status, n in failed["status"].value_counts().items())
    return f"{len(failed)} of {len(runs)} runs did not succeed (by status: {counts})."
