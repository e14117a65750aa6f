"""The ``equilibrium`` column of a run's row: which equilibrium of its case the answer reached.

Labels come from :func:`problem.equilibria.classify_answer` (generating / other-stable-feasible
/ infeasible-root / none) against a :class:`~problem.equilibria.classify.RootTable` per case
(the poses of all its equilibria and which are physical). :func:`prepare_labels` computes the
tables of a whole suite before its runs, in parallel in a small pool of helper processes, and
caches them on disk per suite content (robot geometry, bounds, every case's lengths), so a second
run of the same suite only reads a file. :func:`with_equilibrium` then labels each row as it
comes back, outside every run's timed section (a case nobody prepared is computed on demand in
one helper process). Equilibria are never computed in the runner's own process: doing so was
seen to perturb later same-seed results there in the last bit.

``unlabelled`` marks rows nobody labelled (``cdpr-bench run --no-labels``) and cases the oracle cannot judge:
a robot without stored start roots (computing them would take minutes), a robot it does not
support, or degenerate lengths. The helper processes end with the main process, even a SIGKILLed
one (:func:`benchmarks.lifeline.die_with_parent`).

Cache: ``$CDPR_BENCH_CACHE/labels`` or ``~/.cache/cdpr-bench/labels`` (folder mode 0700), one
``<digest>.npz`` per suite (no pickles) and its SHA-256 in ``<digest>.npz.sha256``; a file whose
digest does not match is ignored and recomputed.
"""

from __future__ import annotations

import hashlib
import io
import json
import multiprocessing
import os
import sys
from concurrent.futures import ProcessPoolExecutor
from functools import lru_cache
from pathlib import Path
from typing import TYPE_CHECKING, Any, Sequence

import numpy as np

from problem.cache import cache_root, read_verified, write_verified
from problem.equilibria import all_equilibria, classify_answer
from problem.equilibria.classify import NONE, RootTable
from problem.equilibria.polynomial import UnsupportedRobotError, check_supported
from problem.equilibria.startdata import cable_subsets, has_start_system
from problem.errors import CdprError
from problem.robot import Robot

from .lifeline import die_with_parent

if TYPE_CHECKING:  # problem.poses pulls in cvxpy (~1 s), which a helper process never needs
    from problem.poses import Case

UNLABELLED = "unlabelled"
#: the label of rows without one (the name the runner and the report use)
NOT_AVAILABLE = UNLABELLED
#: bump when the stored tables change meaning, so old cache files are not read
CACHE_FORMAT = "roots-v1"

#: the prepared tables, by (robot, lengths); None: the oracle cannot judge the case
_tables: dict[tuple[Robot, tuple[float, ...]], RootTable | None] = {}


def _judgeable(robot: Robot) -> bool:
    """The oracle supports the robot and has all its start systems (a check without numerics)."""
    try:
        check_supported(robot)
    except UnsupportedRobotError:
        return False
    return all(has_start_system(robot, cables) for cables in cable_subsets(robot))


def case_roots(robot: Robot, lengths: tuple[float, ...]) -> RootTable | None:
    """The case's root table, or None when the oracle cannot judge it (runs in a helper process)."""
    if not _judgeable(robot):
        return None
    try:
        found = all_equilibria(robot, lengths)
    except CdprError:
        return None
    return None if found.degenerate else RootTable.of(found)


def _many_roots(robot: Robot, many: list[tuple[float, ...]]) -> list[RootTable | None]:
    return [case_roots(robot, lengths) for lengths in many]


def _pool(workers: int) -> ProcessPoolExecutor:
    """Spawned helper processes that die with this one (started from the calling thread)."""
    return ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"),
                               initializer=die_with_parent, initargs=(os.getpid(),))


@lru_cache(maxsize=1)
def _on_demand_process() -> ProcessPoolExecutor:
    """One helper process for cases nobody prepared."""
    return _pool(1)


def suite_digest(robot: Robot, lengths: Sequence[tuple[float, ...]]) -> str:
    """SHA-256 of everything the root tables depend on: the robot's geometry, weight and bounds,
    and every case's lengths."""
    numbers = [robot.anchors, robot.attachments, robot.center_of_gravity, [robot.weight],
               robot.bounds.lower, robot.bounds.upper, np.asarray(lengths, dtype=float)]
    digest = hashlib.sha256(CACHE_FORMAT.encode())
    for array in numbers:
        digest.update(np.ascontiguousarray(array, dtype=float).tobytes())
        digest.update(b"|")
    return digest.hexdigest()


def labels_cache_dir() -> Path:
    """Where the root tables of suites are cached."""
    return cache_root() / "labels"


def _write_tables(path: Path, tables: list[RootTable | None]) -> None:
    """Store the tables as one npz (no pickles) with its digest (:func:`write_verified`)."""
    arrays: dict[str, np.ndarray] = {"judged": np.array([t is not None for t in tables])}
    for i, table in enumerate(tables):
        if table is not None:
            arrays[f"poses_{i}"], arrays[f"physical_{i}"] = table.root_poses, table.root_physical
    buffer = io.BytesIO()
    np.savez(buffer, **arrays)
    write_verified(path, buffer.getvalue())


def _read_tables(path: Path, count: int) -> list[RootTable | None] | None:
    """The cached tables, or None when the file is missing, does not match its digest or does
    not hold ``count`` cases."""
    data = read_verified(path)
    if data is None:
        return None
    try:
        with np.load(io.BytesIO(data), allow_pickle=False) as stored:
            judged = stored["judged"]
            if len(judged) != count:
                return None
            return [RootTable(stored[f"poses_{i}"], stored[f"physical_{i}"]) if ok else None
                    for i, ok in enumerate(judged)]
    except (OSError, KeyError, ValueError):
        return None


def prepare_labels(robot: Robot, cases: Sequence[Case], jobs: int | None = None, cache: bool = True) -> Path | None:
    """Compute (or read from the cache) the root tables of every case, so that labelling the
    rows of a run costs microseconds.

    Parameters
    ----------
    robot
        The suite's robot.
    cases
        The suite's cases.
    jobs
        Helper processes (default: one per core this process may run on, at most one per case).
    cache
        Read and write the on-disk cache.

    Returns
    -------
    Path or None
        The cache file used, or None without the cache.
    """
    lengths = [tuple(float(v) for v in case.lengths) for case in cases]
    path = labels_cache_dir() / f"{suite_digest(robot, lengths)}.npz"
    tables = _read_tables(path, len(lengths)) if cache else None
    if tables is None and not _judgeable(robot):
        tables, cache = [None] * len(lengths), False
    if tables is None:
        tables = _compute_in_parallel(robot, lengths, jobs)
        if cache:
            try:
                _write_tables(path, tables)
            except OSError as exc:
                print(f"cdpr-bench: equilibrium labels not cached ({exc})", file=sys.stderr)
    _tables.update(zip(((robot, key) for key in lengths), tables, strict=True))
    return path if cache else None


def usable_cores() -> int:
    """Cores this process may run on (its affinity, e.g. under ``taskset``; helpers beyond
    that would only queue for the same core, each paying its start-up)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def _compute_in_parallel(robot: Robot, lengths: list[tuple[float, ...]], jobs: int | None) -> list[RootTable | None]:
    """The tables of every case, cases dealt round-robin to the helper processes."""
    if not lengths:
        return []
    workers = max(1, min(jobs or usable_cores(), len(lengths)))
    chunks = [lengths[k::workers] for k in range(workers)]
    with _pool(workers) as pool:
        parts = list(pool.map(_many_roots, [robot] * workers, chunks))
    tables: list[RootTable | None] = [None] * len(lengths)
    for k, part in enumerate(parts):
        tables[k::workers] = part
    return tables


def _table(robot: Robot, lengths: tuple[float, ...]) -> RootTable | None:
    """The case's prepared root table, computed now in the helper process if nobody prepared it."""
    key = (robot, tuple(float(v) for v in lengths))
    if key not in _tables:
        _tables[key] = _on_demand_process().submit(case_roots, *key).result() if _judgeable(robot) else None
    return _tables[key]


def equilibrium_label(robot: Robot, lengths: tuple[float, ...], answer: np.ndarray, truth: tuple[float, ...]) -> str:
    """The label of ``answer`` for the case (robot, lengths, truth), or ``unlabelled``."""
    table = _table(robot, lengths)
    if table is None:
        return UNLABELLED
    return classify_answer(table, np.asarray(answer, dtype=float), np.asarray(truth, dtype=float))


def physical_poses(robot: Robot, lengths: tuple[float, ...]) -> np.ndarray | None:
    """The poses (k, 6) of the case's stable, feasible, in-bounds equilibria (e.g. to score an
    answer of an ambiguous case against any of them), or None when the oracle cannot judge it."""
    table = _table(robot, lengths)
    return None if table is None else table.root_poses[table.root_physical]


def with_equilibrium(row: dict[str, Any], robot: Robot, case: Case) -> dict[str, Any]:
    """``row`` with its ``equilibrium`` label (``none`` for a run that left no answer)."""
    answer = json.loads(row["z"]) if row.get("z") else []
    label = equilibrium_label(robot, tuple(case.lengths), np.asarray(answer), tuple(case.truth)) if answer else NONE
    return row | {"equilibrium": label}
