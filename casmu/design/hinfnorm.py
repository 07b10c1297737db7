"""H-infinity norm of stable systems (AB13DD with equilibration, cross-checked) and stability tests.

Used by the synthesis engine (:mod:`casmu.design.hinfsyn`, which re-exports
both functions), the D-K iteration and controller reduction.
"""

from __future__ import annotations

import numpy as np

__all__ = ["hinf_norm", "is_stable"]


def hinf_norm(sys, tol=1e-10):
    """H-infinity norm and peak frequency of a stable system by SLICOT AB13DD *with equilibration*.

    :func:`casmu.analysis.hinf_norm` calls AB13DD with ``EQUIL = 'N'``; on the
    stiff, badly scaled D-scaled loops of the D-K iteration that returns
    wrong values (e.g. 161.6 "at w = 0" for a loop whose true peak is 2.66
    at 0.216 rad/s). ``EQUIL = 'S'`` (TB01ID scaling first) is accurate there;
    the value is also checked against a direct evaluation at the reported
    frequency, and a dense sweep (golden-section refined) replaces it when
    the two disagree.

    Parameters
    ----------
    sys : casmu.statespace.SS or control.StateSpace
    tol : float

    Returns
    -------
    (float, float)
        Norm and frequency [rad/s].
    """
    from slycot import ab13dd

    from ..statespace import as_ss

    S = as_ss(sys)
    A, B, C, D = S.A, S.B, S.C, S.D
    n = A.shape[0]
    if n == 0:
        return float(np.linalg.norm(D, 2)), 0.0
    g, f = ab13dd("C", "I", "S", "D", n, B.shape[1], C.shape[0], A, np.eye(n), B, C, D, tol)
    g, f = float(g), float(f)
    # cross-check the value at the reported frequency (AB13DD can misjudge w = 0 on stiff loops)
    if not np.isfinite(f) or f > 1e300:      # the peak is at infinite frequency
        direct = float(np.linalg.norm(D, 2))
    else:
        direct = _sigma_max(A, B, C, D, np.array([max(f, 1e-300)]))[0]
    if np.isfinite(g) and abs(direct - g) <= 1e-3 * max(g, 1e-300):
        return g, f
    return _sweep_norm(A, B, C, D)


def _sigma_max(A, B, C, D, w):
    from ..lft import ss_freqresp

    return np.linalg.svd(ss_freqresp(A, B, C, D, w), compute_uv=False)[:, 0]


def _sweep_norm(A, B, C, D):
    """Peak of sigma_max by a dense sweep over the pole range, refined by golden-section search."""
    from scipy.optimize import minimize_scalar

    p = np.abs(np.linalg.eigvals(A))
    p = p[p > 0]
    lo = np.log10(p.min()) - 3 if p.size else -6
    hi = np.log10(p.max()) + 3 if p.size else 6
    w = np.r_[0.0, np.logspace(lo, hi, 60 * int(hi - lo + 1))]
    sv = _sigma_max(A, B, C, D, w)
    i = int(np.argmax(sv))
    if 0 < i < w.size - 1:
        r = minimize_scalar(lambda lw: -_sigma_max(A, B, C, D, np.array([10.0 ** lw]))[0],
                            bounds=(np.log10(w[i - 1]) if w[i - 1] > 0 else lo - 1, np.log10(w[i + 1])),
                            method="bounded", options={"xatol": 1e-10})
        if -r.fun > sv[i]:
            return float(-r.fun), float(10.0 ** r.x)
    return float(sv[i]), float(w[i])


def is_stable(poles, rtol=1e-11):
    """All poles in the open left half plane, with a margin ``rtol * max(1, max |p|)``.

    Parameters
    ----------
    poles : array_like
    rtol : float
        Relative margin.

    The margin is relative to the fastest pole (eigenvalue accuracy scales
    with ``||A||``) and small: D-scaled loops are stiff, e.g. the distillation
    column's weight pole at ``-1e-6`` next to D-scale zeros at ``-1000``.
    """
    poles = np.asarray(poles)
    return bool(poles.size == 0 or np.max(np.real(poles)) < -rtol * max(1.0, np.max(np.abs(poles))))
