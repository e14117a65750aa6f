"""The method interface: a base class, the one meter of a run, and a plain result object.

A method is one small module in ``methods/`` holding a :class:`Method` subclass with a ``name``,
documented ``params`` and a ``run`` implementation. :meth:`Method.solve` wraps ``run``: it hands
it a :class:`Progress` (the meter that counts iterations, keeps the best answer and its history
and answers "stop?" for the iteration cap and the deadline), times only ``run`` itself, takes
nfev/njev from the problem's counters, and judges the answer once with
:func:`problem.scoring.verdict`, whatever the solver claimed.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from problem import model
from problem.dk import DKProblem
from problem.errors import CdprError
from problem.keys import did_you_mean
from problem.robot import Robot
from problem.scoring import Verdict, verdict
from problem.unknowns import UnknownsView

from .budget import check_iteration_cap, check_time_limit
from .status import CONVERGED, FAILED, MAX_ITERATIONS, STATUSES, TIME_LIMIT

#: the largest stop tolerance on Delta a method accepts: the paper's stop rule Delta < 1e-4
MAX_TOLERANCE = 1e-4
#: the largest magnitude of an integer parameter (a C int64, what numpy and the libraries take)
MAX_INT = 2**63 - 1
#: the largest seed of a run (seeds are stored as int64 in the results)
MAX_SEED = 2**63 - 1
#: the largest iteration cap a method parameter accepts
MAX_ITERATION_CAP = 10_000_000


class MethodError(CdprError):
    """Unknown method, unknown or ill-typed parameter."""


@dataclass(frozen=True)
class Param:
    """A documented method parameter.

    Parameters
    ----------
    default : Any
        The default value; its type is the parameter's type.
    help : str
        One line for ``cdpr-bench methods``.
    choices : tuple, optional
        The allowed values.
    low, high : float, optional
        The inclusive numeric range the method can honour.
    """

    default: Any
    help: str
    choices: tuple[Any, ...] | None = None
    low: float | None = None
    high: float | None = None

    @property
    def kind(self) -> type:
        return type(self.default)

    def convert(self, name: str, value: Any) -> Any:
        """Convert a value (possibly a command-line string) to this parameter's type.

        Parameters
        ----------
        name : str
            The parameter's name, for the error message.
        value : Any
            The given value.

        Returns
        -------
        Any
            The converted value, checked against ``choices`` and ``low``..``high``.

        Raises
        ------
        MethodError
            The value has the wrong type, is not finite, or is out of range or choices.
        """
        kind = self.kind
        try:
            if kind is bool and isinstance(value, str):
                if value.lower() not in ("true", "false", "1", "0", "yes", "no"):
                    raise ValueError
                converted: Any = value.lower() in ("true", "1", "yes")
            elif kind is int and isinstance(value, float) and value != int(value):
                raise ValueError
            elif kind is int and isinstance(value, bool) or kind is float and isinstance(value, bool):
                raise ValueError
            else:
                converted = kind(value)
        except OverflowError:  # float() of an int beyond the float range
            raise MethodError(f"parameter '{name}' must be finite, got {shown_value(value)}") from None
        except (TypeError, ValueError):
            raise MethodError(f"parameter '{name}' must be of type {kind.__name__}, got {shown_value(value)}") from None
        shown = shown_value(value)
        if self.choices is not None and converted not in self.choices:
            raise MethodError(f"parameter '{name}' must be one of {', '.join(map(str, self.choices))}, got {shown}")
        if kind is float and not math.isfinite(converted):
            raise MethodError(f"parameter '{name}' must be finite, got {shown}")
        # an int is compared exactly: one too large for a float must not reach float arithmetic
        if kind is int and abs(converted) > MAX_INT:
            raise MethodError(f"parameter '{name}' must fit in 64 bits, got {shown}")
        if self.low is not None and converted < self.low or self.high is not None and converted > self.high:
            low = "-inf" if self.low is None else f"{self.low:g}"
            high = "inf" if self.high is None else f"{self.high:g}"
            raise MethodError(f"parameter '{name}' must lie in [{low}, {high}], got {shown}")
        return converted


def iteration_cap(name: str, default: int) -> Param:
    """The parameter :class:`Method` makes for its ``cap_param``: the method's own iteration cap,
    replaced by the budget's when that sets one, so that the row's ``params`` show the cap applied.

    Parameters
    ----------
    name : str
        The parameter's name, ``max_<unit>s`` ("max_generations": a generation cap).
    default : int
        The cap when the budget sets none (the method's ``default_max_iterations``).

    Returns
    -------
    Param
    """
    unit = name.removeprefix("max_").removesuffix("s") or "iteration"
    text = f"{unit} cap when the budget sets none (shows the cap applied)"
    return Param(default, text, low=0, high=MAX_ITERATION_CAP)


def shown_value(value: Any, width: int = 40) -> str:
    """``repr(value)`` cut to ``width`` characters, so that an error stays one short line, also for
    a value that has no repr to print (a decoded JSON answer nested too deeply, a huge integer)."""
    try:
        text = repr(value)
    except ValueError:  # an int beyond Python's limit of digits for a conversion to text
        return f"an integer of {value.bit_length()} bits"
    except RecursionError:
        return "a value nested too deeply to print"
    return text if len(text) <= width else f"{text[: width - 3]}... ({len(text)} characters)"


def check_seed(seed: Any) -> int:
    """The seed of a run as an int, refusing anything but an integer in [0, MAX_SEED].

    Parameters
    ----------
    seed : Any
        The given seed (a Python or numpy integer).

    Returns
    -------
    int
        The seed.

    Raises
    ------
    MethodError
        The seed is not an integer, is negative or does not fit in 63 bits.
    """
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not 0 <= seed <= MAX_SEED:
        raise MethodError(f"seed must be an integer from 0 to 2**63 - 1, got {shown_value(seed)}")
    return int(seed)


@dataclass
class Budget:
    """Per-run limits.

    Parameters
    ----------
    max_iterations : int, optional
        Generations (GAs) or solver iterations (local methods); ``None``: the method's own
        default cap.
    time_limit : float, optional
        Seconds of wall time for the run (``None``: no limit).
    """

    max_iterations: int | None = None
    time_limit: float | None = None

    def __post_init__(self) -> None:
        check_iteration_cap(self.max_iterations, "max_iterations", MethodError)
        check_time_limit(self.time_limit, "time_limit", MethodError)


@dataclass
class Outcome:
    """What a method's ``run`` returns: the answer ``z``, the solver's own ``status``
    (converged / max-iterations / time-limit / failed) and a message. Iterations and history
    come from the run's :class:`Progress`."""

    z: np.ndarray | None
    status: str
    message: str = ""


class Progress:
    """The one meter of a run, made by :meth:`Method.solve` and shared by every start.

    It counts iterations, keeps the best answer offered (``best_z``, ``best_delta``), records
    the history (the best Delta after each iteration with the problem's nfev then), and answers
    "stop?" for the iteration cap and the deadline. Its clock runs from its creation;
    bookkeeping inside ``with progress.paused():`` is not counted as the method's work.

    Parameters
    ----------
    problem : DKProblem
        The problem of the run (its nfev is read for the history).
    max_iterations : int
        The iteration cap of the run.
    time_limit : float, optional
        Seconds from now until the deadline (``None``: none).
    tol : float
        The method's tolerance: :meth:`step`'s default stop rule is the best Delta below it.
    """

    class Stop(Exception):
        """Raise it inside a library's callback to end the solve once :meth:`should_stop` says so."""

    def __init__(
        self, problem: DKProblem, max_iterations: int, time_limit: float | None = None, tol: float = MAX_TOLERANCE
    ):
        self.problem = problem
        self.tol = tol
        self.max_iterations = max_iterations
        self.time_limit = time_limit
        self.iterations = 0
        self.best_z: np.ndarray | None = None
        self.best_delta = math.inf
        self.history: list[float] = []
        self.history_nfev: list[int] = []
        #: why the last :meth:`should_stop` said stop (CONVERGED, MAX_ITERATIONS, TIME_LIMIT) or None
        self.stop_reason: str | None = None
        self.paused_time = 0.0
        self._pause_began = 0.0
        #: seconds of work a method timed itself around its compiled calls (:meth:`add_work`), or
        #: None while the clock runs from the meter's creation
        self.work_time: float | None = None
        self.started = time.perf_counter()
        self.deadline = math.inf if time_limit is None else self.started + time_limit

    @property
    def left(self) -> int:
        """Iterations left before the cap."""
        left = self.max_iterations - self.iterations
        return left if left > 0 else 0

    def offer(self, z: np.ndarray, delta: float) -> None:
        """Show the meter a point the method evaluated; it keeps the best.

        Parameters
        ----------
        z : numpy.ndarray
            The point (copied if it is the best so far).
        delta : float
            Its Delta (or the square sum of the residual the method is judged by).
        """
        if delta < self.best_delta:
            self.best_z, self.best_delta = np.array(z, dtype=float), float(delta)

    def offer_batch(self, population: np.ndarray, deltas: np.ndarray) -> None:
        """:meth:`offer` every row of a population.

        Parameters
        ----------
        population : numpy.ndarray
            Shape (N, 6 + n).
        deltas : numpy.ndarray
            Their Delta, shape (N,).
        """
        best = int(np.argmin(deltas))
        self.offer(population[best], deltas[best])

    def iteration_done(self, count: int = 1) -> None:
        """Count finished iterations and record one history point (best Delta, nfev so far).

        Parameters
        ----------
        count : int
            Iterations done since the last call (a library that reports only its total).
        """
        self.iterations += count
        self.history.append(self.best_delta)
        self.history_nfev.append(self.problem.nfev)

    def step(self, z: np.ndarray, delta: float | np.ndarray, solved: bool | None = None) -> bool:
        """The one call of an iteration: it reached ``z`` (a point, or a population) of Delta ``delta``.

        It offers the point(s) (:meth:`offer`, :meth:`offer_batch`), counts the iteration with its
        history point (:meth:`iteration_done`) and says whether to stop (:meth:`should_stop`),
        the three parts a library's callbacks may call apart when they see them apart.

        Parameters
        ----------
        z : numpy.ndarray
            The point of the iteration, shape (6 + n,), or its population, shape (N, 6 + n).
        delta : float or numpy.ndarray
            Its Delta, or the population's, shape (N,).
        solved : bool, optional
            The method's own stop rule holds (stop reason CONVERGED); default: the best Delta
            offered so far is below the method's tolerance ``tol``, the paper's stop rule.

        Returns
        -------
        bool
            Whether the run must stop now; ``stop_reason`` says why.
        """
        if np.ndim(delta) == 0:
            self.offer(z, float(delta))
        else:
            self.offer_batch(np.asarray(z), np.asarray(delta))
        self.iteration_done()
        return self.should_stop(self.best_delta < self.tol if solved is None else solved)

    def out_of_time(self) -> bool:
        """Whether the deadline has passed (for work inside an iteration that must end early)."""
        return time.perf_counter() >= self.deadline

    def should_stop(self, solved: bool = False) -> bool:
        """Whether the run must stop now; ``stop_reason`` then says why.

        Parameters
        ----------
        solved : bool
            The method's own stop rule holds (reason CONVERGED).

        Returns
        -------
        bool
            ``solved``, or the iteration cap reached (MAX_ITERATIONS), or the deadline passed
            (TIME_LIMIT).
        """
        if solved:
            self.stop_reason = CONVERGED
        elif self.iterations >= self.max_iterations:
            self.stop_reason = MAX_ITERATIONS
        elif self.out_of_time():
            self.stop_reason = TIME_LIMIT
        else:
            self.stop_reason = None
        return self.stop_reason is not None

    def outcome(self, message: str = "", *, status: str | None = None, z: np.ndarray | None = None) -> Outcome:
        """The :class:`Outcome` of a run (or of one start).

        Parameters
        ----------
        message : str
            What the solver said.
        status : str, optional
            The solver's own status; default: the last stop reason, else FAILED.
        z : numpy.ndarray, optional
            The answer; default: the best point offered.

        Returns
        -------
        Outcome
        """
        return Outcome(self.best_z if z is None else z, status or self.stop_reason or FAILED, message)

    def record_external(self, nfev: int, njev: int, since: int) -> None:
        """Count evaluations a library reports only when it is done.

        They go to :meth:`DKProblem.record_external`, and the nfev of the history points
        recorded since then is spread evenly over them (an estimate: the library does not say
        when it made them).

        Parameters
        ----------
        nfev, njev : int
            The library's residual and Jacobian evaluations.
        since : int
            ``len(progress.history)`` before the library was called.
        """
        before = self.problem.nfev
        self.problem.record_external(nfev, njev)
        points = len(self.history) - since
        if points > 0:
            spread = before + np.linspace(nfev / points, nfev, points).round().astype(int)
            self.history_nfev[since:] = spread.tolist()

    def paused(self) -> Progress:
        """``with progress.paused():`` bookkeeping that is not the method's work (not timed;
        pauses do not nest)."""
        return self

    def __enter__(self) -> Progress:
        self._pause_began = time.perf_counter()
        return self

    def __exit__(self, *exc: object) -> None:
        self.paused_time += time.perf_counter() - self._pause_began

    def add_work(self, seconds: float) -> None:
        """Count ``seconds`` of the method's own work, timed by the method right around a compiled
        call. From the first call on, :meth:`elapsed` is the sum of these alone: for a solve of a
        few microseconds, the Python around it (the starts loop, the meter, its pauses) would
        otherwise be a third of the recorded time.

        Parameters
        ----------
        seconds : float
            The duration of one timed call.
        """
        self.work_time = (self.work_time or 0.0) + seconds

    def elapsed(self) -> float:
        """Seconds of the method's own work since the meter was made (or the sum of
        :meth:`add_work` once the method times its work itself)."""
        if self.work_time is not None:
            return self.work_time
        return time.perf_counter() - self.started - self.paused_time

    def bookkeeping_time(self) -> float:
        """Seconds of the run so far that were not the method's work: its paused bookkeeping or,
        once the method times its work itself, everything around that work."""
        if self.work_time is not None:
            return time.perf_counter() - self.started - self.work_time
        return self.paused_time

    def close(self) -> None:
        """End the history with the final state if it changed after the last point."""
        if not self.history or (self.history[-1], self.history_nfev[-1]) != (self.best_delta, self.problem.nfev):
            self.history.append(self.best_delta)
            self.history_nfev.append(self.problem.nfev)


@dataclass
class Solution(UnknownsView):
    """The plain result of one solve (in the spirit of ``scipy.optimize.OptimizeResult``).

    ``status`` is the solver's claim checked by ``verdict``: a claimed convergence that the
    verdict does not confirm is ``failed``. ``params`` are the values used, the iteration cap
    applied included; ``wall_time`` covers the method's own work only, ``setup_time`` the
    one-off work per robot and ``overhead_time`` the bookkeeping of ``Method.solve`` (starts,
    ranking, judging).
    """

    method: str
    params: dict[str, Any]
    z: np.ndarray
    status: str
    message: str
    iterations: int
    nfev: int
    njev: int
    wall_time: float
    setup_time: float
    history: list[float]
    history_nfev: list[int]
    verdict: Verdict
    overhead_time: float = 0.0

    @property
    def converged(self) -> bool:
        """The method's own stop rule, verified by the verdict."""
        return self.status == CONVERGED

    @property
    def delta(self) -> float:
        return self.verdict.delta

    @property
    def judged_delta(self) -> float:
        return self.verdict.judged_delta

    @property
    def in_bounds(self) -> bool:
        return self.verdict.in_bounds

    @property
    def tolerance(self) -> float:
        return self.verdict.tolerance


class Method:
    """Base class of a direct-kinematics method.

    Subclasses set ``name``, ``summary``, ``iteration_meaning``, ``params`` and
    ``default_max_iterations`` and implement :meth:`run` (and optionally :meth:`setup`).
    ``tolerance`` is the Delta below which an answer counts as solved (a ``tol`` parameter
    overrides it); ``slack_aware`` judges by the complementarity residual instead of Delta.
    ``default_max_iterations`` is the one place a method sets its iteration cap; ``cap_param``
    (e.g. ``"max_iterations"``) also shows it among the parameters: the class adds that
    parameter (:func:`iteration_cap`, default ``default_max_iterations``), ``--param`` may set
    it, and the budget's cap replaces its value, so the Solution's and the row's ``params``
    show the cap applied.

    Parameters
    ----------
    **params
        Parameter values (converted and checked by the ``params`` specifications).
    """

    name: ClassVar[str] = ""
    summary: ClassVar[str] = ""
    iteration_meaning: ClassVar[str] = "iterations"
    params: ClassVar[dict[str, Param]] = {}
    tolerance: ClassVar[float] = MAX_TOLERANCE
    default_max_iterations: ClassVar[int] = 1000
    cap_param: ClassVar[str | None] = None
    slack_aware: ClassVar[bool] = False

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if cls.cap_param is not None:  # an inherited one keeps its place, with this class's default
            cls.params = {**cls.params, cls.cap_param: iteration_cap(cls.cap_param, cls.default_max_iterations)}

    def __init__(self, **params: Any):
        self.config = self.resolve_params(params)
        self._prepared_for: Robot | None = None

    @classmethod
    def resolve_params(cls, params: dict[str, Any], budget: Budget | None = None) -> dict[str, Any]:
        """The full configuration a run uses, without making the method.

        Parameters
        ----------
        params : dict
            Given parameter values (others take their defaults).
        budget : Budget, optional
            The run's budget: its iteration cap then replaces ``cap_param``'s value.

        Returns
        -------
        dict
            Every parameter's converted value.

        Raises
        ------
        MethodError
            An unknown parameter or a bad value.
        """
        unknown = sorted(set(params) - set(cls.params))
        if unknown:
            known = ", ".join(cls.params) or "none"
            hint = did_you_mean(unknown[0], cls.params)
            raise MethodError(
                f"method '{cls.name}' has no parameter {', '.join(map(repr, unknown))}{hint} (known: {known})"
            )
        config = {key: spec.default for key, spec in cls.params.items()}
        config.update({key: cls.params[key].convert(key, value) for key, value in params.items()})
        if cls.cap_param is not None and budget is not None and budget.max_iterations is not None:
            config[cls.cap_param] = int(budget.max_iterations)
        return config

    @property
    def tol(self) -> float:
        return float(self.config.get("tol", self.tolerance))

    def max_iterations(self, budget: Budget) -> int:
        """The iteration cap of a run.

        Parameters
        ----------
        budget : Budget
            The run's budget.

        Returns
        -------
        int
            The budget's cap, else ``cap_param``'s value, else ``default_max_iterations``.
        """
        if budget.max_iterations is not None:
            return int(budget.max_iterations)
        return int(self.config[self.cap_param]) if self.cap_param else self.default_max_iterations

    def setup(self, robot: Robot) -> None:
        """One-off work per robot (e.g. building an NLP); timed separately as setup time."""

    def run(self, problem: DKProblem, rng: np.random.Generator, progress: Progress) -> Outcome:
        """Solve ``problem``.

        Parameters
        ----------
        problem : DKProblem
            The equations, bounds and counters; the only door to the physics.
        rng : numpy.random.Generator
            The run's seeded generator, the only source of randomness.
        progress : Progress
            The run's meter: offer evaluated points, count iterations, stop when it says so.

        Returns
        -------
        Outcome
            The answer, the solver's own status and a message.
        """
        raise NotImplementedError

    def judge(self, problem: DKProblem, z: np.ndarray) -> Verdict:
        """Judge an answer by this method's tolerance and judging rule.

        Parameters
        ----------
        problem : DKProblem
            The case (robot, lengths, bounds); nothing is counted.
        z : numpy.ndarray
            The answer.

        Returns
        -------
        Verdict
            :func:`problem.scoring.verdict` with ``tol`` and ``slack_aware``.
        """
        return verdict(problem.robot, z, problem.lengths, self.tol, slack_aware=self.slack_aware, bounds=problem.bounds,
                       measurements=getattr(problem, "measurements", None))

    def stalled_status(self, problem: DKProblem, z: np.ndarray, progress: Progress) -> str:
        """The status of an answer where the solver stopped because it can make no further progress
        (a step below machine precision: IPOPT's too-small search direction, MINPACK's too-small
        ``xtol``), for a method whose own stop rule takes such a stop at an answer within its
        tolerance as converged. The method opts in for the stop reasons it names; any other
        ``failed`` stays ``failed`` (:meth:`_checked_claim` never promotes one).

        Parameters
        ----------
        problem : DKProblem
            The case (nothing is counted).
        z : numpy.ndarray
            The solver's answer.
        progress : Progress
            The run's meter (the check is bookkeeping, not timed).

        Returns
        -------
        str
            CONVERGED when :meth:`judge` finds the answer solved, else FAILED.
        """
        with progress.paused():
            return CONVERGED if self.judge(problem, z).solved else FAILED

    def solve(self, problem: DKProblem, *, seed: int, budget: Budget | None = None) -> Solution:
        """Run the method once and report honestly (see the module docstring).

        Parameters
        ----------
        problem : DKProblem
            The case to solve (its counters are reset).
        seed : int
            Seed of the run's random generator, from 0 to ``MAX_SEED``.
        budget : Budget, optional
            Iteration cap and time limit (default: the method's cap, no time limit).

        Returns
        -------
        Solution
            The answer with its verified status, verdict, counts, history and times.

        Raises
        ------
        MethodError
            The seed is not an integer from 0 to ``MAX_SEED``.
        """
        seed = check_seed(seed)
        budget = budget or Budget()
        setup_time = self._prepare(problem.robot)
        rng = np.random.default_rng(seed)
        problem.reset_counts()
        progress = self._meter(problem, budget)
        outcome = self.run(problem, rng, progress)
        wall, bookkeeping = progress.elapsed(), progress.bookkeeping_time()
        judging = time.perf_counter()
        progress.close()
        z = np.asarray(outcome.z if outcome.z is not None else math.nan, dtype=float).reshape(-1)
        judged = self.judge(problem, z)
        status, message = self._checked_claim(outcome, judged)
        params = dict(self.config)
        if self.cap_param is not None:
            params[self.cap_param] = progress.max_iterations
        return Solution(
            method=self.name,
            params=params,
            z=z,
            status=status,
            message=message,
            iterations=int(progress.iterations),
            nfev=problem.nfev,
            njev=problem.njev,
            wall_time=wall,
            setup_time=setup_time,
            history=[float(h) for h in progress.history],
            history_nfev=[int(h) for h in progress.history_nfev],
            verdict=judged,
            overhead_time=bookkeeping + time.perf_counter() - judging,
        )

    def _prepare(self, robot: Robot) -> float:
        """The one-off work for ``robot`` (its CasADi graph, ~40 ms, and :meth:`setup`) unless it is
        done already; the seconds it took (0 when done already)."""
        if self._prepared_for is robot:
            return 0.0
        began = time.perf_counter()
        model.casadi_model(robot)
        self.setup(robot)
        self._prepared_for = robot
        return time.perf_counter() - began

    def _meter(self, problem: DKProblem, budget: Budget) -> Progress:
        """The meter of one solve of ``problem`` under ``budget``: the method's cap and tolerance."""
        return Progress(problem, self.max_iterations(budget), budget.time_limit, self.tol)

    def _checked_claim(self, outcome: Outcome, judged: Verdict) -> tuple[str, str]:
        """The status and message of a run: the solver's claim, corrected by the verdict.

        The verdict only refuses: a claim of convergence it does not confirm becomes ``failed``.
        It never promotes a status: a method's own ``failed`` (or ``max-iterations``) stays what
        the method said even when the answer happens to lie within the judge's tolerance, so
        ``converged`` always means "the method's stop rule held and the judge confirmed it".
        """
        status, message = outcome.status, outcome.message
        if not math.isfinite(judged.delta):
            return FAILED, f"the method returned a non-finite or malformed answer ({message})"
        if status == CONVERGED and not judged.solved:
            if judged.judged_delta >= judged.tolerance:
                why = f"Delta {judged.judged_delta:.3g} >= tolerance {judged.tolerance:g}"
            else:
                why = "answer outside the bounds" if not judged.in_bounds else "a negative tension"
            return FAILED, f"solver claimed convergence but {why}; {message}".rstrip("; ")
        if status not in STATUSES:
            raise RuntimeError(f"method '{self.name}' returned unknown status {status!r}")
        return status, message

    @classmethod
    def describe(cls) -> str:
        """One line: name, summary and parameters with defaults."""
        params = " ".join(f"{k}={v.default}" for k, v in cls.params.items())
        return f"{cls.name:<14} {cls.summary} [{params}]"
