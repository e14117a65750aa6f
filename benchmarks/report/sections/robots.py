"""A 3D picture of each robot of the runs: anchors, cables and platform at one of its equilibria.

The robot comes from the ``robot`` column of the runs when there is one, else from the suite's
robot name in meta.json; a robot that no longer loads (a user's file moved away) is left out and
named. The pose drawn is the first random case of :func:`problem.poses.generate_poses` with seed
0, a stable equilibrium with every cable pulling.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from benchmarks.report.base import Section, new_figure
from benchmarks.report.robot_drawing import draw_platform, draw_robot
from problem.errors import CdprError
from problem.poses import generate_poses
from problem.robot import Robot, load_robot


def robot_names(runs: pd.DataFrame, meta: dict) -> list[str]:
    """The robots of a results folder, in order of appearance."""
    if "robot" in runs.columns and not runs.empty:
        return list(dict.fromkeys(runs["robot"].astype(str)))
    name = meta.get("suite", {}).get("robot")
    return [name] if name else []


def robot_row(robot: Robot) -> dict[str, object]:
    """One table row: what distinguishes the robot."""
    heights = np.ptp(robot.attachments[:, 2])
    return {
        "robot": robot.name,
        "cables": robot.n_cables,
        "mass (kg)": robot.mass,
        "anchor heights (m)": f"{robot.anchors[:, 2].min():g}-{robot.anchors[:, 2].max():g}",
        "attachments": "coplanar" if heights == 0 else f"on levels {heights:g} m apart",
        "description": robot.description,
    }


def build(runs: pd.DataFrame, meta: dict) -> Section | None:
    robots, missing = [], []
    for name in robot_names(runs, meta):
        try:
            robots.append(load_robot(name))
        except CdprError:
            missing.append(name)
    if not robots:
        return None
    fig, _ = new_figure(5.0 * len(robots), 9.0)
    fig.clf()
    for k, robot in enumerate(robots, start=1):
        z = generate_poses(robot, 1, seed=0)[0].truth
        draw_robot(fig.add_subplot(2, len(robots), k, projection="3d"), robot, z)
        draw_platform(fig.add_subplot(2, len(robots), len(robots) + k, projection="3d"), robot, z)
    fig.axes[0].legend(fontsize="small", loc="upper left")
    fig.tight_layout()
    text = (
        "Each robot of these runs at one of its stable equilibria (a seeded random case), to scale: anchors, "
        "cables, platform; below it a close-up of the platform with the first 0.2 m of each cable."
    )
    if missing:
        text += f" Not drawn (the robot file no longer loads): {', '.join(missing)}."
    return Section("robots", "Robots", text, table=pd.DataFrame([robot_row(r) for r in robots]), figure=fig)
