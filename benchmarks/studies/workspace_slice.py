"""A map of a workspace slice by batched direct kinematics: the platform's tilt over a grid of two cable lengths.

The paper robot's cables 3 and 4 keep the paper case's lengths; cables 1 and 2 sweep a grid
around theirs. Every grid point is one direct-kinematics solve, all of them in one call of
:meth:`methods.newton.NewtonSolver.solve_many` (from the centre of the pose box, then the paper
case's equilibrium as a second start). The map shows the tilt of the platform (the angle between
its normal and the vertical) where the solve reached an admissible equilibrium, blank elsewhere::

    python3 -m benchmarks.studies.workspace_slice --out docs/figures/workspace-slice.png
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from methods.core.local import deterministic_start
from methods.newton import NewtonSolver
from problem import model
from problem.dk import DKProblem
from problem.poses import PAPER_LENGTHS, paper_case
from problem.robot import load_robot

#: half-width of the sweep of cables 1 and 2 around the paper case (m), and grid points per axis
SPAN, POINTS = 0.6, 300


def tilt_map(points: int = POINTS, span: float = SPAN) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """(l1 values, l2 values, tilt in degrees (l2 rows x l1 columns, NaN without an answer), the
    seconds solve_many took)."""
    robot = load_robot("paper")
    l1 = PAPER_LENGTHS[0] + np.linspace(-span, span, points)
    l2 = PAPER_LENGTHS[1] + np.linspace(-span, span, points)
    grid1, grid2 = np.meshgrid(l1, l2)
    lengths = np.column_stack([grid1.ravel(), grid2.ravel(), *(np.full(grid1.size, v) for v in PAPER_LENGTHS[2:])])
    starts = np.vstack([deterministic_start(DKProblem(robot, PAPER_LENGTHS)), paper_case(robot).truth])
    solver = NewtonSolver(robot)
    began = time.perf_counter()
    batch = solver.solve_many(lengths, starts)
    seconds = time.perf_counter() - began
    normal_z = model.rotation_matrix(batch.z[:, 3:6])[:, 2, 2]  # z component of the platform's normal R e_z
    tilt = np.degrees(np.arccos(np.clip(normal_z, -1.0, 1.0)))
    tilt[~batch.root] = np.nan
    return l1, l2, tilt.reshape(grid1.shape), seconds


def draw(out: Path, points: int = POINTS) -> str:
    """Compute the map and save it as ``out``; returns a one-line summary."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    l1, l2, tilt, seconds = tilt_map(points)
    solved = np.isfinite(tilt)
    fig, ax = plt.subplots(figsize=(6.4, 5.2), dpi=120)
    image = ax.pcolormesh(l1, l2, tilt, shading="auto", cmap="viridis")
    ax.contour(l1, l2, np.where(solved, tilt, np.nan), levels=10, colors="white", linewidths=0.5)
    ax.plot(*PAPER_LENGTHS[:2], marker="x", color="red", markersize=8, label="the paper's case")
    ax.set_xlabel("length of cable 1 (m)")
    ax.set_ylabel("length of cable 2 (m)")
    ax.set_title(f"Platform tilt, paper robot, l3 = {PAPER_LENGTHS[2]} m, l4 = {PAPER_LENGTHS[3]} m")
    fig.colorbar(image, ax=ax, label="tilt of the platform (degrees)")
    ax.legend(loc="upper right", fontsize=8)
    note = f"{tilt.size} solves in one solve_many call, {solved.sum()} admissible equilibria; blank: none found"
    ax.text(0.0, -0.16, note, transform=ax.transAxes, fontsize=7)
    rate = tilt.size / seconds
    summary = f"{tilt.size} solves in {seconds:.2f} s ({rate:,.0f} per second), {solved.sum()} admissible"
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out)
    plt.close(fig)
    return summary


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("docs/figures/workspace-slice.png"))
    parser.add_argument("--points", type=int, default=POINTS, help="grid points per axis")
    args = parser.parse_args(argv)
    print(draw(args.out, args.points))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
