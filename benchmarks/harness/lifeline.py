"""Helper processes end with the process that started them, even when that one is SIGKILLed.

A SIGKILLed process runs no clean-up code, so its children cannot be told to stop: each child
has to notice by itself. :func:`die_with_parent`, called first thing in a child process, arranges
that twice over: on Linux the kernel sends the child SIGKILL when its parent ends
(``prctl(PR_SET_PDEATHSIG)``), and on every platform a daemon thread polls the parent's pid and
kills the child once the child has been handed to another parent (init or a subreaper). The
child also ignores SIGINT: Ctrl-C in a terminal reaches the whole process group, and what it
does is the parent's decision (the parent then ends its children).

The kernel's signal fires when the *thread* that started the child ends, so start children
from a thread that lives as long as its process (the main thread, a forkserver), as the
benchmark's worker pools do. A process that forks (a forkserver) asks for no watchdog thread
where the kernel's signal is available: it should fork while it has no other thread.
"""

from __future__ import annotations

import ctypes
import os
import signal
import sys
import threading
import time

#: prctl option number of PR_SET_PDEATHSIG (linux/prctl.h)
PR_SET_PDEATHSIG = 1
#: seconds between two checks of the parent's pid by the watchdog thread
WATCH_INTERVAL = 0.5


def _parent_death_signal() -> bool:
    """Ask the Linux kernel to SIGKILL this process when its parent ends; False where it cannot."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        return libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


def _end_this_process() -> None:
    os.kill(os.getpid(), signal.SIGKILL)


def _watch(parent: int, interval: float) -> None:
    while os.getppid() == parent:
        time.sleep(interval)
    _end_this_process()


def die_with_parent(parent: int | None = None, interval: float = WATCH_INTERVAL, watchdog: bool = True) -> None:
    """End this process as soon as its parent process ends, however the parent ended, and leave
    Ctrl-C (SIGINT) to the parent.

    Parameters
    ----------
    parent
        The pid this process must have as its parent, as the parent saw itself (``os.getpid()``
        passed to the child, e.g. through ``initargs`` of a pool). Given, a parent that died
        before this call is noticed too; None takes the current parent.
    interval
        Seconds between two checks of the watchdog thread (the fallback where the kernel's
        parent-death signal is not available).
    watchdog
        Start the watchdog thread also where the kernel's signal is available; False: only
        where it is not.
    """
    expected = os.getppid() if parent is None else int(parent)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    kernel = _parent_death_signal()
    if os.getppid() != expected:  # the parent died before the kernel was asked to watch it
        _end_this_process()
    if watchdog or not kernel:
        threading.Thread(target=_watch, args=(expected, interval), name="lifeline", daemon=True).start()
