"""Compiled step of the platform unit (numba): one matrix-vector update per caller step.

:meth:`platform_unit.cummins.CumminsModel.step` calls :func:`advance` with the exact
discretisation of the Cummins system over the caller step (Phi, Gamma and the wave
excitation terms precomputed per block); it forms the generalised tether force, updates
the state and writes the exit point and its velocity, all in one call, so that a step
costs about a microsecond instead of several numpy calls. Set ``NUMBA_DISABLE_JIT=1`` to
run it as plain Python.
"""

from __future__ import annotations

import numpy as np
from numba import njit

#: Layout of the work vector ``ws`` of :func:`advance` (all float64).
WS_FORCE = 0  # tether force on the platform at the exit point, held over the step [N] (3)
WS_P_OK = 3  # the exit point's lever at rest [m] (3)
WS_EXIT = 6  # out: exit point [m] and its velocity [m/s] at the step end (6)
WS_SIZE = 12


@njit(cache=True, fastmath=True)
def advance(pg, excitation, row, x, ws, follows, u):
    """The state after one caller step (a new array); ``u`` and the exit state in ``ws``
    are written in place.

    Parameters
    ----------
    pg : (n, n + 6) array
        [Phi | Gamma]: state transition over the caller step and the response to the
        generalised tether force held over it.
    excitation : (m, n) array
        Precomputed wave excitation terms; row ``row`` is this step's.
    x : (n,) array
        State at the step start [nu, nu', x_r] (not modified: earlier states stay valid
        as snapshots).
    ws : (WS_SIZE,) array
        Work vector: the force and P_OK in, the exit state out (layout ``WS_*``).
    follows : bool
        The exit point follows the platform's rotation (linearised; lever from x).
    u : (6,) array
        Out: the generalised force [F; r x F] [N, N m].
    """
    px, py, pz = ws[WS_P_OK], ws[WS_P_OK + 1], ws[WS_P_OK + 2]
    if follows:
        lx = px + x[4] * pz - x[5] * py
        ly = py + x[5] * px - x[3] * pz
        lz = pz + x[3] * py - x[4] * px
    else:
        lx, ly, lz = px, py, pz
    fx, fy, fz = ws[WS_FORCE], ws[WS_FORCE + 1], ws[WS_FORCE + 2]
    u[0], u[1], u[2] = fx, fy, fz
    u[3] = ly * fz - lz * fy
    u[4] = lz * fx - lx * fz
    u[5] = lx * fy - ly * fx
    n = x.shape[0]
    new = np.empty(n)
    for i in range(n):
        s = excitation[row, i]
        for j in range(n):
            s += pg[i, j] * x[j]
        for j in range(6):
            s += pg[i, n + j] * u[j]
        new[i] = s
    write_exit_state(new, ws, follows)
    return new


@njit(cache=True)
def write_exit_state(x, ws, follows):
    """Exit point P_WK = x_P + r (linearised rotation of P_OK if it follows) and its
    velocity, into ``ws[WS_EXIT:WS_EXIT + 6]``."""
    px, py, pz = ws[WS_P_OK], ws[WS_P_OK + 1], ws[WS_P_OK + 2]
    e = WS_EXIT
    if follows:
        rx, ry, rz = x[3], x[4], x[5]
        wx, wy, wz = x[9], x[10], x[11]
        ws[e] = x[0] + px + ry * pz - rz * py
        ws[e + 1] = x[1] + py + rz * px - rx * pz
        ws[e + 2] = x[2] + pz + rx * py - ry * px
        ws[e + 3] = x[6] + wy * pz - wz * py
        ws[e + 4] = x[7] + wz * px - wx * pz
        ws[e + 5] = x[8] + wx * py - wy * px
    else:
        ws[e] = x[0] + px
        ws[e + 1] = x[1] + py
        ws[e + 2] = x[2] + pz
        ws[e + 3] = x[6]
        ws[e + 4] = x[7]
        ws[e + 5] = x[8]


def compile_kernels() -> None:
    """Compile (or load from numba's cache) the kernels for float64 arrays."""
    n = 13
    ws = np.zeros(WS_SIZE)
    for follows in (False, True):
        advance(np.zeros((n, n + 6)), np.zeros((1, n)), 0, np.zeros(n), ws, follows, np.zeros(6))
        write_exit_state(np.zeros(n), ws, follows)


__all__ = ["WS_EXIT", "WS_FORCE", "WS_P_OK", "WS_SIZE", "advance", "compile_kernels"]
