"""The benchmark report, one module per table or plot (FitBenchmarking-style).

``build_report(folder)`` reads a results folder (runs + meta.json) and writes report.md,
report.html (self-contained) and figures/*.png. Each section module has
``build(runs, meta) -> Section | None`` (None: nothing to show); SECTIONS is their order (a new
section is one module and one line there). A folder where no run left an answer still gets
its report: each figure says why it is empty.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from pathlib import Path

from benchmarks.formats.storage import load_runs, read_meta
from benchmarks.report.base import missing_answers
from benchmarks.report.merge import merge_folders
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
    origins,
    paper,
    profile,
    robots,
    scaling_figure,
    sensitivity,
    sensors,
    setup_times,
    slack,
    statuses,
    summary,
    targets,
    tracking,
    tracking_sensors,
)

SECTIONS = (
    summary,
    jobs,
    origins,
    statuses,
    failures,
    by_robot,
    by_scenario,
    paper,
    memetic,
    slack,
    sensitivity,
    sensors,
    tracking,
    tracking_sensors,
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


def build_report(
    folder: str | Path, with_folders: Sequence[str | Path] = (), out: str | Path | None = None
) -> dict[str, Path]:
    """Write the report of the results in ``folder``, beside those of ``with_folders``.

    Parameters
    ----------
    folder
        A results folder (runs.csv and meta.json).
    with_folders
        Results folders of the same suite whose runs stand beside ``folder``'s in one report
        (:func:`benchmarks.report.merge.merge_folders` says what must match).
    out
        Where the report is written (default ``folder``).

    Returns
    -------
    dict of str to Path
        The written files: ``markdown``, ``html`` and ``figure:<name>`` for each figure.
    """
    folder = Path(folder)
    if with_folders:
        runs, meta = merge_folders([folder, *with_folders])
    else:
        runs, meta = load_runs(folder), read_meta(folder)
    title = f"cdpr-bench report: suite {meta.get('suite', {}).get('name', '?')}"
    if with_folders:
        title += f" ({len(meta['origins'])} folders)"
    sections = [section for section in (module.build(runs, meta) for module in SECTIONS) if section is not None]
    why = missing_answers(runs)
    if why:
        sections = [dataclasses.replace(s, text=f"{why} {s.text}") if s.figure is not None else s for s in sections]
    return write_report(Path(out) if out is not None else folder, title, sections)
