r"""Fixed-order controllers with poles stable by construction (paper, Step 8).

:class:`FixedOrderStructure` is the family, in gain-normalised partial fractions,

.. math::

    K(s) = d + \frac{\rho_0}{s}
           + \sum_k \frac{\rho_{k,1} \sqrt{b_k}\, s + \rho_{k,0}\, b_k}{s^2 + a_k s + b_k}
           + \sum_l \frac{\rho_l\, c_l}{s + c_l},
    \qquad a_k = 10^{\alpha_k},\ b_k = 10^{\beta_k},\ c_l = 10^{\gamma_l},

of order ``m = i + 2 n_q + n_r`` (``i = 1`` with the integrator term, as in
the paper's PID). Every pole other than the integrator is in the open left
half-plane for any parameter value (positive coefficients of each quadratic
or linear factor): the search never meets an unstable controller, and the
logarithmic pole parameters keep widely spaced time constants on comparable
scales. The residues are normalised so that every ``rho`` is a gain (the DC
gain of its term, or the gain near its corner frequency), so all numerator
parameters share the scale of ``K`` whatever the pole locations. The paper's
PID is ``d = K1 + K3/tau``, ``rho_0 = K2`` and one real pole ``c = 1/tau``
with ``rho = -K3/tau``.

``theta = (d, [rho_0], rho_11, rho_10, ..., rho_1, ..., alpha_1, beta_1, ...,
gamma_1, ...)``. Like :class:`casmu.controllers.PIDStructure`, the structure
offers ``response(theta, s)`` and ``polynomials(theta)`` written with plain
arithmetic, so the same code evaluates a numpy swarm (in
:class:`casmu.design.objective.RobustObjective`) and CasADi symbols (in
:class:`casmu.design.nlp.MinimaxNLP`).

Examples
--------
>>> import numpy as np
>>> from casmu.controllers import PID
>>> K = PID(11.9741, 0.0216, 74.6978, 0.1808)
>>> st = FixedOrderStructure(3)
>>> th = st.embed(K)
>>> bool(np.allclose(st.freqresp(th, [0.1, 1.0])[0], K.freqresp([0.1, 1.0])))
True
"""

from __future__ import annotations

import numpy as np

from .hurwitz import _poly_mul

__all__ = ["FixedOrderStructure"]


def _padd(a, b):
    n = max(len(a), len(b))
    a = [0.0] * (n - len(a)) + list(a)
    b = [0.0] * (n - len(b)) + list(b)
    return [x + y for x, y in zip(a, b)]


def _prod(factors):
    out = [1.0]
    for f in factors:
        out = _poly_mul(out, f)
    return out


class FixedOrderStructure:
    """Order-``m`` SISO controllers with stable-by-construction poles (module docstring).

    Parameters
    ----------
    order : int
        Denominator degree ``m >= 1`` (the numerator has degree ``m``: biproper).
    integrator : bool
        Include a pole at ``s = 0`` (the remaining ``m - 1`` poles are stable).
    gain_bounds : array_like (m + 1, 2), optional
        Box of the gains ``d, rho`` (default ``[-1e3, 1e3]`` each).
    log_pole_bounds : (low, high)
        Box of every ``alpha, beta, gamma`` (base-10 logarithms of the
        factor coefficients); default ``(-4, 3)`` (and ``(-8, 6)`` for the
        constant terms ``b`` of the quadratics).

    Attributes
    ----------
    names : tuple of str
    bounds : ndarray (n_params, 2)
    n_params : int
    """

    def __init__(self, order, integrator=True, gain_bounds=None, log_pole_bounds=(-4.0, 3.0)):
        order = int(order)
        if order < 1:
            raise ValueError(f"order must be >= 1, got {order}")
        self.order = order
        self.integrator = bool(integrator)
        rest = order - (1 if self.integrator else 0)
        self.n_quad, self.n_real = rest // 2, rest % 2
        lo, hi = (float(v) for v in log_pole_bounds)
        if not lo < hi:
            raise ValueError("log_pole_bounds must be (low, high) with low < high")
        names = ["d"] + (["rho_0"] if self.integrator else [])
        for k in range(self.n_quad):
            names += [f"rho_{k + 1}s", f"rho_{k + 1}c"]
        names += [f"rho_r{k + 1}" for k in range(self.n_real)]
        self.n_gains = len(names)
        pb = []
        for k in range(self.n_quad):
            names += [f"log_a{k + 1}", f"log_b{k + 1}"]
            pb += [[lo, hi], [2 * lo, 2 * hi]]
        for k in range(self.n_real):
            names.append(f"log_c{k + 1}")
            pb.append([lo, hi])
        gb = np.tile([-1e3, 1e3], (self.n_gains, 1)) if gain_bounds is None else np.asarray(gain_bounds, float)
        if gb.shape != (self.n_gains, 2) or np.any(gb[:, 0] > gb[:, 1]):
            raise ValueError(f"gain_bounds must be {self.n_gains} (low, high) pairs")
        self.names = tuple(names)
        self.bounds = np.vstack([gb, np.asarray(pb, float).reshape(-1, 2)])
        self.n_params = len(self.names)
        self.label = f"fixed-order-{order}{'-integral' if self.integrator else ''}"

    # -- construction ---------------------------------------------------------
    @classmethod
    def for_problem(cls, problem, order, seed=None, integrator=True, spread=4.0):
        """A structure for ``problem`` with a gain box sized from the PID box or a seed.

        Parameters
        ----------
        problem : casmu.problems.Problem
        order : int
        seed : controller, optional
            If given, every gain box is ``+- (spread max|rho_seed| )`` around
            the seed's embedding (the seed is inside); otherwise
            ``+- 2 (K1_max + K2_max + K3_max / tau_typ)`` with ``tau_typ``
            the middle of the PID box's ``tau`` range.
        """
        b = np.asarray(problem.pid_bounds, float)
        st = cls(order, integrator=integrator)
        if seed is not None:
            th = st.embed(seed, clip=False)[: st.n_gains]
            half = spread * max(float(np.max(np.abs(th))), 1.0)
            gb = np.stack([th - half, th + half], axis=1)
        else:
            big = 2.0 * (b[0, 1] + b[1, 1] + b[2, 1] / (0.5 * (b[3, 0] + b[3, 1])))
            gb = np.tile([-big, big], (st.n_gains, 1))
        return cls(order, integrator=integrator, gain_bounds=gb)

    # -- generic arithmetic -----------------------------------------------------
    def _terms(self, theta):
        """``[(numerator coefficients, denominator factor or None)]`` and the factors."""
        j = self.n_gains
        g = [theta[i] for i in range(self.n_gains)]
        factors, terms = [], []
        gi = 1
        if self.integrator:
            factors.append([1.0, 0.0])
            terms.append(([g[1]], 0))
            gi = 2
        for k in range(self.n_quad):
            a, b = 10.0 ** theta[j], 10.0 ** theta[j + 1]
            rb = 10.0 ** (0.5 * theta[j + 1])
            j += 2
            factors.append([1.0, a, b])
            terms.append(([g[gi] * rb, g[gi + 1] * b], len(factors) - 1))
            gi += 2
        for k in range(self.n_real):
            c = 10.0 ** theta[j]
            j += 1
            factors.append([1.0, c])
            terms.append(([g[gi] * c], len(factors) - 1))
            gi += 1
        return g[0], terms, factors

    def polynomials(self, theta):
        """Numerator and denominator in descending powers (generic arithmetic)."""
        d, terms, factors = self._terms(theta)
        den = _prod(factors)
        num = [d * c for c in den]
        for coef, idx in terms:
            others = _prod([f for i, f in enumerate(factors) if i != idx])
            num = _padd(num, _poly_mul(coef, others))
        return num, den

    def response(self, theta, s):
        """``K(s)``: numpy ``theta (n, p)`` and ``s (k,)`` give ``(n, k)``; also CasADi scalars."""
        if isinstance(theta, np.ndarray) and theta.ndim == 2:
            cols = [theta[:, i : i + 1] for i in range(theta.shape[1])]
            s = np.asarray(s)[None, :]
        else:
            cols = theta
        d, terms, factors = self._terms(cols)
        out = d + 0 * s
        for coef, idx in terms:
            out = out + _horner(coef, s) / _horner(factors[idx], s)
        return out

    def freqresp(self, theta, omega):
        """Batched ``K(j w)``: theta ``(n, p)``, omega ``(k,)`` -> ``(n, k)``."""
        th = np.atleast_2d(np.asarray(theta, dtype=float))
        return self.response(th, 1j * np.asarray(omega, dtype=float))

    # -- numbers ----------------------------------------------------------------
    def check(self, theta):
        """``theta`` as an array, validated against the box."""
        th = np.asarray(theta, float).ravel()
        if th.size != self.n_params or not np.all(np.isfinite(th)):
            raise ValueError(f"theta must be {self.n_params} finite numbers")
        bad = [n for n, v, (lo, hi) in zip(self.names, th, self.bounds) if not lo <= v <= hi]
        if bad:
            raise ValueError(f"theta outside the box: {bad}")
        return th

    def tf_coefficients(self, theta):
        """``(num, den)`` as float arrays (descending powers)."""
        num, den = self.polynomials(np.asarray(theta, float))
        return np.array([float(v) for v in num]), np.array([float(v) for v in den])

    def controller(self, theta):
        """The controller as a :class:`casmu.controllers.LTIController`."""
        import control

        from casmu.controllers import LTIController

        num, den = self.tf_coefficients(theta)
        return LTIController(control.tf(num, den), name=self.label)

    def poles(self, theta):
        """Controller poles."""
        return np.roots(self.tf_coefficients(theta)[1])

    def fastest_pole(self, theta):
        """Largest pole magnitude of each row of ``theta``."""
        th = np.atleast_2d(np.asarray(theta, float))
        return np.array([np.max(np.abs(self.poles(t)), initial=0.0) for t in th])

    @property
    def max_pole(self):
        """Upper bound on the pole magnitudes over the box."""
        hi = self.bounds[self.n_gains :, 1]
        if hi.size == 0:
            return 0.0
        out, j = 0.0, 0
        for _ in range(self.n_quad):
            out = max(out, 10.0 ** hi[j] + 10.0 ** (0.5 * hi[j + 1]))
            j += 2
        for _ in range(self.n_real):
            out = max(out, 10.0 ** hi[j])
            j += 1
        return out

    def embed(self, controller, clip=True, pad=None):
        """Parameters of this structure representing ``controller`` exactly (if possible).

        Missing poles are added as fast real poles (default 10 x the fastest
        pole, at least 10 rad/s) with zero residue, so the transfer function is
        unchanged. A controller without integrator (a PID with ``K2 = 0``)
        gets ``rho_0 = 0``.

        Parameters
        ----------
        controller : PID or LTIController
            Biproper or strictly proper, with simple stable poles (and at most
            one at ``s = 0``), of order at most ``self.order``.
        clip : bool
            Clip the result into the box.

        Raises
        ------
        ValueError
            If the controller does not fit.
        """
        tf = controller.tf()
        num = np.trim_zeros(np.asarray(tf.num[0][0], float), "f")
        den = np.trim_zeros(np.asarray(tf.den[0][0], float), "f")
        if num.size > den.size:
            raise ValueError("the controller is improper")
        num, den = num / den[0], den / den[0]
        d = num[0] if num.size == den.size else 0.0
        rem = np.polysub(num, d * den) if num.size == den.size else num
        r = np.roots(den)
        zero = np.abs(r) < 1e-12 * max(1.0, float(np.max(np.abs(r), initial=1.0)))
        dden = np.polyder(den)
        res = np.polyval(rem, r) / np.polyval(dden, r)
        rho0 = 0.0
        if np.any(zero):
            if not self.integrator:
                raise ValueError("the controller has an integrator but the structure has none")
            i0 = int(np.nonzero(zero)[0][0])
            rho0 = float(np.real(res[i0]))
            r, res = np.delete(r, i0), np.delete(res, i0)
        if np.any(r.real >= 0):
            raise ValueError("the controller has poles outside the open left half-plane")
        need = 2 * self.n_quad + self.n_real
        if r.size > need:
            raise ValueError(f"the controller has more poles than order {self.order}")
        p = pad if pad is not None else max(10.0, 10.0 * float(np.max(np.abs(r), initial=1.0)))
        extra = need - r.size
        r = np.r_[r, -p * (1.0 + 0.1 * np.arange(extra))]
        res = np.r_[res, np.zeros(extra)]
        pairs = [(z, R) for z, R in zip(r, res) if z.imag > 1e-12 * abs(z)]
        reals = sorted([(z.real, R.real) for z, R in zip(r, res) if abs(z.imag) <= 1e-12 * abs(z)])
        if len(pairs) > self.n_quad:
            raise ValueError("the controller has more complex pole pairs than quadratic factors")
        quads = []
        for z, R in pairs:              # R/(s-z) + conj: (2Re R s - 2 Re(R conj z)) / (s^2 - 2Re z s + |z|^2)
            quads.append((-2 * z.real, abs(z) ** 2, 2 * R.real, -2 * (R * np.conj(z)).real))
        while len(quads) < self.n_quad:
            (x, Rx), (y, Ry) = reals.pop(0), reals.pop(0)
            quads.append((-(x + y), x * y, Rx + Ry, -(Rx * y + Ry * x)))
        gains = [d] + ([rho0] if self.integrator else [])
        logs = []
        for a, b, rs, rc in quads:
            gains += [rs / np.sqrt(b), rc / b]
            logs += [np.log10(a), np.log10(b)]
        for x, R in reals:
            gains.append(R / (-x))
            logs.append(np.log10(-x))
        th = np.asarray(gains + logs, float)
        return np.clip(th, self.bounds[:, 0], self.bounds[:, 1]) if clip else th

    def __repr__(self):
        return (f"FixedOrderStructure(order={self.order}, integrator={self.integrator}, "
                f"quadratics={self.n_quad}, real poles={self.n_real})")


def _horner(coefs, s):
    out = coefs[0] * (s * 0 + 1)
    for c in coefs[1:]:
        out = out * s + c
    return out
