"""Complex-step-safe scalar functions for the compiled kernels.

The dynamics kernel and the DAVE-ML tape run for float64 and complex128 alike (complex-step
differentiation): a branch must look at the real part, and the function must be analytic
away from its cut so that the imaginary part carries the derivative.
"""

from __future__ import annotations

import numpy as np
from flightsim.jit import numba

__all__ = ["atan2", "atan2_array"]


@numba.njit(cache=True, inline="always", error_model="numpy")
def atan2(y, x):
    """atan2(y, x) by the quadrant of the real parts; complex-analytic away from the branch cut."""
    xr = x.real
    yr = y.real
    if xr > 0.0:
        return np.arctan(y / x)
    if xr < 0.0:
        if yr >= 0.0:
            return np.arctan(y / x) + np.pi
        return np.arctan(y / x) - np.pi
    if yr > 0.0:
        return 0.5 * np.pi - np.arctan(x / y)
    if yr < 0.0:
        return -0.5 * np.pi - np.arctan(x / y)
    return 0.0 * x


_atan2_objects = np.frompyfunc(atan2.py_func, 2, 1)


def atan2_array(y, x):
    """:func:`atan2` elementwise over numpy arrays, from Python: the same function, uncompiled
    (compiling a ufunc of it costs more at start-up than the few short arrays it ever sees)."""
    return _atan2_objects(y, x).astype(np.result_type(y, x, np.float64))
