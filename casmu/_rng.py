"""The one parser of the ``rng`` arguments of casmu's stochastic routines (internal).

Every routine that draws random numbers takes ``rng``: ``None``, an int seed,
a :class:`numpy.random.SeedSequence` or a :class:`numpy.random.Generator`;
the same seed gives the same result.  What ``None`` means is the routine's
documented choice (``default``): a fixed seed where a result should not change
between calls (mu bounds, simulations), fresh entropy where a new sample is
the point (``Uncertain.random``, PSO, as in numpy and scipy).
"""

import numbers

import numpy as np

__all__ = ["as_generator"]


def as_generator(rng, *, name="rng", default=None):
    """A :class:`numpy.random.Generator` from an ``rng`` argument.

    Parameters
    ----------
    rng : None, int, numpy.random.SeedSequence or numpy.random.Generator
        A Generator is returned as it is (and advanced by the caller).
    name : str
        The argument's name, for the error messages.
    default : None or int
        The seed used when ``rng`` is None (None: fresh OS entropy).

    Returns
    -------
    numpy.random.Generator

    Raises
    ------
    TypeError
        ``rng`` is of another type (a bool, a float, a string ...).
    ValueError
        A negative int seed.

    Examples
    --------
    >>> a = as_generator(7).standard_normal()
    >>> bool(a == as_generator(7).standard_normal())
    True
    >>> bool(as_generator(None, default=0).standard_normal() == as_generator(0).standard_normal())
    True
    """
    if isinstance(rng, np.random.Generator):
        return rng
    if rng is None:
        return np.random.default_rng(default)
    if isinstance(rng, numbers.Integral) and not isinstance(rng, (bool, np.bool_)):
        if rng < 0:
            raise ValueError(f"{name} must be a nonnegative int seed, got {int(rng)}")
        return np.random.default_rng(int(rng))
    if isinstance(rng, np.random.SeedSequence):
        return np.random.default_rng(rng)
    raise TypeError(f"{name} must be None, an int seed, a numpy SeedSequence or Generator, "
                    f"got {type(rng).__name__}")
