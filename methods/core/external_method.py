"""External methods: a program in any language, declared by a method file, run as a local method.

:func:`method_class` turns a :class:`~methods.core.method_files.MethodFile` into a subclass of
:class:`ExternalMethod`, which the registry lists like any Python method. The program starts
once per method object (in a benchmark: once per worker process); its start-up, and a warm-up
request that makes it load its libraries, are the run's setup time, not its wall time. Then
each start of the shared start policy (:mod:`methods.core.local`) is one request over the JSON-lines
protocol of :mod:`methods.core.external_protocol`::

    request: {"robot": {"anchors", "attachments", "mass", "gravity", "center_of_gravity",
                        "cables": {"model", ...}, "pulleys": [...] | null,
                        "bounds": {"lower", "upper"}},
              "lengths": [...], "start": [...], "seed": S, "max_iterations": N | null,
              "time_limit": T | null, "params": {...}}
    answer:  {"z": [...], "iterations": N, "status": "converged" | "max-iterations" |
              "time-limit" | "failed", "message": "...", "nfev": N, "history": [...],
              "solve_time": seconds}            (message, nfev, history, solve_time optional)

``max_iterations`` and ``time_limit`` are what is left of the run's budget; the answer's
``history`` is the best Delta after each iteration. :func:`parse_answer` is the boundary: counters
must be finite integers within their caps (``iterations`` the request's ``max_iterations``,
``nfev`` MAX_NFEV), the message is kept to MAX_MESSAGE_CHARS on one line, and anything else is
a protocol error the run records as ``error``. The answer is judged like every method's
(:meth:`~methods.core.base.Method.solve`); the round trip is the run's ``wall_time`` and the
program's own clock, when it reports one, its ``solve_time`` (:class:`ExternalSolution`).

A class built from a method file pickles as that file's content, so benchmark workers (other
processes, other machines with the same checkout) rebuild it without knowing the file.
"""

from __future__ import annotations

import copyreg
import math
import sys
import time
from dataclasses import dataclass, fields
from typing import Any, ClassVar

import numpy as np

from problem import model
from problem.cables import Pulleys
from problem.dk import DKProblem
from problem.robot import Bounds, Robot

from .base import (
    CONVERGED,
    FAILED,
    MAX_ITERATIONS,
    TIME_LIMIT,
    Budget,
    Outcome,
    Progress,
    Solution,
    shown_value,
)
from .external_protocol import ERROR, ExternalProgram, ProgramFailure, one_line
from .local import START_PARAMS, LocalMethod, deterministic_start
from .method_files import MethodFile, file_param

#: statuses an answer may claim
ANSWER_STATUSES = (CONVERGED, MAX_ITERATIONS, TIME_LIMIT, FAILED)
#: seconds an answer may arrive after the run's time limit before the program is killed
#: (less than the benchmark's own kill grace, so the run is recorded as this method's timeout)
ANSWER_GRACE = 1.0
#: seconds the program may take to start and answer the warm-up request without a time limit
STARTUP_TIMEOUT = 120.0
#: seconds the start-up and warm-up may take beyond the run's time limit (less than the
#: benchmark's kill grace, so a program that never answers it is recorded as its own timeout)
STARTUP_GRACE = 3.0
#: characters of an answer's message kept (the rest is trimmed, with a note of its full length)
MAX_MESSAGE_CHARS = 1000
#: the most function evaluations one answer may report (the run's counts stay within int64)
MAX_NFEV = 10**12
#: characters of a malformed value quoted in a protocol error
SHOWN_CHARS = 200


@dataclass
class ExternalSolution(Solution):
    """A :class:`~methods.core.base.Solution` with the program's own clock: ``solve_time`` is the sum
    of the ``solve_time`` its answers reported (NaN when they reported none), next to
    ``wall_time``, the round trips measured here."""

    solve_time: float = math.nan


def robot_request(robot: Robot, bounds: Bounds) -> dict[str, Any]:
    """The ``robot`` object of a request.

    Parameters
    ----------
    robot
        The robot (geometry, mass, gravity, centre of gravity, cable model, pulleys).
    bounds
        The box of z the run uses.

    Returns
    -------
    dict
        Plain lists and floats in SI units, as the protocol spells them: ``cables`` names the
        cable model and its per-cable parameters (``null`` where the model has none), ``pulleys``
        is one object per cable (``point``, ``axis``, ``reference``, ``radius``) or ``null`` for
        point anchors, so a program can refuse a model it does not implement.
    """
    return {
        "anchors": robot.anchors.tolist(),
        "attachments": robot.attachments.tolist(),
        "mass": float(robot.mass),
        "gravity": float(robot.gravity),
        "center_of_gravity": robot.center_of_gravity.tolist(),
        "cables": _plain_fields(robot.cables),
        "pulleys": None if robot.pulleys is None else _pulleys_request(robot.pulleys),
        "bounds": {"lower": bounds.lower.tolist(), "upper": bounds.upper.tolist()},
    }


def _pulleys_request(pulleys: Pulleys) -> list[dict[str, Any]]:
    """One object per cable, in cable order, as the robot file's ``[[pulleys]]`` tables spell it."""
    return [
        {"point": point.tolist(), "axis": axis.tolist(), "reference": reference.tolist(), "radius": float(radius)}
        for point, axis, reference, radius in zip(
            pulleys.points, pulleys.axes, pulleys.references, pulleys.radii, strict=True
        )
    ]


def _plain_fields(record: Any) -> dict[str, Any]:
    """A dataclass's fields as JSON values (arrays as lists, absent parameters as None), so every
    parameter a cable model gains reaches the request without another line here."""
    values = {field.name: getattr(record, field.name) for field in fields(record)}
    return {name: value.tolist() if isinstance(value, np.ndarray) else value for name, value in values.items()}


def _number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _float(value: Any) -> bool:
    """A JSON number a float can hold (NaN and Infinity included; an integer beyond 1.8e308 is not)."""
    return isinstance(value, float) or (_number(value) and abs(value) <= sys.float_info.max)


def _non_negative(value: Any) -> bool:
    """A JSON number from 0 to the largest float: NaN and Infinity fail the comparison, and so does
    an integer too large for a float (JSON has them: ``1`` followed by 400 zeros), which
    ``math.isfinite`` or ``float`` would raise OverflowError on."""
    return _number(value) and 0 <= value <= sys.float_info.max


def _shown(value: Any) -> str:
    """An answer's value for an error message: :func:`shown_value` at SHOWN_CHARS characters."""
    return shown_value(value, SHOWN_CHARS)


def _count(answer: dict[str, Any], key: str, cap: int, default: int | None = None) -> int:
    """The counter ``key`` of an answer: a finite, non-negative integer (3.0 counts as 3) at
    most ``cap``; anything else (Infinity, NaN, 1e999, a count beyond the cap) is a protocol
    error rather than a number the run would store."""
    value = answer.get(key, default)
    if not (_non_negative(value) and value <= cap and value == int(value)):
        what = f"answer field '{key}' must be an integer from 0 to {cap}, got {_shown(value)}"
        raise ProgramFailure(ERROR, what)
    return int(value)


def _message(value: Any) -> str:
    """An answer's message on one line, trimmed to MAX_MESSAGE_CHARS (a non-string is shown)."""
    text = value if isinstance(value, str) else _shown(value)
    line = one_line(text[:MAX_MESSAGE_CHARS])  # escaping may lengthen it
    if len(text) <= MAX_MESSAGE_CHARS and len(line) <= MAX_MESSAGE_CHARS:
        return line
    return f"{line[:MAX_MESSAGE_CHARS]} ... (trimmed: the message had {len(text)} characters)"


def parse_answer(answer: dict[str, Any], n_unknowns: int, max_iterations: int) -> dict[str, Any]:
    """Check an answer object and return its fields with their defaults.

    Parameters
    ----------
    answer
        The decoded answer line.
    n_unknowns
        Length z must have (6 + n).
    max_iterations
        The request's iteration cap: ``iterations`` may not exceed it (``nfev`` may not exceed
        MAX_NFEV).

    Returns
    -------
    dict
        ``z`` (float array; JSON null, e.g. Octave's NaN, becomes NaN), ``iterations``,
        ``status``, ``message`` (one line, at most MAX_MESSAGE_CHARS and a note), ``nfev`` (0
        if absent), ``history`` (list of its first ``iterations`` Deltas), ``solve_time`` (NaN
        if absent).

    Raises
    ------
    ProgramFailure
        Status ``error``, naming the field that is missing or malformed.
    """
    z = answer.get("z")
    if not isinstance(z, list) or len(z) != n_unknowns or not all(v is None or _float(v) for v in z):
        raise ProgramFailure(ERROR, f"answer field 'z' must be a list of {n_unknowns} numbers, got {_shown(z)}")
    status = answer.get("status")
    if status not in ANSWER_STATUSES:
        known = ", ".join(ANSWER_STATUSES)
        raise ProgramFailure(ERROR, f"answer field 'status' must be one of {known}, got {_shown(status)}")
    iterations = _count(answer, "iterations", max_iterations)
    history = answer.get("history", [])
    if not isinstance(history, list) or not all(_non_negative(v) for v in history):
        raise ProgramFailure(ERROR, f"answer field 'history' must be a list of Deltas (>= 0), got {_shown(history)}")
    solve_time = answer.get("solve_time", math.nan)
    if "solve_time" in answer and not _non_negative(solve_time):
        what = f"answer field 'solve_time' must be a finite, non-negative number, got {_shown(solve_time)}"
        raise ProgramFailure(ERROR, what)
    return {
        "z": np.array([math.nan if v is None else v for v in z], dtype=float),
        "iterations": iterations,
        "status": status,
        "message": _message(answer.get("message", "")),
        "nfev": _count(answer, "nfev", MAX_NFEV, 0),
        "history": [float(v) for v in history[:iterations]],
        "solve_time": float(solve_time),
    }


class ExternalMethod(LocalMethod):
    """A local method whose solve from one start is one request to an external program.

    Subclasses come from :func:`method_class`; ``method_file`` is their declaration.
    """

    method_file: ClassVar[MethodFile]

    def __init__(self, **params: Any):
        super().__init__(**params)
        self._program = ExternalProgram(list(self.method_file.command), self.method_file.folder)
        self._solve_times: list[float] = []
        self._seed = 0

    def solve(self, problem: DKProblem, *, seed: int, budget: Budget | None = None) -> ExternalSolution:
        """:meth:`Method.solve`, with the program (re)started beforehand when it is not running
        (first run, or the previous run crashed or was killed): that time is setup time.

        Parameters
        ----------
        problem, seed, budget
            As for :meth:`Method.solve`.

        Returns
        -------
        ExternalSolution
            The judged solution, with the program's own ``solve_time`` (summed over the starts).

        Raises
        ------
        ProgramFailure
            The program crashed, did not answer in time, or answered something that is not an
            answer (its ``status`` says which).
        """
        restart = 0.0
        if not self._program.running:
            began = time.perf_counter()
            self._warm_up(problem, budget)
            restart = time.perf_counter() - began
        self._solve_times = []
        solution = super().solve(problem, seed=seed, budget=budget)
        values = {f.name: getattr(solution, f.name) for f in fields(Solution)}
        values["setup_time"] += restart
        return ExternalSolution(**values, solve_time=math.fsum(self._solve_times) if self._solve_times else math.nan)

    def _warm_up(self, problem: DKProblem, budget: Budget | None) -> None:
        """Start the program and make it answer one request of one iteration from the centre
        start, so that it has loaded its libraries before the first run is timed. It may take
        the run's time limit and STARTUP_GRACE (STARTUP_TIMEOUT without a limit)."""
        self._program.start()
        start = deterministic_start(problem)
        request = self._request(problem, start, max_iterations=1, time_limit=None)
        limit = budget.time_limit if budget is not None else None
        wait = STARTUP_TIMEOUT if limit is None else min(STARTUP_TIMEOUT, limit + STARTUP_GRACE)
        parse_answer(self._program.ask(request, wait), problem.n_unknowns, max_iterations=1)

    def run(self, problem: DKProblem, rng: np.random.Generator, progress: Progress) -> Outcome:
        self._seed = int(rng.integers(2**31 - 1))  # the seed the program gets (the same for every start)
        return super().run(problem, rng, progress)

    def _request(
        self, problem: DKProblem, start: np.ndarray, max_iterations: int | None, time_limit: float | None
    ) -> dict[str, Any]:
        """One request line (see the module docstring); ``params`` are the file's, not the start policy's."""
        own = {key: self.config[key] for key in self.config if key not in START_PARAMS}
        return {
            "robot": robot_request(problem.robot, problem.bounds),
            "lengths": problem.lengths.tolist(),
            "start": np.asarray(start, dtype=float).tolist(),
            "seed": self._seed,
            "max_iterations": max_iterations,
            "time_limit": time_limit,
            "params": own,
        }

    def solve_from(self, problem: DKProblem, z0: np.ndarray, progress: Progress) -> Outcome:
        left = None if math.isinf(progress.deadline) else max(progress.deadline - time.perf_counter(), 0.0)
        request = self._request(problem, z0, progress.left, left)
        wait = math.inf if left is None else left + ANSWER_GRACE
        answer = parse_answer(self._program.ask(request, wait), problem.n_unknowns, progress.left)
        with progress.paused():
            self._count(problem, progress, answer)
        message = answer["message"]
        if answer["status"] != CONVERGED:
            stderr = self._program.last_stderr()
            message += f"; stderr: {stderr}" if stderr else ""
        return Outcome(answer["z"], answer["status"], message)

    def _count(self, problem: DKProblem, progress: Progress, answer: dict[str, Any]) -> None:
        """Account for the program's work in the run's meter: its iterations, one history point
        per reported one (the best Delta it reports; the rest, if it reported fewer, at once),
        its evaluations spread over them, its answer offered with the Delta recomputed here."""
        since = len(progress.history)
        z, history = answer["z"], answer["history"]
        for delta in history:
            progress.offer(z, delta)
            progress.iteration_done()
        if answer["iterations"] > len(history):
            progress.iteration_done(answer["iterations"] - len(history))
        if np.all(np.isfinite(z)):
            residual = model.residual_at(problem.robot, z, problem.lengths)
            progress.offer(z, float(residual @ residual))
        progress.record_external(answer["nfev"], 0, since)
        if not math.isnan(answer["solve_time"]):
            self._solve_times.append(answer["solve_time"])


class _ExternalMeta(type):
    """Metaclass of the classes built from method files; it exists so that those classes pickle
    as their file's content (see :func:`_pickled_as_file`)."""


_classes: dict[MethodFile, type[ExternalMethod]] = {}


def method_class(declaration: MethodFile) -> type[ExternalMethod]:
    """The :class:`ExternalMethod` subclass of a method file (one class per file content).

    Parameters
    ----------
    declaration
        The validated method file (:func:`methods.core.method_files.read_method_file`).

    Returns
    -------
    type[ExternalMethod]
        Named, summarised and parametrised by the file; ``params`` are the start policy's plus
        the file's ``[params]``.
    """
    if declaration not in _classes:
        attributes = {
            "name": declaration.name,
            "summary": declaration.summary,
            "iteration_meaning": declaration.iteration_meaning,
            "params": {key: file_param(key, value) for key, value in declaration.params},  # after START_PARAMS
            "method_file": declaration,
            "__module__": __name__,
            "__doc__": f"External method '{declaration.name}' declared by {declaration.path}.",
        }
        _classes[declaration] = _ExternalMeta(f"External_{declaration.name}", (ExternalMethod,), attributes)
    return _classes[declaration]


def _pickled_as_file(cls: type[ExternalMethod]) -> tuple[Any, tuple[MethodFile]]:
    return method_class, (cls.method_file,)


copyreg.pickle(_ExternalMeta, _pickled_as_file)
