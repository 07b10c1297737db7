r"""Linearly decreasing inertia weight particle swarm optimisation (LDW-PSO).

This module implements the optimiser of the paper, Sec. IV.A, with the
constraint handling of Sec. IV.B (Step 6) and the settings of Sec. V.A, as a
generic bound-constrained minimiser in the style of
:func:`scipy.optimize.differential_evolution`: a plain function,
:func:`ldw_pso`, over a steppable solver class, :class:`LDWPSOSolver`.

Algorithm
---------
Particle ``i`` has position :math:`X_i(k)` and velocity :math:`V_i(k)` at
generation ``k`` (``k = 0`` is the initial swarm). Every iteration applies

.. math::

    V_i(k+1) &= \omega_k V_i(k) + c_1 r_1 (p_{best,i} - X_i(k))
               + c_2 r_2 (g_{best} - X_i(k))                    \qquad (25)

    X_i(k+1) &= X_i(k) + V_i(k+1)

    \omega_k &= \omega_{min} + \frac{iter_{max} - k}{iter_{max}}
                (\omega_{max} - \omega_{min})                   \qquad (26)

with ``r1`` and ``r2`` drawn independently and uniformly from ``[0, 1)`` for
every particle and every dimension. The generation index ``k`` in (26) is the
one of the swarm the update starts from, so the ``iter_max`` updates use
``k = 0, 1, ..., iter_max - 1``: the first update uses exactly ``w_max``, the
last ``w_min + (w_max - w_min) / iter_max``
(:attr:`LDWPSOSolver.inertia_schedule`).

The update is synchronous ("gbest" topology): the whole swarm moves with the
global best of the previous generation, and is then evaluated as one batch.
This is what lets one call of an expensive (vectorised, parallel or joint
objective/constraint) function per swarm per iteration suffice.

Details the paper leaves open, and the rules chosen here:

* **Initial velocities** are zero (Engelbrecht, "Particle swarm
  optimization: velocity initialization", IEEE CEC 2012, finds zero or small
  initial velocities preferable to random ones, which mostly throw particles
  out of the box).
* **Velocity clamp**: every component of ``V_i(k+1)`` is clipped to
  ``[-v_max, v_max]`` with ``v_max = velocity_clamp * (high - low)``
  (default ``velocity_clamp = 0.2``). With ``c1 = c2 = 2`` and
  ``w`` near ``0.9`` the unclamped swarm is not second-order stable (Poli,
  "Mean and variance of the sampling distribution of particle swarm
  optimizers during stagnation", IEEE TEVC 13(4), 2009: stability needs
  ``c1 + c2 < 24 (1 - w^2) / (7 - 5 w)``, i.e. ``< 1.8`` at ``w = 0.9``
  and ``~4.0`` at ``w = 0.4``), so the early, explorative iterations rely
  on a clamp to keep the step bounded; a fifth of the range still lets a
  particle cross the box in five iterations, i.e. explore, while keeping
  most proposals inside the box.
* **Bounds**: positions never leave the box. A proposed position outside
  it is clipped onto the violated face and the corresponding velocity
  components are set to zero ("absorbing walls"), so a particle does not
  keep pushing against the wall in the next iteration.
* **Constraint handling** (paper, Sec. V.A and Step 6): the energy used to
  rank points (personal and global bests) is ``f(x)`` for a feasible point
  and ``f(x) + penalty`` for an infeasible one (static additive penalty,
  Michalewicz et al. 1996, ``penalty = 1e3`` in the paper). With
  ``retain_infeasible_moves=True`` (Step 6), a particle whose proposed
  position is infeasible keeps its previous position (and so its previous
  energy, and its personal best is not updated), but by default
  (``rejected_velocity='keep'``) it keeps the newly computed velocity
  ``V_i(k+1)`` (after the clamp and the wall rule): the paper retains only
  the position. The next iteration therefore proposes a different move (new ``r1, r2``, smaller inertia, accumulated attraction
  towards ``p_best`` and ``g_best``). The rule applies to every particle,
  also to one whose current position is itself infeasible (from the initial
  swarm): it moves only once it proposes a feasible position. The rejected
  proposals are evaluated (feasibility is only known after evaluation) and
  counted in ``nfev``. ``rejected_velocity='zero'`` resets the velocity of
  a rejected particle instead.
* **Non-finite values**: an objective value of NaN is treated as ``+inf``
  (the point is never selected); a NaN constraint value makes the point
  infeasible with infinite violation.

Constraint convention
---------------------
A constraint returns a real value ``g`` or an array of values ``g_j``; the
point is **feasible if and only if every ``g_j <= 0``**; its *violation* is
``sum_j max(g_j, 0)`` (``0`` for a feasible point), used only to pick the
least-violating point when no feasible point is ever found. The paper's
robust-stability condition ``mu_RS < 1`` is thus ``g = mu_RS - 1`` (the
boundary ``mu_RS = 1`` counts as feasible, a measure-zero difference; use
``g = mu_RS - (1 - eps)`` for a margin). Booleans are rejected (a
``TypeError``) because ``True`` would read as the violation ``1``.

The constraint can be given in two ways:

* ``constraint=callable``: ``constraint(x)`` is called at every point
  evaluated, with the same batching as ``func`` (a ``(n_particles, n_dim)``
  array returning ``(n_particles,)`` or ``(n_particles, m)`` values when
  ``vectorized=True``; in the worker processes when ``workers > 1``).
  ``args`` are passed to ``func`` only.
* ``constraint="joint"``: ``func`` returns the pair ``(f, g)`` itself, so
  both come out of one computation (in casmu, one mu analysis yields
  ``mu_RP`` and ``mu_RS``). With ``vectorized=True`` the pair is
  ``(f of shape (n,), g of shape (n,) or (n, m))``.

Examples
--------
>>> import numpy as np
>>> from casmu.design.pso import ldw_pso
>>> res = ldw_pso(lambda x: float(np.sum(x**2)), [(-5, 5)] * 3, rng=1)
>>> bool(res.fun < 1e-3), res.nit, len(res.history)
(True, 50, 51)
"""

from __future__ import annotations

from typing import Any, Callable, Sequence

import numpy as np

from .pso_solver import DEFAULT_N_PARTICLES, DEFAULT_VELOCITY_CLAMP, LDWPSOSolver, PSOResult

__all__ = ["ldw_pso", "LDWPSOSolver", "PSOResult", "DEFAULT_N_PARTICLES",
           "DEFAULT_VELOCITY_CLAMP"]


def ldw_pso(func: Callable, bounds: Any, *, args: tuple = (),
            constraint: Callable | str | None = None, penalty: float = 1e3,
            n_particles: int = DEFAULT_N_PARTICLES, iterations: int = 50,
            w_max: float = 0.9, w_min: float = 0.4, c1: float = 2.0, c2: float = 2.0,
            velocity_clamp: float | Sequence[float] | None = DEFAULT_VELOCITY_CLAMP,
            rng: Any = None, vectorized: bool = False, workers: int | Callable = 1,
            callback: Callable | None = None, init: str | np.ndarray = "uniform",
            retain_infeasible_moves: bool = True, rejected_velocity: str = "keep",
            disp: bool = False, progress: bool | Callable | None = None) -> PSOResult:
    """Minimise ``func`` over a box by LDW-PSO (paper, Sec. IV.A and V.A).

    See the module docstring for the algorithm, the rules for bounds,
    velocities and infeasible moves, and the constraint convention.

    Parameters
    ----------
    func : callable
        ``func(x, *args) -> float`` with ``x`` of shape ``(n_dim,)``. With
        ``vectorized=True``, ``func(X, *args)`` gets ``X`` of shape
        ``(n_particles, n_dim)`` and returns shape ``(n_particles,)``. With
        ``constraint='joint'`` it returns the pair ``(f, g)`` instead.
    bounds : sequence of (low, high) or scipy.optimize.Bounds
        The search box (finite, ``low <= high``; ``low == high`` fixes a
        parameter). For the paper's PID, Table 1:
        ``[(0, 50), (0, 10), (0, 100), (0, 2)]``.
    args : tuple, optional
        Extra arguments of ``func`` (not of a separate constraint).
    constraint : None, callable or 'joint', optional
        ``g = constraint(x)``, feasible iff all ``g <= 0``; or ``'joint'``
        when ``func`` returns ``(f, g)``. Default None: unconstrained.
    penalty : float, optional
        Added to the objective of infeasible points when ranking them.
        Default ``1e3`` (paper). It should exceed the spread of ``func``
        over the box, so that every feasible point ranks above every
        infeasible one.
    n_particles : int, optional
        Swarm size. Default 30 (:data:`DEFAULT_N_PARTICLES`): the paper does
        not state one; 20-50 is the usual range of inertia-weight PSO
        studies, and 30 keeps the paper's 50 iterations at 1530 evaluations.
    iterations : int, optional
        ``iter_max``, the number of swarm updates. Default 50 (paper).
    w_max, w_min : float, optional
        Inertia weight range of eq. (26). Defaults 0.9 and 0.4 (paper).
    c1, c2 : float, optional
        Cognitive and social coefficients of eq. (25). Defaults 2 (paper).
    velocity_clamp : float, array_like or None, optional
        Velocity limit as a fraction of each dimension's range (scalar or one
        per dimension); None or inf: no clamp. Default 0.2: with
        ``c1 = c2 = 2`` and ``w`` up to 0.9 the swarm needs a clamp in the
        early iterations (module docstring), and a fifth of the range still
        crosses the box in five iterations.
    rng : None, int, numpy.random.SeedSequence or numpy.random.Generator
        Randomness source. The same seed gives a bit-identical result,
        whatever ``vectorized`` and ``workers`` (random numbers are drawn in
        the main process, independently of the evaluation order).
    vectorized : bool, optional
        Evaluate the whole swarm in one call of ``func`` (and of a separate
        ``constraint``). ``workers`` is then ignored: parallelising a
        vectorised call is the function's business.
    workers : int or map-like callable, optional
        Parallel evaluation of the particles when ``vectorized=False``: an
        int ``> 1`` uses a :class:`concurrent.futures.ProcessPoolExecutor`
        with that many processes (``-1``: all cores; ``func`` and
        ``constraint`` must then be picklable); a callable is used as
        ``workers(fn, list_of_points)`` like the built-in ``map`` and must
        return the results in order (e.g. ``ThreadPoolExecutor().map``).
        Default 1: serial.
    callback : callable, optional
        ``callback(intermediate_result)`` after each iteration, with an
        :class:`~scipy.optimize.OptimizeResult` holding ``x`` (global best),
        ``fun`` (its objective), ``energy``, ``feasible``, ``nit``, ``nfev``.
        Returning True (or raising StopIteration) stops the run.
    init : {'uniform', 'latinhypercube'} or array_like, optional
        Initial positions: uniform in the box (default), a Latin hypercube,
        or an array of shape ``(m, n_dim)``, ``1 <= m <= n_particles``
        (or ``(n_dim,)``), inside the box, completed with uniform points
        (e.g. to seed the swarm with a known design).
    retain_infeasible_moves : bool, optional
        Step 6 of the paper: a particle whose proposed position is infeasible
        keeps its position. Default True. False: plain penalty method, every
        move is accepted.
    rejected_velocity : {'keep', 'zero'}, optional
        Velocity of a particle whose move was rejected by Step 6: 'keep'
        (default, the paper's literal rule, which retains only the position)
        keeps the new velocity ``V_i(k+1)``; 'zero' resets it, so the next
        proposal is driven by ``p_best`` and ``g_best`` alone (a little more
        precise when the optimum lies on the constraint boundary).
    disp : bool, optional
        Print one progress line per iteration and a final summary to stderr.
    progress : None, bool or callable, optional
        ``progress(nit, best_energy)`` after the initial swarm and each
        iteration, or True to print
        ``PSO it 12/50  best 1.2345  feasible 28/30`` to stderr (feasible:
        particles whose current position is feasible).

    Returns
    -------
    PSOResult
        ``x``, ``fun``, ``nit``, ``nfev``, ``success``, ``status``,
        ``message``, ``feasible``, ``constr_violation``, ``history``,
        ``history_x``, ``population``, ``population_energies``; see
        :class:`PSOResult`. ``success`` is False, with a message saying so,
        if no feasible point was found.

    Raises
    ------
    TypeError, ValueError
        For invalid arguments; the message names the argument.

    References
    ----------
    Shi, Y., Eberhart, R., "Empirical study of particle swarm optimization",
    CEC 1999 (LDW-PSO, the paper's [35]). Michalewicz, Z., Dasgupta, D.,
    Le Riche, R. G., Schoenauer, M., "Evolutionary algorithms for constrained
    engineering problems", Computers & Industrial Engineering 30(4), 1996
    (static penalties).

    Examples
    --------
    Unconstrained, the paper's settings (the defaults):

    >>> import numpy as np
    >>> from casmu.design.pso import ldw_pso
    >>> def rosenbrock(x):
    ...     return float(np.sum(100 * (x[1:] - x[:-1]**2)**2 + (1 - x[:-1])**2))
    >>> res = ldw_pso(rosenbrock, [(-2, 2), (-2, 2)], iterations=150, rng=3)
    >>> np.allclose(res.x, [1, 1], atol=0.05), res.success
    (True, True)

    Constrained, objective and constraint from one (vectorised) computation,
    with the feasible region ``x0 + x1 >= 1`` (``g = 1 - x0 - x1 <= 0``):

    >>> def joint(X):
    ...     return np.sum(X**2, axis=1), 1.0 - X[:, 0] - X[:, 1]
    >>> res = ldw_pso(joint, [(-2, 2)] * 2, constraint="joint", vectorized=True,
    ...               init=[[1.0, 1.0]], rng=0)
    >>> bool(abs(res.fun - 0.5) < 0.01), res.feasible   # optimum (0.5, 0.5)
    (True, True)
    """
    with LDWPSOSolver(func, bounds, args=args, constraint=constraint, penalty=penalty,
                      n_particles=n_particles, iterations=iterations, w_max=w_max,
                      w_min=w_min, c1=c1, c2=c2, velocity_clamp=velocity_clamp, rng=rng,
                      vectorized=vectorized, workers=workers, callback=callback, init=init,
                      retain_infeasible_moves=retain_infeasible_moves,
                      rejected_velocity=rejected_velocity, disp=disp,
                      progress=progress) as solver:
        return solver.solve()
