"""Methods ranked on a group of runs, and the groups (jobs: a robot's cases of one scenario), shared
by the jobs and failures sections."""

from __future__ import annotations

import numpy as np
import pandas as pd

from benchmarks.report.base import method_order

#: the job of all the folder's cases, listed first when there are several jobs
ALL = "all cases"


def method_standing(runs: pd.DataFrame) -> pd.DataFrame:
    """Per method of ``runs``: runs, successes, success rate and median wall time of its successful
    runs, ranked best first (highest rate, then lowest median time, then name)."""
    rows = []
    for method in method_order(runs):
        mine = runs[runs["method"] == method]
        success = mine["success"].astype(bool)
        times = mine.loc[success, "wall_time"].astype(float).to_numpy()
        rows.append(
            {
                "method": method,
                "runs": len(mine),
                "successes": int(success.sum()),
                "rate": float(success.mean()) if len(mine) else 0.0,
                "median_time": float(np.median(times)) if times.size else np.inf,
                "times": times,
            }
        )
    table = pd.DataFrame(rows)
    if table.empty:
        return table
    return table.sort_values(["rate", "median_time", "method"], ascending=[False, True, True]).reset_index(drop=True)


def job_groups(runs: pd.DataFrame) -> list[tuple[str, str, pd.DataFrame]]:
    """The jobs of ``runs`` as (robot, scenario, rows): all cases first when there are several,
    then robot x scenario (one job only is the whole folder, named by its robot and scenario)."""
    groups = [(str(r), str(s), g) for (r, s), g in runs.groupby(["robot", "scenario"], sort=False)]
    return groups if len(groups) == 1 else [(ALL, ALL, runs), *groups]
