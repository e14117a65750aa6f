"""``cdpr-bench report DIR [--with REF_DIR ...] [--out OUT]``: (re)write OUT/report.md,
OUT/report.html and OUT/figures/*.png from the runs stored in DIR, beside those of each REF_DIR of
the same suite (OUT defaults to DIR)."""

from __future__ import annotations

import argparse

NAME = "report"
HELP = "write the report (markdown, self-contained HTML, PNG figures) of a results folder"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("folder", metavar="DIR", help="a results folder written by 'cdpr-bench run'")
    parser.add_argument(
        "--with",
        dest="with_folders",
        action="append",
        default=[],
        metavar="REF_DIR",
        help="a results folder of the same suite and robots whose methods stand beside DIR's in one report "
        "(repeatable; a method in two folders must have the same budgets, and DIR's rows of it are kept)",
    )
    parser.add_argument("--out", default=None, metavar="OUT", help="folder the report is written to (default: DIR)")


def run(args: argparse.Namespace) -> int:
    from benchmarks.report import build_report

    written = build_report(args.folder, args.with_folders, args.out)
    print(f"wrote {written['markdown']} and {written['html']}")
    return 0
