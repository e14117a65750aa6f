"""The results folder: ``runs.csv`` (appended run by run), ``runs.parquet`` and ``meta.json``.

Each finished run is appended to ``runs.csv`` as one complete line and flushed to the operating
system at once, so a killed benchmark loses at most the runs that were in flight (what a killed
process has written survives it; no fsync per row, which cost ~5 ms a run: only a power cut
between the write and the kernel's own flush could lose a row). A row that fails to be written
(full disk) is cut off again, so the rows before it stay intact. Opening a folder for
``--resume`` first cuts a line left half-written by a kill, and drops (with a warning) a last
row that ends in a newline but is damaged, so its run is done again; a damaged row before the
last is refused, naming it. A row is damaged when the report could not read it: a wrong field
count, a NUL or a byte that is not UTF-8, an unreadable key, a number or truth-value cell that
is not one, a params, z or history cell that is not the JSON it must be; every reader of the
folder checks that, so ``cdpr-bench report`` refuses such a row in one line too. A resume then
moves the rows its plan does not hold (:meth:`RunStore.keep_planned`: a duplicate, a run of
another case, method or repeat, an unknown status) to ``runs.dropped.csv``, where the damaged
last row and a half-written line go too: nothing is removed silently. A ``runs.csv`` of an
older version, whose columns are the first ones of :data:`~benchmarks.formats.columns.RECORD_COLUMNS`,
first gets the columns added since, empty in its rows (replaced atomically).

Every value a row can hold is written as a cell its reader accepts (:func:`_format`): integers
of any size (read back as floats beyond int64, which parquet cannot hold), text with NUL
characters or lone surrogates, cells far longer than csv's default field limit.

``runs.parquet`` is written from the CSV when a benchmark ends (and by :func:`load_runs`
whenever it is older than the CSV); it and ``meta.json`` are replaced atomically
(:func:`benchmarks.formats.atomic.write_atomic`), never left half-written.

Every failure to write the folder (full disk, read-only file system, a path below a regular
file, no permission) raises :class:`~benchmarks.formats.atomic.OutputError`, a
:class:`~problem.errors.CdprError`: the command line prints it as one line.
"""

from __future__ import annotations

import csv
import io
import itertools
import json
import logging
import math
import os
import re
from collections import Counter
from collections.abc import Collection, Iterator
from contextlib import contextmanager, suppress
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from benchmarks.formats.atomic import OutputError, write_all, write_atomic, writing
from benchmarks.formats.columns import KEY_COLUMNS, RECORD_COLUMNS
from methods.core.status import RUN_STATUSES
from problem.errors import CdprError
from problem.keys import did_you_mean

RUNS_CSV = "runs.csv"
RUNS_PARQUET = "runs.parquet"
META_JSON = "meta.json"
#: where a resume puts the rows its plan does not hold (duplicates, unknown runs or statuses)
DROPPED_CSV = "runs.dropped.csv"
#: columns of runs.csv that hold text: read back as strings, an empty cell as ""
TEXT_COLUMNS = (
    "case_id", "method", "params", "status", "message", "stability", "equilibrium", "z", "history", "host",
    "robot", "scenario", "sensors",
)
NUMERIC_COLUMNS = tuple(column for column in RECORD_COLUMNS if column not in TEXT_COLUMNS)
#: numeric columns holding a truth value, written as Python writes a bool
BOOL_COLUMNS = ("converged", "success", "feasible", "stable")
#: columns holding JSON, and the type of a non-empty cell's value (what the report parses)
JSON_COLUMNS = {"params": dict, "z": list, "history": list}
#: columns holding whole numbers in every row (a row whose key cannot be read is damaged)
_INTEGER_KEYS = ("repeat", "seed")

#: a character that stands for a byte of runs.csv that is not UTF-8 (decoded with surrogateescape)
_NOT_UTF8 = re.compile("[\udc80-\udcff]")
#: the characters that end a line (str.splitlines)
_LINE_BREAKS = re.compile("[\n\r\x0b\x0c\x1c-\x1e\x85\u2028\u2029]")
#: the largest field size csv accepts (a C long; 32 bits on some platforms)
_C_LONG_MAX = 2**31 - 1

_log = logging.getLogger(__name__)


class ResultsError(CdprError):
    """A results folder that exists where a new one was asked for, is missing, or is damaged.

    Its message is one line whatever it quotes from the folder: a line break in a name read
    from a damaged meta.json or runs.csv is written as its escape (``\\n``).
    """

    def __init__(self, message: str):
        super().__init__(_LINE_BREAKS.sub(lambda found: found.group().encode("unicode_escape").decode(), message))


def _format(value: Any, numeric: bool) -> Any:
    """CSV text of one cell, one that :func:`_record_problem` accepts whatever the row holds.

    Empty for None; floats as their exact repr; numpy scalars as Python's; integers of any size
    as written (:func:`read_csv` reads one beyond int64 as a float). A numeric column's other
    value is written as its float when it has one, else empty (a missing number), never as text
    that would damage the row. A text cell's NUL characters are written as ``\\x00``.
    """
    if value is None:
        return ""
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float):
        return repr(value)
    if not numeric:
        return str(value).replace("\x00", "\\x00")
    if isinstance(value, int):
        return value
    try:
        return repr(float(value))
    except (TypeError, ValueError, OverflowError):
        return ""


def _csv_line(cells: list[Any]) -> bytes:
    """One CSV line, as UTF-8 (a lone surrogate of badly decoded text written as its escape)."""
    buffer = io.StringIO()
    csv.writer(buffer).writerow(cells)
    return buffer.getvalue().encode(errors="backslashreplace")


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


def _number_problem(column: str, cell: str) -> str | None:
    """Why a numeric cell is not one :func:`read_csv` reads as a number (or a truth value), or None."""
    if not cell:
        return None
    if column in BOOL_COLUMNS:
        return None if cell in ("True", "False") else f"{column} {cell[:40]!r} is not True or False"
    try:
        float(cell)
    except ValueError:
        return f"{column} {cell[:40]!r} is not a number"
    return None if "_" not in cell and cell.strip() == cell else f"{column} {cell[:40]!r} is not a number"


def _json_problem(column: str, cell: str) -> str | None:
    """Why a JSON cell (params, z, history) is not the JSON the report reads, or None."""
    if not cell:
        return None
    try:
        value = json.loads(cell)
    except (ValueError, RecursionError):
        return f"{column} is not valid JSON"
    kind = JSON_COLUMNS[column]
    if not isinstance(value, kind):
        return f"{column} is not a JSON {'object' if kind is dict else 'list'}"
    if column == "params":
        return None
    try:  # as the report reads them: z as numbers, history as (k, 3) [iteration, nfev, delta]
        numbers = np.asarray(value, dtype=float)
    except (ValueError, TypeError, OverflowError):
        numbers = None
    if column == "z" and (numbers is None or numbers.ndim != 1):
        return "z is not a list of numbers"
    if column == "history" and (numbers is None or numbers.ndim != 2 or numbers.shape[1:] != (3,)) and value:
        return "history is not a list of [iteration, nfev, delta] points"
    return None


def _record_problem(cells: list[str], columns: tuple[str, ...] = RECORD_COLUMNS, characters: bool = True) -> str | None:
    """Why a parsed runs.csv record under the header ``columns`` is damaged, or None when it is
    whole: its field count, its characters (unless ``characters`` is false: the text holds
    neither NUL nor a byte that is not UTF-8), its key, every numeric cell and every JSON cell
    are checked, so that what :func:`read_csv` returns is what the report can read."""
    if len(cells) != len(columns):
        return f"{len(cells)} fields instead of {len(columns)}"
    row = dict(zip(columns, cells, strict=True))
    if characters and any("\x00" in cell for cell in cells):
        return "a NUL character"
    for column, cell in row.items() if characters else ():
        if _NOT_UTF8.search(cell):
            return f"{column} holds bytes that are not UTF-8"
    if not row["case_id"] or not row["method"]:
        return "an empty case_id or method"
    for column in _INTEGER_KEYS:
        try:
            int(row[column])
        except ValueError:
            return f"{column} {row[column][:40]!r} is not an integer"
    numbers = (_number_problem(column, row[column]) for column in NUMERIC_COLUMNS if column in row)
    texts = (_json_problem(column, row[column]) for column in JSON_COLUMNS if column in row)
    problems = itertools.chain(numbers, texts)
    return next((problem for problem in problems if problem), None)


def _records(text: str) -> Iterator[tuple[int, list[str], str | None]]:
    """(offset in characters where it starts, cells, csv's error or None) of every record of a
    CSV text after its header; a record csv cannot parse has no cells."""
    lines = [line + "\n" for line in text.split("\n")]
    lines[-1] = lines[-1][:-1]
    if not lines[-1]:
        lines.pop()
    starts = np.concatenate([[0], np.cumsum([len(line) for line in lines])]).astype(int)
    with _fields_up_to(len(text)):
        reader = csv.reader(lines)
        next(reader, None)
        while True:
            first_line = reader.line_num
            try:
                cells, error = next(reader), None
            except StopIteration:
                return
            except csv.Error as exc:
                cells, error = [], str(exc)
            yield int(starts[first_line]), cells, error


@contextmanager
def _fields_up_to(size: int) -> Iterator[None]:
    """Let csv read a field as long as ``size`` characters (a text of that length holds no longer
    one), above its default limit of 131,072; the previous limit is restored after."""
    previous = csv.field_size_limit()
    csv.field_size_limit(max(previous, min(size + 1, _C_LONG_MAX)))
    try:
        yield
    finally:
        csv.field_size_limit(previous)


def _header(text: str) -> list[str] | None:
    """The cells of a CSV text's first line, or None when csv cannot read it (a bare CR in it)."""
    try:
        return next(csv.reader([text.split("\n", 1)[0]]), [])
    except csv.Error:
        return None


def _known_columns(path: Path, header: list[str]) -> bool:
    """Whether a runs.csv header names each of its columns once, all known, the key among them;
    an unknown column is refused, naming the nearest known one."""
    for column in header:
        if column not in RECORD_COLUMNS:
            raise ResultsError(f"'{path}' has an unknown column '{column}'{did_you_mean(column, RECORD_COLUMNS)}")
    return len(set(header)) == len(header) and set(KEY_COLUMNS) <= set(header)


@dataclass(frozen=True)
class _Rows:
    """The whole rows of a runs.csv: the bytes they end at, and (offset, cells) of each."""

    keep: int
    records: list[tuple[int, list[str]]]


def _whole_rows(path: Path, data: bytes, *, resuming: bool, older: bool = False) -> _Rows:
    """The rows of a runs.csv that are whole, checked: a last line without its newline (cut by
    a kill) is left out, and so, with a warning, is a damaged last row (a resume does its run again).

    Parameters
    ----------
    path
        The file, as the messages name it.
    data
        Its contents.
    resuming
        Whether a resume reads the file (its messages then begin with ``cannot resume:``).
    older
        Accept the header of an older version too (some of RECORD_COLUMNS, each once), its
        rows checked against it.

    Returns
    -------
    _Rows
        The whole rows.

    Raises
    ------
    ResultsError
        The header is not this version's (nor, with ``older``, an older one's), or a row before
        the last is damaged.
    """
    refusal = "cannot resume: " if resuming else ""
    keep = data.rfind(b"\n") + 1 if data and not data.endswith(b"\n") else len(data)
    text = data[:keep].decode(errors="surrogateescape")
    header = _header(text)
    if header is None:
        raise ResultsError(f"{refusal}'{path}' has a damaged header line (csv cannot read it)")
    if tuple(header) != RECORD_COLUMNS and not (older and _known_columns(path, header)):
        raise ResultsError(f"{refusal}'{path}' has different columns than this version writes")
    columns, characters = tuple(header), "\x00" in text or _NOT_UTF8.search(text) is not None
    records = [
        (start, cells, error or _record_problem(cells, columns, characters)) for start, cells, error in _records(text)
    ]
    for number, (_, _, problem) in enumerate(records[:-1], start=1):
        if problem:
            raise ResultsError(f"{refusal}'{path}' row {number} is damaged ({problem})")
    if records and records[-1][2]:
        _log.warning(
            "%s: %s its damaged last row %d (%s); %s", path, "dropped" if resuming else "left out", len(records),
            records[-1][2], "its run will be done again" if resuming else "a resume does its run again",
        )
        keep = len(text[: records.pop()[0]].encode(errors="surrogateescape"))
    return _Rows(keep, [(start, cells) for start, cells, _ in records])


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
        newline but is damaged (see the module docstring) is removed with a warning, so its run
        is done again. Both are kept in ``runs.dropped.csv``.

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
        with writing(store.csv_path):
            data = store.csv_path.read_bytes()
        widened = _widened(data)
        keep = _whole_rows(store.csv_path, widened, resuming=True).keep  # refused: nothing written
        if keep < len(widened):
            _set_aside(store.folder, widened[keep:])
        if widened[:keep] != data:
            write_atomic(store.csv_path, widened[:keep])
        return store

    def keep_planned(self, planned: Collection[tuple[str, str, int]]) -> None:
        """Move the rows a resumed plan does not hold to ``runs.dropped.csv``, saying so in one line.

        A row is kept when its key is planned, it is the first row of that key and its status
        is one a run ends with (:data:`~methods.core.status.RUN_STATUSES`); any other row (a
        duplicate, a run of another case, method or repeat, a status such as a hand-edited
        one) is appended to ``runs.dropped.csv``, so nothing is lost, and its run (if planned)
        is done again.

        Parameters
        ----------
        planned
            The keys (case_id, method, repeat) of every run of the resumed plan.

        Raises
        ------
        OutputError
            ``runs.csv`` or ``runs.dropped.csv`` cannot be written.
        """
        data = self.csv_path.read_bytes()
        rows = _whole_rows(self.csv_path, data, resuming=True)
        text = data[: rows.keep].decode(errors="surrogateescape")
        first = rows.records[0][0] if rows.records else len(text)
        kept, dropped, reasons, seen = [text[:first]], [], Counter(), set()
        for start, end, cells in _spans(rows.records, len(text)):
            row = dict(zip(RECORD_COLUMNS, cells, strict=True))
            reason = _unplanned(row, planned, seen)
            (dropped if reason else kept).append(text[start:end])
            if reason:
                reasons[reason] += 1
        if not dropped:
            return
        _set_aside(self.folder, "".join(dropped).encode(errors="surrogateescape"))
        write_atomic(self.csv_path, "".join(kept).encode(errors="surrogateescape"))
        _log.warning(
            "%s: moved %d row(s) that the plan does not hold to %s (%s); planned runs among them will be done again",
            self.csv_path, len(dropped), DROPPED_CSV, "; ".join(f"{n} {why}" for why, n in reasons.items()),
        )

    def append(self, row: dict[str, Any]) -> None:
        """Append one finished run as one line, flushed to the operating system at once.

        Parameters
        ----------
        row
            The run's record; keys are :data:`~benchmarks.formats.columns.RECORD_COLUMNS` (missing
            ones are written empty).

        Raises
        ------
        OutputError
            The line cannot be written; ``runs.csv`` is cut back to its rows before it.
        """
        line = _csv_line([_format(row.get(column), column in NUMERIC_COLUMNS) for column in RECORD_COLUMNS])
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


def _unplanned(row: dict[str, str], planned: Collection[tuple[str, str, int]], seen: set) -> str | None:
    """Why a whole row does not belong to the resumed plan (None when it does; ``seen`` collects
    the keys of the rows kept so far, so a later row of the same key is a duplicate)."""
    key = (row["case_id"], row["method"], int(row["repeat"]))
    if row["status"] not in RUN_STATUSES:
        return f"with status {row['status'][:40]!r}, which no run ends with"
    if key in seen:
        return "repeating an earlier row's run"
    if key not in planned:
        return "of runs that are not planned"
    seen.add(key)
    return None


def _set_aside(folder: Path, lines: bytes) -> None:
    """Append lines removed from a folder's runs.csv to its runs.dropped.csv (made with the header)."""
    path = folder / DROPPED_CSV
    with writing(path):
        before = path.read_bytes() if path.is_file() else _csv_line(list(RECORD_COLUMNS))
    ending = b"" if lines.endswith(b"\n") else b"\n"
    write_atomic(path, before + lines + ending)


def _spans(records: list[tuple[int, list[str]]], end: int) -> list[tuple[int, int, list[str]]]:
    """(start, end, cells) of each record of a text: each ends where the next starts, the last at ``end``."""
    ends = [start for start, _ in records[1:]] + [end] if records else []
    return [(start, stop, cells) for (start, cells), stop in zip(records, ends, strict=True)]


def _older_header(header: list[str]) -> bool:
    """Whether a runs.csv header is that of an older version: the first columns of RECORD_COLUMNS."""
    return 0 < len(header) < len(RECORD_COLUMNS) and tuple(header) == RECORD_COLUMNS[: len(header)]


def _widened(data: bytes) -> bytes:
    """An older runs.csv with the columns added since: the new header, and its whole rows (those
    with the old field count, before the last newline) widened by empty cells; a damaged row or
    a half-written last line is kept as it is, for :meth:`RunStore.open` to judge. Another
    runs.csv is returned as it is."""
    text = data.decode(errors="surrogateescape")
    header = _header(text)
    if header is None or not _older_header(header):
        return data
    whole = text[: text.rfind("\n") + 1]
    records = [(start, cells) for start, cells, _ in _records(whole)]
    added = [""] * (len(RECORD_COLUMNS) - len(header))
    lines = [_csv_line(list(RECORD_COLUMNS))]
    for start, end, cells in _spans(records, len(whole)):
        keep = whole[start:end].encode(errors="surrogateescape")
        lines.append(_csv_line(cells + added) if len(cells) == len(header) else keep)
    return b"".join(lines) + text[len(whole):].encode(errors="surrogateescape")


def _with_all_columns(frame: pd.DataFrame) -> pd.DataFrame:
    """``frame`` with every column of RECORD_COLUMNS: the ones an older runs.csv lacks added empty
    (a text column as "", as an empty text cell reads)."""
    missing = [column for column in RECORD_COLUMNS if column not in frame.columns]
    if not missing:
        return frame
    empty = pd.DataFrame({column: [""] * len(frame) if column in TEXT_COLUMNS else np.full(len(frame), np.nan)
                          for column in missing}, index=frame.index)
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
        The file is not a readable runs.csv, or a row before its last is damaged (a damaged
        last row, as a kill leaves, is left out with a warning).
    """
    with writing(path):
        data = path.read_bytes()
    rows = _whole_rows(path, data, resuming=False, older=True)
    try:
        frame = pd.read_csv(
            io.BytesIO(data[: rows.keep]), dtype=dict.fromkeys(TEXT_COLUMNS, str), keep_default_na=False,
            na_values={column: ["", "nan"] for column in NUMERIC_COLUMNS},
        )
    except (ValueError, UnicodeDecodeError, pd.errors.ParserError) as exc:
        raise ResultsError(f"'{path}' is damaged: {str(exc).splitlines()[0]}") from None
    return _with_all_columns(_numbers_as_floats(frame))


def _numbers_as_floats(frame: pd.DataFrame) -> pd.DataFrame:
    """``frame`` with each numeric column that pandas left as Python objects (an integer beyond
    int64, such as a counter of 10**300, which parquet cannot store) turned into floats; an
    integer beyond the floats becomes infinite. Columns of truth values are left alone."""
    for column in NUMERIC_COLUMNS:
        if column in frame.columns and column not in BOOL_COLUMNS and frame[column].dtype == object:
            frame[column] = [_as_float(value) for value in frame[column]]
    return frame


def _as_float(value: Any) -> float:
    try:
        return float(value)
    except OverflowError:
        return math.inf if value > 0 else -math.inf


def load_runs(folder: str | Path) -> pd.DataFrame:
    """All rows of a results folder (refreshing ``runs.parquet`` if it is older than ``runs.csv``).

    Parameters
    ----------
    folder
        A results folder.

    Returns
    -------
    pandas.DataFrame
        One row per run, columns :data:`~benchmarks.formats.columns.RECORD_COLUMNS`; text columns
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
        ``meta.json`` is missing, not valid JSON, nested too deeply, or not a JSON object.
    """
    path = Path(folder) / META_JSON
    if not path.is_file():
        raise ResultsError(f"'{folder}' is not a results folder: {META_JSON} is missing")
    try:
        meta = json.loads(path.read_text())
    except (ValueError, UnicodeDecodeError) as exc:
        raise ResultsError(f"'{path}' is damaged: {exc}") from None
    except RecursionError:
        raise ResultsError(f"'{path}' is damaged: its JSON is nested too deeply to read") from None
    if not isinstance(meta, dict):
        raise ResultsError(f"'{path}' is damaged: it holds a JSON {type(meta).__name__}, not an object")
    return meta
