"""Results of the fixed-structure design (:mod:`casmu.design.synthesis`).

:class:`DesignResult` is what :func:`casmu.design.synthesis.design_pid` and
:func:`~casmu.design.synthesis.design` return; :class:`NLPResult` (with one
:class:`NLPRound` per verification round) is what
:func:`~casmu.design.synthesis.refine` returns.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

__all__ = ["DesignResult", "NLPRound", "NLPResult"]


@dataclass
class DesignResult:
    """A designed controller and its verification.

    Attributes
    ----------
    method : str
    theta : ndarray
        Parameters of the designed controller.
    names : tuple of str
        Their names (``K1, K2, K3, tau`` for the PID).
    controller : PID or LTIController
    K : control.TransferFunction
        The controller ``u = K(s) e``.
    analysis : casmu.analysis.RobustAnalysis
        Fresh verification of ``controller`` (its bounds are the reported ones).
    structure : object
        The controller structure designed over.
    status : str
        ``"ok"``; ``"not-robust"`` (no point with mu_RS < 1 found);
        ``"no-stabilising-point"`` (nothing in the box stabilises the nominal loop).
    message : str
    beta : float or None
        NLP optimum of the round that produced ``theta``.
    nlp_rounds : list of casmu.design.nlp.NLPRound
    pso_history : ndarray or None
        Global-best penalised objective per PSO generation (paper's Fig. 7).
    pso_theta : ndarray or None
        The PSO result (before the NLP).
    pso_analysis : RobustAnalysis or None
        Verification of ``pso_theta`` (method ``pso+nlp``).
    timings : dict
        Wall seconds: ``pso``, ``nlp``, ``verify``, ``total``.
    seed : object
        The ``rng`` argument.
    history : list
        With ``target_rp``: the designs tried on the way (one per order).
    """

    method: str
    theta: np.ndarray
    names: tuple
    controller: object
    analysis: object
    structure: object = field(repr=False)
    status: str = "ok"
    message: str = ""
    beta: float | None = None
    nlp_rounds: list = field(default_factory=list)
    pso_history: np.ndarray | None = field(default=None, repr=False)
    pso_theta: np.ndarray | None = None
    pso_analysis: object = field(default=None, repr=False)
    timings: dict = field(default_factory=dict)
    seed: object = None
    history: list = field(default_factory=list, repr=False)

    @property
    def K(self):
        """The controller as a :class:`control.TransferFunction`."""
        return self.controller.tf()

    @property
    def seconds(self):
        """Total wall time."""
        return float(self.timings.get("total", np.nan))

    @property
    def rp(self):
        """Verified RP peak (:class:`casmu.analysis.MuPeak`) or None."""
        return self.analysis.rp

    @property
    def rs(self):
        """Verified RS peak (:class:`casmu.analysis.MuPeak`) or None."""
        return self.analysis.rs

    @property
    def ipopt_statuses(self):
        """IPOPT return status of every NLP round."""
        return [r.status for r in self.nlp_rounds]

    @property
    def ipopt_iterations(self):
        """IPOPT iterations of every NLP round."""
        return [r.iterations for r in self.nlp_rounds]

    @property
    def success(self):
        """Nominally stable with verified mu_RS < 1."""
        a = self.analysis
        return bool(a.nominally_stable and a.rs.upper < 1)

    def to_dict(self):
        """JSON-ready dict: ``theta`` (by name), ``seconds``, the analysis fields and the design record."""
        d = self.analysis.to_dict()
        d.update(
            method=self.method,
            theta={n: float(v) for n, v in zip(self.names, self.theta)},
            structure=getattr(self.structure, "label", type(self.structure).__name__),
            seconds=self.seconds,
            status=self.status,
            message=self.message,
            beta=None if self.beta is None else float(self.beta),
            ipopt_statuses=self.ipopt_statuses,
            ipopt_iterations=self.ipopt_iterations,
            nlp_rounds=[r.to_dict() for r in self.nlp_rounds],
            pso_history=None if self.pso_history is None else [float(v) for v in self.pso_history],
            pso_theta=None if self.pso_theta is None else [float(v) for v in self.pso_theta],
            timings={k: float(v) for k, v in self.timings.items()},
            analysis_message=self.analysis.message,
            analysis_seconds=float(self.analysis.seconds),
        )
        d["seed"] = self.seed if isinstance(self.seed, (int, type(None))) else repr(self.seed)
        return d

    def summary(self):
        """A readable multi-line summary."""
        a = self.analysis
        th = ", ".join(f"{n}={v:.6g}" for n, v in zip(self.names, self.theta))
        lines = [f"design ({self.method}): {th}"]
        if a.nominally_stable:
            lines.append(f"  verified mu_RS {a.rs.upper:.4f} (lower {a.rs.lower:.4f})   "
                         f"mu_RP {a.rp.upper:.4f} (lower {a.rp.lower:.4f})")
        else:
            lines.append("  NOT nominally stable")
        if self.nlp_rounds:
            lines.append("  NLP rounds: " + "; ".join(
                f"{r.round}: beta {r.beta:.4f} verified {('%.4f' % r.verified_rp) if r.verified_rp is not None else '-'}"
                f" {r.status} ({r.iterations} it){' *' if r.accepted else ''}" for r in self.nlp_rounds))
        lines.append(f"  status {self.status}: {self.message}")
        lines.append("  time " + ", ".join(f"{k} {v:.2f} s" for k, v in self.timings.items()))
        return "\n".join(lines)


# ----------------------------------------------------------------------------
# verification loop
# ----------------------------------------------------------------------------

@dataclass
class NLPRound:
    """One NLP solve and its verification.

    Attributes
    ----------
    round : int
    beta : float
        NLP optimum ``sqrt(t)`` (the RP level at the kept frequencies).
    verified_rp, verified_rs : float or None
        Verified peak upper bounds of the NLP's point (None if not nominally stable).
    status : str
        IPOPT return status.
    iterations : int
    accepted : bool
        The point became the incumbent (verified improvement).
    radius : float
        Trust radius of the round.
    n_rp, n_rs : int
        Kept frequencies.
    trust_active : bool
    seconds : float
    theta : list of float
    """

    round: int
    beta: float
    verified_rp: float | None
    verified_rs: float | None
    status: str
    iterations: int
    accepted: bool
    radius: float
    n_rp: int
    n_rs: int
    trust_active: bool
    seconds: float
    theta: list

    def to_dict(self):
        """Plain dict."""
        return asdict(self)


@dataclass
class NLPResult:
    """Result of :func:`refine`.

    Attributes
    ----------
    theta : ndarray
        The best verified point (the start if no round improved it).
    analysis : casmu.analysis.RobustAnalysis
        Verification of ``theta``.
    beta : float or None
        NLP optimum of the round that produced ``theta`` (None: the start).
    rounds : list of NLPRound
    converged : bool
        The verified peak of the final point is within ``verify_tol`` of ``beta``.
    ipopt_ok : bool
        Every round ended with Solve_Succeeded or Solved_To_Acceptable_Level.
    message : str
    seconds : float
    """

    theta: np.ndarray
    analysis: object
    beta: float | None
    rounds: list
    converged: bool
    ipopt_ok: bool
    message: str
    seconds: float

    @property
    def statuses(self):
        """IPOPT status of every round."""
        return [r.status for r in self.rounds]
