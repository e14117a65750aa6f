"""``newton``: damped Newton on the tension-eliminated system, compiled to C, microseconds a solve.

For a pose q the balance W(q) f + w_g(q) = 0 is linear in the tensions, so the tensions are
eliminated in closed form: f*(q) = argmin |W f + w_g| (normal equations, iterated Tikhonov, so
statically indeterminate poses do not divide by zero and regular ones keep no bias). What
remains is a problem in the 6 pose coordinates, solved by variable projection (Kaufman's form): the Newton step of the
full square system r(z) = 0 at z = [q, f*(q)] gives dq, then f is eliminated again at q + dq.
The merit is the paper's Delta at [q, f*(q)]; steps are projected onto the pose bounds and
halved until Delta decreases. A start ends at a root (Delta <= ftol, or within the rounding floor of
the robot's forces, (FORCE_ROUNDING m g)^2, on heavy robots), at a stalled line search or at
its iteration cap; a root whose tensions leave their bounds is another root of the equations,
not an answer. Starts and restarts are the shared policy of :mod:`methods.core.local`.

Everything the loop needs at a trial point (projection, f*, Delta, the next Newton step by
CasADi's QR solve) is one CasADi Function built from :func:`problem.model.casadi_model`
(:func:`step_function`). The Python loop calling it once per trial point
(:meth:`NewtonSolver.descend_reference`) is the reference the tests compare with, and the
fallback without a C compiler. The fast path compiles the same pieces, with the QR solve cut in
two (:func:`qr_functions`), and a C loop that takes the Newton step by LU where the Jacobian is
well-conditioned, into one library (:mod:`methods.core.newton_loop`), so a whole solve, a batch
(:meth:`NewtonSolver.solve_many`) or a tracked sequence (:meth:`NewtonSolver.track`) is one
call: a solve through the library's Python door where Python.h is installed (a builtin function,
no ctypes), otherwise, and for batches and sequences, one ctypes call.

Sagging cables (problem/cables.py) have two forces per cable, H and V, 2n >= 6 unknowns the
balance cannot fix alone, and their span rows are not linear in them: the elimination does not
apply, so on a sagging robot ``newton`` is a damped projected Newton on the full square system in
6 + 2n unknowns, in Python through the problem's AD Jacobian (:func:`full_descent`; the run's
message says so), with the same start policy, merit, step halving and root rule.

A problem with sensors (``problem.measurements``, docs/sensors.md) is over-determined: there
``newton`` is Gauss-Newton on the weighted residual, the same Python descent (its least-squares
step is the Gauss-Newton step; the run's message says so), since the compiled loop solves the
square system only. As in the compiled path, a start's tensions are first eliminated, the
least-squares balance at its pose clipped into their bounds (:func:`balanced_start`): from the
centre start's even shares of m g the undamped steps stall on IRMA4U's pulleys. Noisy readings
leave a chi-square that no step removes, so a start ends when no halved step lowers it (or at
its cap), converged when the judge finds that a Gauss-Newton step could take off less than the
method's tolerance (:meth:`Method.stalled_status`). Without sensors nothing changes.

Two doors: the method ``newton`` (``Method.solve``: validated problem, shared starts, honest
judging, counts) and :class:`NewtonSolver`, the lower-level fast path for control loops and the
benchmarks: trusted lengths, caller-chosen starts (e.g. the previous answer), none of the
per-call bookkeeping of ``Method.solve`` (which costs several times the solve itself;
docs/performance.md).
"""

from __future__ import annotations

import ctypes
import functools
import time
from dataclasses import dataclass
from typing import NamedTuple

import casadi as ca
import numpy as np

from problem import model
from problem.compiled import Kernel, c_name, thread_kernel
from problem.dk import DKProblem
from problem.errors import LengthsError
from problem.robot import Robot
from problem.sensors import Measurements

from .core.base import CONVERGED, FAILED, MAX_TOLERANCE, Budget, MethodError, Outcome, Param, Progress
from .core.local import LocalMethod, Stepper
from .core.newton_loop import BRANCH_FACTOR, BRANCH_FLOOR, Functions, Loop, load_loop, result_width

#: relative Tikhonov shift of the normal equations W^T W f = W^T (-w_g), and refinement sweeps
TIKHONOV = 1e-8
TIKHONOV_SWEEPS = 3
#: the relative accuracy of forces that double precision reaches (some 450 ulps): Delta at most
#: (FORCE_ROUNDING m g)^2 is a root, so a 13 kg robot's exact roots (Delta ~1e-24) are not failures
FORCE_ROUNDING = 1e-13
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


def _trial_point(robot: Robot) -> tuple[list[ca.SX], ca.SX, ca.SX, ca.SX, ca.SX]:
    """The symbols (q, d, t, lengths) of a trial and, at the projected trial pose clip(q + t d),
    z with the eliminated (unclipped) tensions, the residual r there, and whether the tensions
    are admissible (within their bounds up to TENSION_SLACK)."""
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
    low, high = robot.tension_min, robot.tension_max
    admissible = ca.mmin(ca.vertcat(tensions - (low - TENSION_SLACK), (high + TENSION_SLACK) - tensions)) >= 0
    return [q, d, t, lengths], z, cm.residual(z, lengths), admissible, ca.fmin(ca.fmax(tensions, low), high)


def step_function(robot: Robot) -> ca.Function:
    """``newton_step(q, d, t, lengths) -> (z, delta, d_next, admissible)`` at the projected trial
    pose clip(q + t d): z with its eliminated tensions (clipped into their bounds, which
    ``admissible`` says they were, up to TENSION_SLACK), Delta with the unclipped tensions and
    the Newton step in q from there, by CasADi's symbolic QR solve (robust where the Jacobian is
    singular)."""
    inputs, z, r, admissible, clipped = _trial_point(robot)
    step = ca.solve(model.casadi_model(robot).jacobian(z), -r)
    answer = ca.vertcat(z[:6], clipped)
    name = c_name("newton_step", robot.name)
    return ca.Function(name, inputs, [answer, ca.dot(r, r), step[:6], admissible], {"cse": True})


def point_function(robot: Robot) -> ca.Function:
    """``newton_point(q, d, t, lengths) -> (z, delta, admissible, z_raw, r)``: the trial point of
    :func:`step_function` without its Newton step, plus z with the unclipped tensions and the
    residual there, from which the C loop takes the step (:mod:`methods.core.newton_loop`)."""
    inputs, z, r, admissible, clipped = _trial_point(robot)
    name = c_name("newton_point", robot.name)
    outputs = [ca.vertcat(z[:6], clipped), ca.dot(r, r), admissible, z, r]
    return ca.Function(name, inputs, outputs, {"cse": True})


def jacobian_function(robot: Robot) -> ca.Function:
    """``newton_jacobian(z) -> J``: the model's analytic Jacobian, dense (column-major)."""
    cm = model.casadi_model(robot)
    return ca.Function(c_name("newton_jacobian", robot.name), [cm.z], [ca.densify(cm.jacobian(cm.z))], {"cse": True})


def qr_functions(robot: Robot) -> tuple[ca.Function, ca.Function]:
    """The Newton step of :func:`step_function`, ``ca.solve(J, -r)[:6]``, cut in two:
    ``newton_factor(J) -> factors`` (J dense, column-major) and ``newton_apply(factors, b) -> x[:6]``
    with J x = b.

    CasADi solves a symbolic system by permuting it to block triangular form, factorising it by
    QR and solving the triangular system. These two Functions take the same steps on a matrix
    holding J's constant entries as constants and a symbol for every other entry, so they do the
    same floating-point operations on the same numbers: the same bits as the step inside
    :func:`step_function` (the tests check it). The factors of one Jacobian then serve every
    right-hand side, which is what the C loop's cache exploits."""
    cm = model.casadi_model(robot)
    size = robot.n_unknowns
    pattern = cm.jacobian(cm.z)
    entries = ca.SX.sym("jacobian", size, size)
    rows, cols = pattern.sparsity().get_triplet()
    nonzeros = [e if e.is_constant() else entries[i, j] for e, i, j in zip(pattern.nonzeros(), rows, cols, strict=True)]
    matrix = ca.SX(pattern.sparsity(), ca.vertcat(*nonzeros))
    _, row_order, col_order, *_ = matrix.sparsity().btf()
    q, r = ca.qr(matrix[row_order, col_order])
    factors = ca.SX.sym("factors", q.nnz() + r.nnz())
    q_known, r_known = ca.SX(q.sparsity(), factors[: q.nnz()]), ca.SX(r.sparsity(), factors[q.nnz() :])
    rhs = ca.SX.sym("rhs", size)
    permuted = ca.solve(r_known, ca.mtimes(q_known.T, rhs[row_order]))
    solution = ca.SX(size, 1)
    solution[col_order] = permuted  # undo the column permutation
    factor = ca.Function(c_name("newton_factor", robot.name), [entries], [ca.vertcat(*q.nonzeros(), *r.nonzeros())],
                         {"cse": True})
    apply = ca.Function(c_name("newton_apply", robot.name), [factors, rhs], [solution[:6]], {"cse": True})
    return factor, apply


def loop_functions(robot: Robot) -> Functions:
    """The Functions the one-call loop of ``robot`` is generated from."""
    return Functions(point_function(robot), jacobian_function(robot), *qr_functions(robot))


@dataclass
class Descent:
    """The outcome of Newton from one start (or of :meth:`NewtonSolver.solve` over several):
    z (tensions clipped into their bounds), Delta there as the kernel computed it with the
    unclipped tensions, Newton iterations, kernel calls (trial points evaluated), whether it ended
    at an admissible root, how many starts it took, and how many Newton steps the one-call loop
    took by the QR solve because the Jacobian was singular or ill-conditioned (0 for the Python loop)."""

    z: np.ndarray
    delta: float
    iterations: int
    calls: int
    root: bool
    starts: int = 1
    robust_steps: int = 0


class Batch(NamedTuple):
    """Answers of :meth:`NewtonSolver.solve_many`, one row per row of lengths: z (N, 6 + n),
    Delta (N,), whether each reached an admissible root (N,) and its kernel calls (N,)."""

    z: np.ndarray
    delta: np.ndarray
    root: np.ndarray
    calls: np.ndarray


class Track(NamedTuple):
    """Answers of :meth:`NewtonSolver.track`, one row per step, and ``left_branch``: where a step
    did not stay on the branch of the step before it (see :meth:`NewtonSolver.track`)."""

    z: np.ndarray
    delta: np.ndarray
    root: np.ndarray
    calls: np.ndarray
    left_branch: np.ndarray


class NewtonSolver:
    """The compiled solver of one robot. Lengths are trusted (not validated): this is the fast
    path; the method ``newton`` below is the checked door.

    :meth:`solve`, :meth:`descend`, :meth:`solve_many` and :meth:`track` run the whole solve
    in one call of compiled C (:mod:`methods.core.newton_loop`). ``one_call=False``, or no C compiler
    (a :class:`problem.compiled.CompilerWarning` says so), gives the Python loop around the step
    kernel instead (:meth:`solve_reference`, :meth:`descend_reference`), which takes every Newton
    step by QR and is about 2.5x slower (docs/performance.md); roots are the same, to rounding
    (:mod:`methods.core.newton_loop`). A solver keeps buffers: use one per thread.

    Parameters
    ----------
    robot : Robot
        The robot whose step Function is compiled (once per process; the library is cached).
    ftol : float
        A start has reached a root once Delta is at most this, or at most the rounding floor
        (FORCE_ROUNDING m g)^2 where that is larger.
    iterations_per_start : int
        Newton iterations before a start is abandoned.
    one_call : bool
        False keeps the Python loop even when a C compiler is available (the reference).
    """

    def __init__(self, robot: Robot, ftol: float = 1e-24, iterations_per_start: int = 30, one_call: bool = True):
        if robot.cables.sagging:
            raise MethodError(f"NewtonSolver eliminates the tensions, which the sagging cables of robot "
                              f"'{robot.name}' do not allow; the method 'newton' solves it on the full system")
        self.robot, self.iterations_per_start = robot, iterations_per_start
        self.ftol = max(ftol, (FORCE_ROUNDING * robot.weight) ** 2)
        self.loop: Loop | None = load_loop(robot, lambda: loop_functions(robot), MIN_STEP) if one_call else None
        self._size, self._cache = robot.n_unknowns, 0 if self.loop is None else self.loop.cache_size
        self._solve_c = None if self.loop is None else self.loop.solve
        self._bind_block(np.zeros(self._head() + 6))

    @functools.cached_property
    def kernel(self) -> Kernel:
        """The step kernel of the Python loop (built on first use)."""
        return thread_kernel(("newton-step", self.robot), lambda: step_function(self.robot))

    def _check(self, lengths: np.ndarray) -> None:
        if lengths.shape != self._lengths.shape:
            n, shape = self.robot.n_cables, np.shape(lengths)
            raise LengthsError(f"robot '{self.robot.name}' has {n} cables, got lengths of shape {shape}")

    def _rows(self, lengths: np.ndarray, count: str) -> np.ndarray:
        """``lengths`` as a contiguous (count, n) array, or a LengthsError."""
        rows = np.ascontiguousarray(lengths, dtype=float)
        if rows.ndim != 2 or rows.shape[1] != self.robot.n_cables:
            n = self.robot.n_cables
            raise LengthsError(f"robot '{self.robot.name}' needs lengths of shape ({count}, {n}), got {rows.shape}")
        return rows

    def _unpack(self, results: np.ndarray) -> Batch:
        """A :class:`Batch` of the rows of a C output block (see :mod:`methods.core.newton_loop`)."""
        size = self.robot.n_unknowns
        roots, calls = results[:, size + 3] > 0, results[:, size + 2].astype(np.int64)
        return Batch(results[:, :size], results[:, size], roots, calls)

    def solve(self, lengths: np.ndarray, starts: np.ndarray) -> Descent:
        """Try the poses ``starts`` (rows of at least 6 entries; tensions are ignored) in order
        until one reaches an admissible root; return that, or the best failed descent."""
        if self._door is not None:
            found = self._door(lengths, starts, self.ftol, self.iterations_per_start)
            if found is not None:
                return found
        lengths = np.asarray(lengths, dtype=float)
        self._check(lengths)
        if self.loop is None:
            return self.solve_reference(lengths, starts)
        return self._one_call(lengths, np.asarray(starts, dtype=float), self.iterations_per_start)

    def descend(self, start: np.ndarray, lengths: np.ndarray, max_iterations: int | None = None) -> Descent:
        """Damped, projected Newton from the pose ``start[:6]``."""
        if self.loop is None:
            return self.descend_reference(start, lengths, max_iterations)
        cap = self.iterations_per_start if max_iterations is None else min(max_iterations, self.iterations_per_start)
        if self._door is not None:
            found = self._door(lengths, start, self.ftol, cap)
            if found is not None:
                return found
        return self._one_call(lengths, np.asarray(start, dtype=float), cap)

    def _one_call(self, lengths: np.ndarray, starts: np.ndarray, cap: int) -> Descent:
        """One cdpr_solve call: the lengths and starts (one pose, or rows of poses) written into
        the block, the result read back. A microsecond allows only a few numpy operations, so
        the header [ftol, cap, count] is written only when it changes."""
        if starts.ndim == 1:
            count = 1
            self._first_start[:] = starts[:6]
        else:
            count = len(starts)
            if count == 0:
                raise ValueError("no start given")
            if count > len(self._starts):
                self._grow(count)
            self._starts[:count] = starts[:, :6]
        header = (self.ftol, cap, count)
        if header != self._header:
            self._block[:3], self._header = header, header
        self._lengths[:] = lengths
        self._solve_c(self._address)
        delta, iterations, calls, root, tried, robust = self._counts.tolist()
        return Descent(self._z.copy(), delta, int(iterations), int(calls), root > 0, int(tried), int(robust))

    def _head(self) -> int:
        """Doubles of cdpr_solve's block before the starts."""
        return 3 + self.robot.n_cables + result_width(self.robot) + self._cache

    def _grow(self, count: int) -> None:
        """Room for ``count`` starts in the block (its QR cache kept)."""
        head = self._head()
        self._bind_block(np.concatenate([self._block[:head], np.zeros(6 * count)]))

    def _bind_block(self, block: np.ndarray) -> None:
        """Views of cdpr_solve's block: [ftol, cap, number of starts], lengths, result, the QR
        cache of the C loop (this solver's own, so threads do not share it), starts."""
        n, width = self.robot.n_cables, result_width(self.robot)
        self._block, self._header = block, tuple(block[:3])
        self._lengths, result = block[3 : 3 + n], block[3 + n : 3 + n + width]
        self._z, self._counts = result[: self._size], result[self._size :]
        self._starts = block[self._head() :].reshape(-1, 6)
        self._first_start = self._starts[0]
        self._address = ctypes.c_void_p(block.ctypes.data)
        # the library's Python door on this block, where it was built with Python.h: it reads the
        # caller's float64 arrays in place and makes the Descent in C (None: only the ctypes call)
        state = (block.ctypes.data, Descent, self._z.copy, block)
        self._door = None if self.loop is None else self.loop.python_solve(state)

    def solve_many(self, lengths: np.ndarray, starts: np.ndarray) -> Batch:
        """:meth:`solve` for every row of ``lengths``, in one call of compiled C.

        Parameters
        ----------
        lengths : ndarray, shape (N, n)
            One set of cable lengths per row (trusted, as in :meth:`solve`).
        starts : ndarray
            The poses to try in order: (k, >= 6) for the same starts on every row (a single
            pose (>= 6,) is k = 1), or (N, k, >= 6) for each row's own starts.

        Returns
        -------
        Batch
            z (N, 6 + n), delta (N,), root (N,) and calls (N,), row by row what :meth:`solve`
            returns for that row.
        """
        lengths = self._rows(lengths, "N")
        poses = _start_poses(starts, len(lengths))
        if self.loop is None:
            per_row = np.broadcast_to(poses, (len(lengths), *poses.shape[-2:]))
            return _stack([self.solve_reference(row, own) for row, own in zip(lengths, per_row, strict=True)])
        results = np.empty((len(lengths), result_width(self.robot)))
        row_stride = 0 if poses.ndim == 2 else poses.shape[1] * 6
        self.loop.solve_many(
            len(lengths), lengths.ctypes.data, poses.ctypes.data, poses.shape[-2], row_stride, 6,
            self.ftol, self.iterations_per_start, results.ctypes.data,
        )
        return self._unpack(results)

    def track(self, lengths_sequence: np.ndarray, start: np.ndarray) -> Track:
        """Solve a sequence of lengths in order, each step from the previous answer, in one call
        of compiled C (a single start per step: the warm start).

        Parameters
        ----------
        lengths_sequence : ndarray, shape (T, n)
            The lengths of each step.
        start : ndarray, shape (>= 6,)
            The pose (its first 6 entries) the first step starts from; ValueError otherwise.

        Returns
        -------
        Track
            Per step z, delta, root and calls, as :meth:`solve_many` gives them, and
            ``left_branch`` (T,).

        Notes
        -----
        A step *left the branch* (``left_branch``) when it reached no admissible root, or when
        its pose change misses the first-order prediction by more than BRANCH_FACTOR (0.5) times
        the predicted change plus BRANCH_FLOOR (1e-9; the pose's metres and radians in one
        Euclidean norm). The prediction is the first Newton step from the previous answer for the
        new lengths, dq = J^-1 [dl; 0] there (the implicit function theorem), so an answer on the
        same branch misses it only by the second-order term; a jump to another equilibrium, or a
        fold where J is singular, misses it by more. The first step is flagged only without a root."""
        sequence = self._rows(lengths_sequence, "T")
        pose = np.ascontiguousarray(np.asarray(start, dtype=float)[:6])
        if pose.shape != (6,):  # the C loop reads 6 doubles from it
            raise ValueError(f"start must be a pose of at least 6 entries, got shape {np.shape(start)}")
        if self.loop is None:
            return self._track_reference(sequence, pose)
        results = np.empty((len(sequence), result_width(self.robot)))
        left = np.zeros(len(sequence), dtype=np.uint8)
        self.loop.track(
            len(sequence), sequence.ctypes.data, pose.ctypes.data, self.ftol, self.iterations_per_start,
            results.ctypes.data, left.ctypes.data,
        )
        return Track(*self._unpack(results), left.astype(bool))

    def _track_reference(self, sequence: np.ndarray, pose: np.ndarray) -> Track:
        """:meth:`track` by the Python loop (the fallback, and the tests' reference)."""
        answers, left = [], []
        for k, lengths in enumerate(sequence):
            found = self.descend_reference(pose, lengths)
            off = not found.root
            if k > 0 and found.root:
                predicted = self._first_step(pose, lengths)
                miss = np.linalg.norm(found.z[:6] - pose - predicted)
                off = not miss <= BRANCH_FACTOR * np.linalg.norm(predicted) + BRANCH_FLOOR
            answers.append(found)
            left.append(off)
            pose = found.z[:6]
        batch = _stack(answers)
        return Track(*batch, np.array(left, dtype=bool))

    def _first_step(self, pose: np.ndarray, lengths: np.ndarray) -> np.ndarray:
        """The Newton step in q at the pose ``pose`` for ``lengths`` (one kernel call)."""
        kernel = self.kernel
        q_in, d_in, t_in, l_in = kernel.inputs
        q_in[:], d_in[:], t_in[0], l_in[:] = pose, 0.0, 0.0, lengths
        kernel.call()
        return kernel.outputs[2].copy()

    def solve_reference(self, lengths: np.ndarray, starts: np.ndarray) -> Descent:
        """:meth:`solve` by the Python loop around the step kernel (the fallback and reference)."""
        lengths = np.asarray(lengths, dtype=float)
        self._check(lengths)
        best: Descent | None = None
        iterations = calls = tried = 0
        for start in np.atleast_2d(starts):
            found = self.descend_reference(start, lengths)
            iterations, calls, tried = iterations + found.iterations, calls + found.calls, tried + 1
            if best is None or found.root or found.delta < best.delta:
                best = found
            if found.root:
                break
        if best is None:
            raise ValueError("no start given")
        best.iterations, best.calls, best.starts = iterations, calls, tried
        return best

    def descend_reference(self, start: np.ndarray, lengths: np.ndarray, max_iterations: int | None = None) -> Descent:
        """:meth:`descend` by the Python loop around the step kernel, one kernel call per trial."""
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


#: what a run on a sagging robot says about its path (see the module docstring)
FULL_SYSTEM_REASON = "sagging cables: Newton on the full 6 + 2n system in Python (no tension elimination)"
#: a start on the full system may take this many times ``iterations_per_start`` (from the centre
#: start the bundled sagging robots need about 40 iterations, halved steps far from the root)
FULL_SYSTEM_FACTOR = 4
#: what a run with sensors says about its path (see the module docstring)
SENSORS_REASON = "sensors: Gauss-Newton on the weighted residual in Python (the compiled loop is for square systems)"


def full_descent(problem: DKProblem, start: np.ndarray, cap: int, ftol: float) -> Descent:
    """Damped projected Newton on the whole residual of ``problem`` from ``start``: the least-squares
    Newton step, projected onto the bounds and halved down to MIN_STEP until Delta decreases; a root
    once Delta <= ``ftol``. Used for sagging robots (module docstring)."""
    lower, upper = problem.bounds.lower, problem.bounds.upper
    z = np.clip(np.asarray(start, dtype=float), lower, upper)
    r = problem.residual(z)
    delta, iterations, calls = float(r @ r), 0, 1
    while delta > ftol and iterations < cap and np.isfinite(delta):
        step = np.linalg.lstsq(problem.jacobian(z), -r, rcond=None)[0]
        iterations, t = iterations + 1, 1.0
        while t >= MIN_STEP:
            trial = np.clip(z + t * step, lower, upper)
            r_trial = problem.residual(trial)
            calls += 1
            if float(r_trial @ r_trial) < delta:
                break
            t /= 2
        else:
            break  # the line search stalled
        z, r, delta = trial, r_trial, float(r_trial @ r_trial)
    return Descent(z, delta, iterations, calls, delta <= ftol)


def balanced_start(problem: DKProblem, start: np.ndarray) -> np.ndarray:
    """``start`` with its tensions replaced by argmin |W f + w_g| at its pose (clipped into the
    tension bounds): the pose's best balance, the start of a Gauss-Newton descent with sensors."""
    lower, upper = problem.bounds.lower, problem.bounds.upper
    pose = np.clip(np.asarray(start, dtype=float)[:6], lower[:6], upper[:6])
    wrench, gravity = model.wrench(problem.robot, pose)
    tensions = np.linalg.lstsq(wrench, -gravity, rcond=None)[0]
    return np.concatenate([pose, np.clip(tensions, lower[6:], upper[6:])])


def _start_poses(starts: np.ndarray, rows: int) -> np.ndarray:
    """The poses of ``starts`` as a contiguous (k, 6) array (the same for every row) or
    (rows, k, 6) (each row its own)."""
    starts = np.asarray(starts, dtype=float)
    if starts.ndim == 1:
        starts = starts[None]
    shared = starts.ndim == 2
    if not (shared or starts.ndim == 3 and len(starts) == rows) or starts.shape[-1] < 6 or starts.shape[-2] == 0:
        raise ValueError(f"starts must be (k, >= 6) or ({rows}, k, >= 6) poses, got shape {starts.shape}")
    return np.ascontiguousarray(starts[..., :6])


def _stack(found: list[Descent]) -> Batch:
    """Descents as one :class:`Batch`."""
    return Batch(
        np.array([d.z for d in found]),
        np.array([d.delta for d in found]),
        np.array([d.root for d in found], dtype=bool),
        np.array([d.calls for d in found], dtype=np.int64),
    )


class Newton(LocalMethod):
    name = "newton"
    summary = "damped projected Newton on the tension-eliminated system, compiled by CasADi code generation"
    iteration_meaning = "Newton iterations (over all starts)"
    #: the total cap when the budget sets none; each start is capped by ``iterations_per_start``
    default_max_iterations = 1_000_000
    params = {
        "ftol": Param(1e-24, "a start has reached a root once Delta is below this", low=0.0, high=MAX_TOLERANCE),
        "iterations_per_start": Param(30, "Newton iterations before a start is abandoned", low=1, high=10_000),
    }

    def setup(self, robot: Robot) -> None:
        """Build (or load from the cache) the compiled kernel for this robot (none for sagging cables)."""
        self._solver = None if robot.cables.sagging else NewtonSolver(
            robot, self.config["ftol"], self.config["iterations_per_start"])
        self._ftol = max(self.config["ftol"], (FORCE_ROUNDING * robot.weight) ** 2)

    def stepper(self, robot: Robot, budget: Budget | None = None) -> Stepper:
        """A tracked step as one call of the compiled descent from the previous answer (its own cap
        ``iterations_per_start``; ``budget`` is not consulted: a descent takes microseconds)."""
        self._prepare(robot)

        def step(lengths: np.ndarray, previous: np.ndarray, measurements: Measurements | None = None
                 ) -> tuple[np.ndarray, float]:
            began = time.perf_counter()
            problem = DKProblem(robot, lengths, measurements=measurements)
            found = self._descend(problem, previous, self.config["iterations_per_start"])
            return found.z, time.perf_counter() - began

        return step

    def _descend(self, problem: DKProblem, start: np.ndarray, cap: int) -> Descent:
        """One descent: the compiled one, or on sagging cables and with sensors :func:`full_descent`
        (its own counts)."""
        if self._solver is None or problem.measurements is not None:
            per_start = FULL_SYSTEM_FACTOR * self.config["iterations_per_start"]
            start = start if problem.measurements is None else balanced_start(problem, start)
            return full_descent(problem, start, min(cap, per_start), self._ftol)
        found = self._solver.descend(start, problem.lengths, cap)
        problem.record_external(nfev=found.calls, njev=found.calls)
        return found

    def solve_from(self, problem: DKProblem, z0: np.ndarray, progress: Progress) -> Outcome:
        began = time.perf_counter()
        found = self._descend(problem, z0, progress.left)
        # the run's clock is the descents alone: the Python around a 5 us descent (the starts
        # loop, this bookkeeping) would otherwise be a third of the recorded time
        progress.add_work(time.perf_counter() - began)
        progress.offer(found.z, found.delta)
        progress.iteration_done(found.iterations)
        status = CONVERGED if found.root else progress.stop_reason if progress.should_stop() else FAILED
        message = f"{found.iterations} iterations, {found.calls} kernel calls"
        if problem.measurements is not None:
            status = self.stalled_status(problem, found.z, progress) if status == FAILED else status
            message = f"{found.iterations} iterations, {found.calls} residual calls; {SENSORS_REASON}"
        elif self._solver is None:
            message = f"{found.iterations} iterations, {found.calls} residual calls; {FULL_SYSTEM_REASON}"
        return progress.outcome(message, status=status, z=found.z)
