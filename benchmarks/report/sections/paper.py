"""The paper's reported numbers beside ours, on the paper's case.

Job & Biju report one GA run converging after 11849 generations (population 200, pc 0.7,
pm 0.1) and two GA answers with Delta 7.4e-5 and 2.2e-5. Their Delta and their
distance from the exact equilibrium are recomputed here with problem.scoring, so the table shows
what the stop rule Delta < 1e-4 means in millimetres and radians.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from benchmarks.report.base import PAPER_GENERATIONS, PAPER_POPULATION, Section, method_order
from benchmarks.report.groups import PAPER_CASE
from problem import scoring
from problem.poses import paper_case
from problem.robot import load_robot

PAPER_SETTINGS = f"population {PAPER_POPULATION}, pc 0.7, pm 0.1"
#: the paper's two GA answers z and the Delta it reports for each
PAPER_ANSWERS = (
    ((0.4929, 1.0046, 1.5033, -0.3584, 0.8916, 0.1363, 1.3476, 0.3606, 0.5894, 2.0322), 7.4e-5),
    ((0.4963, 1.0006, 1.5010, -0.3532, 0.8935, 0.1300, 1.3353, 0.3697, 0.5891, 2.0347), 2.2e-5),
)


def paper_rows() -> list[dict]:
    """The paper's answers, with their reported Delta and our recomputed figures."""
    robot = load_robot("paper")
    case = paper_case(robot)
    rows = []
    for number, (z, reported) in enumerate(PAPER_ANSWERS, start=1):
        figures = scoring.score(robot, np.array(z), case.truth, case.lengths)
        rows.append(
            {
                "source": f"paper, GA answer {number}",
                "runs": 1,
                "converged": "yes (reported)",
                "success": "yes"
                if scoring.true_pose_reached(
                    figures["position_error"], figures["orientation_error"], figures["feasible"]
                )
                else "no",
                "iterations": f"{PAPER_GENERATIONS} (reported run)" if number == 1 else "-",
                "Delta": f"{reported:.2g} reported, {figures['delta']:.2g} recomputed",
                "position error (m)": f"{figures['position_error']:.2g}",
                "orientation error (rad)": f"{figures['orientation_error']:.2g}",
                "wall time (s)": "-",
            }
        )
    return rows


def _median(values: pd.Series, spec: str, suffix: str = "") -> str:
    """The median of the finite values formatted with ``spec``, or "-" when there are none."""
    finite = values.astype(float)[np.isfinite(values.astype(float))]
    return "-" if finite.empty else f"{finite.median():{spec}}{suffix}"


def our_rows(runs: pd.DataFrame) -> list[dict]:
    """One row per method on the paper case: rates and medians over its repeats."""
    rows = []
    for method in method_order(runs):
        mine = runs[runs["method"] == method]
        rows.append(
            {
                "source": f"this run, {method}",
                "runs": len(mine),
                "converged": f"{int(mine['converged'].astype(bool).sum())}/{len(mine)}",
                "success": f"{int(mine['success'].astype(bool).sum())}/{len(mine)}",
                "iterations": _median(mine["iterations"], ".0f", " (median)"),
                "Delta": _median(mine["delta"], ".2g", " (median)"),
                "position error (m)": _median(mine["position_error"], ".2g"),
                "orientation error (rad)": _median(mine["orientation_error"], ".2g"),
                "wall time (s)": _median(mine["wall_time"], ".3g"),
            }
        )
    return rows


def build(runs: pd.DataFrame, meta: dict) -> Section:
    on_case = runs[runs["case_id"] == PAPER_CASE]
    if on_case.empty:
        return Section("paper", "The paper's case", f"This suite has no case '{PAPER_CASE}'.")
    text = (
        f"The paper reports convergence after {PAPER_GENERATIONS} generations ({PAPER_SETTINGS}) in a single "
        "run, and two answers that meet its stop rule Delta < 1e-4. Their errors are against the exact "
        "equilibrium for the paper's rounded lengths; ours are medians over our runs on the same lengths."
    )
    table = pd.DataFrame(paper_rows() + our_rows(on_case))
    return Section("paper", "The paper's case: reported numbers beside ours", text, table=table)
