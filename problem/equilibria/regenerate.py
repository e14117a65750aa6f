"""Regenerate the shipped start systems (problem/equilibria/data/<robot>.npz) by monodromy.

    python3 -m problem.equilibria.regenerate paper gantry3

Minutes per robot on one core; each subset is saved as soon as it is done and kept on a rerun
(delete the file to start afresh). With msolve installed every root count is checked exactly.
"""

from __future__ import annotations

import argparse
from importlib import resources
from pathlib import Path

import numpy as np

from ..robot import load_robot
from .startdata import cable_subsets, compute_start_system, fingerprint, start_arrays


def regenerate(robot_name: str, folder: Path) -> Path:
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
        start, expected = compute_start_system(robot, cables)
        state = "degenerate" if start.degenerate else f"{len(start.solutions)} roots (msolve: {expected})"
        print(f"{robot_name}: cables {[c + 1 for c in cables]} taut: {state}", flush=True)
        arrays.update({f"{fp}/{k}": v for k, v in start_arrays(start, expected).items()})
        np.savez_compressed(path, **arrays)
    return path


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description="Regenerate the shipped start systems by monodromy.")
    parser.add_argument("robots", nargs="+", help="bundled robot names, e.g. paper gantry3")
    args = parser.parse_args(argv)
    folder = Path(str(resources.files(__package__).joinpath("data")))
    for name in args.robots:
        print(f"wrote {regenerate(name, folder)}")


if __name__ == "__main__":
    main()
