"""The method interface: a tiny base class and a plain result object.

A method is one small module in ``methods/`` holding a :class:`Method` subclass with a ``name``,
documented ``params`` and a ``run`` implementation. :meth:`Method.solve` (not overridable in
spirit) wraps ``run``: it times it, takes nfev/njev from the problem's counters, recomputes
Delta itself and decides ``status`` and ``success`` honestly, whatever the solver claimed.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from problem import model
from problem.dk import DKProblem
from problem.errors import CdprError
from problem.robot import Robot
from problem.unknowns import UnknownsView

CONVERGED = "converged"
MAX_ITERATIONS = "max-iterations"
TIME_LIMIT = "time-limit"
FAILED = "failed"
ERROR = "error"
STATUSES = (CONVERGED, MAX_ITERATIONS, TIME_LIMIT, FAILED, ERROR)


class MethodError(CdprError):
    """Unknown method, unknown or ill-typed parameter."""


@dataclass(frozen=True)
class Param:
    """A documented method parameter: default, type, help text, optional allowed values and
    optional inclusive numeric range ``low``..``high``."""

    default: Any
    help: str
    choices: tuple[Any, ...] | None = None
    low: float | None = None
    high: float | None = None

    @property
    def kind(self) -> type:
        return type(self.default)

    def convert(self, name: str, value: Any) -> Any:
        """Convert ``value`` (possibly a CLI string) to this parameter's type or raise MethodError."""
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
        except (TypeError, ValueError):
            raise MethodError(f"parameter '{name}' must be of type {kind.__name__}, got {value!r}") from None
        if self.choices is not None and converted not in self.choices:
            raise MethodError(f"parameter '{name}' must be one of {', '.join(map(str, self.choices))}, got {value!r}")
        if kind in (int, float) and not math.isfinite(converted):
            raise MethodError(f"parameter '{name}' must be finite, got {value!r}")
        if self.low is not None and converted < self.low or self.high is not None and converted > self.high:
            low = "-inf" if self.low is None else f"{self.low:g}"
            high = "inf" if self.high is None else f"{self.high:g}"
            raise MethodError(f"parameter '{name}' must lie in [{low}, {high}], got {value!r}")
        return converted


@dataclass
class Budget:
    """Per-run limits. ``max_iterations``: generations (GAs) or solver iterations (local
    methods), ``None`` for the method's own default; ``time_limit``: seconds of wall time."""

    max_iterations: int | None = None
    time_limit: float | None = None

    def __post_init__(self) -> None:
        cap = self.max_iterations
        if cap is not None and (isinstance(cap, bool) or not isinstance(cap, (int, np.integer)) or cap < 0):
            raise MethodError(f"max_iterations must be a non-negative integer, got {cap!r}")
        limit = self.time_limit
        if limit is not None and (isinstance(limit, bool) or not isinstance(limit, (int, float)) or not limit > 0 or not math.isfinite(limit)):
            raise MethodError(f"time_limit must be a positive finite number of seconds, got {limit!r}")

    def deadline(self, start: float) -> float:
        return math.inf if self.time_limit is None else start + self.time_limit

    def iteration_cap(self, default: int) -> int:
        """``max_iterations`` when set, else the method's own ``default`` cap."""
        return default if self.max_iterations is None else self.max_iterations


@dataclass
class RunOutcome:
    """What a method's ``run`` returns; :meth:`Method.solve` turns it into a :class:`Solution`.

    ``claimed_status`` is the solver's own verdict (converged / max-iterations / time-limit /
    failed); ``history`` the best Delta after each iteration with ``history_nfev`` the problem's
    nfev at that moment.
    """

    z: np.ndarray
    iterations: int
    claimed_status: str
    message: str = ""
    history: list[float] = field(default_factory=list)
    history_nfev: list[int] = field(default_factory=list)


@dataclass
class Solution(UnknownsView):
    """The plain result of one solve (in the spirit of ``scipy.optimize.OptimizeResult``)."""

    method: str
    params: dict[str, Any]
    z: np.ndarray
    delta: float
    status: str
    success: bool
    message: str
    iterations: int
    nfev: int
    njev: int
    wall_time: float
    setup_time: float
    history: list[float]
    history_nfev: list[int]
    in_bounds: bool
    tolerance: float
    #: square sum of :meth:`Method.judge_residual` at z, the value success was decided on
    #: (equal to ``delta`` unless the method judges by a slack-aware residual)
    judged_delta: float = math.nan

    @property
    def converged(self) -> bool:
        return self.status == CONVERGED


class Method:
    """Base class of a direct-kinematics method. Subclasses set ``name``, ``summary``,
    ``iteration_meaning``, ``params`` and implement :meth:`run` (and optionally :meth:`setup`)."""

    name: ClassVar[str] = ""
    summary: ClassVar[str] = ""
    iteration_meaning: ClassVar[str] = "iterations"
    params: ClassVar[dict[str, Param]] = {}
    #: Delta below which an answer counts as solved (overridable by a ``tol`` parameter)
    tolerance: ClassVar[float] = 1e-4

    def __init__(self, **params: Any):
        unknown = sorted(set(params) - set(self.params))
        if unknown:
            known = ", ".join(self.params) or "none"
            raise MethodError(f"method '{self.name}' has no parameter {', '.join(map(repr, unknown))} (known: {known})")
        self.config = {key: spec.default for key, spec in self.params.items()}
        self.config.update({key: self.params[key].convert(key, value) for key, value in params.items()})
        self._prepared_for: Robot | None = None

    @property
    def tol(self) -> float:
        return float(self.config.get("tol", self.tolerance))

    def setup(self, robot: Robot) -> None:
        """One-off work per robot (e.g. building an NLP); timed separately as setup time."""

    def run(self, problem: DKProblem, *, rng: np.random.Generator, budget: Budget, deadline: float) -> RunOutcome:
        """Solve ``problem``; use only ``rng`` for randomness and stop by ``deadline``
        (a ``time.perf_counter()`` value) or ``budget.max_iterations``."""
        raise NotImplementedError

    def judge_residual(self, problem: DKProblem, z: np.ndarray) -> np.ndarray:
        """The residual whose square sum, against ``tol``, decides success. Default: the paper's
        all-taut residual (so the judged value is Delta). A method whose model lets cables go
        slack overrides it with a complementarity residual (see methods/energy_ipopt.py).
        Computed from problem.model directly, so judging costs no counted evaluation."""
        return model.residual_at(problem.robot, z, problem.lengths)

    def solve(self, problem: DKProblem, *, seed: int, budget: Budget | None = None) -> Solution:
        """Run the method once and report honestly (see the module docstring)."""
        budget = budget or Budget()
        setup_time = 0.0
        if self._prepared_for is not problem.robot:
            t0 = time.perf_counter()
            model.casadi_model(problem.robot)  # the robot's CasADi graph (~40 ms) is setup too
            self.setup(problem.robot)
            setup_time = time.perf_counter() - t0
            self._prepared_for = problem.robot
        problem.reset_counts()
        start = time.perf_counter()
        outcome = self.run(problem, rng=np.random.default_rng(seed), budget=budget, deadline=budget.deadline(start))
        wall = time.perf_counter() - start
        return self._judge(problem, outcome, wall, setup_time)

    def _judge(self, problem: DKProblem, outcome: RunOutcome, wall: float, setup_time: float) -> Solution:
        z = np.asarray(outcome.z, dtype=float).reshape(-1)
        if z.shape != (problem.n_unknowns,) or not np.all(np.isfinite(z)):
            delta, judged, inside, status = math.inf, math.inf, False, FAILED
            message = f"the method returned a non-finite or malformed answer ({outcome.message})"
        else:
            residual = model.residual_at(problem.robot, z, problem.lengths)
            delta = float(residual @ residual)
            judged = float(np.sum(np.square(self.judge_residual(problem, z))))
            inside = problem.in_bounds(z)
            status, message = outcome.claimed_status, outcome.message
            solved = judged < self.tol and inside and bool(np.all(z[6:] >= 0))
            if status == CONVERGED and not solved:
                status = FAILED
                why = f"Delta {judged:.3g} >= tolerance {self.tol:g}" if judged >= self.tol else "answer outside the bounds"
                message = f"solver claimed convergence but {why}; {message}".rstrip("; ")
            elif status != CONVERGED and solved and status == FAILED:
                status = CONVERGED
        success = status == CONVERGED and judged < self.tol and inside
        if status not in STATUSES:
            raise RuntimeError(f"method '{self.name}' returned unknown status {status!r}")
        return Solution(
            method=self.name,
            params=dict(self.config),
            z=z,
            delta=delta,
            status=status,
            success=success,
            message=message,
            iterations=int(outcome.iterations),
            nfev=problem.nfev,
            njev=problem.njev,
            wall_time=wall,
            setup_time=setup_time,
            history=[float(h) for h in outcome.history],
            history_nfev=[int(h) for h in outcome.history_nfev],
            in_bounds=inside,
            tolerance=self.tol,
            judged_delta=judged,
        )

    @classmethod
    def describe(cls) -> str:
        """One line: name, summary and parameters with defaults."""
        params = " ".join(f"{k}={v.default}" for k, v in cls.params.items())
        return f"{cls.name:<14} {cls.summary} [{params}]"
