"""The performance figures against their targets, computed from ONE pytest-benchmark JSON (one run).

* paper-ga vs PyGAD: the cost of one generation at population 200, (t(11) - t(1)) / 10 from the
  capped runs of test_ga_run, and its ratio (target: paper-ga >= 50x faster);
* newton: the median solve of the paper case (Method.solve and the fast path), its ratio to
  scipy-lsq, and what the Python loop's step-kernel calls alone cost (calls per solve x the
  median of one QR step kernel call through ctypes), which the one-call solve avoids;
* newton's one-call C solve (bench_newton.py): the paper case (target <= 5 us), the standard
  suite (median <= 10 us) side by side with ``least_squares(method="lm")`` on compiled kernels
  (median ratio >= 150x), a batch (>= 200,000 paper-case solves per second), a tracking step,
  and the real robots' cable models against their ideal twins (CPU time ratio <= 2x);
* the harness (bench_harness.py): overhead per run (target <= 1 ms) and the parallel
  efficiency of 2 workers on the quick suite, T1 / (2 T2) (target >= 90 %).

Run ``python3 -m benchmarks.perf.figures [FILE.json]`` (default: the newest saved baseline,
``results/benchmarks/<machine>/NNNN_*.json``); the benchmark suite prints the same lines.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

GA_TARGET = 50.0
OVERHEAD_TARGET = 1e-3
EFFICIENCY_TARGET = 0.9
ONE_CALL_TARGET = 5e-6
SUITE_TARGET = 10e-6
LM_RATIO_TARGET = 150.0
BATCH_RATE_TARGET = 200_000
MODEL_RATIO_TARGET = 2.0


def _by_figure(results: dict) -> dict[tuple, dict]:
    """(figure, method, variant) -> the benchmark's stats + extra_info; the variant tells a figure's
    parametrised benchmarks apart (their generations, jobs or robot)."""
    table = {}
    for bench in results.get("benchmarks", []):
        info = bench.get("extra_info", {})
        key = (info.get("figure"), info.get("method"), info.get("generations") or info.get("jobs") or info.get("robot"))
        table[key] = {**bench["stats"], **info}
    return table


def _us(seconds: float) -> str:
    return f"{seconds * 1e6:.1f} us" if seconds < 1e-3 else f"{seconds * 1e3:.2f} ms"


def ga_generation_costs(table: dict) -> dict[str, float]:
    """Median cost of one generation per GA method (seconds)."""
    costs = {}
    for (figure, method, generations), stats in table.items():
        if figure == "ga-run" and generations == 1 and ("ga-run", method, 11) in table:
            costs[method] = (table[("ga-run", method, 11)]["median"] - stats["median"]) / 10
    return costs


def figure_lines(results: dict) -> list[str]:
    """Human-readable figures; a figure whose benchmarks are missing says so."""
    table = _by_figure(results)
    lines = []
    costs = ga_generation_costs(table)
    for method, cost in sorted(costs.items()):
        lines.append(f"one generation at population 200, {method}: {_us(cost)} (median)")
    if "paper-ga" in costs and "pygad" in costs:
        ratio = costs["pygad"] / costs["paper-ga"]
        verdict = _verdict(ratio >= GA_TARGET)
        lines.append(
            f"paper-ga generation is {ratio:.1f}x faster than a PyGAD generation ({verdict} the {GA_TARGET:g}x target)"
        )
    else:
        lines.append("GA generation ratio: missing (need test_ga_run of paper-ga and pygad)")
    solve = {method: stats for (figure, method, _), stats in table.items() if figure == "local-solve"}
    fast = table.get(("newton-fast-path", None, None))
    kernel = table.get(("newton-kernel", None, None))
    for method, stats in sorted(solve.items()):
        median, iqr = _us(stats["median"]), _us(stats["iqr"])
        lines.append(f"local solve of the paper case, {method} (Method.solve): {median} median, IQR {iqr}")
    if fast:
        median, iqr = _us(fast["median"]), _us(fast["iqr"])
        lines.append(f"newton fast path (NewtonSolver.solve): {median} median, IQR {iqr}, {fast['calls']} kernel calls")
    if "scipy-lsq" in solve and "newton" in solve:
        ratio = solve["scipy-lsq"]["median"] / solve["newton"]["median"]
        lines.append(f"newton vs scipy-lsq, both through Method.solve: {ratio:.1f}x faster")
        if fast:
            lines.append(f"newton fast path vs scipy-lsq: {solve['scipy-lsq']['median'] / fast['median']:.0f}x faster")
    if fast and kernel:
        one_by_one = fast["calls"] * kernel["median"]
        lines.append(
            f"the Python loop's way, {fast['calls']} ctypes calls of the step kernel (a QR step each): "
            f"{fast['calls']} x {_us(kernel['median'])} = {_us(one_by_one)}, "
            f"{one_by_one / fast['median']:.2f}x the one-call solve"
        )
    lines += _one_call_lines(table)
    lines += _harness_lines(table)
    return lines


def _one_call_lines(table: dict) -> list[str]:
    """The figures of bench_newton.py: one-call solve, suite side by side with scipy's lm, batch, tracking."""
    lines = []
    one, loop = table.get(("newton-one-call", None, None)), table.get(("newton-python-loop", None, None))
    if one:
        verdict = _verdict(one["median"] <= ONE_CALL_TARGET)
        lines.append(
            f"newton one-call solve of the paper case: {_us(one['median'])} median, IQR {_us(one['iqr'])}, "
            f"{one['calls']} trial points, {one.get('qr_steps', '?')} QR step(s) "
            f"({verdict} the {_us(ONE_CALL_TARGET)} target); CPU time {_us(one.get('cpu_median', float('nan')))}"
        )
    floor = table.get(("ctypes-floor", None, None))
    if floor:
        lines.append(
            f"  the floor of a ctypes call (an empty C function; the solve's Python door needs none): "
            f"{_us(floor['median'])} (CPU time {_us(floor['cpu_median'])})"
        )
        if loop:
            slower = loop["median"] / one["median"]
            lines.append(f"  the Python loop around the same kernel: {_us(loop['median'])} ({slower:.1f}x slower)")
    side = table.get(("newton-vs-lm", None, None))
    if side:
        lines.append(
            f"standard suite ({side['cases']} cases, side by side, CPU time): newton one-call "
            f"{_us(side['newton_median'])} median per case "
            f"({_verdict(side['newton_median'] <= SUITE_TARGET)} the {_us(SUITE_TARGET)} target), "
            f"least_squares(method='lm') {_us(side['lm_median'])}"
        )
        lines.append(
            f"  newton one-call vs lm: {side['ratio_median']:.0f}x faster, median over cases "
            f"({_verdict(side['ratio_median'] >= LM_RATIO_TARGET)} the {LM_RATIO_TARGET:g}x target)"
        )
        if "lm_floor" in side:
            floor = side["lm_floor"]
            lines.append(
                f"  lm's own floor (residual z - z*, identity Jacobian, one step; CPU time): {_us(floor)}, "
                f"so {LM_RATIO_TARGET:g}x needs newton at {_us(floor / LM_RATIO_TARGET)} on that floor alone"
            )
        per_case = _us(side["median"] / side["cases"])
        lines.append(f"  the whole suite as one solve_many batch: {per_case} per case (wall clock)")
    batch = table.get(("newton-batch", None, None))
    if batch:
        rate, wall_rate = batch["rows"] / batch["cpu_median"], batch["rows"] / batch["median"]
        lines.append(
            f"newton solve_many, {batch['rows']} paper cases: {rate:,.0f} solves/s of one core's CPU time "
            f"({_us(1 / rate)} each; {_verdict(rate >= BATCH_RATE_TARGET)} the {BATCH_RATE_TARGET:,} /s target); "
            f"by the wall clock {wall_rate:,.0f} /s"
        )
    lines += _cable_model_lines(table)
    track = table.get(("newton-track", None, None))
    if track:
        lines.append(
            f"newton track, {track['steps']} steps: {_us(track['cpu_median'] / track['steps'])} CPU time per step "
            f"({_us(track['median'] / track['steps'])} by the wall clock; {track['calls']:.1f} step evaluations "
            "each, warm-started from the previous answer)"
        )
    return lines


def _cable_model_lines(results_table: dict) -> list[str]:
    """newton on each real robot's cable model beside its ideal twin (bench_newton.py)."""
    lines = []
    for (figure, _, _), stats in results_table.items():
        if figure == "newton-cable-model":
            lines.append(
                f"newton on {stats['robot']} ({stats['model']}): {_us(stats['model_cpu'])} CPU time per solve, "
                f"ideal twin {_us(stats['ideal_cpu'])}, {stats['ratio']:.2f}x "
                f"({_verdict(stats['ratio'] <= MODEL_RATIO_TARGET)} the {MODEL_RATIO_TARGET:g}x target; "
                f"{stats['model_solved']}/{stats['cases']} and {stats['ideal_solved']}/{stats['cases']} cases solved)"
            )
    return lines


def _verdict(ok: bool) -> str:
    return "meets" if ok else "MISSES"


def _harness_lines(table: dict) -> list[str]:
    lines = []
    overhead = table.get(("harness-overhead", None, None))
    if overhead:
        per_run = overhead["overhead_per_run"]
        lines.append(
            f"harness overhead per run: {_us(per_run)} ({_verdict(per_run <= OVERHEAD_TARGET)} the 1 ms target; "
            f"fixed start-up {overhead['fixed']:.2f} s)"
        )
        if "labelling" in overhead:
            labelling = overhead["labelling"]
            lines.append(f"  first run of the suite (equilibrium labels of its cases, start-up): {labelling:.1f} s "
                         "beyond its solves")
    one, two = table.get(("quick-suite", None, 1)), table.get(("quick-suite", None, 2))
    if one and two:
        efficiency = one["median"] / (2 * two["median"])
        lines.append(
            f"quick suite ({one['runs']} runs): {one['median']:.1f} s on 1 worker, {two['median']:.1f} s on 2: "
            f"parallel efficiency {100 * efficiency:.0f} % "
            f"({_verdict(efficiency >= EFFICIENCY_TARGET)} the 90 % target)"
        )
        if "longest" in two:
            lines.append(
                f"  time inside Method.solve: {one['inside']:.1f} s on 1 worker, {two['inside']:.1f} s on 2 "
                f"(more means the 2 workers slowed each other: shared cores); longest run {two['longest']:.1f} s"
            )
            lines.append(
                f"  the 2 workers were busy {100 * two['inside'] / (2 * two['median']):.0f} % of the wall time "
                f"(the harness's share); time inside the runs {100 * (two['inside'] / one['inside'] - 1):+.0f} % "
                "against 1 worker (the machine's share)"
            )
    return lines


#: where ``--benchmark-storage=results/benchmarks --benchmark-save=NAME`` keeps its baselines
BASELINES = Path(__file__).resolve().parents[2] / "results" / "benchmarks"


def newest_baseline(folder: Path = BASELINES) -> Path | None:
    """The saved baseline with the highest number (``<machine>/NNNN_name.json``), or None."""
    saved = [path for path in folder.glob("*/[0-9][0-9][0-9][0-9]_*.json") if path.name[:4].isdigit()]
    return max(saved, key=lambda path: (int(path.name[:4]), path.stat().st_mtime), default=None)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "json", type=Path, nargs="?",
        help="a pytest-benchmark JSON (--benchmark-json or --benchmark-save; default: the newest saved baseline)",
    )
    args = parser.parse_args(argv)
    path = args.json or newest_baseline()
    if path is None:
        parser.error(f"no saved baseline in {BASELINES}: name a JSON file")
    print(f"figures of {path}")
    for line in figure_lines(json.loads(path.read_text())):
        print(line)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
