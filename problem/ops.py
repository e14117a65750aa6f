"""Two tiny array namespaces the equations in :mod:`problem.equations` are written against.

The equations work on *components*: a pose quantity is one value per candidate (numpy: shape
``(N, 1)``; CasADi: a 1x1 SX), a per-cable quantity one value per candidate and cable (numpy:
``(N, n)``; CasADi: a 1xn SX row). Broadcasting does the rest, so the same source evaluates a
whole GA population in numpy and builds the symbolic graph that IPOPT differentiates.
"""

from __future__ import annotations

from typing import Any, Sequence

import casadi as ca
import numpy as np


class NumpyOps:
    """Batched numpy evaluation: pose components (N, 1), per-cable components (N, n)."""

    sin = staticmethod(np.sin)
    cos = staticmethod(np.cos)
    sqrt = staticmethod(np.sqrt)
    atan2 = staticmethod(np.arctan2)
    asinh = staticmethod(np.arcsinh)

    @staticmethod
    def cables(values: np.ndarray) -> np.ndarray:
        """A per-cable constant (one value per cable)."""
        return np.asarray(values, dtype=float)

    @staticmethod
    def split(values: Any, n: int) -> tuple[Any, Any]:
        """Two per-cable quantities packed side by side (2n entries per candidate), apart."""
        return values[..., :n], values[..., n:]

    @staticmethod
    def join(first: Any, second: Any) -> np.ndarray:
        """Two per-cable quantities side by side (2n entries per candidate)."""
        return np.concatenate(np.broadcast_arrays(first, second), axis=-1)

    @staticmethod
    def cable_sum(values: Any) -> Any:
        """Sum over the cables, keeping a pose-shaped (N, 1) result."""
        return np.sum(values, axis=-1, keepdims=True)

    @staticmethod
    def residual(length_rows: np.ndarray, wrench: Sequence[Any]) -> np.ndarray:
        """Stack n length residuals and 6 wrench components into (N, n + 6)."""
        n_rows = length_rows.shape[0]
        cols = [np.broadcast_to(w, (n_rows, 1)) for w in wrench]
        return np.concatenate([length_rows, *cols], axis=-1)

    @staticmethod
    def jacobian(length_dq: Sequence[Any], wrench_dq: Sequence[Sequence[Any]], wrench_df: Sequence[Any]) -> np.ndarray:
        """Assemble the (N, n + 6, 6 + n) Jacobian from its blocks (see equations.jacobian)."""
        n_rows, n = np.broadcast_shapes(*(np.shape(a) for a in wrench_df))
        jac = np.zeros((n_rows, n + 6, 6 + n))
        for j, column in enumerate(length_dq):
            jac[:, :n, j] = column
        for k in range(6):
            for j in range(6):
                jac[:, n + k, j] = np.broadcast_to(wrench_dq[k][j], (n_rows, 1))[:, 0]
            jac[:, n + k, 6:] = wrench_df[k]
        return jac


class CasadiOps:
    """Symbolic CasADi evaluation: pose components 1x1 SX, per-cable components 1xn SX rows."""

    sin = staticmethod(ca.sin)
    cos = staticmethod(ca.cos)
    sqrt = staticmethod(ca.sqrt)
    atan2 = staticmethod(ca.atan2)
    asinh = staticmethod(ca.asinh)

    @staticmethod
    def cables(values: np.ndarray) -> ca.DM:
        return ca.DM(np.asarray(values, dtype=float)).T

    @staticmethod
    def split(values: Any, n: int) -> tuple[Any, Any]:
        return values[:, :n], values[:, n:]

    @staticmethod
    def join(first: Any, second: Any) -> ca.SX:
        return ca.horzcat(first, second)

    @staticmethod
    def cable_sum(values: Any) -> Any:
        return ca.sum2(values)

    @staticmethod
    def residual(length_rows: Any, wrench: Sequence[Any]) -> ca.SX:
        return ca.vertcat(length_rows.T, *wrench)

    @staticmethod
    def jacobian(length_dq: Sequence[Any], wrench_dq: Sequence[Sequence[Any]], wrench_df: Sequence[Any]) -> ca.SX:
        n = wrench_df[0].shape[1]
        jac = ca.SX.zeros(n + 6, 6 + n)
        for j, column in enumerate(length_dq):
            jac[:n, j] = column.T
        for k in range(6):
            for j in range(6):
                jac[n + k, j] = wrench_dq[k][j]
            jac[n + k, 6:] = wrench_df[k]
        return jac
