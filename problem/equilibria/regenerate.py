"""Compute start systems by monodromy ahead of time.

    python3 -m problem.equilibria.regenerate paper gantry3     # bundled: problem/equilibria/data/<robot>.npz
    python3 -m problem.equilibria.regenerate my_robot.toml     # a robot file: into the user's cache

Minutes per robot on one core; each subset is saved as soon as it is done and kept on a rerun
(delete the file to start afresh). With msolve installed every root count is checked exactly.
A robot file's start systems go where ``cdpr-bench equilibria --robot FILE.toml`` looks for
them (:func:`problem.equilibria.startdata.ensure_start_systems`).
"""

from __future__ import annotations

import argparse
import sys
from importlib import resources
from pathlib import Path

import numpy as np

from ..errors import CdprError
from ..robot import bundled_robot_names, load_robot
from .startdata import cable_subsets, cache_dir, compute_start_system, ensure_start_systems, fingerprint, start_arrays


def regenerate(robot_name: str, folder: Path, use_msolve: bool = True) -> Path:
    """Recompute by monodromy every start system of a bundled robot into ``<name>.npz``, saved
    after each subset; subsets already in that file are kept (delete it to start afresh)."""
    robot = load_robot(robot_name)
    path = folder / f"{robot_name}.npz"
    arrays: dict[str, np.ndarray] = {}
    if path.is_file():
        with np.load(path) as data:
            arrays = dict(data)
    for cables in cable_subsets(robot):
        fp = fingerprint(robot, cables)
        if f"{fp}/solutions" in arrays:
            continue
        start, expected = compute_start_system(robot, cables, use_msolve)
        state = "degenerate" if start.degenerate else (f"{len(start.solutions)} roots (msolve: {expected}, "
                                                       f"trace test deviation {start.trace:.1e})")
        print(f"{robot_name}: cables {[c + 1 for c in cables]} taut: {state}", flush=True)
        arrays.update({f"{fp}/{k}": v for k, v in start_arrays(start, expected).items()})
        np.savez_compressed(path, **arrays)
    return path


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description="Compute start systems by monodromy ahead of time.")
    parser.add_argument("robots", nargs="+", help="bundled robot names (e.g. paper gantry3) or robot TOML files")
    parser.add_argument("--no-msolve", action="store_true", help="no msolve root counts (the trace test alone)")
    args = parser.parse_args(argv)
    folder = Path(str(resources.files(__package__).joinpath("data")))
    try:
        for name in args.robots:
            _regenerate_one(name, folder, not args.no_msolve)
    except CdprError as exc:
        print(f"regenerate: {exc}", file=sys.stderr)
        raise SystemExit(2) from None


def _regenerate_one(name: str, folder: Path, use_msolve: bool) -> None:
    """A bundled robot into the package data, a robot file into the user's cache."""
    if name in bundled_robot_names():
        print(f"wrote {regenerate(name, folder, use_msolve)}")
        return
    robot = load_robot(name)
    done = ensure_start_systems(robot, cable_subsets(robot))
    print(f"{robot.name}: {len(done)} start system(s) computed; all cached in {cache_dir()}")


if __name__ == "__main__":
    main()
