"""What one iteration is for each method, and why some runs report none.

Iteration counts are each method's own unit (generations, Newton steps, IPOPT iterations), so
they compare runs of one method, not methods. A run that ends at 0 iterations was solved by what
the method does before its loop: memetic-ga polishes its initial population (generation 0)
before the GA moves, so its iterations read 0 when that polish already finds the pose.
"""

from __future__ import annotations

import pandas as pd

from benchmarks.report.base import Section, median_iqr, method_order
from benchmarks.report.iteration_units import iteration_meaning, zero_iteration_note


def iterations_table(runs: pd.DataFrame) -> pd.DataFrame:
    """One row per method: its unit of iteration, the iterations' median [IQR], runs that ended at 0."""
    rows = []
    for method in method_order(runs):
        iterations = runs.loc[runs["method"] == method, "iterations"].astype(float)
        rows.append(
            {
                "method": method,
                "one iteration is": iteration_meaning(method)[0],
                "iterations": median_iqr(iterations, "{:.0f}"),
                "runs ended at 0": int((iterations == 0).sum()),
            }
        )
    return pd.DataFrame(rows)


def build(runs: pd.DataFrame, meta: dict) -> Section | None:
    if runs.empty:
        return None
    text = (
        "Iterations are counted in each method's own unit, so they compare runs of one method, not methods (nfev and "
        f"wall time compare methods). {zero_iteration_note(runs)}"
    )
    return Section("iterations", "What one iteration is", text.strip(), table=iterations_table(runs))
