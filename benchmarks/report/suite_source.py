"""The suite a results folder ran, read again when it still holds the cases that ran, for the
sections that need its cases (ambiguous, equilibria)."""

from __future__ import annotations

from benchmarks.suites.loading import Suite, load_suite
from problem.errors import CdprError


def ran_suite(meta: dict) -> Suite | None:
    """The suite of a results folder, if it can still be read with the cases that ran: the
    bundled suite of its name or the case file of its command, with the recorded content hash."""
    recorded = meta.get("suite", {})
    command = list(meta.get("command", []))
    given = command[command.index("--suite") + 1] if "--suite" in command[:-1] else None
    for source in dict.fromkeys(s for s in (recorded.get("name"), given) if s):
        try:
            suite = load_suite(source)
        except CdprError:
            continue
        if suite.digest == recorded.get("hash"):
            return suite
    return None
