"""Round trip against the program's own clock, for external methods (methods/core/external_method.py).

The report ranks every method by ``wall_time`` (the performance profile, the ECDF, the summary).
For an external method that is the round trip measured by the harness: writing the request,
the program's work, reading and decoding its answer. Programs that report their own
``solve_time`` get this table beside it, so their language's speed and the protocol's cost can
be told apart. Their start-up (and one warm-up request) is setup time, in neither column.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from benchmarks.report.base import Section, median_iqr

TEXT = (
    "The report ranks methods by `wall_time`. For an external method (a program speaking the JSON-lines "
    "protocol) that is the round trip measured by the harness: request written, the program's work, answer "
    "read and decoded. `solve_time` is the program's own clock as it reported it; `round trip - own` is what "
    "the protocol and the process boundary cost per run (in-process Python methods have no other clock: their "
    "`solve_time` is their `wall_time`). The program's start-up is setup time, in neither. "
    "Times in seconds, median [q1, q3] over the runs."
)


def times_table(runs: pd.DataFrame) -> pd.DataFrame:
    """One row per method of ``runs``: success rate, round trip, own clock, their difference,
    and the start-up (the setup time of the runs that started the program)."""
    times = runs.assign(
        wall=runs["wall_time"].astype(float),
        own=runs["solve_time"].astype(float),
        startup=runs["setup_time"].astype(float).replace(0.0, np.nan),
    ).assign(protocol=lambda frame: frame["wall"] - frame["own"])
    by_method = times.groupby("method", sort=False)

    def spread(column: str, fmt: str = "{:.3g}") -> pd.Series:
        return by_method[column].apply(lambda values: median_iqr(values, fmt))

    return pd.DataFrame({
        "runs": by_method.size(),
        "success": by_method["success"].apply(lambda values: f"{values.astype(bool).mean():.0%}"),
        "wall_time (round trip, ranked)": spread("wall"),
        "solve_time (own clock)": spread("own"),
        "round trip - own": spread("protocol", "{:.2g}"),
        "setup_time (start-up)": spread("startup"),
    }).reset_index()


def build(runs: pd.DataFrame, meta: dict) -> Section | None:
    if "solve_time" not in runs:
        return None
    # in-process methods record wall_time as their solve_time; an external program's differs
    own_clock = runs["solve_time"].astype(float).ne(runs["wall_time"].astype(float)) & runs["solve_time"].notna()
    external = runs[runs["method"].isin(runs.loc[own_clock, "method"])]
    if external.empty:
        return None
    title = "External methods: round trip and own solve time"
    return Section("external-times", title, TEXT, table=times_table(external))
