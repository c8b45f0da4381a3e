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


@njit(cache=True)
def advance(phi, gamma, excitation, row, x, force, lever, p_ok, follows, u, exit_state):
    """The state after one caller step; ``u`` and ``exit_state`` are written in place.

    Parameters
    ----------
    phi : (n, n) array
        State transition over the caller step.
    gamma : (n, 6) array
        Response to the generalised tether force held over the step.
    excitation : (m, n) array
        Precomputed wave excitation terms; row ``row`` is this step's.
    x : (n,) array
        State at the step start [nu, nu', x_r] (not modified).
    force : (3,) array
        Tether force on the platform at the exit point, held over the step [N].
    lever : (3,) array
        c.o.g. -> exit point over the step [m] (written: the lever at the step start
        when ``follows``, else ``p_ok``).
    p_ok : (3,) array
        The exit point's lever at rest [m].
    follows : bool
        The exit point follows the platform's rotation (linearised).
    u : (6,) array
        Out: the generalised force [F; r x F] [N, N m].
    exit_state : (6,) array
        Out: the exit point [m] and its velocity [m/s] at the step end.

    Returns
    -------
    (n,) array
        The new state (a new array: earlier states stay valid as snapshots).
    """
    if follows:
        lever[0] = p_ok[0] + x[4] * p_ok[2] - x[5] * p_ok[1]
        lever[1] = p_ok[1] + x[5] * p_ok[0] - x[3] * p_ok[2]
        lever[2] = p_ok[2] + x[3] * p_ok[1] - x[4] * p_ok[0]
    else:
        lever[0], lever[1], lever[2] = p_ok[0], p_ok[1], p_ok[2]
    fx, fy, fz = force[0], force[1], force[2]
    lx, ly, lz = lever[0], lever[1], lever[2]
    u[0], u[1], u[2] = fx, fy, fz
    u[3] = ly * fz - lz * fy
    u[4] = lz * fx - lx * fz
    u[5] = lx * fy - ly * fx
    n = x.shape[0]
    new = np.empty(n)
    for i in range(n):
        s = excitation[row, i]
        for j in range(n):
            s += phi[i, j] * x[j]
        for j in range(6):
            s += gamma[i, j] * u[j]
        new[i] = s
    write_exit_state(new, p_ok, follows, exit_state)
    return new


@njit(cache=True)
def write_exit_state(x, p_ok, follows, exit_state):
    """Exit point P_WK = x_P + r (linearised rotation of P_OK if it follows) and its velocity."""
    if follows:
        rx, ry, rz = x[3], x[4], x[5]
        wx, wy, wz = x[9], x[10], x[11]
        exit_state[0] = x[0] + p_ok[0] + ry * p_ok[2] - rz * p_ok[1]
        exit_state[1] = x[1] + p_ok[1] + rz * p_ok[0] - rx * p_ok[2]
        exit_state[2] = x[2] + p_ok[2] + rx * p_ok[1] - ry * p_ok[0]
        exit_state[3] = x[6] + wy * p_ok[2] - wz * p_ok[1]
        exit_state[4] = x[7] + wz * p_ok[0] - wx * p_ok[2]
        exit_state[5] = x[8] + wx * p_ok[1] - wy * p_ok[0]
    else:
        exit_state[0] = x[0] + p_ok[0]
        exit_state[1] = x[1] + p_ok[1]
        exit_state[2] = x[2] + p_ok[2]
        exit_state[3] = x[6]
        exit_state[4] = x[7]
        exit_state[5] = x[8]


def compile_kernels() -> None:
    """Compile (or load from numba's cache) the kernels for float64 arrays."""
    n = 13
    x = np.zeros(n)
    advance(
        np.eye(n),
        np.zeros((n, 6)),
        np.zeros((1, n)),
        0,
        x,
        np.zeros(3),
        np.zeros(3),
        np.ones(3),
        False,
        np.zeros(6),
        np.zeros(6),
    )


__all__ = ["advance", "compile_kernels", "write_exit_state"]
