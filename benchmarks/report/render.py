"""Writing the sections out: DIR/report.md (figures linked), a self-contained DIR/report.html
(figures embedded as base64 PNG) and DIR/figures/<name>.png, each file replaced atomically (a
reader never sees half a report) and any write error one :class:`~benchmarks.formats.atomic.OutputError`."""

from __future__ import annotations

import base64
import html
import io
from pathlib import Path

import matplotlib.pyplot as plt
import pandas as pd

from benchmarks.formats.atomic import write_atomic, writing
from benchmarks.report.base import Section

STYLE = """
body { font-family: system-ui, sans-serif; max-width: 1200px; margin: 2em auto; padding: 0 1em; color: #222; }
table { border-collapse: collapse; margin: 1em 0; font-size: 0.85em; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.6em; text-align: left; }
th { background: #f0f0f0; }
img { max-width: 100%; }
code { background: #f4f4f4; padding: 0 0.2em; }
"""


def markdown_table(table: pd.DataFrame) -> str:
    """A pipe table (cells' "|" escaped)."""

    def cell(value: object) -> str:
        return str(value).replace("|", "\\|").replace("\n", " ")

    lines = ["| " + " | ".join(map(cell, table.columns)) + " |", "|" + "---|" * len(table.columns)]
    lines += ["| " + " | ".join(map(cell, row)) + " |" for row in table.itertuples(index=False)]
    return "\n".join(lines)


def _png(section: Section) -> bytes:
    buffer = io.BytesIO()
    section.figure.savefig(buffer, format="png", dpi=110, bbox_inches="tight")
    plt.close(section.figure)
    return buffer.getvalue()


def _inline_code(text: str) -> str:
    """HTML of a paragraph whose only markup is `code`."""
    parts = html.escape(text).split("`")
    return "".join(f"<code>{p}</code>" if i % 2 else p for i, p in enumerate(parts))


def write_report(folder: Path, title: str, sections: list[Section]) -> dict[str, Path]:
    """Write report.md, report.html and the figures; returns their paths by kind."""
    figures = folder / "figures"
    with writing(figures):
        figures.mkdir(parents=True, exist_ok=True)
    md, body = [f"# {title}", ""], [f"<h1>{html.escape(title)}</h1>"]
    written: dict[str, Path] = {}
    for section in sections:
        md += [f"## {section.title}", "", section.text, ""]
        body += [f"<h2>{html.escape(section.title)}</h2>", f"<p>{_inline_code(section.text)}</p>"]
        if section.table is not None:
            md += [markdown_table(section.table), ""]
            body.append(section.table.to_html(index=False, border=0, na_rep="-"))
        if section.figure is not None:
            png = _png(section)
            path = figures / f"{section.name}.png"
            write_atomic(path, png)
            written[f"figure:{section.name}"] = path
            md += [f"![{section.title}](figures/{path.name})", ""]
            body.append(
                f'<img alt="{html.escape(section.title)}" src="data:image/png;base64,{base64.b64encode(png).decode()}">'
            )
    written["markdown"] = folder / "report.md"
    write_atomic(written["markdown"], "\n".join(md) + "\n")
    written["html"] = folder / "report.html"
    page = (
        f'<!DOCTYPE html>\n<html><head><meta charset="utf-8"><title>{html.escape(title)}</title>'
        f"<style>{STYLE}</style></head>\n<body>\n"
    )
    write_atomic(written["html"], page + "\n".join(body) + "\n</body></html>\n")
    return written
