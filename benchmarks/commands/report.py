"""``cdpr-bench report DIR``: (re)write DIR/report.md, DIR/report.html and DIR/figures/*.png
from the runs stored in DIR."""

from __future__ import annotations

import argparse

NAME = "report"
HELP = "write the report (markdown, self-contained HTML, PNG figures) of a results folder"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("folder", metavar="DIR", help="a results folder written by 'cdpr-bench run'")


def run(args: argparse.Namespace) -> int:
    from benchmarks.report import build_report

    written = build_report(args.folder)
    print(f"wrote {written['markdown']} and {written['html']}")
    return 0
