"""A batched predictor-corrector path tracker for parameter homotopies of a QuadraticSystem.

The parameters move on the straight segment p(s) = p0 + s (p1 - p0), s in [0, 1]; with a
complex generic p0 this segment misses the discriminant with probability one. Points live in
projective space on a moving orthogonal patch: before each step a path's point is scaled to
|y| = 1 and fixed by a . y = 1 with a = conj(y), so a path heading to a solution at infinity
stays finite (its h tends to 0) and no path can run off to a chart's edge. All paths advance together in numpy: each has its own
step size, chosen from the size of its first Newton correction (RK4 predictor, error ~ step^5).
A step is accepted only when that first correction is small, which guards against path jumping.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .polynomial import QuadraticSystem


@dataclass(frozen=True)
class TrackSettings:
    """Step-size and accuracy controls of :func:`track`."""

    initial_step: float = 0.05
    max_step: float = 0.25
    min_step: float = 1e-10
    #: largest accepted first Newton correction, relative to |y|
    predictor_tolerance: float = 1e-6
    #: largest accepted final Newton correction, relative to |y|
    corrector_tolerance: float = 1e-9
    corrector_iterations: int = 2
    final_iterations: int = 3
    max_iterations: int = 5000
    #: accepted steps after which a path counts as failed (it is crawling near a singularity)
    max_steps: int = 1000


@dataclass(frozen=True)
class PathEnds:
    """Endpoints y (B, m + 1) on the patch, success flags, accepted steps and the s reached."""

    points: np.ndarray
    success: np.ndarray
    steps: np.ndarray
    reached: np.ndarray


def normalised(points: np.ndarray) -> np.ndarray:
    """Homogeneous points scaled to unit norm (F is homogeneous: the roots do not move)."""
    return points / np.linalg.norm(points, axis=1, keepdims=True)


class _Homotopy:
    """H(y, s) = [F(y; p(s)); a . y - 1] and its derivatives for a batch of paths."""

    def __init__(self, system: QuadraticSystem, p0: np.ndarray, p1: np.ndarray):
        self.system, self.p0, self.dp = system, p0, p1 - p0
        self.patch = np.zeros((0, system.n_unknowns + 1), complex)

    def params(self, s: np.ndarray) -> np.ndarray:
        return self.p0[None] + s[:, None] * self.dp[None]

    def newton_step(self, y: np.ndarray, s: np.ndarray) -> np.ndarray:
        values, jac = self.system.evaluate(y, self.params(s))
        full = np.concatenate([jac, self.patch[:, None, :]], axis=1)
        rhs = np.concatenate([values, (np.einsum("bu,bu->b", y, self.patch) - 1.0)[:, None]], axis=1)
        return _solve(full, rhs)

    def velocity(self, y: np.ndarray, s: np.ndarray) -> np.ndarray:
        _, jac = self.system.evaluate(y, self.params(s))
        full = np.concatenate([jac, self.patch[:, None, :]], axis=1)
        ds = self.system.parameter_derivative(y) @ self.dp
        return -_solve(full, np.concatenate([ds, np.zeros((len(y), 1))], axis=1))


def _solve(matrices: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """Batched solve; a singular matrix gives a NaN row instead of an exception."""
    try:
        return np.linalg.solve(matrices, rhs[..., None])[..., 0]
    except np.linalg.LinAlgError:
        out = np.full_like(rhs, np.nan)
        for i in range(len(rhs)):
            try:
                out[i] = np.linalg.solve(matrices[i], rhs[i])
            except np.linalg.LinAlgError:
                pass
        return out


def _rk4(hom: _Homotopy, y: np.ndarray, s: np.ndarray, step: np.ndarray) -> np.ndarray:
    h = step[:, None]
    k1 = hom.velocity(y, s)
    k2 = hom.velocity(y + h / 2 * k1, s + step / 2)
    k3 = hom.velocity(y + h / 2 * k2, s + step / 2)
    k4 = hom.velocity(y + h * k3, s + step)
    return y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def track(
    system: QuadraticSystem,
    starts: np.ndarray,
    p0: np.ndarray,
    p1: np.ndarray,
    settings: TrackSettings = TrackSettings(),
) -> PathEnds:
    """Follow every start root y (B, m + 1) of F(.; p0) to a root of F(.; p1); the endpoints
    come back with unit norm."""
    hom = _Homotopy(system, np.asarray(p0, complex), np.asarray(p1, complex))
    y = normalised(np.asarray(starts, complex))
    count = len(y)
    s = np.zeros(count)
    step = np.full(count, settings.initial_step)
    steps = np.zeros(count, dtype=int)
    active = np.ones(count, dtype=bool)
    failed = np.zeros(count, dtype=bool)
    for _ in range(settings.max_iterations):
        idx = np.flatnonzero(active)
        if idx.size == 0:
            break
        h = np.minimum(step[idx], 1.0 - s[idx])
        s_new = s[idx] + h
        y[idx] = normalised(y[idx])
        hom.patch = y[idx].conj()
        with np.errstate(all="ignore"):
            guess = _rk4(hom, y[idx], s[idx], h)
            scale = np.maximum(1.0, np.linalg.norm(guess, axis=1))
            first = np.inf
            for it in range(settings.corrector_iterations):
                delta = hom.newton_step(guess, s_new)
                guess = guess - delta
                size = np.linalg.norm(delta, axis=1) / scale
                first = size if it == 0 else first
            ok = np.isfinite(size) & (first < settings.predictor_tolerance) & (size < settings.corrector_tolerance)
            ratio = np.where(np.isfinite(first) & (first > 0), settings.predictor_tolerance / first, 0.0)
            factor = np.clip(0.8 * ratio**0.2, 0.25, 2.0)
        acc, rej = idx[ok], idx[~ok]
        y[acc], s[acc] = guess[ok], np.where(s_new[ok] >= 1.0 - 1e-15, 1.0, s_new[ok])
        steps[acc] += 1
        step[idx] = np.minimum(settings.max_step, h * np.where(ok, factor, np.minimum(factor, 0.5)))
        active[acc[s[acc] >= 1.0]] = False
        too_small = rej[(step[rej] < settings.min_step) | (steps[rej] >= settings.max_steps)]
        failed[too_small], active[too_small] = True, False
    failed |= active
    done = ~failed
    with np.errstate(all="ignore"):
        ones = np.ones(int(done.sum()))
        y[done] = normalised(y[done])
        hom.patch = y[done].conj()
        for _ in range(settings.final_iterations):
            y[done] = y[done] - hom.newton_step(y[done], ones)
    return PathEnds(normalised(y), done, steps, s)
