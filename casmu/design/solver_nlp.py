r"""NLP solvers behind :mod:`casmu.design.solvers`: multi-start IPOPT / SQP, and PSO+IPOPT.

All three run :func:`casmu.design.synthesis.refine`, the verified minimax-NLP
loop of ``design_pid(method="nlp")``: each round solves the CasADi NLP of
:mod:`casmu.design.nlp` around the incumbent and verifies the round's point
with :func:`casmu.analysis.robust_analysis`; a step is kept only if the
verified value improves.

* ``ipopt-ms``: ``refine`` from random stabilising starts, uniform in the box
  (the stability test is the closed-loop polynomial, not a mu evaluation),
  one after the other until the budget is spent; the best verified point of
  all starts is the result.
* ``sqp-ms``: the same with CasADi's ``sqpmethod`` instead of IPOPT, its QPs
  solved by OSQP, with a limited-memory BFGS Hessian (the exact Hessian of
  this NLP is indefinite: ``sqpmethod`` with the exact Hessian and qpOASES,
  or with OSQP and a regularised Hessian, fails from the first round; and
  ``blocksqp`` needs the HSL MA27 library, which the installed CasADi does
  not have).
* ``pso+ipopt``: ``design_pid(method="pso+nlp")``: the paper's LDW-PSO, then
  ``refine`` from its best point; the PSO leaves ``1 + max_rounds``
  evaluations of the budget for the NLP rounds.

Counting (see :mod:`casmu.design.solvers`): every verification (the start's
and every round that moved) is one evaluation; the NLP's own function
evaluations (CasADi ``n_call_nlp_f`` / ``n_call_nlp_fg``) are counted in
``nlp_evaluations``, and the derivative evaluations in the run's ``extra``.
A start is begun only if the evaluation budget still holds its verification
and at least one round; its rounds are capped so that its verifications fit
the remaining evaluations and the remaining wall time (estimated from the
rounds timed so far, or, before the first, from the start's verification).
With a wall-time limit, no NLP round is begun after the limit (``refine``
then ends with its best verified point), and a running solve is stopped at
it (an iteration callback; IPOPT: ``max_wall_time`` set to the time left when
the start begins), so a run ends at most about one round after its limit.

The NLP backend
---------------
:class:`casmu.design.nlp.MinimaxNLP` builds its solver with
``casadi.nlpsol(..., "ipopt", ...)`` and reports no function-call counts.
:func:`nlp_backend` therefore substitutes, for the duration of one
``refine`` call and under a lock, a subclass that (a) rebuilds the solver
from the same NLP (``Function.oracle()``) with another plugin when asked and
(b) records CasADi's call statistics of every solve. ``refine`` itself is
unchanged; the statuses of the rounds are the backend's own.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import threading
import time

import numpy as np

from .solvers import Solver, SolverOutcome, register_solver

__all__ = ["NLPMultiStart", "PSOThenNLP", "nlp_backend", "SQP_OPTIONS", "verifications_of",
           "WallTimeBudgetReached"]

#: CasADi ``sqpmethod`` options of ``sqp-ms`` (module docstring).
SQP_OPTIONS = {
    "qpsol": "osqp",
    "qpsol_options": {"error_on_fail": False, "osqp": {"verbose": False}},
    "hessian_approximation": "limited-memory",
    "max_iter": 60,
    "tol_du": 1e-5,
    "tol_pr": 1e-7,
    "print_header": False,
    "print_iteration": False,
    "print_status": False,
    "print_time": False,
    "error_on_fail": False,
}

_PATCH_LOCK = threading.RLock()


class WallTimeBudgetReached(RuntimeError):
    """Raised when ``refine`` would build an NLP after the deadline: ``refine``
    records it as the round's status and ends with its best verified point."""


#: Prior of the duration of one refine round, in units of one start verification
#: (``lower=False``), until rounds have been timed: the NLP solve plus the round's
#: verification with lower bounds (about 2.5 times an upper-bound verification).
_ROUND_PER_VERIFY = 4.0


def _deadline_callback(nx, ng, deadline):
    """A CasADi iteration callback asking the solver to stop once ``time.perf_counter() > deadline``."""
    import casadi as ca

    class _Deadline(ca.Callback):
        def __init__(self):
            ca.Callback.__init__(self)
            self.construct("deadline", {})

        def get_n_in(self):
            return ca.nlpsol_n_out()

        def get_n_out(self):
            return 1

        def get_name_in(self, i):
            return ca.nlpsol_out(i)

        def get_name_out(self, i):
            return "ret"

        def get_sparsity_in(self, i):
            name = ca.nlpsol_out(i)
            if name == "f":
                return ca.Sparsity.scalar()
            if name in ("x", "lam_x"):
                return ca.Sparsity.dense(nx)
            if name in ("g", "lam_g"):
                return ca.Sparsity.dense(ng)
            return ca.Sparsity(0, 0)

        def eval(self, arg):
            return [1 if time.perf_counter() > deadline else 0]

    return _Deadline()


def _backend_class(plugin, plugin_options, sink, deadline):
    import casadi as ca

    from .nlp import MinimaxNLP

    class _BackendNLP(MinimaxNLP):
        def __init__(self, *args, **kwargs):
            if deadline is not None and time.perf_counter() >= deadline:
                raise WallTimeBudgetReached("the wall-time budget is spent; no further round")
            super().__init__(*args, **kwargs)
            if plugin != "ipopt":
                opts = dict(plugin_options)
                if deadline is not None:
                    self._deadline = _deadline_callback(self.n_variables, self.n_constraints, deadline)
                    opts["iteration_callback"] = self._deadline
                self._solver = ca.nlpsol("S", plugin, self._solver.oracle(), opts)

        def solve(self):
            out = super().solve()
            st = self._solver.stats()
            sink.append({k: int(v) for k, v in st.items() if k.startswith("n_call_")})
            if plugin != "ipopt":
                out["success"] = bool(st.get("success", False))
            return out

    return _BackendNLP


@contextlib.contextmanager
def nlp_backend(plugin="ipopt", options=None, sink=None, deadline=None):
    """Within the block, :func:`~casmu.design.synthesis.refine` solves with ``plugin``.

    Parameters
    ----------
    plugin : str
        CasADi ``nlpsol`` plugin (``"ipopt"``, ``"sqpmethod"``, ...).
    options : dict, optional
        Plugin options (ignored for ``"ipopt"``, which keeps
        :class:`~casmu.design.nlp.NLPOptions`).
    sink : list, optional
        Receives one dict of CasADi call counts (``n_call_*``) per NLP solve.
    deadline : float, optional
        ``time.perf_counter()`` value after which no NLP is built (the
        round raises :class:`WallTimeBudgetReached`, which ends ``refine``)
        and a running non-IPOPT solve is stopped by an iteration callback
        (for IPOPT, use its ``max_wall_time`` option in ``NLPOptions.ipopt``).

    Yields
    ------
    list
        ``sink``.
    """
    from . import synthesis

    sink = [] if sink is None else sink
    with _PATCH_LOCK:
        original = synthesis.MinimaxNLP
        synthesis.MinimaxNLP = _backend_class(plugin, options or {}, sink, deadline)
        try:
            yield sink
        finally:
            synthesis.MinimaxNLP = original


def _function_calls(calls):
    """NLP value evaluations of one solve (IPOPT: ``nlp_f``; SQP: ``nlp_fg``)."""
    return max(calls.get("n_call_nlp_f", 0), calls.get("n_call_nlp_fg", 0), calls.get("n_call_nlp_g", 0))


def _derivative_calls(calls):
    return sum(v for k, v in calls.items() if k in ("n_call_nlp_grad_f", "n_call_nlp_jac_g", "n_call_nlp_jac_fg",
                                                    "n_call_nlp_hess_l", "n_call_nlp_grad"))


def verifications_of(theta0, rounds):
    """Which rounds of a :func:`~casmu.design.synthesis.refine` result verified a new point.

    ``refine`` verifies a round's point only when it differs from the
    incumbent (``np.allclose`` with ``rtol = 1e-10``, the incumbent moving
    to every accepted point); a round that failed to build or solve verifies
    nothing.

    Parameters
    ----------
    theta0 : array_like
        The start of ``refine``.
    rounds : list
        Its ``rounds`` (one record per NLP round).

    Returns
    -------
    list of bool
    """
    inc = np.asarray(theta0, float)
    out = []
    for r in rounds:
        th = np.asarray(r.theta, float)
        moved = not str(r.status).startswith("error") and not np.allclose(th, inc, rtol=1e-10, atol=0)
        out.append(bool(moved))
        if r.accepted:
            inc = th
    return out


def _short_status(status):
    status = str(status)
    if "WallTimeBudgetReached" in status:
        return "stopped: wall-time budget"
    return status[:80]


def _value(rp, rs):
    """Verified value of a point: mu_RP if stable with mu_RS < 1, else inf."""
    if rp is None or rs is None or rs >= 1.0:
        return math.inf
    return float(rp)


class _RefineRunner:
    """Runs ``refine`` starts against a tracker: budget caps, counting, trace."""

    def __init__(self, task, tracker, plugin, plugin_options, nlp_options):
        from .nlp import NLPOptions

        self.task, self.tracker = task, tracker
        self.plugin, self.plugin_options = plugin, dict(plugin_options or {})
        self.options = nlp_options if nlp_options is not None else NLPOptions()
        self.round_seconds: list[float] = []
        self.verify_seconds: list[float] = []
        self.best = None                        # (merit, theta)
        self.derivative_calls = 0
        self.starts: list[dict] = []

    def max_rounds(self, after_start=False):
        """Rounds the budget allows for the next start (0: none); ``after_start``: its
        verification is already done and counted."""
        tr = self.tracker
        if tr.exhausted():
            return 0
        k = int(self.options.max_rounds)
        rem = tr.remaining_evaluations
        if rem is not None:
            k = min(k, rem if after_start else rem - 1)   # (the start's verification) + one per round
            if k < 1:
                tr.stop_reason = "evaluations"
        left = tr.remaining_seconds
        if left is not None and (self.round_seconds or self.verify_seconds):
            if self.round_seconds:
                per_round = float(np.median(self.round_seconds))
            else:                               # prior: an NLP solve plus a full verification
                per_round = _ROUND_PER_VERIFY * float(np.median(self.verify_seconds))
            if not after_start and self.verify_seconds:
                left -= float(np.median(self.verify_seconds))
            k_time = int(left // max(per_round, 1e-9))
            if k_time < 1 <= k:
                tr.stop_reason = "time"           # no further round fits in the time left
            k = min(k, k_time)
        return max(k, 0)

    def run(self, theta0, *, incumbent=False, label="start"):
        """One ``refine`` from ``theta0`` (verified and counted here). Returns its record."""
        from .synthesis import refine

        tr, task = self.tracker, self.task
        t0 = time.perf_counter()
        a0 = task.analyze(theta0)
        self.verify_seconds.append(time.perf_counter() - t0)
        rp0 = float(a0.rp.upper) if a0.nominally_stable else None
        rs0 = float(a0.rs.upper) if a0.nominally_stable else None
        v0 = _value(rp0, rs0)
        self._consider(theta0, rp0, rs0, a0.nominally_stable)
        tr.record(1, value=v0, x=theta0, incumbent=incumbent and math.isfinite(v0))
        k = self.max_rounds(after_start=True)
        rec = {"kind": label, "theta0": [float(v) for v in theta0], "start_rp": rp0, "start_rs": rs0,
               "rounds": 0, "statuses": [], "final_rp": rp0, "final_rs": rs0, "seconds": 0.0,
               "nlp_evaluations": 0, "verifications": 1}
        if k < 1 or not a0.nominally_stable:
            rec["message"] = "no round (budget)" if k < 1 else "start not nominally stable"
            self.starts.append(rec)
            return rec
        opt = dataclasses.replace(self.options, max_rounds=int(k))
        left = tr.remaining_seconds
        deadline = None if left is None else time.perf_counter() + left
        if left is not None and self.plugin == "ipopt":
            opt = dataclasses.replace(opt, ipopt=dict(opt.ipopt, max_wall_time=max(left, 1e-3)))
        t_ref = tr.elapsed
        with nlp_backend(self.plugin, self.plugin_options, deadline=deadline) as sink:
            res = refine(task.problem, np.asarray(theta0, float), task.structure, opt, analysis0=a0, rng=0)
        moved = verifications_of(np.clip(theta0, task.bounds[:, 0], task.bounds[:, 1]), res.rounds)
        fcalls = [_function_calls(c) for c in sink]
        self.derivative_calls += sum(_derivative_calls(c) for c in sink)
        t = t_ref
        nlp_total = 0
        for i, (r, mv) in enumerate(zip(res.rounds, moved)):
            t += float(r.seconds)
            self.round_seconds.append(float(r.seconds))
            nf = fcalls[i] if i < len(fcalls) else 0
            nlp_total += nf
            if mv:
                stable = r.verified_rp is not None
                self._consider(r.theta, r.verified_rp, r.verified_rs, stable)
                tr.record(1, value=_value(r.verified_rp, r.verified_rs), x=r.theta, nlp_evaluations=nf,
                          seconds=min(t, tr.elapsed))
            elif nf:
                tr.nlp_evaluations += nf
        fa = res.analysis
        rec.update(rounds=len(res.rounds), statuses=[_short_status(r.status) for r in res.rounds],
                   final_rp=float(fa.rp.upper) if fa.nominally_stable else None,
                   final_rs=float(fa.rs.upper) if fa.nominally_stable else None,
                   seconds=float(res.seconds), nlp_evaluations=int(nlp_total),
                   verifications=1 + int(sum(moved)), message=res.message, max_rounds=int(k))
        self._consider(res.theta, rec["final_rp"], rec["final_rs"], fa.nominally_stable)
        self.starts.append(rec)
        return rec

    def _consider(self, theta, rp, rs, stable):
        if not stable or rp is None:
            merit = (2, math.inf)
        elif rs is not None and rs >= 1.0:
            merit = (1, float(rs))
        else:
            merit = (0, float(rp))
        if self.best is None or merit < self.best[0]:
            self.best = (merit, np.asarray(theta, float).copy())

    def outcome(self, extra=None):
        statuses = sorted({s for st in self.starts for s in st["statuses"]})
        x = None if self.best is None else self.best[1]
        ex = {"starts": self.starts, "nlp_derivative_evaluations": int(self.derivative_calls),
              "plugin": self.plugin}
        ex.update(extra or {})
        return SolverOutcome(x=x, status=", ".join(statuses) if statuses else "no round",
                             message=f"{len(self.starts)} start(s), "
                                     f"{sum(s['rounds'] for s in self.starts)} NLP round(s)",
                             extra=ex)


class NLPMultiStart(Solver):
    """``refine`` from random stabilising starts until the budget is spent (module docstring).

    Parameters
    ----------
    name, label : str
    plugin : str
        CasADi ``nlpsol`` plugin.
    plugin_options : dict, optional
        Its options (not used for IPOPT).
    nlp_options : NLPOptions, optional
        Options of the NLP and of ``refine`` (default :class:`~casmu.design.nlp.NLPOptions`).
    batch, max_draws : int
        Random candidates per stability test, and the cap on candidates per start.
    """

    kind = "nlp"

    def __init__(self, name, label, *, plugin="ipopt", plugin_options=None, nlp_options=None, batch=64,
                 max_draws=6400):
        self.name, self.label = name, label
        self.plugin = plugin
        self.plugin_options = dict(plugin_options or {})
        self.nlp_options = nlp_options
        self.batch, self.max_draws = int(batch), int(max_draws)

    def draw_start(self, task, rng):
        """A uniform random point of the box that stabilises the nominal loop, and the draws used."""
        lo, hi = task.bounds[:, 0], task.bounds[:, 1]
        drawn = 0
        while drawn < self.max_draws:
            X = lo + rng.random((self.batch, task.n_dim)) * (hi - lo)
            drawn += self.batch
            ok = np.flatnonzero(task.stable(X))
            if ok.size:
                return X[ok[0]], drawn
        return None, drawn

    def solve(self, task, tracker, rng):
        runner = _RefineRunner(task, tracker, self.plugin, self.plugin_options, self.nlp_options)
        draws = 0
        # the first start is verified even if the budget allows no round after it
        while not tracker.exhausted() and (not runner.starts or runner.max_rounds() >= 1):
            theta0, n = self.draw_start(task, rng)
            draws += n
            if theta0 is None:
                break
            runner.run(theta0)
        out = runner.outcome({"stability_checks": int(draws)})
        if not runner.starts:
            out.status = "no-stabilising-start" if draws else "no start (budget)"
        return out


class PSOThenNLP(Solver):
    """``design_pid(method="pso+nlp")`` under a budget: LDW-PSO, then ``refine`` from its point.

    Parameters
    ----------
    plugin, plugin_options, nlp_options
        As in :class:`NLPMultiStart`.
    """

    name = "pso+ipopt"
    label = "LDW-PSO, then IPOPT refinement (design_pid pso+nlp)"
    kind = "nlp"

    def __init__(self, *, plugin="ipopt", plugin_options=None, nlp_options=None):
        self.plugin = plugin
        self.plugin_options = dict(plugin_options or {})
        self.nlp_options = nlp_options

    def solve(self, task, tracker, rng):
        from .nlp import NLPOptions
        from .solver_sampling import PSOSolver

        opt = self.nlp_options if self.nlp_options is not None else NLPOptions()
        pso = PSOSolver("ldw-pso", "", w_max=0.9, w_min=0.4, c1=2.0, c2=2.0)
        reserve = 1 + int(opt.max_rounds) if tracker.budget.evaluations is not None else 0
        if tracker.budget.evaluations is not None and tracker.budget.evaluations <= reserve + 1:
            reserve = max(tracker.budget.evaluations - 2, 0)     # tiny budget: PSO gets 2 points
        p = pso.solve(task, tracker, rng, reserve=reserve)
        x = tracker.best_x
        runner = _RefineRunner(task, tracker, self.plugin, self.plugin_options, opt)
        extra = {"pso": p.extra, "pso_evaluations": int(tracker.nfev), "pso_seconds": float(tracker.elapsed)}
        if x is None or not bool(task.stable(x[None, :])[0]):
            return SolverOutcome(x=x, status="no-stabilising-point", message=p.message, extra=extra)
        if tracker.exhausted() or (tracker.remaining_evaluations is not None and tracker.remaining_evaluations < 1):
            return SolverOutcome(x=x, status="pso only (budget)", message=p.message, extra=extra)
        runner.run(x, incumbent=True, label="pso point")
        out = runner.outcome(extra)
        out.message = f"PSO: {p.message}; NLP: {out.message}"
        return out


def _ipopt_ms():
    return NLPMultiStart("ipopt-ms", "IPOPT minimax NLP (refine) from random stabilising starts")


def _sqp_ms():
    return NLPMultiStart("sqp-ms", "SQP (CasADi sqpmethod, OSQP, L-BFGS) from random stabilising starts",
                         plugin="sqpmethod", plugin_options=SQP_OPTIONS)


register_solver("ipopt-ms", _ipopt_ms)
register_solver("sqp-ms", _sqp_ms)
register_solver("pso+ipopt", PSOThenNLP)
