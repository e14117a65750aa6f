"""The benchmark report, one module per table or plot (FitBenchmarking-style).

``build_report(folder)`` reads a results folder (runs + meta.json) and writes report.md,
report.html (self-contained) and figures/*.png. Each section module has
``build(runs, meta) -> Section | None`` (None: nothing to show); SECTIONS is their order (a new
section is one module and one line there). A folder where no run left an answer still gets
its report: each figure says why it is empty.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from benchmarks.formats.storage import load_runs, read_meta
from benchmarks.report.base import missing_answers
from benchmarks.report.render import write_report
from benchmarks.report.sections import (
    ambiguous,
    boxplots,
    by_robot,
    by_scenario,
    cases,
    convergence,
    ecdf,
    environment,
    equilibria,
    evaluations,
    external_times,
    failures,
    iterations,
    jobs,
    memetic,
    paper,
    profile,
    robots,
    scaling_figure,
    sensitivity,
    setup_times,
    slack,
    statuses,
    summary,
    targets,
    tracking,
)

SECTIONS = (
    summary,
    jobs,
    statuses,
    failures,
    by_robot,
    by_scenario,
    paper,
    memetic,
    slack,
    sensitivity,
    tracking,
    equilibria,
    ambiguous,
    profile,
    ecdf,
    targets,
    external_times,
    convergence,
    evaluations,
    boxplots,
    cases,
    scaling_figure,
    robots,
    iterations,
    setup_times,
    environment,
)


def build_report(folder: str | Path) -> dict[str, Path]:
    """Write the report of the results in ``folder``.

    Parameters
    ----------
    folder
        A results folder (runs.csv and meta.json).

    Returns
    -------
    dict of str to Path
        The written files: ``markdown``, ``html`` and ``figure:<name>`` for each figure.
    """
    folder = Path(folder)
    runs, meta = load_runs(folder), read_meta(folder)
    title = f"cdpr-bench report: suite {meta.get('suite', {}).get('name', '?')}"
    sections = [section for section in (module.build(runs, meta) for module in SECTIONS) if section is not None]
    why = missing_answers(runs)
    if why:
        sections = [dataclasses.replace(s, text=f"{why} {s.text}") if s.figure is not None else s for s in sections]
    return write_report(folder, title, sections)
