"""Drawing a robot in 3D: anchors, cables (taut or slack) and the platform at a pose, for the robots
section and the pictures of the ambiguous cases."""

from __future__ import annotations

from typing import Any

import numpy as np

from problem import model
from problem.robot import Robot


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
