"""Shared test fixtures: the first-order problem with a known mu optimum.

``tests/data/first_order.toml`` is a first-order plant ``G = b/(s + 1)`` with
one real uncertain gain ``b = 1 +- 50 %``, weights ``Wp = 1/(s + 1)``,
``Wu = 0.2``; with a static controller ``K = k`` its mixed mu is known in
closed form (derivation in ``test_nlp``'s docstring): the optimum is
``k* = 3.31115``, ``mu* = 0.2 k* = 0.662229``.
"""

from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import brentq

from casmu.controllers import PID
from casmu.problems import load_problem

TOY_FILE = Path(__file__).parent / "data" / "first_order.toml"


class StaticGain:
    """``K(s) = k`` (a one-parameter structure with the PIDStructure interface)."""

    names = ("k",)
    n_params = 1
    label = "static-gain"
    max_pole = 0.0

    def __init__(self, lo=0.1, hi=10.0):
        self.bounds = np.array([[lo, hi]])

    def response(self, theta, s):
        if isinstance(theta, np.ndarray) and theta.ndim == 2:
            return theta[:, :1] + 0 * np.asarray(s)[None, :]
        return theta[0] + 0 * s

    def polynomials(self, theta):
        return [theta[0]], [1.0]

    def controller(self, theta):
        return PID(float(np.ravel(theta)[0]), 0.0, 0.0, 1.0)

    def fastest_pole(self, theta):
        return np.zeros(np.atleast_2d(theta).shape[0])


@pytest.fixture(scope="session")
def toy():
    """The first-order problem (``tests/data/first_order.toml``)."""
    return load_problem(str(TOY_FILE))


@pytest.fixture(scope="session")
def static_gain():
    """The one-parameter structure ``K(s) = k`` (a class; call it for an instance)."""
    return StaticGain


@pytest.fixture(scope="session")
def toy_optimum():
    """``(k*, mu*)`` of the first-order problem: where the w = 0 and w -> inf mu values cross."""
    f = lambda k: (np.sqrt(1 + 0.04 * k * k) + 0.5 * k) / (1 + k)   # noqa: E731
    k = brentq(lambda k: f(k) - 0.2 * k, 1.0, 10.0)
    return k, 0.2 * k
