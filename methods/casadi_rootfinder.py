"""``casadi-rootfinder``: CasADi's ``rootfinder`` on the square system r(z; lengths) = 0.

The residual has n + 6 components in the 6 + n unknowns (square). :meth:`setup` builds, once
per robot, the CasADi Function (z, lengths) -> r from ``problem.model.casadi_model(robot)`` with
the lengths as a parameter input, and ``plugin`` "newton" (CasADi's own full Newton steps with
its exact Jacobian) or "kinsol" (SUNDIALS KINSOL, inexact Newton with its default strategy).
Neither knows the bounds. Starts are the shared start policy of :mod:`methods.core.local`, with 20
restarts by default: from the centre of the box the root reached often lies outside it.

The plugin's claim is its ``return_status`` ("success" / "KIN_SUCCESS" count as a claimed
convergence; ``stats()["success"]`` is shown in the message). What was found, on the paper's case
from 200 starts uniform in the box, with full Newton steps (max_iter 1000):

* newton's ``return_status`` is stale when it stops on its step-size test (abstolStep) at a
  point that is not a root: it keeps the previous call's status. A rootfinder reused across
  starts (as here: built once per robot) reported "success" at 13 non-roots (Delta ~1 to ~20,
  e.g. 7.4 after 170 steps) with ``stats()["success"]`` False; a fresh one reports "" there;
* of newton's 176 real roots, 119 lie outside the box (angles beyond the range, negative
  tensions): roots of the equations, not answers;
* kinsol reported "KIN_SUCCESS" only at roots (30 times, 22 of them outside the box) and
  failed ("KIN_MXNEWT_5X_EXCEEDED" and others) from the other 170 starts.

Every claim is checked by the one judge (:meth:`Method.solve`): a claimed success at a non-root
or outside the box is recorded as failed.

Iterations and counts: for newton one iteration is one Newton step (``iter_count``); each step
evaluates the residual and its Jacobian once, and one more evaluation checks the last point, so
nfev = njev = iter_count + 1 are recorded (from the algorithm: CasADi reports no call counts
for the plugins' internal evaluations). KINSOL's iterations and evaluations are not reported
by CasADi and its ``max_iter`` option was seen not to bind, so for kinsol one iteration is one
rootfinder call and only the final check counts as an evaluation. A call cannot be interrupted,
so newton runs in calls of at most ``CHUNK`` steps (``max_iter``), each resuming from where the
last ended (a full Newton iteration's state is z alone), with the iteration cap and the deadline
checked between calls; a rootfinder per ``max_iter`` value is built once and kept. A start gets
at most ``iterations_per_start`` steps (full Newton converges in ~5-15 steps when it converges:
from the centre of the box it wanders for hundreds), then the next start is tried.

A problem with sensors is over-determined and refused before any start, as scipy-root refuses
it (``square_only``, :meth:`methods.core.local.LocalMethod.refusal`).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from problem import model
from problem.compiled import c_name
from problem.dk import DKProblem
from problem.robot import Robot

from .core.base import CONVERGED, FAILED, Outcome, Param, Progress
from .core.local import ROOT_FINDER_RESTARTS, LocalMethod

#: the plugins' return statuses that claim a root
CLAIMS = ("success", "KIN_SUCCESS")
#: Newton steps per rootfinder call: between calls the cap and the deadline are checked
CHUNK = 20
#: KINSOL's max_iter option (its own default is 200; it was not seen to bind)
DEFAULT_KINSOL_ITERATIONS = 200


class CasadiRootfinder(LocalMethod):
    name = "casadi-rootfinder"
    summary = "CasADi rootfinder (newton, or kinsol) on the square system, built once per robot"
    iteration_meaning = "Newton steps (newton) or rootfinder calls (kinsol)"
    default_max_iterations = 1000
    square_only = True
    params = {
        "restarts": ROOT_FINDER_RESTARTS,
        "plugin": Param("newton", "CasADi rootfinder plugin", ("newton", "kinsol")),
        "abstol": Param(1e-12, "the plugin's tolerance on the residual (option abstol)", low=1e-300, high=1.0),
        "iterations_per_start": Param(
            50, "newton: most Newton steps from one start before the next", low=1, high=10**6
        ),
    }

    def setup(self, robot: Robot) -> None:
        cm = model.casadi_model(robot)
        self._residual = ca.Function("dk_residual", [cm.z, cm.lengths], [cm.residual_expr])
        self._solvers: dict[int, ca.Function] = {}
        self._robot = robot

    def _solver(self, max_iter: int) -> ca.Function:
        """The rootfinder with the iteration limit ``max_iter`` (built on first use)."""
        if max_iter not in self._solvers:
            options = {"error_on_fail": False, "abstol": self.config["abstol"], "max_iter": max_iter}
            if self.config["plugin"] == "kinsol":
                options["disable_internal_warnings"] = True  # KINSOL's failure flags are in the status
            name = c_name("dk_root", self._robot.name, str(max_iter))
            self._solvers[max_iter] = ca.rootfinder(name, self.config["plugin"], self._residual, options)
        return self._solvers[max_iter]

    def solve_from(self, problem: DKProblem, z0: np.ndarray, progress: Progress) -> Outcome:
        plugin = self.config["plugin"]
        z = np.asarray(z0, dtype=float)
        steps_left = self.config["iterations_per_start"]
        while True:
            if progress.should_stop():
                return progress.outcome(f"{plugin}: stopped at {progress.stop_reason}")
            # newton resumes from where the last chunk of steps ended (its state is z alone)
            limit = min(progress.left, steps_left, CHUNK) if plugin == "newton" else DEFAULT_KINSOL_ITERATIONS
            solver = self._solver(limit)
            z = np.asarray(solver(z, problem.lengths), dtype=float).reshape(-1)
            stats = solver.stats()
            steps = int(stats["iter_count"]) if plugin == "newton" else 1
            if plugin == "newton":
                problem.record_external(nfev=steps + 1, njev=steps + 1)
            r = problem.residual(z)
            progress.offer(z, r @ r)
            progress.iteration_done(steps)
            steps_left -= steps
            status = stats["return_status"]
            if plugin != "newton" or status != "max_iteration_reached" or steps_left <= 0:
                break
        message = f"{plugin}: {status} (stats success={stats['success']})"
        return progress.outcome(message, status=CONVERGED if status in CLAIMS else FAILED, z=z)
