"""``casadi-ipopt``: IPOPT through CasADi on the problem's own symbolic residual.

The NLP is built once per robot in :meth:`setup` from ``problem.model.casadi_model(robot)``
with the given lengths as NLP parameters, so one compiled solver serves every case of a robot.
Two formulations (parameter ``formulation``):

* "least-squares": minimise Delta = r . r subject to the bounds on z;
* "equality": find z with r(z) = 0 (n + 6 equality constraints, objective 0) inside the bounds.

A problem with sensors (``problem.measurements``, docs/sensors.md) is the weighted estimation
problem; its NLP is built on first use per robot and quantity set from
:func:`problem.sensors.casadi_functions`, with the readings and weights as parameters:

* "least-squares": minimise the chi-square r_w . r_w of the whole weighted residual (readings
  over their sigma, the balance weighted as exact), as ``wls`` does;
* "equality": minimise the readings' part of r_w . r_w subject to the 6 balance rows = 0 (the
  statics as exact constraints). Its estimate differs from the least-squares one by the balance
  error that one allows (measured on three noisy IRMA4U cases with IRMA-LAB's noise: by 1e-6 to
  4e-6 m and 1e-5 to 3e-5 rad), so the judge, which weights the statics as exact to 1e-4 m g, still
  sees a Gauss-Newton step take 3e-4 to 3e-3 off its chi-square and may call it failed.

IPOPT is silent (print_level 0, sb yes, no timing print). One iteration is one IPOPT iteration.
The iteration cap and the deadline are enforced by an IPOPT iteration callback that asks IPOPT to
stop when the run's meter says so (so one solver per robot serves every budget). The method's own
stop rule: IPOPT's Solve_Succeeded or Solved_To_Acceptable_Level, or Search_Direction_Becomes_Too_Small
(a step below machine precision) at an answer within the method's tolerance
(:meth:`Method.stalled_status`); the verdict then confirms the claim or refuses it (:meth:`Method.solve`).

Evaluation counts come from CasADi's call counters in ``solver.stats()`` and are recorded with
``problem.record_external``: nfev = n_call_nlp_f + n_call_nlp_g (each evaluates the residual),
njev = n_call_nlp_grad_f + n_call_nlp_jac_g (each needs its Jacobian); Hessian-of-Lagrangian
evaluations (n_call_nlp_hess_l) are second derivatives and are not counted as either.

History: the iteration callback offers each iterate with the Delta IPOPT already evaluated there:
the objective plus the constraints' squares, f + g . g (Delta, or with sensors the chi-square).
IPOPT does not report evaluations per iteration, so the history's nfev spreads the start's
counted evaluations evenly over its iterations (an estimate).
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

from problem import model, sensors
from problem.compiled import c_name
from problem.dk import DKProblem
from problem.robot import Robot

from .core.base import CONVERGED, FAILED, MAX_ITERATIONS, Outcome, Param, Progress
from .core.local import LocalMethod

_STATUS = {
    "Solve_Succeeded": CONVERGED,
    "Solved_To_Acceptable_Level": CONVERGED,
    "Maximum_Iterations_Exceeded": MAX_ITERATIONS,
}
#: IPOPT's stop at a step below machine precision: converged when the answer meets the method's tolerance
_STALLED = "Search_Direction_Becomes_Too_Small"
#: positions of the iterate, the objective and the constraints among an iteration callback's inputs
_X, _F, _G = (ca.nlpsol_out().index(name) for name in ("x", "f", "g"))


class _Watch(ca.Callback):
    """IPOPT iteration callback: offers each iterate to the run's meter, counts the iterations
    after IPOPT's iteration 0 (the start), and asks IPOPT to stop when the meter says so."""

    def __init__(self, robot: Robot, n_constraints: int):
        ca.Callback.__init__(self)
        self.sizes = {"x": robot.n_unknowns, "lam_x": robot.n_unknowns, "g": n_constraints, "lam_g": n_constraints}
        self.progress: Progress | None = None
        self.at_start = True
        self.construct("dk_watch", {})

    def get_n_in(self) -> int:
        return ca.nlpsol_n_out()

    def get_n_out(self) -> int:
        return 1

    def get_name_in(self, i: int) -> str:
        return ca.nlpsol_out(i)

    def get_name_out(self, i: int) -> str:
        return "ret"

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        name = ca.nlpsol_out(i)
        if name == "f":
            return ca.Sparsity.scalar()
        return ca.Sparsity.dense(self.sizes[name]) if name in self.sizes else ca.Sparsity(0, 0)

    def eval(self, arg: list) -> list[int]:
        constraints = np.asarray(arg[_G], dtype=float).reshape(-1)
        delta = float(arg[_F]) + float(constraints @ constraints)
        self.progress.offer(np.asarray(arg[_X], dtype=float).reshape(-1), delta)
        if not self.at_start:
            self.progress.iteration_done()
        self.at_start = False
        return [int(self.progress.should_stop())]


class CasadiIpopt(LocalMethod):
    name = "casadi-ipopt"
    summary = "IPOPT via CasADi: NLP built once per robot, lengths as parameters, least-squares or equality form"
    iteration_meaning = "IPOPT iterations"
    default_max_iterations = 500
    cap_param = "max_iterations"
    params = {
        "formulation": Param(
            "least-squares",
            "minimise Delta with bounds, or r = 0 as equality constraints",
            ("least-squares", "equality"),
        ),
        "ipopt_tol": Param(1e-16, "IPOPT's convergence tolerance (option tol, > 0)", low=1e-300, high=1.0),
    }

    def setup(self, robot: Robot) -> None:
        cm = model.casadi_model(robot)
        nlp = {"x": cm.z, "p": cm.lengths}
        if self.config["formulation"] == "least-squares":
            nlp["f"] = ca.sumsqr(cm.residual_expr)
        else:
            nlp["f"], nlp["g"] = ca.SX(0), cm.residual_expr
        self._robot, self._weighted = robot, {}
        self._plain = self._nlpsol(robot, c_name("dk", robot.name), nlp)

    def _nlpsol(self, robot: Robot, name: str, nlp: dict[str, Any]) -> tuple[ca.Function, _Watch]:
        """IPOPT on ``nlp`` (silent, ``ipopt_tol``) and its iteration callback."""
        watch = _Watch(robot, int(nlp["g"].numel()) if "g" in nlp else 0)
        options = {
            "print_time": False,
            "ipopt.print_level": 0,
            "ipopt.sb": "yes",
            "ipopt.tol": self.config["ipopt_tol"],
            "ipopt.max_iter": 1_000_000,
            "iteration_callback": watch,
        }
        return ca.nlpsol(name, "ipopt", nlp, options), watch

    def _weighted_nlp(self, measured: tuple[str, ...]) -> tuple[ca.Function, _Watch]:
        """The solver of the weighted estimation problem of the quantities ``measured`` (module
        docstring) for the robot of :meth:`setup`, built on first use; parameters [y; w]."""
        if measured not in self._weighted:
            robot = self._robot
            residual, _ = sensors.casadi_functions(robot, measured)
            z = ca.SX.sym("z", robot.n_unknowns)
            y, w = ca.SX.sym("y", residual.size1_in(1)), ca.SX.sym("w", residual.size1_in(2))
            r = residual(z, y, w)
            nlp = {"x": z, "p": ca.vertcat(y, w)}
            if self.config["formulation"] == "least-squares":
                nlp["f"] = ca.sumsqr(r)
            else:
                nlp["f"], nlp["g"] = ca.sumsqr(r[:-6]), r[-6:]
            name = c_name("dk_" + "_".join(measured), robot.name)
            self._weighted[measured] = self._nlpsol(robot, name, nlp)
        return self._weighted[measured]

    def solve_from(self, problem: DKProblem, z0: np.ndarray, progress: Progress) -> Outcome:
        m = problem.measurements
        if m is None:
            (solver, watch), parameters = self._plain, problem.lengths
        else:
            (solver, watch) = self._weighted_nlp(m.quantities)
            parameters = np.concatenate([m.vector(problem.lengths), m.weights(problem.robot)])
        watch.progress, watch.at_start = progress, True
        bounds = {"lbx": problem.bounds.lower, "ubx": problem.bounds.upper}
        if watch.sizes["g"]:
            bounds.update(lbg=0.0, ubg=0.0)
        points_before = len(progress.history)
        result = solver(x0=z0, p=parameters, **bounds)
        stats = solver.stats()
        progress.record_external(
            nfev=stats["n_call_nlp_f"] + stats["n_call_nlp_g"],
            njev=stats["n_call_nlp_grad_f"] + stats["n_call_nlp_jac_g"],
            since=points_before,
        )
        z = np.asarray(result["x"], dtype=float).reshape(-1)
        returned = stats["return_status"]
        status = progress.stop_reason or _STATUS.get(returned)
        if status is None:
            status = self.stalled_status(problem, z, progress) if returned == _STALLED else FAILED
        return progress.outcome(f"IPOPT: {returned}", status=status, z=z)
