"""The runs of several results folders of one suite, merged into one report's rows and meta.

A new method run alone is compared with an archive's methods (``cdpr-bench report DIR --with
REF``, ``cdpr-bench run --compare``) only when the folders ran the same cases on the same robots:
the suite's content hash and every robot's hash must match, else the merge is refused naming both.
A method in two folders is refused unless its budgets are identical; then the first folder's rows
are kept (the folder given as DIR, the new measurement) and the later folder's rows of that
method are left out, which the merged meta records. Each row keeps its origin (folder, commit,
machine) in columns of the merged table only; the stored rows are not changed.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import pandas as pd

from benchmarks.formats.storage import ResultsError, load_runs, read_meta

#: the bundled reference run of each suite that has one (``cdpr-bench run --compare``); a suite's earlier
#: version keeps its run under the version's name
REFERENCE_RUNS = {"standard": "standard-v3", "standard-v2": "standard-v2"}
#: where the reference runs are committed: results/ of the repository
ARCHIVE = Path(__file__).resolve().parents[2] / "results"
#: the columns the merged table adds to each row
ORIGIN_COLUMNS = ("origin", "origin_commit", "origin_machine")


def machine(meta: dict[str, Any]) -> str:
    """The machine a folder ran on, as meta.json's environment describes it (CPU, cores, host)."""
    env = meta.get("environment", {})
    return f"{env.get('cpu', '?')} ({env.get('cores', '?')} cores, host {env.get('host', '?')})"


def calibration_seconds(meta: dict[str, Any]) -> float | None:
    """The folder's calibration time (:mod:`benchmarks.harness.calibration`), None if it has none."""
    seconds = meta.get("calibration", {}).get("seconds") if isinstance(meta.get("calibration"), dict) else None
    return float(seconds) if isinstance(seconds, (int, float)) and seconds > 0 else None


def origin(folder: Path, meta: dict[str, Any]) -> dict[str, Any]:
    """Where a folder's rows come from: its path, git commit, machine and calibration."""
    return dict(
        folder=str(folder),
        commit=meta.get("environment", {}).get("git_commit", "?"),
        machine=machine(meta),
        calibration=calibration_seconds(meta),
    )


def reference_folder(suite_name: str, suite_hash: str) -> Path | None:
    """The bundled reference run of a suite, if one exists and ran the suite's current cases.

    Parameters
    ----------
    suite_name, suite_hash
        The suite's name and content hash, as meta.json records them.

    Returns
    -------
    Path or None
        The committed folder, or None when the suite has none or its cases have changed since.
    """
    folder = ARCHIVE / REFERENCE_RUNS.get(suite_name, "")
    if suite_name not in REFERENCE_RUNS or not (folder / "meta.json").is_file():
        return None
    return folder if read_meta(folder).get("suite", {}).get("hash") == suite_hash else None


def _check_same_suite(first: Path, meta: dict[str, Any], other: Path, theirs: dict[str, Any]) -> None:
    """Refuse two folders whose suites or robots differ, naming both."""
    mine, its = meta.get("suite", {}), theirs.get("suite", {})
    if mine.get("hash") != its.get("hash"):
        raise ResultsError(
            f"cannot compare '{other}' with '{first}': '{first}' ran suite '{mine.get('name')}' "
            f"(sha256 {str(mine.get('hash'))[:16]}), '{other}' suite '{its.get('name')}' "
            f"(sha256 {str(its.get('hash'))[:16]}): other cases"
        )
    robots, their_robots = mine.get("robots"), its.get("robots")
    if not isinstance(robots, dict) or not isinstance(their_robots, dict):
        lacking = first if not isinstance(robots, dict) else other
        raise ResultsError(f"cannot compare '{other}' with '{first}': '{lacking}' does not record its robots' hashes")
    # a folder of part of the suite records only the robots it ran (the suite's hash covers the rest)
    for name in sorted(set(robots) & set(their_robots)):
        if robots[name] != their_robots[name]:
            raise ResultsError(
                f"cannot compare '{other}' with '{first}': robot '{name}' is sha256 "
                f"{str(robots.get(name))[:16]} in '{first}' and {str(their_robots.get(name))[:16]} in '{other}'"
            )


def _shared_methods(methods: dict[str, Any], meta: dict[str, Any], other: Path, owners: dict[str, Path]) -> list[str]:
    """The methods of ``other`` already merged from an earlier folder; refused unless same budgets."""
    shared = []
    for label, described in meta.get("methods", {}).items():
        if label not in methods:
            continue
        if described != methods[label]:
            ours = methods[label]
            differ = sorted(key for key in set(described) | set(ours) if described.get(key) != ours.get(key))
            raise ResultsError(
                f"method '{label}' is in '{owners[label]}' and '{other}' with other budgets ({', '.join(differ)}): "
                "compare folders whose shared methods ran with the same budgets"
            )
        shared.append(label)
    return shared


def merge_folders(folders: Sequence[str | Path]) -> tuple[pd.DataFrame, dict[str, Any]]:
    """The rows and meta of one report over several results folders of the same suite.

    Parameters
    ----------
    folders
        Results folders; the first is the one reported on (its meta is the merged meta's base;
        its rows win for a method several folders ran with the same budgets).

    Returns
    -------
    tuple of pandas.DataFrame and dict
        Every kept row with ORIGIN_COLUMNS added, and the meta: the first folder's, with every
        folder's methods, ``origins`` (each folder's origin, in order) and ``left_out`` (which
        folder's rows of which method were not kept, and why).

    Raises
    ------
    ResultsError
        The folders ran other suites or robots, or share a method with other budgets.
    """
    paths = [Path(folder) for folder in folders]
    first, base = paths[0], read_meta(paths[0])
    merged = dict(base, methods=dict(base.get("methods", {})), origins=[], left_out=[])
    owners = {label: first for label in merged["methods"]}
    frames = []
    for index, folder in enumerate(paths):
        meta = base if index == 0 else read_meta(folder)
        runs = load_runs(folder)
        if index:
            _check_same_suite(first, base, folder, meta)
            shared = _shared_methods(merged["methods"], meta, folder, owners)
            merged["left_out"] += [
                dict(method=label, folder=str(folder), kept=str(owners[label]), why="same budgets") for label in shared
            ]
            runs = runs[~runs["method"].isin(shared)]
            for label, described in meta.get("methods", {}).items():
                merged["methods"].setdefault(label, described)
                owners.setdefault(label, folder)
        where = origin(folder, meta)
        merged["origins"].append(where)
        columns = dict(zip(ORIGIN_COLUMNS, (where["folder"], where["commit"], where["machine"]), strict=True))
        frames.append(runs.assign(**columns))
    return pd.concat(frames, ignore_index=True), merged
