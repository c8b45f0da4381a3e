"""Entry points that break the native build's kernel rules, one rule each, and one that
keeps them (the gates of orchestrator.interop.numba_native must tell them apart)."""

from __future__ import annotations

import math

import numpy as np

SIGNATURES = {
    "kernel_raises": "int32(voidptr)",
    "kernel_allocates": "int32(voidptr)",
    "kernel_calls_cfunc": "int32(voidptr)",
    "kernel_clean": "int32(voidptr)",
}


def entry_points() -> dict:
    """The entry points by exported name."""
    from numba import carray, cfunc

    @cfunc("float64(float64)")
    def helper(x):
        return 2.0 * x

    def kernel_raises(p):
        a = carray(p, 2, np.float64)
        if a[0] < 0.0:
            raise ValueError("negative")
        a[1] = a[0]
        return 0

    def kernel_allocates(p):
        a = carray(p, 2, np.float64)
        b = np.empty(int(a[0]) + 3)
        b[:] = a[0]
        a[1] = b.sum()
        return 0

    def kernel_calls_cfunc(p):
        a = carray(p, 2, np.float64)
        a[1] = helper(a[0])
        return 0

    def kernel_clean(p):
        a = carray(p, 2, np.float64)
        a[1] = math.sin(a[0])
        return 0

    return {
        "kernel_raises": kernel_raises,
        "kernel_allocates": kernel_allocates,
        "kernel_calls_cfunc": kernel_calls_cfunc,
        "kernel_clean": kernel_clean,
    }
