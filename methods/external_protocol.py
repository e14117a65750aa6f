"""The process side of an external method: one persistent program, JSON lines over its pipes.

:class:`ExternalProgram` starts the program once and then, per run, writes one request line to
its stdin and reads one answer line from its stdout, waiting at most a given number of seconds
(``select`` on the pipe, so a silent program cannot block the caller). What can go wrong is
raised as :class:`ProgramFailure` with the status the benchmark records:

* ``crashed``: the program exited (or closed its stdout) before answering;
* ``timeout``: no answer in time; the program is killed;
* ``error``: the answer line is not a JSON object.

A program that crashed or was killed is started again by the next :meth:`ExternalProgram.ask`
(or explicitly by :meth:`ExternalProgram.start`). Its stderr goes to a temporary file, never to
a pipe nobody reads (a chatty program would fill the pipe and stall), emptied at each request
(so it holds what the last request made the program write, and does not grow over a long
benchmark); that is quoted in a failure's message. The program runs in its own session (so
Ctrl-C in a terminal reaches the benchmark, which decides) and, on Linux, is killed by the
kernel when the process that started it dies. POSIX only (``select`` on pipes, process groups).
"""

from __future__ import annotations

import ctypes
import fcntl
import json
import math
import os
import select
import signal
import subprocess
import sys
import tempfile
import time
import weakref
from pathlib import Path
from typing import IO, Any

from .base import MethodError

CRASHED = "crashed"
TIMEOUT = "timeout"
ERROR = "error"
#: characters of the program's stderr quoted in a failure message (the last ones)
STDERR_TAIL = 800
#: prctl option number of PR_SET_PDEATHSIG (linux/prctl.h)
_PR_SET_PDEATHSIG = 1


class ProgramFailure(MethodError):
    """The external program crashed, timed out or answered something that is not an answer.

    Parameters
    ----------
    status
        What the benchmark records for the run: ``crashed``, ``timeout`` or ``error``.
    message
        What happened, with the tail of the program's stderr.
    """

    def __init__(self, status: str, message: str):
        super().__init__(message)
        self.status = status


def _parent_death_hook() -> Any:
    """A function for the child to run before exec that asks Linux to SIGKILL it when its
    parent dies (a benchmark worker killed for overrunning its time limit must not leave the
    program running); None elsewhere. libc is loaded here, in the parent: the child runs only
    the prepared call."""
    if not sys.platform.startswith("linux"):
        return None
    prctl = ctypes.CDLL(None, use_errno=True).prctl
    return lambda: prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)


def _kill(process: subprocess.Popen) -> None:
    """SIGKILL the process group of ``process`` (the program and whatever it started)."""
    try:
        os.killpg(process.pid, signal.SIGKILL)
    except ProcessLookupError:  # it has just ended by itself
        pass
    process.wait()


def _stop(process: subprocess.Popen, stderr: IO[bytes]) -> None:
    """End ``process``: close its stdin (a well-behaved program exits on EOF), then SIGKILL its
    process group if it is still running after a moment."""
    if process.poll() is None:
        try:
            process.stdin.close()
            process.wait(timeout=1.0)
        except (OSError, subprocess.TimeoutExpired):
            _kill(process)
    for pipe in (process.stdin, process.stdout):
        try:
            pipe.close()
        except OSError:
            pass
    stderr.close()


class ExternalProgram:
    """A persistent program that answers one JSON line per JSON line it is sent.

    Parameters
    ----------
    command
        The program and its arguments (no shell).
    cwd
        Folder the program runs in.
    """

    def __init__(self, command: list[str], cwd: Path):
        self.command = list(command)
        self.cwd = Path(cwd)
        self._process: subprocess.Popen | None = None
        self._stderr: IO[bytes] | None = None
        self._buffer = b""
        self._finalizer: weakref.finalize | None = None

    @property
    def running(self) -> bool:
        return self._process is not None and self._process.poll() is None

    def start(self) -> None:
        """Start the program (stopping a previous instance first).

        Raises
        ------
        MethodError
            When the command cannot be executed (not found, not executable).
        """
        self.stop()
        self._stderr = tempfile.TemporaryFile(prefix="cdpr-bench-stderr-")
        # the program appends, so it keeps writing at the start once the file is emptied
        fd = self._stderr.fileno()
        fcntl.fcntl(fd, fcntl.F_SETFL, fcntl.fcntl(fd, fcntl.F_GETFL) | os.O_APPEND)
        try:
            self._process = subprocess.Popen(
                self.command, cwd=self.cwd, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=self._stderr,
                bufsize=0, start_new_session=True, preexec_fn=_parent_death_hook(),
            )
        except OSError as exc:
            self._stderr.close()
            raise MethodError(f"cannot start {self.command[0]!r} (from {self.cwd}): {exc.strerror or exc}") from None
        self._buffer = b""
        self._finalizer = weakref.finalize(self, _stop, self._process, self._stderr)

    def stop(self, kill: bool = False) -> None:
        """End the program if it runs (see :func:`_stop`); ``kill``: SIGKILL it right away."""
        if kill and self.running:  # not yet reaped, so its pid cannot belong to another group
            assert self._process is not None
            _kill(self._process)
        if self._finalizer is not None:
            self._finalizer()
        self._process, self._stderr, self._finalizer = None, None, None

    def ask(self, request: dict[str, Any], timeout: float = math.inf) -> dict[str, Any]:
        """Send one request, return the answer object.

        Parameters
        ----------
        request
            The JSON-serialisable request.
        timeout
            Seconds to wait for the answer line (``inf``: no limit).

        Returns
        -------
        dict
            The decoded answer line (only checked to be a JSON object here).

        Raises
        ------
        ProgramFailure
            ``crashed``, ``timeout`` (the program is killed) or ``error``, see the module docs.
        """
        if not self.running:
            self.start()
        assert self._process is not None
        self._stderr.truncate(0)
        stray = self._buffer + self._pending()
        if stray:
            what = f"the program printed more than one line for the previous request: {stray[:200]!r}"
            self._fail(ERROR, what)
        try:
            self._process.stdin.write(json.dumps(request).encode() + b"\n")
        except OSError:  # BrokenPipeError: it exited since the last answer
            self._fail(CRASHED, "the program exited before reading the request")
        line = self._read_line(time.monotonic() + timeout)
        try:
            answer = json.loads(line)
        except ValueError:
            self._fail(ERROR, f"the answer is not JSON: {line[:200]!r}", stop=False)
        if not isinstance(answer, dict):
            self._fail(ERROR, f"the answer is not a JSON object: {line[:200]!r}", stop=False)
        return answer

    def last_stderr(self) -> str:
        """The last STDERR_TAIL characters the program wrote to stderr since the last request."""
        if self._stderr is None:
            return ""
        self._stderr.seek(0)
        return self._stderr.read().decode(errors="replace").strip()[-STDERR_TAIL:]

    def _pending(self) -> bytes:
        """Whatever the program has written to stdout and nobody has read yet (no waiting)."""
        assert self._process is not None
        fd, pending = self._process.stdout.fileno(), b""
        while select.select([fd], [], [], 0)[0]:
            chunk = os.read(fd, 1 << 16)
            if not chunk:
                break
            pending += chunk
        return pending

    def _read_line(self, deadline: float) -> str:
        """The next line of stdout, waiting until ``deadline`` (``time.monotonic()``)."""
        assert self._process is not None
        fd = self._process.stdout.fileno()
        while b"\n" not in self._buffer:
            left = deadline - time.monotonic()
            if left <= 0:
                self._fail(TIMEOUT, "no answer in time; the program was killed")
            ready, _, _ = select.select([fd], [], [], min(left, 3600.0))
            if not ready:
                continue
            chunk = os.read(fd, 1 << 16)
            if not chunk:
                code = self._process.wait()
                self._fail(CRASHED, f"the program exited with code {code} before answering")
            self._buffer += chunk
        line, _, self._buffer = self._buffer.partition(b"\n")
        return line.decode(errors="replace")

    def _fail(self, status: str, what: str, stop: bool = True) -> None:
        """Raise ProgramFailure quoting the stderr of the request; ``stop`` ends the program
        first (the next request starts a fresh one)."""
        stderr = self.last_stderr()
        if stop:
            self.stop(kill=status == TIMEOUT)
        raise ProgramFailure(status, f"{what}" + (f"; stderr: {stderr}" if stderr else ""))
