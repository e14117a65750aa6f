"""Which equilibrium each method reached, judged against every equilibrium of the case.

The ``equilibrium`` column (:mod:`benchmarks.equilibrium_labels`) tells a wrong answer from
another valid equilibrium, which the errors against the generating pose cannot.
"""

from __future__ import annotations

import pandas as pd

from problem.equilibria.classify import LABELS

from ..equilibrium_labels import NOT_AVAILABLE
from .base import Section, method_order

TEXT = (
    "Each answer matched to the nearest of all the case's equilibria (every real root of the all-taut "
    "equations and the equilibria with one or two slack cables, from `cdpr-bench equilibria`): "
    "`generating` is the case's own equilibrium; `other-stable-feasible` another stable equilibrium with "
    "tensions >= 0 inside the bounds (a valid answer the generating pose alone would call wrong); "
    "`infeasible-root` a root with a negative tension, outside the bounds or unstable; `none` no root "
    "within 0.02 m / 0.05 rad; `n/a` cases the oracle cannot judge (no stored start roots for the robot, "
    "or degenerate lengths). Shares of each method's runs."
)


def equilibrium_table(runs: pd.DataFrame) -> pd.DataFrame:
    """One row per method: runs and the share of each label."""
    rows = []
    for method in method_order(runs):
        labels = runs.loc[runs["method"] == method, "equilibrium"].astype(str)
        row: dict[str, object] = {"method": method, "runs": len(labels)}
        row |= {label: f"{(labels == label).mean():.0%}" for label in (*LABELS, NOT_AVAILABLE)}
        rows.append(row)
    return pd.DataFrame(rows)


def build(runs: pd.DataFrame, meta: dict) -> Section | None:
    if "equilibrium" not in runs.columns:
        return None
    return Section("equilibria", "Equilibrium reached", TEXT, table=equilibrium_table(runs))
