"""The results folder: ``runs.csv`` (appended run by run), ``runs.parquet`` and ``meta.json``.

Each finished run is appended to ``runs.csv`` as one complete line and flushed to the operating
system at once, so a killed benchmark loses at most the runs that were in flight (what a killed
process has written survives it; no fsync per row, which cost ~5 ms a run: only a power cut
between the write and the kernel's own flush could lose a row). Opening a folder for ``--resume``
first cuts a line left half-written by a kill. ``runs.parquet`` is written from the CSV when a
benchmark ends (and by :func:`load_runs` whenever it is older than the CSV).
"""

from __future__ import annotations

import csv
import io
import json
import os
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from problem.errors import CdprError

from .records import KEY_COLUMNS, RECORD_COLUMNS

RUNS_CSV = "runs.csv"
RUNS_PARQUET = "runs.parquet"
META_JSON = "meta.json"


class ResultsError(CdprError):
    """A results folder that exists where a new one was asked for, is missing, or is damaged."""


def _format(value: Any) -> Any:
    """CSV text of one cell: empty for None, exact repr for floats, numpy scalars as Python's."""
    if value is None:
        return ""
    if isinstance(value, np.generic):
        value = value.item()
    return repr(value) if isinstance(value, float) else value


class RunStore:
    """Append-only store of run rows in one folder."""

    def __init__(self, folder: str | Path):
        self.folder = Path(folder)
        self.csv_path = self.folder / RUNS_CSV

    @classmethod
    def create(cls, folder: str | Path) -> RunStore:
        """A new store; refuses a folder that already exists and is not empty."""
        store = cls(folder)
        if store.folder.exists() and any(store.folder.iterdir()):
            raise ResultsError(f"output folder '{store.folder}' already exists; pass --resume to continue it or choose another --out")
        store.folder.mkdir(parents=True, exist_ok=True)
        with open(store.csv_path, "w", newline="") as handle:
            csv.writer(handle).writerow(RECORD_COLUMNS)
        return store

    @classmethod
    def open(cls, folder: str | Path) -> RunStore:
        """An existing store, with any half-written last line removed."""
        store = cls(folder)
        if not store.csv_path.is_file():
            raise ResultsError(f"cannot resume: '{store.csv_path}' does not exist")
        with open(store.csv_path, "r+b") as handle:
            data = handle.read()
            if data and not data.endswith(b"\n"):
                handle.truncate(data.rfind(b"\n") + 1)
        header = store.csv_path.read_text().split("\n", 1)[0]
        if tuple(next(csv.reader([header]), [])) != RECORD_COLUMNS:
            raise ResultsError(f"cannot resume: '{store.csv_path}' has different columns than this version writes")
        return store

    def append(self, row: dict[str, Any]) -> None:
        """Append one finished run (flushed, so a kill of this process cannot lose it)."""
        buffer = io.StringIO()
        csv.writer(buffer).writerow([_format(row.get(column)) for column in RECORD_COLUMNS])
        with open(self.csv_path, "a", newline="") as handle:
            handle.write(buffer.getvalue())

    def completed_keys(self) -> set[tuple[str, str, int]]:
        """(case_id, method, repeat) of every recorded run, whatever its status."""
        frame = read_csv(self.csv_path)
        return {(str(c), str(m), int(r)) for c, m, r in frame[list(KEY_COLUMNS)].itertuples(index=False)}

    def write_parquet(self) -> Path:
        path = self.folder / RUNS_PARQUET
        read_csv(self.csv_path).to_parquet(path, index=False)
        return path


def read_csv(path: Path) -> pd.DataFrame:
    """The rows of a runs.csv with stable dtypes (ids and text as strings)."""
    text_columns = {"case_id": str, "method": str, "params": str, "status": str, "message": str,
                    "stability": str, "equilibrium": str, "z": str, "history": str, "host": str}
    return pd.read_csv(path, dtype=text_columns, keep_default_na=False, na_values=["", "nan"])


def load_runs(folder: str | Path) -> pd.DataFrame:
    """All rows of a results folder as a DataFrame (refreshing runs.parquet if it is stale)."""
    folder = Path(folder)
    csv_path, parquet_path = folder / RUNS_CSV, folder / RUNS_PARQUET
    if not csv_path.is_file():
        raise ResultsError(f"'{folder}' is not a results folder: {RUNS_CSV} is missing")
    if not parquet_path.is_file() or parquet_path.stat().st_mtime < csv_path.stat().st_mtime:
        RunStore(folder).write_parquet()
    return pd.read_parquet(parquet_path)


def write_meta(folder: str | Path, meta: dict[str, Any]) -> None:
    path = Path(folder) / META_JSON
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(meta, indent=2, sort_keys=False, default=str) + "\n")
    os.replace(tmp, path)


def read_meta(folder: str | Path) -> dict[str, Any]:
    path = Path(folder) / META_JSON
    if not path.is_file():
        raise ResultsError(f"'{folder}' is not a results folder: {META_JSON} is missing")
    return json.loads(path.read_text())
