"""Argument checks and the point evaluator of :mod:`casmu.design.pso` (internal).

The checks raise ``TypeError``/``ValueError`` naming the argument; the
evaluator applies the module's constraint convention (feasible iff every
``g_j <= 0``, violation ``sum_j max(g_j, 0)``) and its treatment of
non-finite values (NaN objective -> ``+inf``, NaN constraint -> infinite
violation).
"""

from __future__ import annotations

import math
import numbers
from typing import Any

import numpy as np
from scipy.optimize import Bounds


def _int_arg(name: str, value: Any, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise TypeError(f"{name} must be an integer, got {type(value).__name__}")
    value = int(value)
    if value < minimum:
        raise ValueError(f"{name} must be >= {minimum}, got {value}")
    return value


def _real_arg(name: str, value: Any, minimum: float | None = None) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be a real number, got {type(value).__name__}")
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"{name} must be finite, got {value}")
    if minimum is not None and value < minimum:
        raise ValueError(f"{name} must be >= {minimum}, got {value}")
    return value


def _parse_bounds(bounds: Any) -> tuple[np.ndarray, np.ndarray]:
    if isinstance(bounds, Bounds):
        try:
            lb, ub = np.broadcast_arrays(np.atleast_1d(np.asarray(bounds.lb, dtype=float)),
                                         np.atleast_1d(np.asarray(bounds.ub, dtype=float)))
        except ValueError as exc:
            raise ValueError(f"bounds: lb and ub of the Bounds object have incompatible "
                             f"shapes ({exc})") from None
        if lb.ndim != 1:
            raise ValueError(f"bounds: Bounds.lb and Bounds.ub must be 1-D, got shape {lb.shape}")
        lb, ub = lb.copy(), ub.copy()
    else:
        if bounds is None or isinstance(bounds, (str, bytes, dict)) or not hasattr(bounds, "__len__"):
            raise TypeError("bounds must be a sequence of (low, high) pairs or a "
                            f"scipy.optimize.Bounds, got {type(bounds).__name__}")
        try:
            arr = np.asarray(bounds, dtype=float)
        except (TypeError, ValueError):
            raise ValueError("bounds must be a sequence of (low, high) pairs of real numbers") from None
        if arr.ndim != 2 or arr.shape[1] != 2:
            raise ValueError("bounds must be a sequence of (low, high) pairs, i.e. of shape "
                             f"(n_dim, 2); got shape {arr.shape}")
        lb, ub = arr[:, 0].copy(), arr[:, 1].copy()
    if lb.size == 0:
        raise ValueError("bounds must describe at least one dimension")
    if not (np.all(np.isfinite(lb)) and np.all(np.isfinite(ub))):
        bad = np.flatnonzero(~(np.isfinite(lb) & np.isfinite(ub)))
        raise ValueError(f"bounds must be finite (PSO samples the box); dimension(s) "
                         f"{bad.tolist()} are not")
    if np.any(lb > ub):
        bad = np.flatnonzero(lb > ub)
        raise ValueError(f"bounds: low > high in dimension(s) {bad.tolist()}")
    return lb, ub


def _as_violation(g: Any, n: int | None) -> np.ndarray | float:
    """Violation(s) ``sum_j max(g_j, 0)`` of constraint output ``g``.

    With ``n`` None, ``g`` belongs to one point (scalar or 1-D); otherwise to
    ``n`` points (shape (n,) or (n, m)).
    """
    arr = np.asarray(g)
    if arr.dtype == bool:
        raise TypeError("the constraint must return real values g (feasible iff all g <= 0), "
                        "not booleans; return e.g. 0.0 / 1.0 or mu - 1")
    try:
        arr = arr.astype(float)
    except (TypeError, ValueError):
        raise TypeError(f"the constraint returned a non-numeric value ({g!r})") from None
    if n is None:
        if arr.ndim > 1:
            raise ValueError(f"the constraint must return a scalar or a 1-D array per point, "
                             f"got shape {arr.shape}")
        arr = arr.reshape(1, -1)
    else:
        if arr.ndim == 1 and arr.shape[0] == n:
            arr = arr.reshape(n, 1)
        elif not (arr.ndim == 2 and arr.shape[0] == n):
            raise ValueError(f"with vectorized=True the constraint must return shape ({n},) or "
                             f"({n}, m), got shape {arr.shape}")
    if arr.shape[1] == 0:
        viol = np.zeros(arr.shape[0])
    else:
        pos = np.where(np.isnan(arr), np.inf, np.maximum(arr, 0.0))
        viol = pos.sum(axis=1)
    return float(viol[0]) if n is None else viol


def _as_objective(f: Any, n: int | None) -> np.ndarray | float:
    try:
        arr = np.asarray(f, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(f"func must return real values, got {f!r}") from None
    if n is None:
        if arr.size != 1:
            raise ValueError(f"func must return a scalar, got shape {arr.shape}")
        val = float(arr.reshape(()))
        return math.inf if math.isnan(val) else val
    if arr.size != n or arr.ndim > 2 or (arr.ndim == 2 and 1 not in arr.shape):
        raise ValueError(f"with vectorized=True func must return shape ({n},), got {arr.shape}")
    arr = arr.reshape(n).copy()
    arr[np.isnan(arr)] = np.inf
    return arr


def _split_joint(out: Any) -> tuple[Any, Any]:
    if isinstance(out, (str, bytes)):
        raise TypeError("with constraint='joint' func must return a pair (f, g)")
    try:
        f, g = out
    except (TypeError, ValueError):
        raise TypeError("with constraint='joint' func must return a pair (f, g), got "
                        f"{type(out).__name__}") from None
    return f, g


class _PointEvaluator:
    """Picklable evaluation of one point: returns ``(f, g)`` (g None if unconstrained)."""

    def __init__(self, func, args, constraint, joint):
        self.func = func
        self.args = args
        self.constraint = constraint
        self.joint = joint

    def __call__(self, x):
        if self.joint:
            return _split_joint(self.func(x, *self.args))
        f = self.func(x, *self.args)
        g = None if self.constraint is None else self.constraint(x)
        return f, g
