"""What one iteration is for each method, and what a run that reports 0 iterations did, for the
iterations section and the summary."""

from __future__ import annotations

import pandas as pd

from benchmarks.report.base import method_order
from methods.core.registry import available_methods


def iteration_meaning(method: str) -> tuple[str, str]:
    """A method's unit of iteration and its one-line summary ("iterations", "" if it is not installed)."""
    cls = available_methods().get(method)
    return (cls.iteration_meaning, cls.summary) if cls is not None else ("iterations", "")


def zero_iteration_note(runs: pd.DataFrame) -> str:
    """One sentence per method whose median iteration count is 0, saying what that 0 means; "" if none."""
    notes = []
    for method in method_order(runs):
        iterations = runs.loc[runs["method"] == method, "iterations"].astype(float).dropna()
        if iterations.empty or iterations.median() > 0:
            continue
        unit, summary = iteration_meaning(method)
        notes.append(
            f"{method}: {int((iterations == 0).sum())} of its {len(iterations)} runs report 0 {unit}: the answer was "
            f"found before the first of them, by the method's work on its starting state"
            + (f" ({method}: {summary})." if summary else ".")
        )
    return " ".join(notes)
