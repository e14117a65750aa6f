"""The paper's GA against its memetic variant (paper GA + Levenberg-Marquardt polish).

The question is the one the memetic GA was built for: on the cases where the plain GA stalls
(none of its runs finds the pose), does the memetic GA reach the exact equilibrium, and at
what cost in generations and time?
"""

from __future__ import annotations

import pandas as pd

from benchmarks.report.base import Section, median_iqr

PLAIN, MEMETIC = "paper-ga", "memetic-ga"


def comparison_table(runs: pd.DataFrame) -> pd.DataFrame:
    """One row per GA: overall success, success on the cases where paper-ga never succeeded,
    and median [IQR] generations, wall time and position error."""
    plain = runs[runs["method"] == PLAIN]
    wins = plain.groupby("case_id")["success"].agg(lambda s: bool(s.astype(bool).any()))
    stalled = set(wins.index[~wins])
    rows = []
    for method in (PLAIN, MEMETIC):
        mine = runs[runs["method"] == method]
        hard = mine[mine["case_id"].isin(stalled)]
        rows.append(
            {
                "method": method,
                "runs": len(mine),
                "success": f"{mine['success'].astype(bool).mean():.0%}",
                f"success where {PLAIN} stalls ({len(stalled)} cases)": (
                    f"{int(hard['success'].astype(bool).sum())}/{len(hard)}" if len(hard) else "-"
                ),
                "generations": median_iqr(mine["iterations"], "{:.0f}"),
                "wall time (s)": median_iqr(mine["wall_time"], "{:.3g}"),
                "position error (m)": median_iqr(mine["position_error"], "{:.2g}"),
                "Delta": median_iqr(mine["delta"]),
            }
        )
    return pd.DataFrame(rows)


def build(runs: pd.DataFrame, meta: dict) -> Section:
    present = set(runs["method"])
    if not {PLAIN, MEMETIC} <= present:
        return Section("memetic", "paper-ga vs memetic-ga", f"Needs runs of both {PLAIN} and {MEMETIC}.")
    text = (
        f"{MEMETIC} is {PLAIN} unchanged plus, every 10 generations, 8 projected Levenberg-Marquardt steps on its "
        "4 best chromosomes (written back), its population redrawn when the polish ends at a local minimum of "
        "Delta, and the stop rule Delta < 1e-20 instead of 1e-4. A case where paper-ga 'stalls' is one where none "
        "of its runs found the pose within the budget. Generation 0 is polished before the GA moves, so a run whose "
        "first polish already finds the pose reports 0 generations."
    )
    return Section("memetic", "paper-ga vs memetic-ga", text, table=comparison_table(runs))
