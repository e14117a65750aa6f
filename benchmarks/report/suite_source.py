"""The suite a results folder ran, read again when it still holds the cases that ran, for the
sections that need its cases (ambiguous, equilibria)."""

from __future__ import annotations

import hashlib

from benchmarks.suites.loading import Suite, load_suite, named_suites, suites_folder
from problem.errors import CdprError


def _bundled_with_hash(digest: str | None) -> list[str]:
    """The bundled suites whose file has this content hash (a suite renamed when a new version took its name)."""
    return [name for name in named_suites()
            if hashlib.sha256((suites_folder() / f"{name}.csv").read_bytes()).hexdigest() == digest]


def ran_suite(meta: dict) -> Suite | None:
    """The suite of a results folder, if it can still be read with the cases that ran: the
    bundled suite of its name, the case file of its command, or the bundled suite that now holds
    those cases under another name (``standard`` of December 2026 is ``standard-v2``), with the
    recorded content hash."""
    recorded = meta.get("suite", {})
    command = list(meta.get("command", []))
    given = command[command.index("--suite") + 1] if "--suite" in command[:-1] else None
    candidates = (recorded.get("name"), given, *_bundled_with_hash(recorded.get("hash")))
    for source in dict.fromkeys(s for s in candidates if s):
        try:
            suite = load_suite(source)
        except CdprError:
            continue
        if suite.digest == recorded.get("hash"):
            return suite
    return None
