"""``njit`` of numba, or a stand-in that leaves the function as plain Python.

The kernels are written for numba and decorated with :func:`njit`. Without numba installed
(an FMU run by a Python that has only numpy and scipy) the same functions run interpreted:
same results (to round-off: numba's ``fastmath`` may reorder sums), much slower.
:data:`HAVE_NUMBA` tells which; the numba path is numba's own decorator, unchanged.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

try:
    from numba import njit
except ImportError:  # interpreted kernels
    HAVE_NUMBA = False

    def njit(*args: Any, **options: Any) -> Any:
        """``@njit`` or ``@njit(...)`` without numba: return the function unchanged."""
        if len(args) == 1 and callable(args[0]) and not options:
            return args[0]

        def decorate(function: Callable[..., Any]) -> Callable[..., Any]:
            return function

        return decorate

else:
    HAVE_NUMBA = True

__all__ = ["HAVE_NUMBA", "njit"]
