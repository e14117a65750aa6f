"""Compute start systems by monodromy ahead of time.

    python3 -m problem.equilibria.regenerate paper gantry3     # bundled: problem/equilibria/data/<robot>.npz
    python3 -m problem.equilibria.regenerate my_robot.toml     # a robot file: into the user's cache
    python3 -m problem.equilibria.regenerate --retrace paper   # the trace test again on stored roots

Minutes per robot on one core; each subset is saved as soon as it is done and kept on a rerun
(delete the file to start afresh). With msolve installed every root count is checked exactly.
A robot file's start systems go where ``cdpr-bench equilibria --robot FILE.toml`` looks for
them (:func:`problem.equilibria.startdata.ensure_start_systems`).
"""

from __future__ import annotations

import argparse
import os
import sys
from dataclasses import replace
from importlib import resources
from pathlib import Path

import numpy as np

from ..errors import CdprError
from ..robot import Robot, bundled_robot_names, load_robot
from .monodromy import StartSystem, certified, solve_by_monodromy
from .startdata import (
    MONODROMY_SEED,
    arrays_to_start,
    cable_subsets,
    cache_dir,
    compute_start_system,
    deformed_start_system,
    ensure_start_systems,
    expected_root_count,
    fill_from_msolve,
    fingerprint,
    forget_start_systems,
    read_cached,
    start_arrays,
    start_system,
    write_cached,
)
from .units import nondimensional


def regenerate(robot_name: str, folder: Path, use_msolve: bool = True, continue_incomplete: bool = False,
               retrace: bool = False) -> Path:
    """Recompute by monodromy every start system of a bundled robot into ``<name>.npz``, saved
    after each subset (one already in the user's cache, e.g. computed for a copy of the robot
    file, is taken from there); subsets already in that file are kept (delete it to start
    afresh), or
    with ``continue_incomplete`` those the trace test did not pass are completed (a deformation
    from another robot's certified start system, msolve's parametrisation, then more
    monodromy), and
    with ``retrace`` the trace test is run again on the stored roots (seconds a subset)."""
    robot = load_robot(robot_name)
    path = folder / f"{robot_name}.npz"
    arrays: dict[str, np.ndarray] = {}
    if path.is_file():
        with np.load(path) as data:
            arrays = dict(data)
    for cables in cable_subsets(robot):
        fp = fingerprint(robot, cables)
        if f"{fp}/solutions" in arrays:
            stored = arrays_to_start(robot, cables, {k.partition("/")[2]: v for k, v in arrays.items()
                                                     if k.startswith(f"{fp}/")})
            if use_msolve and stored.verified_count < 0 and not stored.degenerate:  # seconds (msolve.root_count)
                count = expected_root_count(robot, cables, np.random.default_rng(MONODROMY_SEED))
                stored = replace(stored, verified_count=-1 if count is None else count)
            expected = None if stored.verified_count < 0 else stored.verified_count
            if retrace and not stored.degenerate:
                _store(arrays, fp, certified(stored, np.random.default_rng(MONODROMY_SEED)), expected, path,
                       f"{robot_name}: cables {[c + 1 for c in cables]} taut, trace test run again")
                stored = arrays_to_start(robot, cables, {k.partition("/")[2]: v for k, v in arrays.items()
                                                         if k.startswith(f"{fp}/")})
            if continue_incomplete and not (stored.degenerate or stored.trace_passed):
                _store(arrays, fp, continued(robot, cables, stored, expected, use_msolve), expected, path,
                       f"{robot_name}: cables {[c + 1 for c in cables]} taut, continued")
            continue
        cached = read_cached(robot, cables)
        if cached is not None:  # computed for a robot file of the same geometry
            start, expected = arrays_to_start(robot, cables, cached), int(cached["verified_count"])
            _store(arrays, fp, start, None if expected < 0 else expected, path,
                   f"{robot_name}: cables {[c + 1 for c in cables]} taut, from {cache_dir()}")
            continue
        start, expected = compute_start_system(robot, cables, use_msolve)
        _store(arrays, fp, start, expected, path, f"{robot_name}: cables {[c + 1 for c in cables]} taut")
    return path


def continued(robot: Robot, cables: tuple[int, ...], stored: StartSystem, expected: int | None,
              use_msolve: bool = True) -> StartSystem:
    """More work on a start system the trace test did not pass: a deformation from another
    robot's certified start system merged with the known roots, msolve's parametrisation, then
    monodromy. Each rerun works longer than the one before (``stored.attempts`` more idle loops
    allowed) and from a fresh seed, so rerunning on a stubborn set is never the same search again."""
    attempts = stored.attempts + 1
    rng = np.random.default_rng([MONODROMY_SEED, len(stored.solutions), attempts])
    start = deformed_start_system(robot, cables, rng, known=stored, expected=expected) or stored
    if use_msolve and not start.trace_passed:
        start = fill_from_msolve(robot, start, rng)
    if not start.trace_passed:
        start = solve_by_monodromy(stored.system, rng, expected=expected, stall_loops=40 * attempts, known=start)
    return replace(start, attempts=attempts)


def _store(arrays: dict[str, np.ndarray], fp: str, start: StartSystem, expected: int | None, path: Path,
           what: str) -> None:
    """Add one start system to the robot's data file (rewritten at once) and say what it holds."""
    print(f"{what}: {_state(start, expected)}", flush=True)
    arrays.update({f"{fp}/{k}": v for k, v in start_arrays(start, expected).items()})
    partial = path.with_name(path.name + ".partial")  # not *.npz: readers of the folder skip it
    with partial.open("wb") as handle:
        np.savez_compressed(handle, **arrays)
    os.replace(partial, path)  # a run stopped while writing leaves the previous file whole


def _state(start: StartSystem, expected: int | None) -> str:
    """What a start system holds and its verdict, in one line."""
    if start.degenerate:
        return "degenerate"
    verdict = "passed" if start.trace_passed else "failed"
    return (f"{len(start.solutions)} roots (msolve: {expected}, trace test {verdict}, deviation {start.trace:.1e}, "
            f"escaping coordinates {list(start.escaping)})")


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description="Compute start systems by monodromy ahead of time.")
    parser.add_argument("robots", nargs="+", help="bundled robot names (e.g. paper gantry3) or robot TOML files")
    parser.add_argument("--no-msolve", action="store_true", help="no msolve root counts (the trace test alone)")
    parser.add_argument("--continue", dest="resume", action="store_true",
                        help="go on with monodromy from stored start systems that are not certified complete")
    parser.add_argument("--retrace", action="store_true", help="run the trace test again on stored start systems")
    args = parser.parse_args(argv)
    folder = Path(str(resources.files(__package__).joinpath("data")))
    try:
        for name in args.robots:
            _regenerate_one(name, folder, not args.no_msolve, args.resume, args.retrace)
    except CdprError as exc:
        print(f"regenerate: {exc}", file=sys.stderr)
        raise SystemExit(2) from None


def _regenerate_one(name: str, folder: Path, use_msolve: bool, resume: bool, retrace: bool) -> None:
    """A bundled robot into the package data, a robot file into the user's cache."""
    if name in bundled_robot_names():
        print(f"wrote {regenerate(name, folder, use_msolve, resume, retrace)}")
        return
    robot = nondimensional(load_robot(name))  # the unit its start systems are cached in
    done = ensure_start_systems(robot, cable_subsets(robot))
    print(f"{robot.name}: {len(done)} start system(s) computed; all cached in {cache_dir()}")
    if resume or retrace:
        uncertified = regenerate_cached(robot, [c for c in cable_subsets(robot) if c not in done], use_msolve,
                                        resume, retrace)
        print(f"{robot.name}: {len(uncertified)} start system(s) not certified complete"
              + (f" (cables {', '.join(str([c + 1 for c in cables]) for cables in uncertified)}): run "
                 f"--continue again to search longer" if uncertified else ""))


def regenerate_cached(robot: Robot, subsets: list[tuple[int, ...]], use_msolve: bool = True,
                      continue_incomplete: bool = False, retrace: bool = False) -> list[tuple[int, ...]]:
    """``--retrace`` and ``--continue`` on a robot file's cached start systems of ``subsets``
    (as :func:`regenerate` on a bundled robot's), each rewritten in the cache with its digest;
    returns the subsets still not certified complete."""
    uncertified = []
    for cables in subsets:
        start = start_system(robot, cables)
        expected = None if start.verified_count < 0 else start.verified_count
        what = f"{robot.name}: cables {[c + 1 for c in cables]} taut"
        if retrace and not start.degenerate:
            start = certified(start, np.random.default_rng(MONODROMY_SEED))
            write_cached(robot, cables, start, expected)
            print(f"{what}, trace test run again: {_state(start, expected)}", flush=True)
        if continue_incomplete and not (start.degenerate or start.trace_passed):
            start = continued(robot, cables, start, expected, use_msolve)
            write_cached(robot, cables, start, expected)
            print(f"{what}, continued: {_state(start, expected)}", flush=True)
        if not (start.degenerate or start.trace_passed):
            uncertified.append(cables)
    forget_start_systems()
    return uncertified


if __name__ == "__main__":
    main()
