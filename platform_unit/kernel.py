"""Compiled step of the platform unit (numba): the internal steps of one caller step.

:meth:`platform_unit.cummins.CumminsModel.step`, the in-process entry points of
:mod:`platform_unit.native` and the native platform FMU (:mod:`platform_unit.native_fmu`)
all step through :func:`advance`: the internal steps of dt one by one,

    s_{k+1} = Phi s_k + G_0 f_k + G_b f_{k+1} + G_a (u + F_d(s_k, t_k)),

the exact discretisation of the linear Cummins system (first-order hold on the wave
excitation f, zero-order hold on the generalised force) with the quadratic drag F_d
(:func:`drag_force`, :mod:`platform_unit.drag`) evaluated from the state at the start of
each internal step and held over it (explicit; the linear part stays exact). It forms the
generalised tether force, updates the state and writes the exit point and its velocity,
each sum in one fixed order, so that every caller of the same numbers gets the same bits.
:func:`mooring_force` forms the mooring lines' force on the platform from the state.

The kernels follow the coding rules of ``docs/architecture.md`` (no allocation, no
exception, no fastmath). Set ``NUMBA_DISABLE_JIT=1`` to run them as plain Python.
"""

from __future__ import annotations

import numpy as np

from platform_unit._jit import njit

#: Layout of the work vector ``ws`` of :func:`advance` (all float64).
WS_FORCE = 0  # tether force on the platform at the exit point, held over the step [N] (3)
WS_P_OK = 3  # the exit point's lever at rest [m] (3)
WS_EXIT = 6  # out: exit point [m] and its velocity [m/s] at the step end (6)
WS_EXTERNAL = 12  # external mooring load on the DOF about the c.o.g. [N, N m] (6)
WS_EXTERNAL_ON = 18  # nonzero: the external mooring load is added to the generalised force
WS_SIZE = 19

#: Layout of the drag description ``drag`` of :func:`drag_force` (all float64): the counts
#: and the wave heading, then the strips (heights, coefficients) and the keel points
#: (x, y, coefficients). Built by :func:`platform_unit.drag.drag_array`.
D_NS = 0  # number of hull strips n_s
D_NK = 1  # number of keel points n_k
D_COS, D_SIN = 2, 3  # cos and sin of the wave heading
D_DATA = 4  # strip heights z [m] (n_s), strip coefficients 0.5 rho C_D D dz [kg/m] (n_s),
#             keel point x, y [m] (n_k each), keel coefficients 0.5 rho C_k dA [kg/m] (n_k)


@njit(cache=True)
def generalised_tether_force(x, ws, follows, u):
    """u = [F; r x F] [N, N m]: the tether force F of ``ws`` at the exit point, lever r from
    P_OK (rotated with the state ``x``, linearised, if it ``follows``); plus the external
    mooring load of ``ws`` when it is switched on."""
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
    if ws[WS_EXTERNAL_ON] != 0.0:  # the lines as a unit of their own (else untouched)
        for i in range(6):
            u[i] += ws[WS_EXTERNAL + i]


@njit(cache=True)
def drag_force(x, kin, ncol, row, with_kin, drag, out):
    """Quadratic drag on the hull strips and the keel points, as a generalised force
    [N, N m] about the c.o.g., into ``out`` (6).

    Parameters
    ----------
    x : (n,) array
        State [nu, nu', x_r]; the velocities nu' = x[6:12] are used.
    kin : flat (m, ncol = n_s + 1) array
        Wave particle velocities: row ``row`` holds the horizontal velocity along the
        wave heading at each strip [m/s] and the vertical velocity at the keel [m/s]
        (read only if ``with_kin``; else still water).
    drag : array
        The drag description (layout ``D_*``).
    """
    ns, nk = np.int64(drag[D_NS]), np.int64(drag[D_NK])
    c, s = drag[D_COS], drag[D_SIN]
    vx, vy, vz, wx, wy = x[6], x[7], x[8], x[9], x[10]
    fx = 0.0
    fy = 0.0
    fz = 0.0
    mx = 0.0
    my = 0.0
    z0, c0 = D_DATA, D_DATA + ns
    for j in range(ns):
        z = drag[z0 + j]
        uw = np.float64(kin[row * ncol + j]) if with_kin else 0.0
        ux = vx + wy * z - c * uw
        uy = vy - wx * z - s * uw
        q = -drag[c0 + j] * np.sqrt(ux * ux + uy * uy)
        fx += q * ux
        fy += q * uy
        mx -= z * q * uy
        my += z * q * ux
    x0, y0, k0 = c0 + ns, c0 + ns + nk, c0 + ns + 2 * nk
    ww = np.float64(kin[row * ncol + ns]) if with_kin else 0.0
    for i in range(nk):
        px, py = drag[x0 + i], drag[y0 + i]
        w = vz + wx * py - wy * px - ww
        f = -drag[k0 + i] * abs(w) * w
        fz += f
        mx += py * f
        my -= px * f
    out[0], out[1], out[2] = fx, fy, fz
    out[3], out[4], out[5] = mx, my, 0.0


@njit(cache=True)
def advance(m, f, kin, ncol, row, n_sub, x, out, work, ws, follows, u, fd, drag, viscous, with_kin):
    """``n_sub`` internal steps from the state ``x`` into ``out``; ``u`` (the generalised
    tether force, held over the caller step) and the exit state in ``ws`` are written.

    Parameters
    ----------
    The arrays are flat (row-major), so that a caller can pass any part of a buffer.

    m : (n + 18, n) array
        The transpose of [Phi | G_0 | G_b | G_a] of one internal step (G_0 = G_a - G_b):
        row j is the matrix's column j (``CumminsModel.step_matrix_t``).
    f : (r, 6) array
        Wave excitation [N, N m] by internal step: the steps use rows ``row``, ``row + 1``
        ... (modulo r: a whole periodic record, or a block that holds them all).
    kin : (r, ncol) array
        The wave kinematics of the drag by internal step, like ``f`` (``with_kin``).
    x : (n,) array
        State at the step start [nu, nu', x_r] (not modified: earlier states stay valid
        as snapshots); ``out`` (n) the state at the end, ``work`` (n) scratch.
    ws : (WS_SIZE,) array
        Work vector: the force and P_OK in, the exit state out (layout ``WS_*``).
    fd : (6,) array
        Scratch: the held force of an internal step.
    drag : array
        The drag description (used if ``viscous``).
    """
    generalised_tether_force(x, ws, follows, u)
    n = x.shape[0]
    rows = f.shape[0] // 6
    g0, gb, ga = n, n + 6, n + 12
    cur = x
    for k in range(n_sub):
        dst = out if (n_sub - 1 - k) % 2 == 0 else work  # the last step writes out
        r0 = (row + k) % rows
        r1 = (row + k + 1) % rows
        if viscous:
            drag_force(cur, kin, ncol, r0, with_kin, drag, fd)
            for j in range(6):
                fd[j] += u[j]
        else:
            for j in range(6):
                fd[j] = u[j]
        # column by column (an axpy per state and input, each element summed in the
        # order of the columns: independent lanes that vectorise at any vector width
        # with the same bits)
        for i in range(n):
            dst[i] = 0.0
        for j in range(n):
            c = cur[j]
            b = j * n
            for i in range(n):
                dst[i] += m[b + i] * c
        for j in range(6):
            c = f[6 * r0 + j]
            b = (g0 + j) * n
            for i in range(n):
                dst[i] += m[b + i] * c
        for j in range(6):
            c = f[6 * r1 + j]
            b = (gb + j) * n
            for i in range(n):
                dst[i] += m[b + i] * c
        for j in range(6):
            c = fd[j]
            b = (ga + j) * n
            for i in range(n):
                dst[i] += m[b + i] * c
        cur = dst
    write_exit_state(out, ws, follows)


@njit(cache=True)
def mooring_force(x, rows, out):
    """The mooring lines' force on the platform from the still-water equilibrium [N] into
    ``out`` (3): -(K_m nu + B_m nu')[0:3] with ``rows`` = [K_m | B_m][0:3] (3 x 12, flat) and the
    state ``x`` (nu = x[0:6], nu' = x[6:12]); summed in a fixed order (the native FMU's)."""
    for i in range(3):
        s = 0.0
        for j in range(12):
            s += rows[12 * i + j] * x[j]
        out[i] = -s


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
    """Compile (or load from numba's cache) the kernels for float64 arrays (and the
    single-precision wave kinematics)."""
    n = 13
    ws = np.zeros(WS_SIZE)
    drag = np.zeros(D_DATA + 5)
    drag[D_NS], drag[D_NK] = 1.0, 1.0
    for follows in (False, True):
        for kin in (np.zeros(2), np.zeros(2, dtype=np.float32)):
            advance(
                np.zeros(n * (n + 18)),
                np.zeros(12),
                kin,
                2,
                0,
                1,
                np.zeros(n),
                np.zeros(n),
                np.zeros(n),
                ws,
                follows,
                np.zeros(6),
                np.zeros(6),
                drag,
                True,
                True,
            )
        write_exit_state(np.zeros(n), ws, follows)
    mooring_force(np.zeros(n), np.zeros(36), np.zeros(3))


__all__ = [
    "D_COS",
    "D_DATA",
    "D_NK",
    "D_NS",
    "D_SIN",
    "WS_EXIT",
    "WS_EXTERNAL",
    "WS_EXTERNAL_ON",
    "WS_FORCE",
    "WS_P_OK",
    "WS_SIZE",
    "advance",
    "compile_kernels",
    "drag_force",
    "mooring_force",
]
