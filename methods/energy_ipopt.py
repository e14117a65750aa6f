"""``energy-ipopt``: the realised equilibrium as the minimum of potential energy, with IPOPT.

min m g z_G(q) subject to |L_i(q)|^2 <= l_i^2 and the pose box (:class:`problem.energy.EnergyNLP`,
built once per robot in :meth:`setup` with the lengths as parameters). Tensions come from the
constraint multipliers, f_i = 2 lambda_i l_i, and slack cables get f_i = 0. Unlike the paper's
all-taut equations this also answers lengths at which a cable hangs slack, so success is judged
by the complementarity residual of :func:`problem.energy.complementarity_residual` (taut: length
residual; slack: only a stretch counts; wrench balance always): the method is ``slack_aware``.

Sagging cables (Irvine's elastic catenary; the unknowns z = [q, H_1..H_n, V_1..V_n]) never go
slack: the NLP is then :class:`problem.energy.SaggingEnergyNLP`, the minimum of the total
potential energy (the platform's, each catenary's strain energy and its own weight's) over q, H
and V subject to each cable's two span rows, so that its stationarity is the wrench balance and
the answer is judged by the model's plain residual. Each start's forces are those of straight
cables along the chords at its pose (:func:`problem.energy.straight_forces`), whatever the start's
own entries for them. Sensors are refused on sagging robots (the sensor models do not cover them).

Starts: the shared start policy of :mod:`methods.core.local` (``start``, ``restarts``), where the
deterministic start is :func:`problem.energy.hanging_start` (level, below the anchors' centroid,
no cable stretched). Every start is solved (a local minimum is not necessarily the lowest one);
the answer is the lowest-energy one among those that pass the judge, else the lowest-residual
one. One iteration is one IPOPT iteration, summed over the starts (one history point per
start); nfev / njev are IPOPT's own calls of the constraint function and its Jacobian.

With sensors (``problem.measurements``, docs/sensors.md) the pose sensors (swivel, wrap, roll,
pitch, yaw) enter as a penalty that picks the equilibrium: each start is first solved for
min z_G + (``sensor_weight`` / 2) chi^2_pose (:class:`SensorPenalty`; chi^2_pose the weighted
misfit of those readings, ``sensor_weight`` in metres of height per unit of chi^2), which draws
it into the basin of the equilibrium the sensors see, then polished without the penalty, so the
answer is an exact equilibrium of the measured lengths (the truth itself when the readings are
exact). Load cells cannot enter the penalty (the tensions are multipliers, not variables); they
and the pose sensors rank the solved starts by the chi-square of the weighted residual instead
of the energy. Such an answer is judged as an equilibrium of the measured lengths (the slack-aware
rule above), not as a least-squares estimate: it fits the lengths exactly and does not spread
their noise over the other sensors as ``wls`` does.
"""

from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np

from problem import sensors
from problem.dk import DKProblem
from problem.energy import EnergyNLP, EnergyResult, SaggingEnergyNLP, hanging_start
from problem.robot import Robot
from problem.scoring import Verdict, verdict

from .core.base import (
    CONVERGED,
    FAILED,
    MAX_ITERATIONS,
    MAX_TOLERANCE,
    TIME_LIMIT,
    Method,
    MethodError,
    Outcome,
    Param,
    Progress,
)
from .core.local import START_PARAMS, start_points

_IPOPT_STATUS = {
    "Solve_Succeeded": CONVERGED,
    "Solved_To_Acceptable_Level": CONVERGED,
    "Maximum_Iterations_Exceeded": MAX_ITERATIONS,
    "Maximum_WallTime_Exceeded": TIME_LIMIT,
    "Maximum_CpuTime_Exceeded": TIME_LIMIT,
}
#: IPOPT's wall-time cap when the budget sets no time limit (s)
NO_TIME_LIMIT = 1e6
#: the quantities of the sensor penalty: those that depend on the pose alone
POSE_QUANTITIES = ("swivel", "wrap", "roll", "pitch", "yaw")


class SensorPenalty(EnergyNLP):
    """min z_G(q) + (weight / 2) |r_pose(q)|^2 s.t. the cable constraints of :class:`EnergyNLP`:
    r_pose the pose sensors' rows of the weighted residual (:func:`problem.sensors.casadi_functions`
    at z = [q, 0], the other rows weighted 0), readings and weights as parameters beside the lengths.

    Parameters
    ----------
    robot
        The robot.
    measured
        The problem's quantities (:attr:`problem.sensors.Measurements.quantities`).
    weight
        Metres of height one unit of chi^2 costs.
    tol
        IPOPT's tolerance.
    """

    def __init__(self, robot: Robot, measured: tuple[str, ...], weight: float, tol: float):
        super().__init__(robot, tol)
        residual, _ = sensors.casadi_functions(robot, measured)
        y, w = ca.SX.sym("y", residual.size1_in(1)), ca.SX.sym("w", residual.size1_in(2))
        q = self._nlp["x"]
        r = residual(ca.vertcat(q, ca.SX.zeros(robot.n_cables)), y, w)
        self._nlp = {**self._nlp, "f": self._nlp["f"] + weight / 2 * ca.sumsqr(r),
                     "p": ca.vertcat(self._nlp["p"], y, w)}
        rows = [np.full(sensors.quantity_size(k, robot.n_cables), float(k in POSE_QUANTITIES)) for k in measured]
        self._mask = np.concatenate([*rows, np.zeros(6)])  # 1 on the pose sensors' rows, 0 on the others

    def pose(self, problem: DKProblem, start: np.ndarray, max_iter: int, max_wall_time: float) -> EnergyResult:
        """The penalised minimum from ``start`` (6,) for the problem's lengths and readings (the
        tensions of the result are not meaningful: the penalty is no cable force)."""
        m = problem.measurements
        parameters = np.concatenate([problem.lengths, m.vector(problem.lengths), m.weights(problem.robot) * self._mask])
        lower, upper = self.robot.bounds.lower[:6], self.robot.bounds.upper[:6]
        solver = self._solver(int(max_iter), float(max_wall_time))
        out = solver(x0=np.clip(start, lower, upper), p=parameters, lbx=lower, ubx=upper, lbg=-np.inf, ubg=0.0)
        stats = solver.stats()
        return EnergyResult(
            pose=np.array(out["x"], dtype=float).reshape(-1), tensions=np.zeros(self.robot.n_cables),
            energy=self.robot.weight * float(out["f"]), iterations=int(stats.get("iter_count", 0)),
            solved=bool(stats.get("success", False)), status=str(stats.get("return_status", "unknown")),
            nfev=int(stats.get("n_call_nlp_g", 0)), njev=int(stats.get("n_call_nlp_jac_g", 0)),
        )


class EnergyIpopt(Method):
    name = "energy-ipopt"
    summary = (
        "minimum potential energy s.t. |L_i| <= l_i (slack cables allowed), CasADi/IPOPT, tensions from multipliers"
    )
    iteration_meaning = "IPOPT iterations, summed over the starts"
    default_max_iterations = 500  # a solve needs ~10-40
    cap_param = "max_iterations"
    tolerance = 1e-12
    slack_aware = True
    params = {
        **START_PARAMS,
        "ipopt_tol": Param(1e-12, "IPOPT's convergence tolerance (> 0)", low=1e-300, high=1.0),
        "tol": Param(
            1e-12,
            "converged when the square sum of the complementarity residual is below this",
            low=0.0,
            high=MAX_TOLERANCE,
        ),
        "sensor_weight": Param(
            0.01, "with sensors: metres of height one unit of the pose sensors' chi-square costs in the guiding solve "
            "(0: no guiding solve)", low=0.0, high=1e6,
        ),
    }

    def setup(self, robot: Robot) -> None:
        nlp = SaggingEnergyNLP if robot.cables.sagging else EnergyNLP
        self._nlp = nlp(robot, tol=self.config["ipopt_tol"])
        self._penalties: dict[tuple[str, ...], SensorPenalty] = {}

    def judge(self, problem: DKProblem, z: np.ndarray) -> Verdict:
        """The slack-aware verdict on the measured lengths, with or without sensors (module docstring)."""
        return verdict(problem.robot, z, problem.lengths, self.tol, slack_aware=True, bounds=problem.bounds)

    def _guided(self, problem: DKProblem, start: np.ndarray, max_iter: int, wall_cap: float) -> EnergyResult:
        """One start: the penalised solve when the problem has pose sensors (module docstring),
        then the energy minimum from where it ended, the counts of both summed."""
        m = problem.measurements
        guide = None
        if m is not None and self.config["sensor_weight"] > 0 and set(m.quantities) & set(POSE_QUANTITIES):
            if m.quantities not in self._penalties:
                self._penalties[m.quantities] = SensorPenalty(
                    problem.robot, m.quantities, self.config["sensor_weight"], self.config["ipopt_tol"])
            guide = self._penalties[m.quantities].pose(problem, start, max_iter, wall_cap)
            start, max_iter = guide.pose, max(max_iter - guide.iterations, 1)
        result = self._nlp.solve(problem.lengths, start, max_iter=max_iter, max_wall_time=wall_cap)
        if guide is None:
            return result
        return dataclasses.replace(result, iterations=result.iterations + guide.iterations,
                                   nfev=result.nfev + guide.nfev, njev=result.njev + guide.njev)

    def _misfit(self, problem: DKProblem, z: np.ndarray) -> float:
        """The chi-square of the weighted residual at z (how well the sensors agree with it)."""
        r = sensors.weighted_residuals(problem.robot, z, problem.lengths, problem.measurements)
        return float(r @ r)

    def run(self, problem: DKProblem, rng: np.random.Generator, progress: Progress) -> Outcome:
        sagging = problem.robot.cables.sagging
        if sagging and problem.measurements is not None:
            raise MethodError(f"method '{self.name}' takes no sensors on robot '{problem.robot.name}': the sensor "
                              "models do not cover sagging cables")
        with progress.paused():
            hanging = np.concatenate([hanging_start(problem.robot, problem.lengths),
                                      np.zeros(problem.n_unknowns - 6)])
            starts = start_points(problem, rng, self.config, hanging)
        wall_cap = NO_TIME_LIMIT if progress.time_limit is None else min(progress.time_limit, NO_TIME_LIMIT)
        best: tuple[tuple[bool, float], EnergyResult] | None = None
        status = FAILED
        for start in starts:
            if best is not None and progress.should_stop():
                if best[0][0]:  # nothing solved yet: the limit is the verdict
                    status = progress.stop_reason
                break
            result = self._guided(problem, start[:6], progress.left, wall_cap)
            problem.record_external(result.nfev, result.njev)
            with progress.paused():
                judged = self.judge(problem, result.z)
                fit = result.energy if problem.measurements is None else self._misfit(problem, result.z)
            solved = result.solved and judged.judged_delta < self.tol
            rank = (not solved, fit if solved else judged.judged_delta)
            if best is None or rank < best[0]:
                best = (rank, result)
                status = _IPOPT_STATUS.get(result.status, FAILED)
            progress.offer(result.z, judged.judged_delta)
            progress.iteration_done(result.iterations)
        result = best[1]
        if sagging:  # the tensions are H and V, and a catenary hangs, never slack
            return Outcome(result.z, status, f"IPOPT: {result.status}; total potential energy {result.energy:.6g} J")
        slack = int(np.sum(result.tensions == 0))
        message = f"IPOPT: {result.status}; energy {result.energy:.6g} J; {slack} slack cable(s)"
        return Outcome(result.z, status, message)
