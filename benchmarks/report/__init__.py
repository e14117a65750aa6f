"""The benchmark report, one module per table or plot (FitBenchmarking-style).

``build_report(folder)`` reads a results folder (runs + meta.json) and writes report.md,
report.html (self-contained) and figures/*.png. Each section module has
``build(runs, meta) -> Section | None`` (None: nothing to show); SECTIONS is their order.
"""

from __future__ import annotations

from pathlib import Path

from ..storage import load_runs, read_meta
from . import boxplots, cases, convergence, ecdf, environment, equilibria, memetic, paper, profile, scaling, slack, summary
from .render import write_report

SECTIONS = (summary, paper, memetic, slack, equilibria, profile, ecdf, convergence, boxplots, cases, scaling, environment)


def build_report(folder: str | Path) -> dict[str, Path]:
    """Write the report of the results in ``folder``; returns the written paths."""
    folder = Path(folder)
    runs, meta = load_runs(folder), read_meta(folder)
    title = f"cdpr-bench report: suite {meta.get('suite', {}).get('name', '?')}"
    sections = [module.build(runs, meta) for module in SECTIONS]
    return write_report(folder, title, [section for section in sections if section is not None])
