"""Where each method's runs come from, in a report over several folders, and their times calibrated.

Success, accuracy and iteration columns compare across folders as they are (the caps decide
them); wall times do not, unless the folders ran on one machine at one load. Each folder records
a calibration (:mod:`benchmarks.harness.calibration`); a folder's times are scaled to the first
folder's machine by the ratio of the two calibrations. A folder without one (written before
calibrations were recorded) shows its raw times only, marked "not calibrated".
"""

from __future__ import annotations

from typing import Any

import pandas as pd

from benchmarks.report.base import Section

NOT_CALIBRATED = "not calibrated"


def time_ratio(reference: dict[str, Any], other: dict[str, Any]) -> float | None:
    """The factor that scales ``other``'s wall times to ``reference``'s machine (None: either lacks a calibration)."""
    if reference["calibration"] is None or other["calibration"] is None:
        return None
    return reference["calibration"] / other["calibration"]


def origins_table(runs: pd.DataFrame, origins: list[dict[str, Any]]) -> pd.DataFrame:
    """One row per method and folder: its runs, successes and median wall time, raw and calibrated.

    Parameters
    ----------
    runs : pandas.DataFrame
        Merged rows with an ``origin`` column (:func:`benchmarks.report.merge.merge_folders`).
    origins
        Each folder's origin, the first the one the times are scaled to.

    Returns
    -------
    pandas.DataFrame
        The table; a ``machine`` column only when the folders' machines differ.
    """
    by_folder = {o["folder"]: o for o in origins}
    several_machines = len({o["machine"] for o in origins}) > 1
    rows = []
    for (method, folder), mine in runs.groupby(["method", "origin"], sort=True):
        where = by_folder[folder]
        ratio = time_ratio(origins[0], where)
        median = float(mine["wall_time"].median())
        row: dict[str, Any] = {"method": method, "folder": folder, "commit": where["commit"]}
        if several_machines:
            row["machine"] = where["machine"]
        row |= {
            "runs": len(mine),
            "successes": int(mine["success"].astype(bool).sum()),
            "median wall time, raw (s)": f"{median:.4g}",
            "time ratio": NOT_CALIBRATED if ratio is None else f"{ratio:.3g}",
            "median wall time, calibrated (s)": NOT_CALIBRATED if ratio is None else f"{median * ratio:.4g}",
        }
        rows.append(row)
    return pd.DataFrame(rows)


def _calibrations(origins: list[dict[str, Any]]) -> str:
    """One sentence per folder: its calibration and its time ratio to the first folder."""
    said = []
    for where in origins:
        ratio = time_ratio(origins[0], where)
        seconds = NOT_CALIBRATED if where["calibration"] is None else f"calibration {where['calibration']:.4g} s"
        scale = "" if ratio is None else f", times x {ratio:.3g}"
        said.append(f"`{where['folder']}` ({seconds}{scale})")
    return "; ".join(said)


def build(runs: pd.DataFrame, meta: dict) -> Section | None:
    origins = meta.get("origins", [])
    if len(origins) < 2 or runs.empty:
        return None
    left_out = "; ".join(
        f"`{item['method']}` of `{item['folder']}` left out (same budgets as in `{item['kept']}`, whose rows are kept)"
        for item in meta.get("left_out", [])
    )
    text = (
        f"This report merges {len(origins)} results folders of the same suite (same suite and robot hashes). Success, "
        "accuracy and iterations compare as they are; wall times are scaled to the first folder's machine by the ratio "
        "of the folders' calibrations (the fastest times of a fixed set of scipy-root and newton solves, measured "
        "before each folder's runs); a folder without a calibration shows raw times only. The other tables show "
        f"raw times. Folders: {_calibrations(origins)}." + (f" {left_out}." if left_out else "")
    )
    return Section("origins", "Where the runs come from", text, table=origins_table(runs, origins))
