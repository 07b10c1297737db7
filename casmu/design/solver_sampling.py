r"""Sampling solvers behind :mod:`casmu.design.solvers`: PSO variants, DE, random search.

All of them see the search objective only through the
:class:`~casmu.design.solvers.EvaluationTracker` (batched, counted, limited)
and use the same constraint handling as the paper's LDW-PSO where they can:
the static penalty ``1e3`` added to the objective of an infeasible point
(paper, Sec. V.A).

* ``ldw-pso``: the paper's LDW-PSO (:class:`casmu.design.pso.LDWPSOSolver`),
  ``c1 = c2 = 2``, ``w`` from 0.9 to 0.4 over the iterations, 30 particles,
  velocity clamp 0.2 of the range, Step 6 (an infeasible move is not taken).
* ``pso-const``: the same swarm with a constant inertia ``w = 0.65``, the
  mean of the paper's schedule: an ablation of the linear decrease alone.
* ``pso-cf``: Clerc & Kennedy's constriction factor (2002),
  ``v <- chi (v + c1 r1 (p - x) + c2 r2 (g - x))`` with ``chi = 0.7298``,
  ``c1 = c2 = 2.05``. Multiplied out, this is the inertia form with
  ``w = chi`` and ``c_i = chi 2.05 = 1.4962``, so it runs on
  :class:`~casmu.design.pso.LDWPSOSolver` with ``w_max = w_min = chi``. The
  velocity clamp is the whole range (``V_max = X_max``, the setting Eberhart
  & Shi, CEC 2000, found best with the constriction factor).
* ``de``: :func:`scipy.optimize.differential_evolution`, ``best1bin``,
  ``NP = 10 n_dim`` (Storn & Price 1997), dithered mutation ``[0.5, 1)``,
  crossover 0.7, Latin-hypercube start, vectorised with deferred updating
  (one objective call per generation), no polishing, ``tol = 0`` (the run
  uses its whole budget like the others), and the penalty above.
* ``random``: uniform samples in the box, in batches of 30: the floor.

With an evaluation budget ``B``, a population method of size ``n`` runs
``B // n - 1`` generations after the initial one (so ``n (iterations + 1)
<= B``; the paper's 30 particles and 50 iterations are ``B = 1530``); a
budget below two generations shrinks the population to ``B // 2``. Without an
evaluation limit the PSO schedules use the paper's 50 iterations and DE 1000
generations, cut by the wall-time limit.
"""

from __future__ import annotations


import numpy as np

from .pso import LDWPSOSolver
from .solver_budget import BudgetExhausted
from .solvers import Solver, SolverOutcome, register_solver

__all__ = ["PSOSolver", "DESolver", "RandomSearch", "CHI", "PENALTY"]

#: Clerc & Kennedy's constriction coefficient for phi = c1 + c2 = 4.1.
CHI = 0.7298

#: Static penalty of an infeasible point (paper, Sec. V.A).
PENALTY = 1e3


def _population_plan(budget_evals, size, default_iterations, min_size=1):
    """``(size, iterations)`` with ``size * (iterations + 1) <= budget_evals``."""
    if budget_evals is None:
        return size, default_iterations
    if budget_evals < 2 * size:
        size = max(min_size, budget_evals // 2)
    return size, max(budget_evals // size - 1, 0)


class PSOSolver(Solver):
    """A PSO variant on :class:`casmu.design.pso.LDWPSOSolver` (module docstring).

    Parameters
    ----------
    name, label : str
    w_max, w_min, c1, c2 : float
        Inertia range and acceleration coefficients (``w_max = w_min``:
        constant inertia).
    n_particles : int
    velocity_clamp : float
        Fraction of each range.
    iterations : int
        Iterations when the budget has no evaluation limit.
    penalty : float
        Static penalty added to an infeasible point's value (default :data:`PENALTY`).
    """

    kind = "sampling"

    def __init__(self, name, label, *, w_max, w_min, c1, c2, n_particles=30, velocity_clamp=0.2,
                 iterations=50, penalty=PENALTY):
        self.name, self.label = name, label
        self.w_max, self.w_min, self.c1, self.c2 = float(w_max), float(w_min), float(c1), float(c2)
        self.n_particles = int(n_particles)
        self.velocity_clamp = float(velocity_clamp)
        self.iterations = int(iterations)
        self.penalty = float(penalty)

    def solve(self, task, tracker, rng, *, reserve=0):
        """Run the swarm; ``reserve`` evaluations are left unused (for a following NLP)."""
        ev = tracker.budget.evaluations
        n, iters = _population_plan(None if ev is None else max(ev - reserve, 1), self.n_particles,
                                    self.iterations)
        pso = LDWPSOSolver(tracker, task.bounds, constraint="joint", vectorized=True, rng=rng,
                           n_particles=n, iterations=max(iters, 1), w_max=self.w_max, w_min=self.w_min,
                           c1=self.c1, c2=self.c2, velocity_clamp=self.velocity_clamp,
                           penalty=self.penalty)
        try:
            pso.initialize()
            while pso.nit < iters and not tracker.exhausted():
                pso.step()
        except BudgetExhausted:
            pass
        feasible = int(np.count_nonzero(pso.feasible_mask)) if pso.initialized else 0
        return SolverOutcome(status="completed" if pso.nit >= iters else "stopped",
                             message=f"{pso.nit} of {iters} iterations, {n} particles",
                             extra={"iterations": int(pso.nit), "planned_iterations": int(iters),
                                    "n_particles": int(n), "feasible_particles": feasible})


class DESolver(Solver):
    """:func:`scipy.optimize.differential_evolution` with the static penalty (module docstring).

    Parameters
    ----------
    popsize : int
        Population size per dimension (scipy's ``popsize``; ``NP = popsize n_dim``).
    mutation, recombination, strategy, init
        As in scipy.
    maxiter : int
        Generations when the budget has no evaluation limit (scipy's ``maxiter``).
    penalty : float
        Static penalty added to an infeasible point's value (default :data:`PENALTY`).
    """

    name = "de"
    label = "differential evolution (scipy, best1bin, NP = 10 n, penalty)"
    kind = "sampling"

    def __init__(self, *, popsize=10, mutation=(0.5, 1.0), recombination=0.7, strategy="best1bin",
                 init="latinhypercube", maxiter=1000, penalty=PENALTY):
        self.popsize = int(popsize)
        self.mutation = tuple(mutation)
        self.recombination = float(recombination)
        self.strategy = strategy
        self.init = init
        self.maxiter = int(maxiter)
        self.penalty = float(penalty)

    def solve(self, task, tracker, rng):
        from scipy.optimize import differential_evolution

        d = task.n_dim
        ev = tracker.budget.evaluations
        popsize = self.popsize
        if ev is not None and ev < 2 * max(5, popsize * d):
            popsize = max(1, (ev // 2) // d)
        size = max(5, popsize * d)           # scipy's population size
        if ev is not None and ev < 2 * size:
            # too small for a population: sample instead
            return RandomSearch().solve(task, tracker, rng)
        iters = self.maxiter if ev is None else ev // size - 1
        gens = [0]

        def func(x):
            X = np.asarray(x, float).T        # scipy passes (n_dim, S) when vectorized
            f, g = tracker(X)
            viol = np.where(np.isnan(g), np.inf, np.maximum(g, 0.0)).reshape(len(f), -1).sum(axis=1)
            return np.where(viol > 0, f + self.penalty, f)

        def callback(intermediate_result):
            gens[0] += 1
            return tracker.remaining_seconds is not None and tracker.remaining_seconds <= 0

        status, msg = "completed", ""
        try:
            res = differential_evolution(func, task.bounds, strategy=self.strategy, maxiter=iters,
                                         popsize=popsize, tol=0.0, atol=0.0, mutation=self.mutation,
                                         recombination=self.recombination, rng=rng, polish=False,
                                         init=self.init, updating="deferred", vectorized=True,
                                         callback=callback)
            msg = str(res.message)
        except BudgetExhausted:
            status, msg = "stopped", "stopped by the budget"
        return SolverOutcome(status=status, message=f"{msg} ({gens[0]} of {iters} generations, "
                                                    f"population {size})",
                             extra={"generations": gens[0], "planned_generations": int(iters),
                                    "population": int(size)})


class RandomSearch(Solver):
    """Uniform random samples in the box, in batches (the floor).

    Parameters
    ----------
    batch : int
        Points per objective call.
    max_evaluations : int
        Cap when the budget has no evaluation limit.
    """

    name = "random"
    label = "random search (uniform in the box)"
    kind = "sampling"

    def __init__(self, *, batch=30, max_evaluations=10**6):
        self.batch = int(batch)
        self.max_evaluations = int(max_evaluations)

    def solve(self, task, tracker, rng):
        lo, hi = task.bounds[:, 0], task.bounds[:, 1]
        batches = 0
        try:
            while not tracker.exhausted() and tracker.nfev < self.max_evaluations:
                rem = tracker.remaining_evaluations
                m = self.batch if rem is None else min(self.batch, rem)
                tracker(lo + rng.random((m, task.n_dim)) * (hi - lo))
                batches += 1
        except BudgetExhausted:
            pass
        return SolverOutcome(status="completed", message=f"{tracker.nfev} samples",
                             extra={"batches": batches})


def _ldw():
    return PSOSolver("ldw-pso", "LDW-PSO (paper: w 0.9 -> 0.4, c1 = c2 = 2, 30 particles)",
                     w_max=0.9, w_min=0.4, c1=2.0, c2=2.0)


def _const():
    return PSOSolver("pso-const", "PSO, constant inertia w = 0.65, c1 = c2 = 2",
                     w_max=0.65, w_min=0.65, c1=2.0, c2=2.0)


def _cf():
    return PSOSolver("pso-cf", "PSO, constriction chi = 0.7298, c1 = c2 = 2.05 (Clerc & Kennedy)",
                     w_max=CHI, w_min=CHI, c1=CHI * 2.05, c2=CHI * 2.05, velocity_clamp=1.0)


register_solver("ldw-pso", _ldw)
register_solver("pso-const", _const)
register_solver("pso-cf", _cf)
register_solver("de", DESolver)
register_solver("random", RandomSearch)
