"""The platform unit behind compiled entry points of the FMI 2.0 shape (no FMI library).

:class:`NativePlatform` keeps the state of a :class:`platform_unit.cummins.CumminsModel`
run (the state vector, the step matrix [Phi | G_0 | G_b | G_a], the current block of the
wave record: excitation, elevation and the drag's kinematics by internal step) and the
port values in one contiguous float64 buffer, and publishes numba ``cfunc`` entry points
with the C signatures of ``fmi2SetReal``, ``fmi2GetReal`` and ``fmi2DoStep`` whose
instance argument is the buffer's address. One call of the step entry point is one
caller step of :meth:`CumminsModel.step` (the same kernel,
:func:`platform_unit.kernel.advance`, on the same numbers: the same bits).

Buffer layout (float64 slots; the header as int64): the header (``I_*``, ``HEADER``
slots), the port values (and 6 slots after them for the external mooring load inputs of
a platform with ``external_mooring``), the kernel work vector, the generalised tether
force (6), the mooring rows [K_m | B_m][0:3] (3 x 12: the mooring force output is
-rows @ [nu, nu']), the held force (6), the state vector x (n), the next state (n), a
scratch state (n), the step matrix (n (n + 18)), the drag description, and the block:
``BLOCK + 1`` rows of the excitation (6 each), of the elevation (1 each) and of the
kinematics (``I_NK`` each), row j that of internal step k_0 + j.

Value references index the port values: the tether force inputs, then the outputs
(:mod:`platform_unit.ports`). Status codes: 0 (OK); 1 (warning: the block is used up, the
host calls :meth:`NativePlatform.service` before the next step, which loads the next
block); 3 (error: :meth:`NativePlatform.failure` says why).
"""

from __future__ import annotations

import functools
from typing import Any

import numpy as np
from numba import carray, cfunc, types

from platform_unit.cummins import CumminsModel
from platform_unit.kernel import (
    D_DATA,
    WS_EXIT,
    WS_EXTERNAL,
    WS_EXTERNAL_ON,
    WS_FORCE,
    WS_SIZE,
    advance,
    mooring_force,
)
from platform_unit.ports import (
    EXIT_OFFSET,
    INPUTS,
    MOORING_LOAD_INPUTS,
    MOORING_OFFSET,
    OUTPUTS,
    STATE_OFFSET,
    WAVE_OFFSET,
)

N_IN = len(INPUTS)
N_VALUES = N_IN + len(OUTPUTS)
#: The external mooring load inputs (6) follow the outputs; they are ports only of a
#: platform with ``external_mooring`` (otherwise unused slots).
N_LOAD = len(MOORING_LOAD_INPUTS)
#: Offsets of the outputs in the port values: exit point and velocity (6), the state
#: snapshot nu, nu' (12), the mooring force (3), the wave elevation.
O_EXIT, O_STATE, O_MOOR, O_WAVE = EXIT_OFFSET, STATE_OFFSET, MOORING_OFFSET, WAVE_OFFSET

# Header (int64 slots)
I_SIZE = 0  # buffer length (float64 slots)
I_N = 1  # states n
I_ROWS = 2  # rows of the block (BLOCK + 1)
I_ROW = 3  # row of the next step
I_K = 4  # internal steps done
I_PN = 5  # internal steps per caller step
I_H_NS = 6  # prepared caller step [ns]
I_FOLLOWS = 7  # the exit point follows the platform's rotation
I_STATUS = 8  # why the last step failed (F_*)
I_X, I_M, I_EXC, I_ELEV = 9, 10, 11, 12  # offsets of x, the step matrix, the block rows
I_DRAG, I_KIN, I_NK = 13, 14, 15  # offsets of the drag description and of the
#                                   kinematics rows, columns of the kinematics (0: none)
I_VISCOUS = 16  # the drag is on
HEADER = 17
V0 = HEADER  # port values
WS0 = V0 + N_VALUES + N_LOAD  # kernel work vector
U0 = WS0 + WS_SIZE  # generalised tether force (6)
K0 = U0 + 6  # [K_m | B_m] rows 0..2 (3 x 12, row-major): the mooring force
FD0 = K0 + 36  # the held force of an internal step (6)
X0 = FD0 + 6  # state vector, the next state, scratch, then the matrices

#: Internal steps of one block of the wave record.
BLOCK = 4096

F_STEP, F_BLOCK = 1, 2  # failures: step not prepared, block used up

_VALUES = types.int32(types.voidptr, types.voidptr, types.uintp, types.voidptr)
_STEP = types.int32(types.voidptr, types.float64, types.float64, types.int32)


def _set_real(c, vr, n, v):
    f = carray(c, carray(c, HEADER, np.int64)[I_SIZE], np.float64)
    refs = carray(vr, n, np.uint32)
    src = carray(v, n, np.float64)
    limit = N_VALUES + N_LOAD if f[WS0 + WS_EXTERNAL_ON] != 0.0 else N_VALUES
    for i in range(n):
        if refs[i] >= limit:
            return 3
        f[V0 + refs[i]] = src[i]
    return 0


def _get_real(c, vr, n, v):
    f = carray(c, carray(c, HEADER, np.int64)[I_SIZE], np.float64)
    refs = carray(vr, n, np.uint32)
    out = carray(v, n, np.float64)
    for i in range(n):
        if refs[i] >= N_VALUES:
            return 3
        out[i] = f[V0 + refs[i]]
    return 0


def _do_step(c, t, h, no_set_prior):
    size = carray(c, HEADER, np.int64)[I_SIZE]
    f = carray(c, size, np.float64)
    iv = carray(c, size, np.int64)
    if np.int64(h * 1e9 + 0.5) != iv[I_H_NS]:
        iv[I_STATUS] = F_STEP
        return 3
    row, rows, n = iv[I_ROW], iv[I_ROWS], iv[I_N]
    used = iv[I_PN]
    if row + used >= rows:
        iv[I_STATUS] = F_BLOCK
        return 3
    ws = f[WS0 : WS0 + WS_SIZE]
    for j in range(3):
        ws[WS_FORCE + j] = f[V0 + j]
    if ws[WS_EXTERNAL_ON] != 0.0:
        for j in range(N_LOAD):
            ws[WS_EXTERNAL + j] = f[V0 + N_VALUES + j]
    x0 = iv[I_X]
    x = f[x0 : x0 + n]
    new = f[x0 + n : x0 + 2 * n]
    m = f[iv[I_M] : iv[I_M] + n * (n + 18)]
    exc = f[iv[I_EXC] : iv[I_EXC] + rows * 6]
    nk = iv[I_NK]
    kin = f[iv[I_KIN] : iv[I_KIN] + rows * nk]
    advance(
        m,
        exc,
        kin,
        nk,
        row,
        used,
        x,
        new,
        f[x0 + 2 * n : x0 + 3 * n],
        ws,
        iv[I_FOLLOWS] != 0,
        f[U0 : U0 + 6],
        f[FD0 : FD0 + 6],
        f[iv[I_DRAG] : iv[I_KIN]],
        iv[I_VISCOUS] != 0,
        nk > 0,
    )
    for j in range(n):
        x[j] = new[j]
    iv[I_K] += used
    iv[I_ROW] = row + used
    for j in range(6):
        f[V0 + O_EXIT + j] = ws[WS_EXIT + j]
    for j in range(12):
        f[V0 + O_STATE + j] = x[j]
    mooring_force(x, f[K0 : K0 + 36], f[V0 + O_MOOR : V0 + O_MOOR + 3])
    f[V0 + O_WAVE] = f[iv[I_ELEV] + row + used]
    return 1 if row + 2 * used >= rows else 0


@functools.cache
def _cfuncs() -> dict[str, Any]:
    # Compiled when first asked for, not at import; functools.cache keeps the cfunc
    # objects (and so their code) alive. Not cached on disk: numba checks only this file
    # for changes, not platform_unit.kernel and the ports whose code and constants the entry points
    # compile in, so a cached copy could outlive an edit of the physics (the kernels
    # they call are cached in their own module; compiling the entry points takes about
    # a second per process).
    return {
        "fmi2SetReal": cfunc(_VALUES)(_set_real),
        "fmi2GetReal": cfunc(_VALUES)(_get_real),
        "fmi2DoStep": cfunc(_STEP)(_do_step),
    }


class NativePlatform:
    """A :class:`CumminsModel` run with FMI-shaped compiled entry points (module docstring).

    Parameters
    ----------
    model : CumminsModel
        The platform (hydrodynamics, mooring, waves); it provides the step matrices and
        excitation blocks, the state lives in the buffer.
    """

    variables: tuple[tuple[str, str, str | None], ...] = (
        *((p.name, "input", p.unit) for p in INPUTS),
        *((p.name, "output", p.unit) for p in OUTPUTS),
    )

    def __init__(self, model: CumminsModel):
        self.model = model
        if model.external_mooring:  # the load inputs after the outputs (value order)
            self.variables = (
                *NativePlatform.variables,
                *((p.name, "input", p.unit) for p in MOORING_LOAD_INPUTS),
            )
        n = model.n_states
        rows = BLOCK + 1
        drag = model.drag if model.drag is not None else np.zeros(D_DATA)
        self._nk = model.kinematics.shape[1] if model._with_kin else 0
        self._x0 = X0
        self._m0 = X0 + 3 * n
        self._drag0 = self._m0 + n * (n + 18)
        self._kin0 = self._drag0 + drag.size
        self._exc0 = self._kin0 + rows * self._nk
        self._elev0 = self._exc0 + rows * 6
        size = self._elev0 + rows
        self.buffer = np.zeros(size)
        iv = self._ints = self.buffer.view(np.int64)
        iv[I_SIZE], iv[I_N], iv[I_ROWS] = size, n, rows
        iv[I_X], iv[I_M], iv[I_EXC], iv[I_ELEV] = self._x0, self._m0, self._exc0, self._elev0
        iv[I_DRAG], iv[I_KIN], iv[I_NK] = self._drag0, self._kin0, self._nk
        iv[I_VISCOUS] = int(model.drag is not None)
        self.buffer[self._m0 : self._drag0] = model.step_matrix_t.ravel()
        self.buffer[self._drag0 : self._kin0] = drag
        iv[I_FOLLOWS] = int(bool(model.params.exit_point_follows_rotation))
        self.buffer[WS0 : WS0 + WS_SIZE] = model._ws
        self.buffer[K0 : K0 + 36] = model.mooring_rows.ravel()
        self.values = self.buffer[V0 : V0 + len(self.variables)]
        self._refs = {name: i for i, (name, _, _) in enumerate(self.variables)}

    @property
    def component(self) -> int:
        """The instance argument of the entry points (the buffer's address)."""
        return self.buffer.ctypes.data

    @staticmethod
    def entry_points() -> dict[str, int]:
        """Addresses of the ``fmi2SetReal``, ``fmi2GetReal`` and ``fmi2DoStep`` cfuncs."""
        return {name: f.address for name, f in _cfuncs().items()}

    def value_reference(self, name: str) -> int:
        """The value reference of port ``name`` (KeyError if there is none)."""
        return self._refs[name]

    # --------------------------------------------------------------- the host's calls
    def start(self, t0_s: float) -> None:
        """At rest at t = 0 (the platform unit starts at t = 0)."""
        if t0_s != 0.0:
            raise ValueError("the platform unit starts at t = 0")
        m = self.model
        m.reset()
        n = m.n_states
        self.buffer[self._x0 : self._x0 + n] = m.state_vector
        self._ints[I_K] = 0
        self._ints[I_ROW] = self._ints[I_ROWS]  # no block yet
        self._ints[I_H_NS] = -1
        v = self.values
        v[O_EXIT : O_EXIT + 6] = m.exit_state
        v[O_STATE : O_STATE + 12] = m.state_vector[0:12]
        v[O_MOOR : O_MOOR + 3] = m.outputs().mooring_force
        v[O_WAVE] = m.outputs().wave_elevation

    def prepare_step(self, h: float) -> None:
        """Steps of ``h`` [s] from now: the block of the wave record for them."""
        iv = self._ints
        p_n = self.model.internal_steps(h)
        if p_n >= BLOCK:
            raise ValueError(
                f"a caller step of {p_n} internal steps is longer than the block of the "
                f"wave record ({BLOCK} steps)"
            )
        iv[I_PN] = p_n
        iv[I_H_NS] = round(h * 1e9)
        self._load_block()

    def _load_block(self) -> None:
        """The rows of the wave record from the current internal step on."""
        iv, m = self._ints, self.model
        k, rows = int(iv[I_K]), int(iv[I_ROWS])
        idx = (k + np.arange(rows)) % m.waves.n_samples
        b = self.buffer
        b[self._exc0 : self._elev0] = m.waves.excitation[idx].ravel()
        b[self._elev0 : self._elev0 + rows] = m.waves.elevation[idx]
        if self._nk:
            b[self._kin0 : self._exc0] = m.kinematics[idx].astype(np.float64).ravel()
        iv[I_ROW] = 0

    def service(self, h: float) -> None:
        """After a step returned a warning: load the next excitation block."""
        self._load_block()

    def failure(self, h: float) -> str:
        """Why the last step failed, in words."""
        if self._ints[I_STATUS] == F_STEP:
            return f"step of {h:g} s was not prepared (prepare_step)"
        return "the block of the wave record was used up (service was not called)"

    def get_state(self) -> Any:
        """A copy of the whole state (buffer)."""
        return self.buffer.copy()

    def set_state(self, state: Any) -> None:
        """Restore a state of :meth:`get_state`."""
        self.buffer[:] = state


def compile_entry_points() -> None:
    """Compile the entry points (once per process)."""
    NativePlatform.entry_points()


__all__ = ["N_IN", "N_VALUES", "NativePlatform", "compile_entry_points"]
