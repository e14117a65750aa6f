"""The process side of an external method: one persistent program, JSON lines over its pipes.

:class:`ExternalProgram` starts the program once and then, per run, writes one request line to
its stdin and reads one answer line from its stdout, waiting at most a given number of seconds
(``select`` on the pipe, so a silent program cannot block the caller). What can go wrong is
raised as :class:`ProgramFailure` with the status the benchmark records:

* ``crashed``: the program exited, or closed its stdout, before answering (an exit is noticed
  within EXIT_POLL seconds even while a child of the program still holds its stdout);
* ``timeout``: no answer in time; the program is killed;
* ``error``: the answer line is not a JSON object, is nested too deeply to decode, or is longer
  than MAX_ANSWER_BYTES (the program is then killed: it may be writing without end).

A program that crashed or was killed is started again by the next :meth:`ExternalProgram.ask`
(or explicitly by :meth:`ExternalProgram.start`). Its stderr goes to a temporary file, never to
a pipe nobody reads (a chatty program would fill the pipe and stall), emptied at each request
(so it holds what the last request made the program write, and does not grow over a long
benchmark) and, past MAX_STDERR_BYTES while an answer is awaited, emptied with its tail kept in
memory (so no program fills the disk); its last STDERR_TAIL characters, on one line (control characters escaped), are
quoted in a failure's message.

The program and whatever it starts live in a process group of their own, led by a guard (a
``/bin/sh`` that waits for the end of its stdin, a pipe only this process writes, then kills its
group): Ctrl-C in a terminal reaches the benchmark, which decides, not the program; and the whole
group ends when the program is stopped, when it crashes or hangs, and when the process that
started it dies, however it dies (the pipe closes with it). POSIX only (``select`` on pipes,
process groups).
"""

from __future__ import annotations

import fcntl
import json
import math
import os
import re
import select
import subprocess
import tempfile
import time
import weakref
from pathlib import Path
from typing import IO, Any

from .base import MethodError
from .status import CRASHED, ERROR, TIMEOUT

#: characters of the program's stderr quoted in a failure message (the last ones)
STDERR_TAIL = 800
#: bytes of stderr the file may hold while an answer is awaited; past them, its tail is kept in
#: memory and the file emptied (checked every EXIT_POLL seconds), so no program fills the disk
MAX_STDERR_BYTES = 1 << 20
#: bytes an answer line may have (an answer of 10^5 iterations' history is about 2.5 MB)
MAX_ANSWER_BYTES = 16 << 20
#: seconds between two checks that the program still runs while its answer is awaited
EXIT_POLL = 0.1
#: seconds a program that closed its stdout gets to exit (for its exit code) before it is killed
EXIT_WAIT = 0.5
#: seconds a program gets to exit by itself once its stdin is closed, before its group is killed
STOP_WAIT = 1.0
#: the guard that leads the program's process group: it waits for the end of its stdin (the
#: pipe closes when it is stopped or when the process that started it dies), then kills the group
GUARD = ("/bin/sh", "-c", "read line; kill -KILL 0")
_CONTROL = re.compile(r"[\x00-\x1f\x7f]")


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


def one_line(text: str) -> str:
    """``text`` with its control characters (newlines, tabs, escape sequences) escaped as in a
    Python string literal, so that a quoted stderr or message stays one line of a report."""
    return _CONTROL.sub(lambda match: repr(match.group())[1:-1], text)


def _guard() -> subprocess.Popen:
    """Start the guard of a new process group (see :data:`GUARD`); the program joins its group."""
    return subprocess.Popen(
        GUARD, stdin=subprocess.PIPE, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, process_group=0
    )


def _release(guard: subprocess.Popen) -> None:
    """Close the guard's stdin, so that it kills its process group, and reap it."""
    guard.stdin.close()
    guard.wait()


def _kill(process: subprocess.Popen, guard: subprocess.Popen) -> None:
    """Kill the program's process group (the program and whatever it started) and reap both;
    the program is also killed by pid, in case it left the group."""
    _release(guard)
    if process.poll() is None:
        process.kill()
    process.wait()


def _stop(process: subprocess.Popen, guard: subprocess.Popen, stderr: IO[bytes]) -> None:
    """End ``process``: close its stdin (a well-behaved program exits on EOF) and give it
    STOP_WAIT seconds, then kill its process group (what it started too)."""
    if process.poll() is None:
        try:
            process.stdin.close()
            process.wait(timeout=STOP_WAIT)
        except (OSError, subprocess.TimeoutExpired):
            pass
    _kill(process, guard)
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
        self._guard: subprocess.Popen | None = None
        self._stderr: IO[bytes] | None = None
        self._stderr_kept = b""  # the tail of what was emptied from the stderr file since the request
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
            guard = _guard()
        except OSError as exc:
            self._stderr.close()
            raise MethodError(f"cannot start the process-group guard {GUARD[0]}: {exc.strerror or exc}") from None
        try:  # the guard first: the group exists before the program joins it
            self._process = subprocess.Popen(
                self.command, cwd=self.cwd, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=self._stderr,
                bufsize=0, process_group=guard.pid,
            )
        except OSError as exc:
            _release(guard)
            self._stderr.close()
            raise MethodError(f"cannot start {self.command[0]!r} (from {self.cwd}): {exc.strerror or exc}") from None
        self._guard, self._buffer = guard, b""
        self._finalizer = weakref.finalize(self, _stop, self._process, guard, self._stderr)

    def stop(self, kill: bool = False) -> None:
        """End the program and its process group (see :func:`_stop`); ``kill``: kill them right away."""
        if kill and self._process is not None:
            _kill(self._process, self._guard)
        if self._finalizer is not None:
            self._finalizer()
        self._process, self._guard, self._stderr, self._finalizer = None, None, None, None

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
        self._stderr_kept = b""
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
        except RecursionError:
            self._fail(ERROR, f"the answer is nested too deeply to decode: {line[:200]!r}", stop=False)
        if not isinstance(answer, dict):
            self._fail(ERROR, f"the answer is not a JSON object: {line[:200]!r}", stop=False)
        return answer

    def last_stderr(self) -> str:
        """The last STDERR_TAIL characters the program wrote to stderr since the last request,
        on one line (:func:`one_line`); only the end of the file is read."""
        if self._stderr is None:
            return ""
        text = (self._stderr_kept + self._stderr_tail()).decode(errors="replace")
        return one_line(text.strip()[-STDERR_TAIL:])

    def _stderr_tail(self) -> bytes:
        """The last bytes of the stderr file, enough for STDERR_TAIL characters."""
        size = os.fstat(self._stderr.fileno()).st_size
        self._stderr.seek(max(0, size - 4 * STDERR_TAIL))  # 4: the longest UTF-8 character
        return self._stderr.read()

    def _bound_stderr(self) -> None:
        """Past MAX_STDERR_BYTES, keep the stderr file's tail in memory and empty the file."""
        if os.fstat(self._stderr.fileno()).st_size > MAX_STDERR_BYTES:
            self._stderr_kept = self._stderr_tail()
            self._stderr.truncate(0)

    def _pending(self) -> bytes:
        """Whatever the program has written to stdout and nobody has read yet (no waiting; at
        most about MAX_ANSWER_BYTES of it)."""
        assert self._process is not None
        fd, pending = self._process.stdout.fileno(), b""
        while len(pending) <= MAX_ANSWER_BYTES and select.select([fd], [], [], 0)[0]:
            chunk = os.read(fd, 1 << 16)
            if not chunk:
                break
            pending += chunk
        return pending

    def _read_line(self, deadline: float) -> str:
        """The next line of stdout, waiting until ``deadline`` (``time.monotonic()``), checking
        every EXIT_POLL seconds that the program still runs and that its stderr file stays small."""
        assert self._process is not None
        fd = self._process.stdout.fileno()
        while b"\n" not in self._buffer:
            if len(self._buffer) > MAX_ANSWER_BYTES:
                what = f"the answer is longer than {MAX_ANSWER_BYTES} bytes; the program was killed"
                self._fail(ERROR, what, kill=True)
            left = deadline - time.monotonic()
            if left <= 0:
                self._fail(TIMEOUT, "no answer in time; the program was killed", kill=True)
            self._bound_stderr()
            if select.select([fd], [], [], min(left, EXIT_POLL))[0]:
                self._read_chunk(fd)
            elif self._process.poll() is not None and not select.select([fd], [], [], 0)[0]:
                # it exited, and nothing it wrote before is left to read: a child holds stdout
                self._fail(CRASHED, f"the program exited with code {self._process.returncode} before answering")
        line, _, self._buffer = self._buffer.partition(b"\n")
        return line.decode(errors="replace")

    def _read_chunk(self, fd: int) -> None:
        """Read what the program wrote; at the end of its stdout, fail as ``crashed``."""
        chunk = os.read(fd, 1 << 16)
        if chunk:
            self._buffer += chunk
            return
        try:
            code = self._process.wait(timeout=EXIT_WAIT)
        except subprocess.TimeoutExpired:
            self._fail(CRASHED, "the program closed its stdout before answering; it was killed", kill=True)
        self._fail(CRASHED, f"the program exited with code {code} before answering")

    def _fail(self, status: str, what: str, stop: bool = True, kill: bool = False) -> None:
        """Raise ProgramFailure quoting the stderr of the request; ``stop`` ends the program
        first (the next request starts a fresh one), ``kill`` at once."""
        stderr = self.last_stderr()
        if stop or kill:
            self.stop(kill=kill)
        raise ProgramFailure(status, f"{what}" + (f"; stderr: {stderr}" if stderr else ""))
