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


#: The platform's size kernel and a set-up that breaks a rule (below).
PLATFORM_SIGNATURES = {
    "awe_unit_size": "int64(voidptr, voidptr)",
    "awe_unit_setup": "int32(voidptr, voidptr, float64)",
}


def platform_allocating_its_normals(variables, n_values: int, n_states: int) -> dict:
    """The platform's own size kernel, and a set-up that draws the wave amplitudes' normals
    into an array it allocates instead of a part of its buffer (the platform's kernels,
    one rule broken: the gate must refuse the platform library)."""
    from numba import carray

    from platform_unit import native_fmu, waves

    real = native_fmu.fmu_entry_points(variables, n_values, n_states)

    def awe_unit_setup(r_ptr, s_ptr, t0):
        s = carray(s_ptr, 8, np.float64)
        normals = np.empty(8)
        waves.normals_into(np.int64(s[0]), normals)
        s[1] = normals[0]
        return 0

    return {"awe_unit_size": real["awe_unit_size"], "awe_unit_setup": awe_unit_setup}
