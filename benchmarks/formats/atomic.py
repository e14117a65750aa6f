"""Writing output files so that a failure leaves nothing half-written, as one clear error.

:func:`write_atomic` writes a file through a temporary file in the same folder renamed over it
(``os.replace``): readers see the old file or the new one, never a part, and on any failure the
temporary file is removed. Every operating-system error (full disk, read-only file system, a
path below a regular file, no permission) becomes an :class:`OutputError`, which the command
line prints as one line.
"""

from __future__ import annotations

import errno
import os
import secrets
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from problem.errors import CdprError


class OutputError(CdprError):
    """An output file or folder cannot be written: full disk, read-only, not a folder, no permission."""


@contextmanager
def writing(path: Path) -> Iterator[None]:
    """Turn an operating-system error while writing ``path`` into an :class:`OutputError`."""
    try:
        yield
    except OSError as exc:
        raise OutputError(f"cannot write '{path}': {exc.strerror or exc}") from None


def write_all(fd: int, data: bytes) -> None:
    """``os.write`` until every byte is written (a regular file may take fewer at a time)."""
    view = memoryview(data)
    while view:
        written = os.write(fd, view)
        if written == 0:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        view = view[written:]


def write_atomic(path: str | Path, data: bytes | str, *, make_folder: bool = False) -> Path:
    """Replace ``path`` by ``data`` in one step (see the module docstring).

    Parameters
    ----------
    path
        The file to write. An existing path that is not a regular file (a folder, a device
        such as /dev/full) is refused rather than replaced.
    data
        Its new contents; text is written as UTF-8.
    make_folder
        Create the file's folder (and its parents) when missing.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    OutputError
        The file cannot be written; an existing ``path`` is unchanged.
    """
    path = Path(path)
    if not path.name:
        raise OutputError(f"cannot write '{path}': not a file name")
    payload = data.encode() if isinstance(data, str) else data
    tmp = path.with_name(f".{path.name}.{secrets.token_hex(4)}.tmp")
    with writing(path):
        if make_folder:
            try:
                path.parent.mkdir(parents=True, exist_ok=True)
            except (FileExistsError, NotADirectoryError):
                raise OutputError(f"cannot write '{path}': part of its path is a file, not a folder") from None
        if path.exists() and not path.is_file():
            raise OutputError(f"cannot write '{path}': it exists and is not a regular file")
        # 0o666 under the umask: the same permissions as a file made by open(path, "w")
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
        try:
            try:
                write_all(fd, payload)
                os.fsync(fd)
            finally:
                os.close(fd)
            os.replace(tmp, path)
        except BaseException:
            tmp.unlink(missing_ok=True)
            raise
    return path
