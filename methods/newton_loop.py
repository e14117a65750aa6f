"""The whole Newton solve of :mod:`methods.newton` as one compiled C call: single solves, batches, tracking.

CasADi generates C for the step Function of :func:`methods.newton.step_function` (projection,
eliminated tensions, Delta, admissibility and the next Newton step at a trial pose); the
hand-written C loop below is compiled with it into one library and runs what
:meth:`methods.newton.NewtonSolver.descend_reference` runs in Python, step for step: the
halving line search, the stall and iteration-cap tests, the list of starts, and loops over a
batch of lengths or a tracked sequence. A solve costs one ctypes call, and so does a batch of a
million solves. Both paths call the same generated code with the same inputs in the same order,
so they give the same numbers (the tests compare them); the only difference is that the loop
keeps the state of a stalled start instead of evaluating it again, so ``calls`` can be one less.

The library is built through :func:`problem.compiled.compile_program` (the signed, verified
cache); without a C compiler :func:`load_loop` returns None and the caller keeps the Python
loop. The C keeps all its state on the stack, so one library serves every thread.
"""

from __future__ import annotations

import ctypes
from dataclasses import dataclass
from typing import Callable

import casadi as ca
import numpy as np

from problem.compiled import c_name, compile_program, generate_source
from problem.robot import Robot

#: first-order branch test of tracking: a step left the branch when its pose change differs from
#: the predicted one by more than BRANCH_FACTOR x |predicted change| + BRANCH_FLOOR (see track)
BRANCH_FACTOR = 0.5
BRANCH_FLOOR = 1e-9

#: per-solve results in the output block after z: delta, iterations, calls, root, starts tried
RESULT_FIELDS = 5

LOOP_SOURCE = r"""
/* ---- hand-written loop around the generated step function above ---- */
#include <math.h>
#include <string.h>

#define NC {n_cables}
#define NZ (6 + NC)
#define STEP {step}
#define STEP_WORK {work}

static const double MIN_STEP = {min_step};
static const double BRANCH_FACTOR = {branch_factor}, BRANCH_FLOOR = {branch_floor};

/* the step function's outputs at one trial pose: z (tensions clipped), Delta, next step, admissible */
typedef struct {{
    double z[NZ], delta, step[6], admissible;
}} point;

typedef struct {{
    point end;
    double first_step[6]; /* the Newton step at the start */
    long long iterations, calls;
}} descent;

/* the state at the projected trial pose clip(q + t d), by the generated step function */
static void evaluate(point *p, const double *q, const double *d, double t, const double *lengths) {{
    double w[STEP_WORK + 1];
    const double *arg[4] = {{q, d, &t, lengths}};
    double *res[4] = {{p->z, &p->delta, p->step, &p->admissible}};
    STEP(arg, res, 0, w, 0);
}}

/* damped, projected Newton from the pose start[0..5]: NewtonSolver.descend_reference, step for step */
static void descend(descent *out, const double *start, const double *lengths, double ftol, long long cap) {{
    static const double zero[6] = {{0.0}};
    point *cur = &out->end, trial;
    evaluate(cur, start, zero, 0.0, lengths);
    memcpy(out->first_step, cur->step, sizeof cur->step);
    out->calls = 1;
    out->iterations = 0;
    while (cur->delta > ftol && out->iterations < cap) {{
        double t = 1.0;
        for (;;) {{
            evaluate(&trial, cur->z, cur->step, t, lengths);
            out->calls += 1;
            if (trial.delta < cur->delta || t < MIN_STEP) break;
            t *= 0.5;
        }}
        out->iterations += 1;
        if (!(trial.delta < cur->delta)) break; /* no descent even for a tiny step: stalled, keep cur */
        *cur = trial;
    }}
}}

static int is_root(const point *p, double ftol) {{ return p->delta <= ftol && p->admissible > 0; }}

/* z, then delta, iterations, calls, root, starts tried */
static void write_result(double *out, const point *p, long long iterations, long long calls, double ftol,
                         long long starts) {{
    memcpy(out, p->z, sizeof p->z);
    out[NZ] = p->delta;
    out[NZ + 1] = (double)iterations;
    out[NZ + 2] = (double)calls;
    out[NZ + 3] = is_root(p, ftol);
    out[NZ + 4] = (double)starts;
}}

/* the starts (rows of stride doubles, pose first) in order until one reaches an admissible root;
   that one, or the best failed descent, with iterations and calls summed over the starts tried */
static void solve(double *out, const double *lengths, const double *starts, long long count,
                  long long stride, double ftol, long long cap) {{
    descent found, best;
    long long iterations = 0, calls = 0, tried = 0;
    for (long long s = 0; s < count; ++s) {{
        descend(&found, starts + s * stride, lengths, ftol, cap);
        iterations += found.iterations;
        calls += found.calls;
        tried = s + 1;
        int root = is_root(&found.end, ftol);
        if (s == 0 || root || found.end.delta < best.end.delta) best = found;
        if (root) break;
    }}
    write_result(out, &best.end, iterations, calls, ftol, tried);
}}

/* one solve; block = [ftol, iteration cap, number of starts], the lengths (NC), the result
   (NZ + {fields}), then the starts (6 doubles each) */
int cdpr_solve(double *block) {{
    double *lengths = block + 3, *out = lengths + NC, *starts = out + NZ + {fields};
    solve(out, lengths, starts, (long long)block[2], 6, block[0], (long long)block[1]);
    return 0;
}}

/* count solves: row k has lengths + k * NC and n_starts starts from starts + k * row_stride
   (row_stride 0: the same starts for every row), start_stride doubles apart */
int cdpr_solve_many(long long count, const double *lengths, const double *starts, long long n_starts,
                    long long row_stride, long long start_stride, double ftol, long long cap, double *results) {{
    for (long long k = 0; k < count; ++k)
        solve(results + k * (NZ + {fields}), lengths + k * NC, starts + k * row_stride, n_starts, start_stride,
              ftol, cap);
    return 0;
}}

/* a sequence: step k starts from the answer of step k - 1 (step 0 from start). The first Newton
   step from the previous answer for the new lengths is the first-order prediction of the pose
   change (there r = [l(q) - lengths_k; 0] = [-dl; 0], so dq = J^-1 [dl; 0]). left[k] = 1 when step k
   reached no root, or its pose change misses that prediction by more than
   BRANCH_FACTOR |prediction| + BRANCH_FLOOR (step 0: when it reached no root) */
int cdpr_track(long long steps, const double *lengths, const double *start, double ftol, long long cap,
               double *results, unsigned char *left) {{
    descent found;
    double previous[6];
    for (long long k = 0; k < steps; ++k) {{
        descend(&found, k == 0 ? start : previous, lengths + k * NC, ftol, cap);
        write_result(results + k * (NZ + {fields}), &found.end, found.iterations, found.calls, ftol, 1);
        int off_branch = !is_root(&found.end, ftol);
        if (k > 0 && !off_branch) {{
            double gap = 0.0, size = 0.0;
            for (int j = 0; j < 6; ++j) {{
                double miss = found.end.z[j] - previous[j] - found.first_step[j];
                gap += miss * miss;
                size += found.first_step[j] * found.first_step[j];
            }}
            off_branch = !(sqrt(gap) <= BRANCH_FACTOR * sqrt(size) + BRANCH_FLOOR);
        }}
        left[k] = (unsigned char)off_branch;
        memcpy(previous, found.end.z, sizeof previous);
    }}
    return 0;
}}
"""


def program_source(step: ca.Function, n_cables: int, min_step: float) -> str:
    """The C source of the one-call solver: CasADi's code of the ``step`` Function
    (:func:`methods.newton.step_function`) and the loop above, MIN_STEP written exactly."""
    loop = LOOP_SOURCE.format(
        n_cables=n_cables,
        step=step.name(),
        work=step.sz_w(),
        min_step=repr(float(min_step)),
        branch_factor=repr(BRANCH_FACTOR),
        branch_floor=repr(BRANCH_FLOOR),
        fields=RESULT_FIELDS,
    )
    return generate_source(step) + loop


@dataclass(frozen=True)
class Loop:
    """The loaded one-call library of one robot: its three entry points, typed for ctypes."""

    library: ctypes.CDLL

    def __post_init__(self) -> None:
        pointer, count, real = ctypes.c_void_p, ctypes.c_longlong, ctypes.c_double
        signatures = {
            "cdpr_solve": [pointer],
            "cdpr_solve_many": [count, pointer, pointer, count, count, count, real, count, pointer],
            "cdpr_track": [count, pointer, pointer, real, count, pointer, pointer],
        }
        for name, argtypes in signatures.items():
            entry = getattr(self.library, name)
            entry.argtypes, entry.restype = argtypes, ctypes.c_int

    @property
    def solve(self):
        return self.library.cdpr_solve

    @property
    def solve_many(self):
        return self.library.cdpr_solve_many

    @property
    def track(self):
        return self.library.cdpr_track


#: (robot, MIN_STEP) -> its loaded loop (None: no compiler), once per process (the library is thread-safe)
_loops: dict[tuple[Robot, float], Loop | None] = {}


def load_loop(robot: Robot, step: Callable[[], ca.Function], min_step: float) -> Loop | None:
    """The one-call library of ``robot`` around the step Function ``step()``, compiled or loaded
    from the verified cache; None, with a :class:`problem.compiled.CompilerWarning`, without a
    C compiler."""
    key = (robot, min_step)
    if key not in _loops:
        function = step()
        source = program_source(function, robot.n_cables, min_step)
        purpose = f"newton on '{robot.name}' keeps its Python loop around the step kernel (slower)"
        library = compile_program(c_name("newton_loop", robot.name), source, purpose)
        _loops[key] = None if library is None else Loop(library)
    return _loops[key]


def result_width(robot: Robot) -> int:
    """Doubles per solve in an output block: z (6 + n) and the RESULT_FIELDS after it."""
    return robot.n_unknowns + RESULT_FIELDS


def empty_results(robot: Robot, count: int) -> np.ndarray:
    """An output block for ``count`` solves."""
    return np.zeros((count, result_width(robot)))
