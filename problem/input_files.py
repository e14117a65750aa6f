"""Reading a user's input file (robot file, method file, suite budgets file) as text, refusing
what is not one: unreadable, larger than ``MAX_FILE_BYTES`` (1 MiB; a robot, method or budgets
file is a few KiB, so a larger one is another file or an attack on memory) or not UTF-8."""

from __future__ import annotations

from pathlib import Path

#: largest input file read (bytes)
MAX_FILE_BYTES = 1 << 20


def read_text(path: str | Path, where: str, error: type[Exception], hint: str = "") -> str:
    """The UTF-8 text of an input file of at most MAX_FILE_BYTES.

    Parameters
    ----------
    path
        The file.
    where
        How messages name it (``"method file '/x/m.toml'"``).
    error
        The exception type raised (the reader's own, so the CLI prints one line).
    hint
        Appended to the messages of a file that is too large or not text (``"; is it a robot file?"``).

    Returns
    -------
    str
        The file's text.

    Raises
    ------
    error
        The file cannot be opened or read, is larger than MAX_FILE_BYTES, or is not UTF-8.
    """
    try:
        with Path(path).open("rb") as handle:
            data = handle.read(MAX_FILE_BYTES + 1)
    except OSError as exc:
        raise error(f"{where} cannot be read: {exc.strerror or exc}") from None
    except ValueError:  # a NUL byte in the path
        raise error(f"{where} cannot be read: its name holds a NUL byte") from None
    if len(data) > MAX_FILE_BYTES:
        raise error(f"{where} is larger than {MAX_FILE_BYTES} bytes{hint}")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise error(f"{where} is not UTF-8 text (byte {exc.start}){hint}") from None
