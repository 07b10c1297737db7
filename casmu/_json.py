"""Strict JSON for casmu's outputs (internal): non-finite floats become ``null``."""

import math

import numpy as np

__all__ = ["finite"]


def finite(obj):
    """``obj`` with numpy scalars and arrays as Python values and non-finite floats as None.

    The result serialises with ``json.dumps(..., allow_nan=False)``.
    """
    if isinstance(obj, (float, np.floating)):
        return float(obj) if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [finite(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return finite(obj.tolist())
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj
