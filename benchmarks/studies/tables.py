"""Tables of a parameter study: one row per setting, the paper's claim beside them.

Success rates come with a Wilson 95 % interval (honest for 0 or N successes out of a few tens);
times and errors as median [q1, q3]. "converged" is the paper's stop rule (Delta < 1e-4 within
the budget, verified); "accurate" is the harness's ``success`` (position and orientation within
problem.scoring's POSITION_TOLERANCE / ORIENTATION_TOLERANCE of the true pose, feasible), since a
GA can meet the stop rule millimetres from the pose.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd

from benchmarks.formats.storage import load_runs
from benchmarks.report.base import median_iqr
from benchmarks.report.render import markdown_table
from benchmarks.studies.observed_ga import read_observation
from benchmarks.studies.parameter_studies import STUDIES
from problem.scoring import ORIENTATION_TOLERANCE, POSITION_TOLERANCE

#: z of the two-sided 95 % interval
Z95 = 1.959964


def wilson_interval(successes: int, runs: int) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion (95 %)."""
    if runs == 0:
        return math.nan, math.nan
    p = successes / runs
    centre = (p + Z95**2 / (2 * runs)) / (1 + Z95**2 / runs)
    half = Z95 * math.sqrt(p * (1 - p) / runs + Z95**2 / (4 * runs**2)) / (1 + Z95**2 / runs)
    return max(0.0, centre - half), min(1.0, centre + half)


def _rate(flags: pd.Series) -> str:
    wins, runs = int(flags.astype(bool).sum()), len(flags)
    low, high = wilson_interval(wins, runs)
    return f"{wins}/{runs} ({100 * wins / runs:.0f} %, CI {100 * low:.0f}-{100 * high:.0f} %)"


def _per_case(group: pd.DataFrame) -> str:
    counts = group.groupby("case_id", sort=False)["converged"].agg(lambda f: f"{int(f.astype(bool).sum())}/{len(f)}")
    return ", ".join(f"{case} {count}" for case, count in counts.items())


def summary_table(runs: pd.DataFrame) -> pd.DataFrame:
    """One row per setting (in the order run) of a study's runs."""
    runs = runs.copy()
    for column in ("converged", "accurate"):
        runs[column] = runs[column].astype(str).str.lower() == "true"
    rows = []
    for value, group in runs.groupby("value", sort=False):
        converged = group[group["converged"]]
        observed = group[np.isfinite(group["mean_fitness_observed"].astype(float))]
        ratio = (observed["mean_fitness_observed"] / observed["best_fitness_observed"]).astype(float)
        rows.append(
            {
                group["parameter"].iloc[0]: value,
                "converged (Delta < 1e-4)": _rate(group["converged"]),
                f"accurate ({POSITION_TOLERANCE:g} m, {ORIENTATION_TOLERANCE:g} rad)": _rate(group["accurate"]),
                "generations to converge": median_iqr(converged["generations"], "{:.0f}"),
                "time to converge (s)": median_iqr(converged["wall_time"], "{:.2f}"),
                "position error when converged (m)": median_iqr(converged["position_error"], "{:.2g}"),
                "final Delta": median_iqr(group["delta"]),
                "position error (m)": median_iqr(group["position_error"], "{:.2g}"),
                "wall time per run (s)": median_iqr(group["wall_time"], "{:.2f}"),
                "ms per generation": f"{group['ms_per_generation'].median():.3f}",
                "best / mean fitness at the observed generation": (
                    f"{observed['best_fitness_observed'].median():.4g} / "
                    f"{observed['mean_fitness_observed'].median():.4g} "
                    f"(mean/best {ratio.median():.2f})"
                    if len(observed)
                    else "-"
                ),
                "converged per case": _per_case(group),
            }
        )
    return pd.DataFrame(rows)


def study_markdown(name: str, runs: pd.DataFrame, command: str) -> str:
    """The markdown page of one study: claim, budget, table."""
    study = STUDIES[name]
    seeds = runs.groupby(["value", "case_id"]).size().max()
    last = runs["observed_generation"].max()
    observed = f"{last:.0f}" if np.isfinite(last) else "-"
    lines = [
        f"# Study '{name}': paper-ga, {study.parameter} varied",
        "",
        f"**The paper's claim.** {study.claim}",
        "",
        f"**What ran.** `{command}`: {runs['case_id'].nunique()} cases (the paper case and seeded random poses of the "
        f"paper robot) x {seeds} seeds per setting, the same seeds for every setting; every other parameter at the "
        f"paper's defaults (pop 200, pc 0.7, pm 0.1, orientation-block crossover), the budget as in the command. "
        f"Fitness (1/Delta) of the population observed at generation {observed} (or the last one reached). "
        "Wall times were measured on one core of a 2-core machine shared with other jobs (under load): compare "
        "them within a table, not with other machines.",
        "",
        markdown_table(summary_table(runs)),
        "",
    ]
    return "\n".join(lines)


def study_runs(runs: pd.DataFrame, name: str) -> pd.DataFrame:
    """The rows of a study's results folder in the study's terms.

    Parameters
    ----------
    runs
        The folder's rows (:func:`benchmarks.formats.storage.load_runs`).
    name
        The study.

    Returns
    -------
    pandas.DataFrame
        One row per run with ``study, parameter, value, case_id, seed, status, converged,
        accurate, generations, delta, position_error, wall_time, ms_per_generation,
        observed_generation, best_fitness_observed, mean_fitness_observed``, in the order run.
    """
    study = STUDIES[name]
    observed = np.array([read_observation(m) for m in runs["message"]], dtype=float).reshape(-1, 3)
    iterations = runs["iterations"].astype(float)
    return pd.DataFrame(
        {
            "study": name,
            "parameter": study.parameter,
            "value": [json.loads(p).get(study.parameter) if p else None for p in runs["params"]],
            "case_id": runs["case_id"],
            "seed": runs["seed"],
            "status": runs["status"],
            "converged": runs["converged"].astype(bool),
            "accurate": runs["success"].astype(bool),
            "generations": iterations,
            "delta": runs["delta"].astype(float),
            "position_error": runs["position_error"].astype(float),
            "wall_time": runs["wall_time"].astype(float),
            "ms_per_generation": 1e3 * runs["wall_time"].astype(float) / iterations.clip(lower=1),
            "observed_generation": observed[:, 0],
            "best_fitness_observed": observed[:, 1],
            "mean_fitness_observed": observed[:, 2],
        }
    )


def write_study_tables(folder: str | Path, name: str, command: str) -> Path:
    """Write ``<study>.md`` into a study's results folder.

    Parameters
    ----------
    folder
        The folder :func:`benchmarks.studies.parameter_studies.run_study` wrote.
    name
        The study.
    command
        The command line shown as "what ran".

    Returns
    -------
    Path
        The markdown file.
    """
    folder = Path(folder)
    out = folder / f"{name}.md"
    out.write_text(study_markdown(name, study_runs(load_runs(folder), name), command))
    return out
