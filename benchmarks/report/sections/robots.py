"""A 3D picture of each robot of the runs: anchors, cables and platform at one of its equilibria.

The robot comes from the ``robot`` column of the runs when there is one, else from the suite's
robot name in meta.json; a robot that no longer loads (a user's file moved away) is left out and
named. The pose drawn is the first random case of :func:`problem.poses.generate_poses` with seed
0, a stable equilibrium with every cable pulling.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from benchmarks.report.base import Section, new_figure
from problem import model
from problem.errors import CdprError
from problem.poses import generate_poses
from problem.robot import Robot, load_robot


def robot_names(runs: pd.DataFrame, meta: dict) -> list[str]:
    """The robots of a results folder, in order of appearance."""
    if "robot" in runs.columns and not runs.empty:
        return list(dict.fromkeys(runs["robot"].astype(str)))
    name = meta.get("suite", {}).get("robot")
    return [name] if name else []


def _posed(robot: Robot, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World positions of the attachments (n, 3) and of the centre of gravity at ``z``."""
    rotation = model.rotation_matrix(z[3:6]).reshape(3, 3)
    return z[:3] + robot.attachments @ rotation.T, z[:3] + rotation @ robot.center_of_gravity


def _platform(ax: Any, attached: np.ndarray, origin: np.ndarray, gravity_centre: np.ndarray) -> None:
    """The attachments' outline, and the centre of gravity joined to the platform frame's origin
    (so a centre of gravity above or below the attachments shows)."""
    outline = np.vstack([attached, attached[:1]])
    ax.plot(*outline.T, color="tab:orange", linewidth=2, label="platform (attachments)")
    ax.plot(*np.stack([origin, gravity_centre]).T, color="tab:red", linewidth=1)
    ax.scatter(*gravity_centre, color="tab:red", label="centre of gravity")


def _cable_style(taut: tuple[bool, ...] | None, i: int) -> dict[str, object]:
    """Line style of cable ``i`` (from 0): solid blue when it pulls, dashed grey when ``taut`` marks it slack."""
    if taut is None or taut[i]:
        return {"color": "tab:blue", "linewidth": 1}
    return {"color": "dimgrey", "linewidth": 1.5, "linestyle": "--"}


def _labels(ax: Any, title: str) -> None:
    ax.set_xlabel("X (m)")
    ax.set_ylabel("Y (m)")
    ax.set_zlabel("Z (m)")
    ax.set_title(title, fontsize="medium")


def draw_robot(ax: Any, robot: Robot, z: np.ndarray, taut: tuple[bool, ...] | None = None) -> None:
    """The whole robot at ``z``, to scale: anchors, cables, platform, the box of positions; a
    cable that ``taut`` marks slack is drawn as a dashed grey chord (its real sag is not modelled)."""
    attached, gravity_centre = _posed(robot, z)
    ax.scatter(*robot.anchors.T, marker="^", color="black", label="anchors")
    named: set[str] = set()
    for i, (anchor, end) in enumerate(zip(robot.anchors, attached, strict=True), start=1):
        style = _cable_style(taut, i - 1)
        label = "slack cable" if "linestyle" in style else "cable"
        ax.plot(*np.stack([anchor, end]).T, **style, label="_nolegend_" if label in named else label)
        named.add(label)
        ax.text(*anchor, f" {i}", fontsize="small")
    _platform(ax, attached, z[:3], gravity_centre)
    lower, upper = robot.bounds.lower[:3], np.maximum(robot.bounds.upper[:3], robot.anchors.max(axis=0))
    ax.set_xlim(lower[0], upper[0])
    ax.set_ylim(lower[1], upper[1])
    ax.set_zlim(lower[2], upper[2])
    ax.set_box_aspect(upper - lower)
    _labels(ax, f"{robot.name}: {robot.n_cables} cables, {robot.mass:g} kg")


def draw_platform(ax: Any, robot: Robot, z: np.ndarray, taut: tuple[bool, ...] | None = None) -> None:
    """A close-up of the platform at ``z``: attachments, the first 0.2 m of each cable (styled as
    in :func:`draw_robot`), the centre of gravity, so attachments on several levels show."""
    attached, gravity_centre = _posed(robot, z)
    directions = robot.anchors - attached
    stubs = attached + 0.2 * directions / np.linalg.norm(directions, axis=1, keepdims=True)
    for i, (end, stub) in enumerate(zip(attached, stubs, strict=True), start=1):
        ax.plot(*np.stack([end, stub]).T, **_cable_style(taut, i - 1))
        ax.text(*end, f" {i}", fontsize="small")
    _platform(ax, attached, z[:3], gravity_centre)
    points = np.vstack([attached, stubs, gravity_centre, z[:3]])
    ax.set_box_aspect(np.maximum(np.ptp(points, axis=0), 1e-3))
    _labels(ax, "platform close-up")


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
