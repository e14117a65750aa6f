"""Refusing the keys of an input file that nobody reads, with the nearest known key named.

A misspelled key (``centre_of_gravity`` for ``center_of_gravity``, ``mas`` for ``mass``) must
never be silently ignored: the default it leaves in place changes the physics. Every reader of a
user's file (robot files, suite budgets files, method files) checks its tables with
:func:`check_keys`, and every lookup of a name in a fixed list (method names) words its refusal
with :func:`did_you_mean`.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable, Mapping


def nearest(name: str, known: Iterable[str]) -> str | None:
    """The known name closest to ``name``, or None when none is close.

    Parameters
    ----------
    name
        The name that was given.
    known
        The names that would have been understood.

    Returns
    -------
    str or None
        The best match by :func:`difflib.get_close_matches` at a cut-off of 0.6 (the ratio of
        matching characters), which catches dropped, doubled or swapped letters and British
        spellings without naming unrelated keys.
    """
    matches = difflib.get_close_matches(str(name), [str(k) for k in known], n=1, cutoff=0.6)
    return matches[0] if matches else None


def shown(name: object) -> str:
    """A name for a one-line message: quoted, escaped (a key may hold a newline) and cut to 60 characters."""
    text = repr(str(name))
    return text if len(text) <= 60 else text[:56] + "...'"


def did_you_mean(name: str, known: Iterable[str]) -> str:
    """`` (did you mean 'x'?)`` for the nearest known name, or an empty string when none is close."""
    match = nearest(name, known)
    return f" (did you mean {shown(match)}?)" if match is not None else ""


def unknown_keys(data: Mapping, known: Iterable[str]) -> list[str]:
    """The keys of ``data`` that are not in ``known``, in the file's order."""
    known = set(known)
    return [str(key) for key in data if key not in known]


def check_keys(data: Mapping, known: Iterable[str], where: str, error: type[Exception], what: str = "key") -> None:
    """Refuse the first key of ``data`` that is not in ``known``.

    Parameters
    ----------
    data
        One table of a parsed file.
    known
        Every key that table may hold.
    where
        How the message names the table (e.g. ``"robot file 'x.toml' [bounds]"``).
    error
        The exception type raised (the reader's own, so the CLI prints one line).
    what
        What a key is called in the message ("key", "parameter").

    Raises
    ------
    error
        ``<where>: unknown key 'k' (did you mean 'm'?)``, the nearest known key named when one is
        close, else the known keys listed.
    """
    known = list(known)
    unknown = unknown_keys(data, known)
    if not unknown:
        return
    key = unknown[0]
    hint = did_you_mean(key, known) or f" (known {what}s: {', '.join(known) or 'none'})"
    raise error(f"{where}: unknown {what} {shown(key)}{hint}")


def missing_key_message(key: str, data: Mapping, known: Iterable[str], where: str, kind: str = "field") -> str:
    """The message for a required ``key`` that is missing, naming any unknown keys beside it.

    ``mas = 5.0`` then reads ``field 'mass' is missing (unknown key 'mas' beside it: did you mean
    'mass' for 'mas'?)`` rather than only that ``mass`` is missing. ``kind`` is what the key holds
    ("field", or "table" for a sub-table such as a robot's ``[bounds]``).
    """
    message = f"{where}: {kind} '{key}' is missing"
    unknown = unknown_keys(data, known)
    if unknown:
        listed = ", ".join(shown(k) for k in unknown[:5]) + (", ..." if len(unknown) > 5 else "")
        close = nearest(key, unknown)
        hint = f": did you mean '{key}' for {shown(close)}?" if close is not None else ""
        message += f" (unknown key{'s' if len(unknown) > 1 else ''} {listed} beside it{hint})"
    return message
