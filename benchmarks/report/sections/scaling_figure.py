"""The scaling figure: end-to-end wall time against cases and against workers, local and Dask
(measured by ``cdpr-bench scaling``; the section is left out when no measurement is stored)."""

from __future__ import annotations

import pandas as pd

from benchmarks.report.base import Section, new_figure


def build(runs: pd.DataFrame, meta: dict) -> Section | None:
    scaling = meta.get("scaling")
    if not scaling:
        return None
    table = pd.DataFrame(scaling["rows"])
    fig, (by_cases, by_workers) = new_figure(11.0, 4.5, ncols=2)
    for (kind, workers), group in table.groupby(["executor", "workers"]):
        by_cases.plot(group["cases"], group["wall_time"], marker="o", label=f"{kind}, {workers} worker(s)")
    for (kind, cases), group in table.groupby(["executor", "cases"]):
        by_workers.plot(group["workers"], group["wall_time"], marker="o", label=f"{kind}, {cases} cases")
    by_cases.set_xlabel("cases")
    by_workers.set_xlabel("workers")
    by_workers.set_xticks(sorted(table["workers"].unique()))
    for ax in (by_cases, by_workers):
        ax.set_ylabel("wall time (s)")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize="small")
    fig.suptitle("Scaling of the harness")
    fig.tight_layout()
    pivot = table.pivot_table(index=["executor", "cases"], columns="workers", values="wall_time")
    shown = pivot.round(2).rename(columns=lambda w: f"{w} worker(s), s").reset_index()
    if {1, 2} <= set(pivot.columns):
        shown["2-worker efficiency"] = [f"{e:.0%}" for e in pivot[1] / (2 * pivot[2])]
    text = (
        f"One run per case of {scaling['method']} capped at {scaling['max_iterations']} iterations, first N cases "
        f"of the standard suite, end-to-end (worker start-up and storage included); measured {scaling['measured']} "
        "on the machine in the environment section, whatever else it ran at the time included. "
        "Each figure is one measurement. Efficiency = T1 / (2 T2)."
    )
    return Section("scaling", "Scaling (cases, workers, executors)", text, table=shown, figure=fig)
