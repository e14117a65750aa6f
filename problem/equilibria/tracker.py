"""A batched predictor-corrector path tracker for parameter homotopies of a QuadraticSystem.

Each path b moves its parameters on the straight segment p_b(s) = p0_b + s (p1_b - p0_b),
s in [0, 1]; with a complex generic p0 the segment misses the discriminant with probability one.
Every path carries its own subset of taut cables, so the paths of all subsets of a robot (which
share the unknowns, see :mod:`problem.equilibria.polynomial`) advance together in one batch:
one evaluation of the quadratic forms and one batched LAPACK solve per corrector iteration for
the whole batch.

Points live in projective space on a moving orthogonal patch: a path's point is kept at
|y| = 1 and fixed by a . y = 1 with a = conj(y), so a path heading to a solution at infinity
stays finite (its h tends to 0). A step costs two batched solves:

* predictor: cubic Hermite extrapolation through the last two points and their tangents
  (error ~ step^4; the first step of a path is an Euler step from the tangent);
* corrector: two Newton iterations at the new s; the second solves for the tangent there as a
  second right-hand side, so the next prediction needs no solve of its own.

A step is accepted only when the first Newton correction is below ``predictor_tolerance``
(relative to |y|) and the second shows quadratic convergence, which guards against path jumping;
the step size follows the first correction.

:func:`track` runs these steps in one compiled C call for the whole batch
(:mod:`problem.equilibria.compiled_tracker`, path after path, the same rules, except that its
final Newton iterations at s = 1 stop early once a correction is below
``compiled_tracker.CONVERGED`` (1e-14) times |y|, where the numpy code always runs all
``final_iterations``); the numpy code here is the fallback without a C compiler and the reference
the compiled tracker is tested against.
"""

from __future__ import annotations

from typing import Callable

import numpy as np
from threadpoolctl import threadpool_limits

from .compiled_tracker import load_tracker
from .polynomial import QuadraticSystem
from .track_types import PathEnds, TrackSettings

#: the settings of a call that gives none (frozen: one instance serves every call)
DEFAULT_SETTINGS = TrackSettings()


def normalised(points: np.ndarray) -> np.ndarray:
    """Homogeneous points scaled to unit norm (F is homogeneous: the roots do not move)."""
    return points / np.linalg.norm(points, axis=1, keepdims=True)


def batched_solve(matrices: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """Batched solve of (B, M, M) with right-hand sides (B, M, r); a singular matrix gives a
    NaN row instead of an exception."""
    try:
        return np.linalg.solve(matrices, rhs)
    except np.linalg.LinAlgError:
        out = np.full_like(rhs, np.nan)
        for i in range(len(rhs)):
            try:
                out[i] = np.linalg.solve(matrices[i], rhs[i])
            except np.linalg.LinAlgError:
                pass
        return out


def _to_patch(patch: np.ndarray, y: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A point y and its tangent v moved to the chart patch . y = 1 (the same projective curve)."""
    scale = np.einsum("bu,bu->b", patch, y)[:, None]
    slope = np.einsum("bu,bu->b", patch, v)[:, None]
    return y / scale, v / scale - y * slope / scale**2


def _hermite(y0, v0, y1, v1, d, h):
    """The cubic through (0, y0, v0) and (d, y1, v1), evaluated at d + h (all per path)."""
    t = (1.0 + h / d)[:, None]
    dd = d[:, None]
    t2, t3 = t * t, t * t * t
    return (2 * t3 - 3 * t2 + 1) * y0 + (t3 - 2 * t2 + t) * dd * v0 + (-2 * t3 + 3 * t2) * y1 + (t3 - t2) * dd * v1


class Homotopy:
    """H(y, s) = [G(y, s); a . y - 1] for a batch of paths: a subclass gives G, dG/dy and dG/ds,
    the Newton step on the patch a . y = 1 is shared."""

    def evaluate(self, idx: np.ndarray, y: np.ndarray, s: np.ndarray,
                 derivative: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """G (B, m), dG/dy (B, m, m + 1) and, with ``derivative``, dG/ds (B, m) of paths ``idx``
        at (y, s) (one call, so a subclass computes what they share once)."""
        raise NotImplementedError

    def newton(self, idx: np.ndarray, y: np.ndarray, s: np.ndarray, patch: np.ndarray,
               tangent: bool = False) -> tuple[np.ndarray, np.ndarray | None]:
        """The Newton correction at (y, s) for paths ``idx`` (and the tangent dy/ds there)."""
        values, jac, ds = self.evaluate(idx, y, s, tangent)
        full = np.concatenate([jac, patch[:, None, :]], axis=1)
        rhs = [np.concatenate([values, (np.einsum("bu,bu->b", y, patch) - 1.0)[:, None]], axis=1)]
        if tangent:
            rhs.append(np.concatenate([ds, np.zeros((len(y), 1))], axis=1))
        out = batched_solve(full, np.stack(rhs, axis=-1))
        return out[..., 0], (-out[..., 1] if tangent else None)


class _ParameterHomotopy(Homotopy):
    """G(y, s) = F(y; p0 + s (p1 - p0)) for paths with their own parameters and subsets."""

    def __init__(self, system: QuadraticSystem, p0: np.ndarray, p1: np.ndarray, taut: np.ndarray):
        self.system, self.p0, self.dp, self.taut = system, p0, p1 - p0, taut

    def evaluate(self, idx: np.ndarray, y: np.ndarray, s: np.ndarray,
                 derivative: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        values, jac = self.system.evaluate(y, self.p0[idx] + s[:, None] * self.dp[idx], self.taut[idx])
        ds = self.system.parameter_derivative(y, self.dp[idx], self.taut[idx]) if derivative else None
        return values, jac, ds


def track(
    system: QuadraticSystem,
    starts: np.ndarray,
    p0: np.ndarray,
    p1: np.ndarray,
    settings: TrackSettings = DEFAULT_SETTINGS,
    taut: np.ndarray | None = None,
    stop: Callable[[], bool] | None = None,
    compiled: bool = True,
    start_tangents: np.ndarray | None = None,
) -> PathEnds:
    """Follow every start root y (B, m + 1) of F(.; p0) to a root of F(.; p1); the endpoints
    come back with unit norm. ``p0``, ``p1`` are (n,) or per path (B, n); ``taut`` (B, n) gives
    each path its subset of taut cables (default: the system's); ``stop()`` true before a step
    (compiled: before a chunk of paths) ends the tracking there (the unfinished paths count as
    failed). ``start_tangents`` (B, m + 1, n), the :func:`tangent_basis` of these starts, saves
    each path the solve of its first tangent. ``compiled=False``, or no C compiler, runs the
    numpy tracker below; BLAS then runs single-threaded: its threads only contend on products
    this small."""
    count = len(starts)
    n = system.n_cables
    p0 = np.broadcast_to(np.asarray(p0, complex), (count, n))
    p1 = np.broadcast_to(np.asarray(p1, complex), (count, n))
    taut = np.broadcast_to(system.taut_mask if taut is None else taut, (count, n))
    tangents = None if start_tangents is None else np.einsum("bun,bn->bu", start_tangents, p1 - p0)
    library = load_tracker(system) if compiled else None
    if library is not None:
        return PathEnds(*library.track(starts, p0, p1, taut, settings, stop, tangents))
    return track_homotopy(_ParameterHomotopy(system, p0, p1, taut), starts, settings, stop, tangents)


def tangent_basis(system: QuadraticSystem, starts: np.ndarray, p0: np.ndarray,
                  taut: np.ndarray | None = None) -> np.ndarray:
    """dy/dp (B, m + 1, n) at the start roots y (B, m + 1) of F(.; p0), scaled to unit norm
    and on their charts conj(y) . y = 1, as the trackers begin: F is linear in p, so the first
    tangent of a path to any p1 is this times p1 - p0. Computed once for a start system that
    serves many targets (the oracle's moved starts), it saves every path one solve a target."""
    y = normalised(np.asarray(starts, complex))
    count, n = len(y), system.n_cables
    p0 = np.broadcast_to(np.asarray(p0, complex), (count, n))
    taut = np.broadcast_to(system.taut_mask if taut is None else taut, (count, n))
    _, jac = system.evaluate(y, p0, taut)
    full = np.concatenate([jac, y.conj()[:, None, :]], axis=1)
    unit = np.eye(n, dtype=complex)
    columns = [np.concatenate([system.parameter_derivative(y, np.broadcast_to(unit[i], (count, n)), taut),
                               np.zeros((count, 1))], axis=1) for i in range(n)]
    with threadpool_limits(limits=1, user_api="blas"):
        return -batched_solve(full, np.stack(columns, axis=-1))


def track_homotopy(hom: Homotopy, starts: np.ndarray, settings: TrackSettings = DEFAULT_SETTINGS,
                   stop: Callable[[], bool] | None = None, tangents: np.ndarray | None = None) -> PathEnds:
    """The numpy tracker, for any :class:`Homotopy`: every path from s = 0 to 1, one step per
    iteration for all paths at once (BLAS single-threaded); arguments and result as :func:`track`,
    ``tangents`` (B, m + 1) the paths' first tangents dy/ds (default: solved for)."""
    with threadpool_limits(limits=1, user_api="blas"):
        return _track(hom, starts, settings, stop, tangents)


def _track(hom: Homotopy, starts: np.ndarray, settings: TrackSettings, stop: Callable[[], bool] | None,
           tangents: np.ndarray | None) -> PathEnds:
    y = normalised(np.asarray(starts, complex))
    count = len(y)
    every = np.arange(count)
    s = np.zeros(count)
    with np.errstate(all="ignore"):
        v = hom.newton(every, y, s, y.conj(), tangent=True)[1] if tangents is None else np.array(tangents, complex)
    y_prev, v_prev = np.zeros_like(y), np.zeros_like(y)
    d_prev = np.zeros(count)  # s-distance to the previous point (0: no history yet)
    step = np.full(count, settings.initial_step)
    steps = np.zeros(count, dtype=int)
    active = np.ones(count, dtype=bool)
    failed = np.zeros(count, dtype=bool)
    for _ in range(settings.max_iterations):
        idx = np.flatnonzero(active)
        if idx.size == 0 or (stop is not None and stop()):
            break
        h = np.minimum(step[idx], 1.0 - s[idx])
        s_new = s[idx] + h
        patch = y[idx].conj()
        history = d_prev[idx] > 0
        with np.errstate(all="ignore"):
            guess = y[idx] + h[:, None] * v[idx]
            if history.any():
                k = np.flatnonzero(history)
                j = idx[k]
                guess[k] = _hermite(y_prev[j], v_prev[j], y[j], v[j], d_prev[j], h[k])
            delta, _ = hom.newton(idx, guess, s_new, patch)
            guess = guess - delta
            first = np.linalg.norm(delta, axis=1)
            delta, tangent = hom.newton(idx, guess, s_new, patch, tangent=True)
            guess = guess - delta
            second = np.linalg.norm(delta, axis=1)
            scale = np.linalg.norm(guess, axis=1)
            first, second = first / scale, second / scale
            ok = (np.isfinite(second) & np.isfinite(first) & (first < settings.predictor_tolerance)
                  & ((second < settings.corrector_tolerance) | (second < settings.contraction * first)))
            order = np.where(history, 4.0, 2.0)
            ratio = np.where(np.isfinite(first) & (first > 0), settings.predictor_tolerance / first, 0.0)
            factor = np.clip(0.8 * ratio ** (1.0 / order), 0.2, 3.0)
        acc = idx[ok]
        if acc.size:
            new_patch = normalised(guess[ok]).conj()
            y_prev[acc], v_prev[acc] = _to_patch(new_patch, y[acc], v[acc])
            y[acc], v[acc] = _to_patch(new_patch, guess[ok], tangent[ok])
            d_prev[acc] = h[ok]
            s[acc] = np.where(s_new[ok] >= 1.0 - 1e-14, 1.0, s_new[ok])
            steps[acc] += 1
        step[idx] = np.minimum(settings.max_step, h * np.where(ok, factor, np.minimum(factor, 0.5)))
        active[acc[s[acc] >= 1.0]] = False
        rej = idx[~ok]
        too_small = rej[(step[rej] < settings.min_step) | (steps[rej] >= settings.max_steps)]
        failed[too_small], active[too_small] = True, False
    failed |= active
    done = np.flatnonzero(~failed)
    with np.errstate(all="ignore"):
        ones = np.ones(done.size)
        for _ in range(settings.final_iterations):
            y[done] = normalised(y[done])
            delta, _ = hom.newton(done, y[done], ones, y[done].conj())
            y[done] = y[done] - delta
    return PathEnds(normalised(y), ~failed, steps, s)


def _affine_arguments(system: QuadraticSystem, x: np.ndarray, p: np.ndarray,
                      taut: np.ndarray | None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """x (B, m) complex and p, taut broadcast to (B, n) (``taut`` default: the system's)."""
    x = np.asarray(x, complex)
    params = np.broadcast_to(np.asarray(p, complex), (len(x), system.n_cables))
    return x, params, np.broadcast_to(system.taut_mask if taut is None else taut, (len(x), system.n_cables))


def _homogeneous(x: np.ndarray) -> np.ndarray:
    return np.concatenate([x, np.ones((len(x), 1), dtype=x.dtype)], axis=1)


def polish(system: QuadraticSystem, x: np.ndarray, p: np.ndarray, taut: np.ndarray | None = None,
           iterations: int = 3, compiled: bool = True) -> np.ndarray:
    """``iterations`` complex Newton steps on the affine system (h = 1) from each point x (B, m)
    at squared lengths p ((n,) or (B, n)) with its subset ``taut`` ((n,) or (B, n); default: the
    system's); compiled like :func:`track` where a C compiler is available (there the steps stop
    once a correction is of rounding size)."""
    x, params, taut = _affine_arguments(system, x, p, taut)
    library = load_tracker(system) if compiled else None
    if library is not None:
        return library.polish(x, params, taut, iterations)
    with np.errstate(all="ignore"), threadpool_limits(limits=1, user_api="blas"):
        for _ in range(iterations):
            values, jac = system.evaluate(_homogeneous(x), params, taut)
            x = x - batched_solve(jac[:, :, :-1], values[..., None])[..., 0]
    return x


def affine_evaluate(system: QuadraticSystem, x: np.ndarray, p: np.ndarray, taut: np.ndarray | None = None,
                    compiled: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """F (B, m) and dF/dx (B, m, m) of the affine system at the points x (B, m), arguments as
    :func:`polish`."""
    x, params, taut = _affine_arguments(system, x, p, taut)
    library = load_tracker(system) if compiled else None
    if library is not None:
        return library.evaluate(x, params, taut)
    values, jac = system.evaluate(_homogeneous(x), params, taut)
    return values, jac[:, :, :-1]
