"""Nominal-stability constraints of the minimax NLP (internal to :mod:`casmu.design.nlp`).

The closed-loop characteristic polynomial of a fixed-structure controller
and the Hurwitz minors that make it stable, in generic arithmetic (numbers
or CasADi symbols), and the detection of a pole-zero cancellation at
``s = 0`` in the controller.
"""

from __future__ import annotations

import numpy as np

__all__ = ["closed_loop_polynomial", "hurwitz_minors"]


def _poly_at_jw(coefs, w):
    """Real and imaginary parts of ``sum_i c_i (j w)^(m - i)`` for generic coefficients."""
    m = len(coefs) - 1
    part = [[0.0, 0.0]]
    for i, c in enumerate(coefs):      # (j w)^p = w^p * (1, j, -1, -j)[p % 4]
        p = m - i
        sign, k = ((1, 0), (1, 1), (-1, 0), (-1, 1))[p % 4]
        part[0][k] = part[0][k] + sign * (w ** p) * c
    return part[0][0], part[0][1]


def _poly_mul(a, b):
    out = [0.0] * (len(a) + len(b) - 1)
    for i, x in enumerate(a):
        for j, y in enumerate(b):
            out[i + j] = out[i + j] + x * y
    return out


def closed_loop_polynomial(structure, theta, num_P22, den_P22, cancel=False):
    """``den_P22 den_K - num_P22 num_K`` with generic coefficients (descending powers).

    With ``cancel``, the factor ``s`` common to ``num_K`` and ``den_K`` is removed first.

    Parameters
    ----------
    structure : PIDStructure or FixedOrderStructure
    theta : sequence
        Controller parameters (numbers or CasADi symbols).
    num_P22, den_P22 : array_like
        The nominal loop ``P22 = e/u``.
    cancel : bool

    Returns
    -------
    list
        Coefficients in descending powers.
    """
    num, den = structure.polynomials(theta)
    num, den = (list(num)[:-1], list(den)[:-1]) if cancel else (list(num), list(den))
    a = _poly_mul([float(v) for v in den_P22], den)
    b = _poly_mul([float(v) for v in num_P22], num)
    n = max(len(a), len(b))
    return [x - y for x, y in zip([0.0] * (n - len(a)) + a, [0.0] * (n - len(b)) + b)]


def hurwitz_minors(c, det=None):
    r"""Leading principal minors ``Delta_1 .. Delta_(n-1)`` of the Hurwitz matrix of ``c``.

    ``c = [c_0, ..., c_n]`` in descending powers, ``c_0 > 0``. The polynomial
    is Hurwitz iff ``Delta_1, ..., Delta_n > 0``, ``Delta_n = c_n Delta_(n-1)``
    (Hurwitz criterion; equivalently, Lienard-Chipart). Generic arithmetic
    (numpy or CasADi), ``det`` the matching determinant.

    Parameters
    ----------
    c : sequence
        Polynomial coefficients, descending powers.
    det : callable, optional
        Determinant of a nested list (default ``numpy.linalg.det``).

    Returns
    -------
    list
    """
    if det is None:
        det = np.linalg.det
    n = len(c) - 1

    def coef(i):
        return c[i] if 0 <= i <= n else 0.0

    return [det([[coef(2 * j - i + 1) for j in range(k)] for i in range(k)]) for k in range(1, n)]


def _shift(c, sigma):
    """Coefficients of ``c(s - sigma)`` (generic arithmetic, descending powers)."""
    r = [c[0]]
    for ci in c[1:]:
        r = _poly_mul(r, [1.0, -sigma])
        r[-1] = r[-1] + ci
    return r


def _cancellation(structure, theta0):
    """Whether ``K(theta0)`` has a factor ``s`` in numerator and denominator, and which
    parameters must stay fixed to keep it (those that move either constant coefficient)."""
    th0 = np.asarray(theta0, float)
    num, den = structure.polynomials(th0)
    cancel = float(num[-1]) == 0.0 and float(den[-1]) == 0.0
    fixed = np.zeros(th0.size, bool)
    if cancel:
        for i in range(th0.size):
            dth = th0.copy()
            dth[i] += 1e-3 * max(1.0, abs(th0[i]))
            n1, d1 = structure.polynomials(dth)
            fixed[i] = float(n1[-1]) != 0.0 or float(d1[-1]) != 0.0
    return cancel, fixed
