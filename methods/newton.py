"""``newton``: damped Newton on the tension-eliminated system, compiled to C, microseconds a solve.

For a pose q the balance W(q) f + w_g(q) = 0 is linear in the tensions, so the tensions are
eliminated in closed form: f*(q) = argmin |W f + w_g| (normal equations, iterated Tikhonov, so
statically indeterminate poses do not divide by zero and regular ones keep no bias). What remains is a problem in
the 6 pose coordinates, solved by variable projection (Kaufman's form): the Newton step of the
full square system r(z) = 0 at z = [q, f*(q)] gives dq, then f is eliminated again at q + dq.
The merit is the paper's Delta at [q, f*(q)]; steps are projected onto the pose bounds and
halved until Delta decreases. A start ends at a root (Delta <= ftol), at a stalled line search or at
its iteration cap; a root whose tensions leave their bounds is another root of the equations,
not an answer. Starts and restarts are the shared policy of :mod:`methods.local`.

Everything the loop needs at a trial point (projection, f*, Delta, the next Newton step) is one
CasADi Function built from :func:`problem.model.casadi_model` and compiled by
:mod:`problem.compiled`, so an iteration costs one ctypes call.

Two doors: the method ``newton`` (``Method.solve``: validated problem, shared starts, honest
judging, counts) and :class:`NewtonSolver`, the lower-level fast path for control loops and the
benchmarks: trusted lengths, caller-chosen starts (e.g. the previous answer), none of the
per-call bookkeeping of ``Method.solve`` (which costs ~10x the solve itself; docs/performance.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from problem import model
from problem.compiled import Kernel, c_name, thread_kernel
from problem.dk import DKProblem
from problem.errors import LengthsError
from problem.robot import Robot

from .base import CONVERGED, FAILED, MAX_TOLERANCE, Outcome, Param, Progress
from .local import LocalMethod

#: relative Tikhonov shift of the normal equations W^T W f = W^T (-w_g), and refinement sweeps
TIKHONOV = 1e-8
TIKHONOV_SWEEPS = 2
#: smallest line-search step before the start is abandoned
MIN_STEP = 1.0 / 1024
#: how far (N) eliminated tensions may stray outside their bounds and still count as admissible
TENSION_SLACK = 1e-9


def _least_squares_tensions(wrench: ca.SX, rhs: ca.SX) -> ca.SX:
    """argmin |W f - rhs| by iterated Tikhonov: the shift keeps statically indeterminate poses
    (rank-deficient W) finite, and each refinement sweep multiplies its bias by ~shift/sigma^2."""
    normal, target = wrench.T @ wrench, wrench.T @ rhs
    shifted = normal + TIKHONOV * ca.trace(normal) * ca.SX.eye(wrench.shape[1])
    tensions = ca.solve(shifted, target)
    for _ in range(TIKHONOV_SWEEPS):
        tensions = tensions + ca.solve(shifted, target - normal @ tensions)
    return tensions


def step_function(robot: Robot) -> ca.Function:
    """``newton_step(q, d, t, lengths) -> (z, delta, d_next, admissible)`` at the projected trial
    pose clip(q + t d): z with its eliminated tensions (clipped into their bounds, which
    ``admissible`` says they were, up to TENSION_SLACK), Delta with the unclipped tensions and
    the Newton step in q from there."""
    cm = model.casadi_model(robot)
    n = robot.n_cables
    q, d, t = ca.SX.sym("q", 6), ca.SX.sym("d", 6), ca.SX.sym("t")
    lengths = ca.SX.sym("lengths", n)
    lower, upper = robot.bounds.lower[:6], robot.bounds.upper[:6]
    trial = ca.fmin(ca.fmax(q + t * d, lower), upper)
    slack = ca.vertcat(trial, ca.SX.zeros(n))
    wrench = cm.jacobian(slack)[n:, 6:]  # W: the tension block of the Jacobian
    gravity = cm.residual(slack, lengths)[n:]  # w_g: the balance residual without tensions
    tensions = _least_squares_tensions(wrench, -gravity)
    z = ca.vertcat(trial, tensions)
    r = cm.residual(z, lengths)
    step = ca.solve(cm.jacobian(z), -r)
    low, high = robot.tension_min, robot.tension_max
    admissible = ca.mmin(ca.vertcat(tensions - (low - TENSION_SLACK), (high + TENSION_SLACK) - tensions)) >= 0
    answer = ca.vertcat(trial, ca.fmin(ca.fmax(tensions, low), high))
    name = c_name("newton_step", robot.name)
    return ca.Function(
        name, [q, d, t, lengths], [answer, ca.dot(r, r), step[:6], admissible], {"cse": True}
    )


@dataclass
class Descent:
    """The outcome of Newton from one start (or of :meth:`NewtonSolver.solve` over several):
    z (tensions clipped into their bounds), Delta there as the kernel computed it with the
    unclipped tensions, Newton iterations, kernel calls (each evaluates the residual and the
    Jacobian once), whether it ended at an admissible root, and how many starts it took."""

    z: np.ndarray
    delta: float
    iterations: int
    calls: int
    root: bool
    starts: int = 1


class NewtonSolver:
    """The compiled solver of one robot. Lengths are trusted (not validated): this is the fast
    path; the method ``newton`` below is the checked door."""

    def __init__(self, robot: Robot, ftol: float = 1e-24, iterations_per_start: int = 30):
        self.robot, self.ftol, self.iterations_per_start = robot, ftol, iterations_per_start
        self.kernel: Kernel = thread_kernel(("newton-step", robot), lambda: step_function(robot))

    def solve(self, lengths: np.ndarray, starts: np.ndarray) -> Descent:
        """Try the poses ``starts`` (rows of at least 6 entries; tensions are ignored) in order
        until one reaches an admissible root; return that, or the best failed descent."""
        if np.shape(lengths) != (self.robot.n_cables,):
            raise LengthsError(f"robot '{self.robot.name}' has {self.robot.n_cables} cables, got lengths of shape {np.shape(lengths)}")
        best: Descent | None = None
        iterations = calls = 0
        for tried, start in enumerate(np.atleast_2d(starts), start=1):
            found = self.descend(start, lengths)
            iterations, calls = iterations + found.iterations, calls + found.calls
            if best is None or found.root or found.delta < best.delta:
                best = found
            if found.root:
                break
        assert best is not None, "no start given"
        best.iterations, best.calls, best.starts = iterations, calls, tried
        return best

    def descend(self, start: np.ndarray, lengths: np.ndarray, max_iterations: int | None = None) -> Descent:
        """Damped, projected Newton from the pose ``start[:6]``."""
        cap = self.iterations_per_start if max_iterations is None else min(max_iterations, self.iterations_per_start)
        kernel, call = self.kernel, self.kernel.call
        q_in, d_in, t_in, l_in = kernel.inputs
        z_out, delta_out, d_out, admissible_out = kernel.outputs
        q_in[:], d_in[:], t_in[0], l_in[:] = start[:6], 0.0, 0.0, lengths
        call()
        calls, iterations = 1, 0
        delta = float(delta_out[0])
        while delta > self.ftol and iterations < cap:
            q_in[:], d_in[:] = z_out[:6], d_out
            t = 1.0
            while True:
                t_in[0] = t
                call()
                calls += 1
                trial = float(delta_out[0])
                if trial < delta or t < MIN_STEP:
                    break
                t *= 0.5
            iterations += 1
            if not trial < delta:  # no descent even for a tiny step: stalled (or at round-off)
                d_in[:], t_in[0] = 0.0, 0.0  # back to the state at q
                call()
                calls += 1
                break
            delta = trial
        delta = float(delta_out[0])
        return Descent(z_out.copy(), delta, iterations, calls, delta <= self.ftol and bool(admissible_out[0] > 0))


class Newton(LocalMethod):
    name = "newton"
    summary = "damped projected Newton on the tension-eliminated system, compiled by CasADi code generation"
    iteration_meaning = "Newton iterations (over all starts)"
    #: the total cap when the budget sets none; each start is capped by ``iterations_per_start``
    default_max_iterations = 1_000_000
    params = {
        **LocalMethod.params,
        "ftol": Param(1e-24, "a start has reached a root once Delta is below this", low=0.0, high=MAX_TOLERANCE),
        "iterations_per_start": Param(30, "Newton iterations before a start is abandoned", low=1, high=10_000),
    }

    def setup(self, robot: Robot) -> None:
        """Build (or load from the cache) the compiled kernel for this robot."""
        self._solver = NewtonSolver(robot, self.config["ftol"], self.config["iterations_per_start"])

    def solve_from(self, problem: DKProblem, z0: np.ndarray, progress: Progress) -> Outcome:
        found = self._solver.descend(z0, problem.lengths, progress.left)
        problem.record_external(nfev=found.calls, njev=found.calls)
        progress.offer(found.z, found.delta)
        progress.iteration_done(found.iterations)
        status = CONVERGED if found.root else progress.stop_reason if progress.should_stop() else FAILED
        message = f"{found.iterations} iterations, {found.calls} kernel calls, kernel Delta {found.delta:.3g}"
        return progress.outcome(message, status=status, z=found.z)
