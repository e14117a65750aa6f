"""The results folder: ``runs.csv`` (appended run by run), ``runs.parquet`` and ``meta.json``.

Each finished run is appended to ``runs.csv`` as one complete line and flushed to the operating
system at once, so a killed benchmark loses at most the runs that were in flight (what a killed
process has written survives it; no fsync per row, which cost ~5 ms a run: only a power cut
between the write and the kernel's own flush could lose a row). A row that fails to be written
(full disk) is cut off again, so the rows before it stay intact. Opening a folder for
``--resume`` first cuts a line left half-written by a kill, and drops (with a warning) a last
row that ends in a newline but is damaged, so its run is done again; a ``runs.csv`` of an older
version, whose columns are the first ones of :data:`~benchmarks.records.RECORD_COLUMNS`, first
gets the columns added since, empty in its rows (replaced atomically). ``runs.parquet`` is
written from the CSV when a benchmark ends (and by :func:`load_runs` whenever it is older than
the CSV); it and ``meta.json`` are replaced atomically (:func:`benchmarks.atomic.write_atomic`),
never left half-written.

Every failure to write the folder (full disk, read-only file system, a path below a regular
file, no permission) raises :class:`~benchmarks.atomic.OutputError`, a
:class:`~problem.errors.CdprError`: the command line prints it as one line.
"""

from __future__ import annotations

import csv
import io
import json
import logging
import os
from collections.abc import Iterator
from contextlib import suppress
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from problem.errors import CdprError

from .atomic import OutputError, write_all, write_atomic, writing
from .records import KEY_COLUMNS, RECORD_COLUMNS

RUNS_CSV = "runs.csv"
RUNS_PARQUET = "runs.parquet"
META_JSON = "meta.json"
#: columns of runs.csv that hold text: read back as strings, an empty cell as ""
TEXT_COLUMNS = (
    "case_id", "method", "params", "status", "message", "stability", "equilibrium", "z", "history", "host",
    "robot", "scenario",
)
#: columns holding whole numbers in every row (a row whose key cannot be read is damaged)
_INTEGER_KEYS = ("repeat", "seed")

_log = logging.getLogger(__name__)


class ResultsError(CdprError):
    """A results folder that exists where a new one was asked for, is missing, or is damaged."""


def _format(value: Any) -> Any:
    """CSV text of one cell: empty for None, exact repr for floats, numpy scalars as Python's."""
    if value is None:
        return ""
    if isinstance(value, np.generic):
        value = value.item()
    return repr(value) if isinstance(value, float) else value


def _csv_line(cells: list[Any]) -> bytes:
    buffer = io.StringIO()
    csv.writer(buffer).writerow(cells)
    return buffer.getvalue().encode()


def _make_folder(folder: Path) -> None:
    """Create ``folder`` (and its parents), accepting only a folder that is new or empty."""
    if not str(folder):
        raise ResultsError("the output folder name is empty")
    with writing(folder):
        try:
            folder.parent.mkdir(parents=True, exist_ok=True)
        except (FileExistsError, NotADirectoryError):
            raise OutputError(f"cannot create '{folder}': part of its path is a file, not a folder") from None
        try:
            os.mkdir(folder)
        except FileExistsError:
            if not folder.is_dir():
                raise ResultsError(f"output '{folder}' exists and is not a folder; choose another --out") from None
            if any(folder.iterdir()):
                raise ResultsError(
                    f"output folder '{folder}' already exists; pass --resume to continue it or choose another --out"
                ) from None


def _record_problem(cells: list[str]) -> str | None:
    """Why a parsed runs.csv record is damaged, or None when it is whole."""
    if len(cells) != len(RECORD_COLUMNS):
        return f"{len(cells)} fields instead of {len(RECORD_COLUMNS)}"
    if any("\x00" in cell for cell in cells):
        return "a NUL character"
    row = dict(zip(RECORD_COLUMNS, cells, strict=True))
    if not row["case_id"] or not row["method"]:
        return "an empty case_id or method"
    for column in _INTEGER_KEYS:
        try:
            int(row[column])
        except ValueError:
            return f"{column} {row[column]!r} is not an integer"
    return None


def _records(text: str) -> Iterator[tuple[int, list[str]]]:
    """(offset in characters where it starts, cells) of every record of a CSV text after its header."""
    lines = [line + "\n" for line in text.split("\n")]
    lines[-1] = lines[-1][:-1]
    if not lines[-1]:
        lines.pop()
    starts = np.concatenate([[0], np.cumsum([len(line) for line in lines])]).astype(int)
    reader = csv.reader(lines)
    next(reader, None)
    while True:
        first_line = reader.line_num
        try:
            cells = next(reader)
        except StopIteration:
            return
        except csv.Error:
            cells = []
        yield int(starts[first_line]), cells


class RunStore:
    """Append-only store of run rows in one folder.

    Parameters
    ----------
    folder
        The results folder; use :meth:`create` or :meth:`open` rather than this constructor,
        which checks nothing.
    """

    def __init__(self, folder: str | Path):
        self.folder = Path(folder)
        self.csv_path = self.folder / RUNS_CSV

    @classmethod
    def create(cls, folder: str | Path) -> RunStore:
        """A new store in a new (or empty) folder, claimed exclusively.

        ``runs.csv`` is created with ``O_EXCL``: of two benchmarks started into the same new
        folder at the same moment, exactly one gets it and the other is refused.

        Parameters
        ----------
        folder
            The results folder; created with its parents if missing.

        Returns
        -------
        RunStore
            The store, its ``runs.csv`` holding the header only.

        Raises
        ------
        ResultsError
            The folder exists and is not empty, or is not a folder.
        OutputError
            The folder or ``runs.csv`` cannot be written.
        """
        store = cls(folder)
        _make_folder(store.folder)
        with writing(store.csv_path):
            try:
                fd = os.open(store.csv_path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
            except FileExistsError:
                raise ResultsError(
                    f"output folder '{store.folder}' was just taken by another benchmark; choose another --out"
                ) from None
            try:
                write_all(fd, _csv_line(list(RECORD_COLUMNS)))
            except OSError:
                os.close(fd)
                store.csv_path.unlink(missing_ok=True)
                raise
            os.close(fd)
        return store

    @classmethod
    def open(cls, folder: str | Path) -> RunStore:
        """An existing store, repaired so that every line of ``runs.csv`` is a whole row.

        A last line without its newline (cut by a kill) is removed; a last row that ends in a
        newline but is damaged (wrong field count, NUL bytes, unreadable key) is removed with a
        warning, so its run is done again.

        Parameters
        ----------
        folder
            A folder written by :meth:`create`.

        Returns
        -------
        RunStore
            The store, ready to append to.

        Raises
        ------
        ResultsError
            ``runs.csv`` is missing, has other columns than this version writes, or has a
            damaged row before its last one.
        OutputError
            The repair cannot be written.
        """
        store = cls(folder)
        if not store.csv_path.is_file():
            raise ResultsError(f"cannot resume: '{store.csv_path}' does not exist")
        _widen_older_csv(store.csv_path)
        with writing(store.csv_path), open(store.csv_path, "r+b") as handle:
            data = handle.read()
            keep = data.rfind(b"\n") + 1 if data and not data.endswith(b"\n") else len(data)
            text = data[:keep].decode(errors="surrogateescape")
            header = next(csv.reader([text.split("\n", 1)[0]]), [])
            if tuple(header) != RECORD_COLUMNS:
                raise ResultsError(f"cannot resume: '{store.csv_path}' has different columns than this version writes")
            records = list(_records(text))
            for number, (_, cells) in enumerate(records[:-1], start=1):
                problem = _record_problem(cells)
                if problem:
                    raise ResultsError(f"cannot resume: '{store.csv_path}' row {number} is damaged ({problem})")
            if records and (problem := _record_problem(records[-1][1])):
                _log.warning(
                    "%s: dropped its damaged last row %d (%s); its run will be done again",
                    store.csv_path, len(records), problem,
                )
                keep = len(text[: records[-1][0]].encode(errors="surrogateescape"))
            if keep < len(data):
                handle.truncate(keep)
        return store

    def append(self, row: dict[str, Any]) -> None:
        """Append one finished run as one line, flushed to the operating system at once.

        Parameters
        ----------
        row
            The run's record; keys are :data:`~benchmarks.records.RECORD_COLUMNS` (missing
            ones are written empty).

        Raises
        ------
        OutputError
            The line cannot be written; ``runs.csv`` is cut back to its rows before it.
        """
        line = _csv_line([_format(row.get(column)) for column in RECORD_COLUMNS])
        with writing(self.csv_path):
            fd = os.open(self.csv_path, os.O_WRONLY | os.O_APPEND)
            try:
                size = os.fstat(fd).st_size
                try:
                    write_all(fd, line)
                except OSError:
                    with suppress(OSError):  # not a regular file (/dev/full): nothing to cut back
                        os.ftruncate(fd, size)
                    raise
            finally:
                os.close(fd)

    def completed_keys(self) -> set[tuple[str, str, int]]:
        """The keys of every recorded run, whatever its status.

        Returns
        -------
        set of (str, str, int)
            (case_id, method, repeat) of each row of ``runs.csv``.
        """
        frame = read_csv(self.csv_path)
        return {(str(c), str(m), int(r)) for c, m, r in frame[list(KEY_COLUMNS)].itertuples(index=False)}

    def write_parquet(self) -> Path:
        """Write ``runs.parquet`` from ``runs.csv`` (atomically).

        Returns
        -------
        Path
            The parquet file.
        """
        path = self.folder / RUNS_PARQUET
        buffer = io.BytesIO()
        read_csv(self.csv_path).to_parquet(buffer, index=False)
        return write_atomic(path, buffer.getvalue())


def _older_header(header: list[str]) -> bool:
    """Whether a runs.csv header is that of an older version: the first columns of RECORD_COLUMNS."""
    return 0 < len(header) < len(RECORD_COLUMNS) and tuple(header) == RECORD_COLUMNS[: len(header)]


def _widen_older_csv(path: Path) -> None:
    """Give an older runs.csv the columns added since: the new header, and its whole rows
    (those with the old field count, before the last newline) widened by empty cells; a damaged
    row or a half-written last line is kept as it is, for :meth:`RunStore.open` to judge."""
    data = path.read_bytes()
    text = data.decode(errors="surrogateescape")
    header = next(csv.reader([text.split("\n", 1)[0]]), [])
    if not _older_header(header):
        return
    whole = text[: text.rfind("\n") + 1]
    records = list(_records(whole))
    ends = [start for start, _ in records[1:]] + [len(whole)]
    added = [""] * (len(RECORD_COLUMNS) - len(header))
    lines = [_csv_line(list(RECORD_COLUMNS))]
    for (start, cells), end in zip(records, ends, strict=True):
        keep = whole[start:end].encode(errors="surrogateescape")
        lines.append(_csv_line(cells + added) if len(cells) == len(header) else keep)
    write_atomic(path, b"".join(lines) + text[len(whole):].encode(errors="surrogateescape"))


def _with_all_columns(frame: pd.DataFrame) -> pd.DataFrame:
    """``frame`` with every column of RECORD_COLUMNS: the ones an older runs.csv lacks added empty."""
    missing = [column for column in RECORD_COLUMNS if column not in frame.columns]
    if not missing:
        return frame
    empty = pd.DataFrame({column: np.full(len(frame), np.nan) for column in missing}, index=frame.index)
    return pd.concat([frame, empty], axis=1)


def read_csv(path: Path) -> pd.DataFrame:
    """The rows of a runs.csv with stable dtypes.

    Parameters
    ----------
    path
        A ``runs.csv``.

    Returns
    -------
    pandas.DataFrame
        One row per run; the :data:`TEXT_COLUMNS` as strings (an empty cell as ``""``, a label
        such as ``n/a`` as itself), empty numeric cells as NaN; columns that an older runs.csv
        lacks are added, empty.

    Raises
    ------
    ResultsError
        The file is not a readable runs.csv.
    """
    numeric = [column for column in RECORD_COLUMNS if column not in TEXT_COLUMNS]
    try:
        return _with_all_columns(pd.read_csv(
            path, dtype=dict.fromkeys(TEXT_COLUMNS, str), keep_default_na=False,
            na_values={column: ["", "nan"] for column in numeric},
        ))
    except (ValueError, UnicodeDecodeError, pd.errors.ParserError) as exc:
        raise ResultsError(f"'{path}' is damaged: {str(exc).splitlines()[0]}") from None


def load_runs(folder: str | Path) -> pd.DataFrame:
    """All rows of a results folder (refreshing ``runs.parquet`` if it is older than ``runs.csv``).

    Parameters
    ----------
    folder
        A results folder.

    Returns
    -------
    pandas.DataFrame
        One row per run, columns :data:`~benchmarks.records.RECORD_COLUMNS`; text columns
        read back as strings.

    Raises
    ------
    ResultsError
        ``runs.csv`` is missing or damaged.
    OutputError
        A stale ``runs.parquet`` cannot be rewritten.
    """
    folder = Path(folder)
    csv_path, parquet_path = folder / RUNS_CSV, folder / RUNS_PARQUET
    if not csv_path.is_file():
        raise ResultsError(f"'{folder}' is not a results folder: {RUNS_CSV} is missing")
    if not parquet_path.is_file() or parquet_path.stat().st_mtime < csv_path.stat().st_mtime:
        RunStore(folder).write_parquet()
    return _with_all_columns(pd.read_parquet(parquet_path))


def write_meta(folder: str | Path, meta: dict[str, Any]) -> None:
    """Write ``meta.json`` of a results folder atomically.

    Parameters
    ----------
    folder
        The results folder.
    meta
        JSON-serialisable description of the benchmark (values that are not are written as
        their ``str``).

    Raises
    ------
    OutputError
        The file cannot be written; the previous ``meta.json`` (if any) is unchanged.
    """
    write_atomic(Path(folder) / META_JSON, json.dumps(meta, indent=2, sort_keys=False, default=str) + "\n")


def read_meta(folder: str | Path) -> dict[str, Any]:
    """The ``meta.json`` of a results folder.

    Parameters
    ----------
    folder
        The results folder.

    Returns
    -------
    dict
        Its contents.

    Raises
    ------
    ResultsError
        ``meta.json`` is missing or not valid JSON.
    """
    path = Path(folder) / META_JSON
    if not path.is_file():
        raise ResultsError(f"'{folder}' is not a results folder: {META_JSON} is missing")
    try:
        return json.loads(path.read_text())
    except (ValueError, UnicodeDecodeError) as exc:
        raise ResultsError(f"'{path}' is damaged: {exc}") from None
