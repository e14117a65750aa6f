"""``homotopy``: the all-equilibria oracle used as a DK method.

Every equilibrium for the case's lengths comes from parameter homotopy continuation
(:func:`problem.equilibria.all_equilibria`: the stored start roots of the all-taut system and of
every subset with one or two slack cables, tracked to the target lengths). The answer is the
stable, feasible equilibrium inside the problem's bounds; where there are several, the one of
lowest potential energy (the pose a platform settles in from rest), the others' count in the
message. An iteration is one homotopy path tracked: a cap below the paths of the all-taut system
stops before tracking, a cap below all paths drops the slack subsets; the deadline is checked
before every step of the tracker. The answer may have slack
cables, so it is judged slack-aware (complementarity residual) as ``energy-ipopt`` is. On a
sagging robot the stored roots are its straight cables' and each is followed to the cables'
weight (:mod:`problem.equilibria.sagging`); the ranking by energy is the platform's alone.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from problem.dk import DKProblem
from problem.energy import potential_energy
from problem.robot import Robot

from .core.base import CONVERGED, FAILED, MAX_ITERATIONS, TIME_LIMIT, Method, MethodError, Outcome, Param, Progress

if TYPE_CHECKING:
    from problem.equilibria import Equilibrium

# problem.equilibria (scipy.linalg, ~0.15 s) is imported where a solve needs it, so that listing
# the methods stays quick


class Homotopy(Method):
    name = "homotopy"
    summary = "every equilibrium by parameter homotopy from stored start roots; the stable one of lowest energy"
    iteration_meaning = "homotopy paths tracked"
    default_max_iterations = 1_000_000
    slack_aware = True
    params = {"slack": Param(True, "also track the subsets with one or two slack cables")}

    def setup(self, robot: Robot) -> None:
        """Load every start system (and refuse a robot without stored ones: computing them takes
        minutes, see ``python3 -m problem.equilibria.regenerate``)."""
        from problem.equilibria.cable_models import missing_oracle_start_systems, oracle_start_system, polynomial_model
        from problem.equilibria.polynomial import check_supported
        from problem.equilibria.startdata import cable_subsets

        # the stored roots are the polynomial model's: a pulley robot's point anchors, a sagging
        # robot's straight cables (problem.equilibria follows them out to the robot's own model)
        model = polynomial_model(robot)
        check_supported(model)
        missing = missing_oracle_start_systems(model)
        if missing:
            raise MethodError(
                f"method 'homotopy': robot '{robot.name}' has no stored start roots for {len(missing)} cable "
                "subset(s); compute them first with: python3 -m problem.equilibria.regenerate ROBOT.toml"
            )
        for cables in cable_subsets(model):
            oracle_start_system(model, cables)

    def run(self, problem: DKProblem, rng: np.random.Generator, progress: Progress) -> Outcome:
        from problem.equilibria import all_equilibria

        robot = problem.robot
        centre = problem.bounds.lower + problem.bounds.width / 2
        progress.offer(centre, float(problem.batch_delta(centre[None])[0]))  # the answer until one is found
        slack = self._affordable_subsets(robot, progress.left)
        if slack is None:
            return progress.outcome(f"an iteration cap of {progress.max_iterations} paths is below the "
                                    "all-taut system's start roots; nothing tracked", status=MAX_ITERATIONS)
        found = all_equilibria(robot, problem.lengths, slack=slack, stop=progress.should_stop)
        progress.iteration_done(sum(c.paths_tracked for c in found.certificates))
        candidates = [s for s in found.solutions if s.stable and s.feasible and problem.bounds.contains(s.z)]
        if found.interrupted:
            lowest = min(candidates, key=lambda s: potential_energy(robot, s.z)) if candidates else None
            return progress.outcome(f"time limit reached while tracking ({len(candidates)} stable equilibria in "
                                    "bounds among the paths finished)", status=TIME_LIMIT,
                                    z=None if lowest is None else lowest.z)
        if not candidates:
            return progress.outcome(f"no stable, feasible equilibrium in bounds among the {len(found.solutions)} "
                                    "equilibria found", status=FAILED)
        best = min(candidates, key=lambda s: potential_energy(robot, s.z))
        progress.offer(best.z, float(problem.batch_delta(best.z[None])[0]))
        return progress.outcome(self._message(best, candidates, found.complete, slack),
                                status=CONVERGED if progress.should_stop(solved=True) else MAX_ITERATIONS, z=best.z)

    def _affordable_subsets(self, robot: Robot, left: int) -> bool | None:
        """Whether the slack subsets fit in ``left`` paths (None: not even the all-taut system)."""
        from problem.equilibria.cable_models import oracle_start_system, polynomial_model
        from problem.equilibria.startdata import cable_subsets

        subsets = cable_subsets(robot) if self.config["slack"] else cable_subsets(robot, 0)
        model = polynomial_model(robot)
        paths = [len(oracle_start_system(model, cables).solutions) for cables in subsets]
        if paths[0] > left:
            return None
        return self.config["slack"] and sum(paths) <= left

    @staticmethod
    def _message(best: Equilibrium, candidates: list[Equilibrium], complete: bool, slack: bool) -> str:
        slack_cables = [i + 1 for i, taut in enumerate(best.taut) if not taut]
        parts = [f"lowest-energy stable equilibrium in bounds; {len(candidates) - 1} other(s)"]
        if slack_cables:
            parts.append(f"slack cable(s) {slack_cables}")
        if not slack:
            parts.append("slack subsets not tracked")
        if not complete:
            parts.append("oracle certificate incomplete")
        return "; ".join(parts)
