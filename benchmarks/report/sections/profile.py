"""Dolan-More performance profile on wall time.

For each case p and method s, t_ps is the median over the method's repeats of the time to
success (infinite for a run that failed, so t_ps is infinite when most repeats fail). The ratio
r_ps = t_ps / min_s t_ps, and rho_s(tau) is the fraction of cases with r_ps <= tau: rho_s(1) is
how often s is fastest, rho_s at large tau how often it succeeds at all.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from benchmarks.report.base import Section, finish_share_axes, method_order, new_figure, time_to_success
from benchmarks.report.styles import method_styles


def performance_ratios(runs: pd.DataFrame) -> pd.DataFrame:
    """Cases x methods table of r_ps (inf where a method failed or no method succeeded)."""
    times = runs.assign(t=time_to_success(runs)).groupby(["case_id", "method"])["t"].median().unstack("method")
    times = times[[m for m in method_order(runs) if m in times.columns]]
    best = times.min(axis=1)
    ratios = times.div(best.where(np.isfinite(best)), axis=0)
    return ratios.fillna(np.inf)


def build(runs: pd.DataFrame, meta: dict) -> Section:
    ratios = performance_ratios(runs)
    finite = ratios.to_numpy()[np.isfinite(ratios.to_numpy())]
    top = max(2.0, float(finite.max()) * 1.5) if finite.size else 2.0
    taus = np.geomspace(1.0, top, 400)
    fig, ax = new_figure()
    styles = method_styles(list(ratios.columns))
    for method in ratios.columns:
        r = np.sort(ratios[method].to_numpy())
        ax.step(taus, np.searchsorted(r, taus, side="right") / len(r), where="post", label=method, **styles[method])
    finish_share_axes(
        ax,
        "tau (time relative to the fastest method on the case)",
        "fraction of cases with ratio <= tau",
        "Performance profile on wall time (failures at infinity)",
        base=2,
    )
    text = (
        f"Over {len(ratios)} cases. A case's time for a method is the median over its repeats of the "
        "wall time to success, a failed run counting as infinite. The curve's value at tau = 1 is "
        "the share of cases where the method was fastest; its plateau is the share it solves. Each method has its "
        "own colour, dash pattern and marker, so curves that coincide stay apart."
    )
    never = [m for m in ratios.columns if not np.isfinite(ratios[m].to_numpy()).any()]
    if never:
        text += f" Never solved a case (their curves lie on 0): {', '.join(never)}."
    return Section("performance_profile", "Performance profile (time)", text, figure=fig)
