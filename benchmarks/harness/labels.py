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

A robot file's start systems (:mod:`problem.equilibria.startdata`) are built by
:func:`prepare_labels` on the first run of a suite of it, announced in one line and with a
progress bar on stderr, in a helper process, and cached; later runs read them.

``unlabelled`` marks rows nobody labelled (``cdpr-bench run --no-labels``) and cases the oracle
cannot judge: a robot it does not support, a robot whose start systems could not be built, or
degenerate lengths. :func:`prepare_labels` says so in one line before the runs start, and keeps
each such case's reason (:func:`unlabelled_reasons`, stored with the cached tables, so the
report can say it too). The helper processes end with the main process, even a SIGKILLed one
(:func:`benchmarks.harness.lifeline.die_with_parent`).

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

from benchmarks.harness.environment import usable_cores
from benchmarks.harness.lifeline import die_with_parent
from problem.cables import is_ideal
from problem.cache import cache_root, read_verified, write_verified
from problem.equilibria import all_equilibria, classify_answer
from problem.equilibria.cable_models import ensure_oracle_start_systems, missing_oracle_start_systems, polynomial_model
from problem.equilibria.classify import NONE, RootTable
from problem.equilibria.polynomial import UnsupportedRobotError, check_supported
from problem.equilibria.startdata import cable_subsets, cache_dir
from problem.errors import CdprError
from problem.robot import Robot

if TYPE_CHECKING:  # problem.poses pulls in cvxpy (~1 s), which a helper process never needs
    from problem.poses import Case

#: the label of a row whose case has no root table (the runner and the report use it)
UNLABELLED = "unlabelled"
#: bump when the stored tables change meaning, so old cache files are not read
CACHE_FORMAT = "roots-v1"

#: at most this many characters of an exception's text go into a reason (it stays one short line)
MESSAGE_CHARACTERS = 200
#: why the cache file of an older version left a case unlabelled (it kept no reasons)
UNSTATED = "the oracle could not judge its lengths"

#: the prepared tables, by (robot, lengths); None: the oracle cannot judge the case
_tables: dict[tuple[Robot, tuple[float, ...]], RootTable | None] = {}
#: why each case of a prepared suite is unlabelled ("" for a labelled case), by the suite's
#: content digest (a report reloads the suite: its robot is another object with the same content)
_reasons: dict[str, list[str]] = {}


def unjudgeable_robot(robot: Robot) -> str | None:
    """Why the oracle cannot judge any case of ``robot`` as things stand (a check without
    numerics: the robot unsupported, or start systems missing), or None. A pulley robot is judged
    by continuation from its point-anchor model (:mod:`problem.equilibria.pulleys`) and a sagging
    one from its straight inextensible cables (:mod:`problem.equilibria.sagging`), so that model
    (:func:`problem.equilibria.cable_models.polynomial_model`) is the one checked."""
    try:
        check_supported(polynomial_model(robot))
    except UnsupportedRobotError as exc:
        return f"the oracle does not support robot '{robot.name}' ({exc})"
    missing = missing_oracle_start_systems(robot)
    if missing:
        total = len(cable_subsets(robot))
        return f"robot '{robot.name}' has no start systems for {len(missing)} of its {total} cable subsets"
    return None


def case_roots(robot: Robot, lengths: tuple[float, ...]) -> tuple[RootTable | None, str]:
    """The case's root table, or None and why the oracle cannot judge it (runs in a helper process)."""
    why = unjudgeable_robot(robot)
    if why is not None:
        return None, why
    try:
        found = all_equilibria(robot, lengths)
    except CdprError as exc:
        return None, f"the oracle failed on its lengths ({exc})"
    if found.degenerate:
        return None, f"degenerate lengths ({found.message})"
    return RootTable.of(found), ""


def _many_roots(robot: Robot, many: list[tuple[float, ...]]) -> list[tuple[RootTable | None, str]]:
    return [case_roots(robot, lengths) for lengths in many]


def _build_start_systems(robot: Robot, progress: bool) -> None:
    """Build and cache every start system ``robot`` lacks (in a helper process: its numerics
    never run in the runner's own process)."""
    ensure_oracle_start_systems(robot, cable_subsets(robot), progress=progress)


def ready_to_judge(robot: Robot, progress: bool = True) -> str | None:
    """Make the oracle ready to judge ``robot``'s cases: build the start systems a robot file
    lacks (announced in one line on stderr, minutes once, then cached). Returns why it cannot
    judge them, or None when it can.

    Parameters
    ----------
    robot
        The suite's robot.
    progress
        Show the build's progress bar on stderr.

    Returns
    -------
    str or None
        The reason its cases stay unlabelled.
    """
    try:
        check_supported(polynomial_model(robot))
    except UnsupportedRobotError:
        return unjudgeable_robot(robot)
    missing = missing_oracle_start_systems(robot)
    if not missing:
        return None
    print(f"cdpr-bench: building the start systems of robot '{robot.name}' for the equilibrium labels "
          f"({len(missing)} cable subsets, once: seconds to minutes; cached in {cache_dir()})", file=sys.stderr)
    try:
        with _pool(1) as pool:
            pool.submit(_build_start_systems, robot, progress).result()
    except Exception as exc:  # noqa: BLE001 (whatever stops the build, the runs go on unlabelled)
        said = " ".join(str(exc).split())[:MESSAGE_CHARACTERS]  # one line, whatever the exception holds
        return f"building the start systems of robot '{robot.name}' failed ({type(exc).__name__}: {said})"
    return unjudgeable_robot(robot)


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
    every case's lengths, and for real cables the stiffnesses and pulleys (an ideal robot's
    digest is what it was before real cables existed, so its cached tables stay valid)."""
    numbers = [robot.anchors, robot.attachments, robot.center_of_gravity, [robot.weight],
               robot.bounds.lower, robot.bounds.upper, np.asarray(lengths, dtype=float)]
    if not is_ideal(robot):
        numbers += _cable_numbers(robot)
    digest = hashlib.sha256(CACHE_FORMAT.encode())
    for array in numbers:
        digest.update(np.ascontiguousarray(array, dtype=float).tobytes())
        digest.update(b"|")
    return digest.hexdigest()


def _cable_numbers(robot: Robot) -> list[np.ndarray]:
    """The numbers of a real-cable robot's cable model that its equilibria depend on."""
    numbers = [np.frombuffer(robot.cables.model.encode(), dtype=np.uint8)]
    for value in (robot.cables.stiffness, getattr(robot.cables, "weight", None)):
        if value is not None:
            numbers.append(np.asarray(value, dtype=float))
    pulleys = robot.pulleys
    if pulleys is not None:
        numbers += [pulleys.points, pulleys.axes, pulleys.references, pulleys.radii]
    return numbers


def labels_cache_dir() -> Path:
    """Where the root tables of suites are cached."""
    return cache_root() / "labels"


def _write_tables(path: Path, tables: list[RootTable | None], reasons: list[str]) -> None:
    """Store the tables and the reasons of the unjudged cases as one npz (no pickles) with its
    digest (:func:`write_verified`)."""
    arrays: dict[str, np.ndarray] = {"judged": np.array([t is not None for t in tables]),
                                     "reasons": np.array(reasons, dtype=str)}
    for i, table in enumerate(tables):
        if table is not None:
            arrays[f"poses_{i}"], arrays[f"physical_{i}"] = table.root_poses, table.root_physical
    buffer = io.BytesIO()
    np.savez(buffer, **arrays)
    write_verified(path, buffer.getvalue())


def _read_tables(path: Path, count: int) -> tuple[list[RootTable | None], list[str]] | None:
    """The cached tables and reasons, or None when the file is missing, does not match its
    digest or does not hold ``count`` cases."""
    data = read_verified(path)
    if data is None:
        return None
    try:
        with np.load(io.BytesIO(data), allow_pickle=False) as stored:
            judged = stored["judged"]
            if len(judged) != count:
                return None
            tables = [RootTable(stored[f"poses_{i}"], stored[f"physical_{i}"]) if ok else None
                      for i, ok in enumerate(judged)]
            reasons = [str(r) for r in stored["reasons"]] if "reasons" in stored else [""] * count
    except (OSError, KeyError, ValueError):
        return None
    return tables, [why or (UNSTATED if table is None else "") for table, why in zip(tables, reasons, strict=True)]


def _cache_path(robot: Robot, lengths: Sequence[tuple[float, ...]]) -> Path:
    return labels_cache_dir() / f"{suite_digest(robot, lengths)}.npz"


def _lengths_of(cases: Sequence[Case]) -> list[tuple[float, ...]]:
    return [tuple(float(v) for v in case.lengths) for case in cases]


def prepare_labels(robot: Robot, cases: Sequence[Case], jobs: int | None = None, cache: bool = True,
                   progress: bool = True) -> Path | None:
    """Compute (or read from the cache) the root tables of every case, so that labelling the
    rows of a run costs microseconds; build the robot's start systems first if it lacks them
    (:func:`ready_to_judge`). Cases that stay unlabelled are named, with why, in one line on
    stderr.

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
    progress
        Show the progress bar of a start-system build.

    Returns
    -------
    Path or None
        The cache file used, or None without the cache.
    """
    lengths = _lengths_of(cases)
    path = _cache_path(robot, lengths)
    stored = _read_tables(path, len(lengths)) if cache else None
    if stored is None:
        why = ready_to_judge(robot, progress)
        if why is not None:
            stored, cache = ([None] * len(lengths), [why] * len(lengths)), False
    if stored is None:
        found = _compute_in_parallel(robot, lengths, jobs)
        stored = [table for table, _ in found], [why for _, why in found]
        if cache:
            try:
                _write_tables(path, *stored)
            except OSError as exc:
                print(f"cdpr-bench: equilibrium labels not cached ({exc})", file=sys.stderr)
    tables, reasons = stored
    keys = [(robot, key) for key in lengths]
    _tables.update(zip(keys, tables, strict=True))
    _reasons[suite_digest(robot, lengths)] = reasons
    _announce_unlabelled(robot, cases, reasons)
    return path if cache else None


def _by_reason(cases: Sequence[Case], reasons: Sequence[str]) -> dict[str, list[str]]:
    """The case ids of the unlabelled cases, by reason."""
    grouped: dict[str, list[str]] = {}
    for case, why in zip(cases, reasons, strict=True):
        if why:
            grouped.setdefault(why, []).append(case.case_id)
    return grouped


def _announce_unlabelled(robot: Robot, cases: Sequence[Case], reasons: Sequence[str]) -> None:
    """One line on stderr naming the cases of ``robot`` that will be unlabelled, and why."""
    grouped = _by_reason(cases, reasons)
    if grouped:
        count = sum(len(ids) for ids in grouped.values())
        parts = "; ".join(f"{why}: {named_few(ids)}" for why, ids in grouped.items())
        print(f"cdpr-bench: {count} of {len(cases)} cases of robot '{robot.name}' will be {UNLABELLED} ({parts})",
              file=sys.stderr)


def named_few(names: list[str], shown: int = 3) -> str:
    """``a, b, c and 4 more``: the first ``shown`` names and how many others (a line stays short)."""
    return ", ".join(names[:shown]) + (f" and {len(names) - shown} more" if len(names) > shown else "")


def unlabelled_reasons(robot: Robot, cases: Sequence[Case]) -> dict[str, str]:
    """Why each case of ``cases`` (a suite's cases of ``robot``, as :func:`prepare_labels` got
    them) is unlabelled, by case id, for the cases the oracle could not judge; computes nothing.

    The reasons come from this process's preparation of the same cases, else the cached tables
    of the suite, else the robot as it stands (unsupported, start systems missing); a case whose
    tables are not in this machine's cache and whose robot the oracle could judge gets none.

    Parameters
    ----------
    robot
        The suite's robot.
    cases
        Its cases, in the order they were prepared.

    Returns
    -------
    dict of str to str
        Case id to reason.
    """
    lengths = _lengths_of(cases)
    reasons = _reasons.get(suite_digest(robot, lengths))
    if reasons is None:
        stored = _read_tables(_cache_path(robot, lengths), len(lengths))
        reasons = stored[1] if stored is not None else [unjudgeable_robot(robot) or ""] * len(lengths)
    return {case.case_id: why for case, why in zip(cases, reasons, strict=True) if why}


def _compute_in_parallel(robot: Robot, lengths: list[tuple[float, ...]],
                         jobs: int | None) -> list[tuple[RootTable | None, str]]:
    """The tables (and reasons) of every case, cases dealt round-robin to the helper processes."""
    if not lengths:
        return []
    workers = max(1, min(jobs or usable_cores(), len(lengths)))
    chunks = [lengths[k::workers] for k in range(workers)]
    with _pool(workers) as pool:
        parts = list(pool.map(_many_roots, [robot] * workers, chunks))
    tables: list[tuple[RootTable | None, str]] = [(None, "")] * len(lengths)
    for k, part in enumerate(parts):
        tables[k::workers] = part
    return tables


def _table(robot: Robot, lengths: tuple[float, ...]) -> RootTable | None:
    """The case's prepared root table, computed now in the helper process if nobody prepared it."""
    key = (robot, tuple(float(v) for v in lengths))
    if key not in _tables:
        _tables[key] = None if unjudgeable_robot(robot) else _on_demand_process().submit(case_roots, *key).result()[0]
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
