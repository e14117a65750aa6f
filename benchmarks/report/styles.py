"""Line styles that keep every method's curve visible where curves coincide (two methods that
never succeed both lie on 0 of a profile): colour, dash pattern and marker all differ."""

from __future__ import annotations

from typing import Any

import matplotlib.pyplot as plt

DASHES = ("-", "--", "-.", ":")
MARKERS = ("o", "s", "^", "v", "D", "x", "+", "*")


def method_styles(methods: list[str]) -> dict[str, dict[str, Any]]:
    """Matplotlib keyword arguments per method: its own colour, dash pattern and marker
    (markers spaced so they do not hide the line)."""
    colours = plt.get_cmap("tab20").colors  # 20 colours: a dozen methods without a repeat
    return {
        method: dict(
            color=colours[i % len(colours)],
            linestyle=DASHES[i % len(DASHES)],
            marker=MARKERS[i % len(MARKERS)],
            markevery=(0.02 * (i % 5), 0.1),
            markersize=5,
            fillstyle="none",
        )
        for i, method in enumerate(methods)
    }
