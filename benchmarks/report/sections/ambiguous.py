"""An ambiguous case's equilibria side by side, and which of them the runs reached.

A case of the ``ambiguous`` scenario (:func:`problem.scenarios.ambiguous_cases`) has two or more
stable, feasible, in-bounds equilibria for its lengths; any of them scores as success. The case's
lengths come from the suite the folder ran (a bundled suite, or the case file its command named,
either only if its content hash is the one meta.json records); its equilibria from the
all-equilibria oracle. The case drawn is the first one whose runs reached the most distinct
equilibria, so the picture shows the choice the methods really made.
"""

from __future__ import annotations

import json

import numpy as np
import pandas as pd

from benchmarks.report.base import Section, new_figure
from benchmarks.report.robot_drawing import draw_platform, draw_robot
from benchmarks.report.suite_source import ran_suite
from benchmarks.suites.loading import Suite
from problem import model, scoring
from problem.energy import potential_energy
from problem.equilibria import Equilibrium, all_equilibria
from problem.poses import Case
from problem.robot import Robot

#: the scenario whose cases this section draws
SCENARIO = "ambiguous"

TEXT = (
    "A case of the `ambiguous` scenario: for the same cable lengths the platform can rest in each of "
    "these stable, feasible, in-bounds equilibria (all the oracle finds; dashed grey: a slack cable), "
    "and an answer reaching any of them scores as success. Below each, a close-up of the platform. "
    "The table gives each equilibrium, its potential energy (the case's stored truth is the lowest) and "
    "the runs that reached it (within the success tolerances), with their methods."
)


def _answer(z: object) -> np.ndarray:
    values = np.asarray(json.loads(z) if isinstance(z, str) and z else [], dtype=float)
    return values if values.size >= 6 and np.all(np.isfinite(values)) else np.empty(0)


def reached(runs: pd.DataFrame, equilibria: list[Equilibrium]) -> list[pd.DataFrame]:
    """For each equilibrium, the runs whose feasible answer lies within the success tolerances of it."""
    hits: list[list[int]] = [[] for _ in equilibria]
    for index, row in runs.iterrows():
        z = _answer(row["z"])
        if not z.size or not bool(row["feasible"]):
            continue
        for k, e in enumerate(equilibria):
            if scoring.true_pose_reached(scoring.position_error(z, e.z), scoring.orientation_error(z, e.z), True):
                hits[k].append(index)
                break
    return [runs.loc[h] for h in hits]


def equilibrium_row(robot: Robot, k: int, e: Equilibrium, truth: np.ndarray, runs: pd.DataFrame, total: int) -> dict:
    """One table row: the equilibrium, its energy, whether it is the stored truth, who reached it."""
    degrees = np.degrees(e.z[3:6])
    slack = [str(i) for i, taut in enumerate(e.taut, start=1) if not taut]
    return {
        "equilibrium": k,
        "X, Y, Z (m)": ", ".join(f"{v:.3f}" for v in e.z[:3]),
        "theta, phi, psi (deg)": ", ".join(f"{v:.1f}" for v in degrees),
        "tensions (N)": ", ".join(f"{v:.1f}" for v in e.tensions),
        "slack cables": ", ".join(slack) or "-",
        "energy (J)": f"{potential_energy(robot, e.z):.2f}",
        "stored truth": "yes" if np.allclose(e.z[:6], truth[:6], atol=1e-6) else "",
        "runs reaching it": f"{len(runs)} of {total}",
        "methods": ", ".join(dict.fromkeys(runs["method"])) or "-",
    }


def _chosen(runs: pd.DataFrame, suite: Suite) -> tuple[Case, list[Equilibrium], list[pd.DataFrame]] | None:
    """The ambiguous case of the runs whose runs reached the most distinct equilibria (first on ties)."""
    best, cases = None, {case.case_id: case for case in suite.cases}
    for case_id in dict.fromkeys(runs.loc[runs["scenario"] == SCENARIO, "case_id"]):
        case, robot = cases[case_id], suite.robot_of(case_id)
        equilibria = all_equilibria(robot, case.lengths).physical
        hits = reached(runs[runs["case_id"] == case_id], equilibria)
        spread = sum(not h.empty for h in hits)
        if len(equilibria) >= 2 and (best is None or spread > best[0]):
            best = (spread, (case, equilibria, hits))
    return None if best is None else best[1]


def build(runs: pd.DataFrame, meta: dict) -> Section | None:
    if "scenario" not in runs.columns or not (runs["scenario"] == SCENARIO).any():
        return None
    suite = ran_suite(meta)
    if suite is None:
        return Section("ambiguous", "An ambiguous case", "The runs include ambiguous cases, but the suite they "
                       "ran (with the content hash meta.json records) cannot be read any more, so their "
                       "lengths are unknown and their equilibria are not drawn.")
    chosen = _chosen(runs, suite)
    if chosen is None:
        return None
    case, equilibria, hits = chosen
    robot = suite.robot_of(case.case_id)
    total = int((runs["case_id"] == case.case_id).sum())
    fig, _ = new_figure(4.6 * len(equilibria), 8.5)
    fig.clf()
    for k, e in enumerate(equilibria, start=1):
        ax = fig.add_subplot(2, len(equilibria), k, projection="3d")
        draw_robot(ax, robot, e.z, taut=e.taut)
        tilt = np.degrees(np.arccos(np.clip(model.rotation_matrix(e.z[3:6]).reshape(3, 3)[2, 2], -1.0, 1.0)))
        ax.set_title(f"equilibrium {k}: tilt {tilt:.0f} deg, {len(hits[k - 1])} of {total} runs", fontsize="medium")
        draw_platform(fig.add_subplot(2, len(equilibria), len(equilibria) + k, projection="3d"), robot, e.z, e.taut)
    handles = {label: handle for ax in fig.axes for handle, label in zip(*ax.get_legend_handles_labels(), strict=True)}
    fig.legend(handles.values(), handles.keys(), loc="lower center", ncol=len(handles), fontsize="small")
    fig.suptitle(f"case {case.case_id}: lengths " + ", ".join(f"{v:.3f}" for v in case.lengths) + " m")
    fig.tight_layout(rect=(0, 0.04, 1, 1))
    table = pd.DataFrame([equilibrium_row(robot, k, e, case.truth, h, total)
                          for k, (e, h) in enumerate(zip(equilibria, hits, strict=True), start=1)])
    return Section("ambiguous", "An ambiguous case", TEXT, table=table, figure=fig)
