"""The kite unit behind compiled entry points of the FMI 2.0 shape (no FMI library needed).

:class:`NativeKite` keeps the whole mutable state of a :class:`kite_unit.unit.KiteUnit`
(integrator, controller, clock, constants) and its port values in one contiguous float64
buffer, and publishes three numba ``cfunc`` entry points with the C signatures of
``fmi2SetReal``, ``fmi2GetReal`` and ``fmi2DoStep``, whose first argument (the FMI
instance) is the buffer's address. A compiled master calls them through their addresses
exactly as it calls an FMU's functions, so one loop drives FMUs and builtin units alike.

Value references are indices into the port values: first the inputs (the exit point and
its velocity, :data:`kite_unit.ports`), then the outputs (one per output column), then
the reeling inputs (reel speed and depower, :data:`kite_unit.ports.REELING_INPUTS`; both 0
take the fixed-length kernel, :func:`kite_unit.dynamics.step_reeling_packed`). The
tether force follows the exit point (direct feedthrough): setting an input marks it stale
and the next read recomputes it.

Status codes: 0 (OK); 1 (warning: the tether newly exceeded its breaking load, the host
calls :meth:`NativeKite.service`, which reports it or raises); 3 (error: the step failed,
:meth:`NativeKite.failure` says why).
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from typing import Any

import numpy as np
from numba import carray, cfunc, types

from kite_unit import dynamics as dyn
from kite_unit.ports import FORCE_COLUMNS, INPUTS, OUTPUT_COLUMNS, OUTPUTS, REELING_INPUTS
from kite_unit.unit import KiteUnit

N_IN = len(INPUTS)
N_VALUES = N_IN + dyn.N_OUT + len(REELING_INPUTS)
#: Value references of the reel speed and the depower inputs (after the output row).
REEL_VR = N_IN + dyn.N_OUT
DEPOWER_VR = REEL_VR + 1
#: Value reference of the first tether-force output (magnitude, then x, y, z).
FORCE_VR = N_IN + OUTPUT_COLUMNS.index(FORCE_COLUMNS[0])

# Buffer layout (float64 slots; the integer slots are read through an int64 view).
I_STALE = 0  # the tether force must be recomputed (an input changed)
I_OVERLOAD_REPORTED = 1  # the overload has been handed to the host
I_STATUS = 2  # kite_unit.dynamics status of the last failed step
I_DT_NS = 3  # internal step [ns]
I_TS_NS = 4  # controller sample time [ns]
CLOCK = 5  # the unit's clock (2 int64: time, next controller sample) [ns]
V0 = 8  # port values (N_VALUES)
X0 = V0 + N_VALUES  # kite state [p, v] (6)
C0 = X0 + 6  # controller state (dyn.N_CTRL)
P0 = C0 + dyn.N_CTRL  # packed constants (len(dyn.KiteConstants._fields))
R0 = P0 + len(dyn.KiteConstants._fields)  # reeling constants (dyn.N_REEL)
SIZE = R0 + dyn.N_REEL

_VALUES = types.int32(types.voidptr, types.voidptr, types.uintp, types.voidptr)
_STEP = types.int32(types.voidptr, types.float64, types.float64, types.int32)


def _set_real(c, vr, n, v):
    f = carray(c, SIZE, np.float64)
    iv = carray(c, SIZE, np.int64)
    refs = carray(vr, n, np.uint32)
    src = carray(v, n, np.float64)
    for i in range(n):
        r = refs[i]
        if r >= N_VALUES:
            return 3
        f[V0 + r] = src[i]
        if r < N_IN:
            iv[I_STALE] = 1
    return 0


def _get_real(c, vr, n, v):
    f = carray(c, SIZE, np.float64)
    iv = carray(c, SIZE, np.int64)
    if iv[I_STALE] != 0:
        e = (f[V0], f[V0 + 1], f[V0 + 2])
        ft, fx, fy, fz = dyn.tether_force_packed(f[X0 : X0 + 6], f[P0:R0], e)
        f[V0 + FORCE_VR], f[V0 + FORCE_VR + 1] = ft, fx
        f[V0 + FORCE_VR + 2], f[V0 + FORCE_VR + 3] = fy, fz
        iv[I_STALE] = 0
    refs = carray(vr, n, np.uint32)
    out = carray(v, n, np.float64)
    for i in range(n):
        r = refs[i]
        if r >= N_VALUES:
            return 3
        out[i] = f[V0 + r]
    return 0


def _do_step(c, t, h, no_set_prior):
    f = carray(c, SIZE, np.float64)
    iv = carray(c, SIZE, np.int64)
    h_ns = np.int64(h * 1e9 + 0.5)
    e0 = (f[V0], f[V0 + 1], f[V0 + 2])
    ev = (f[V0 + 3], f[V0 + 4], f[V0 + 5])
    status = dyn.step_reeling_packed(
        f[X0 : X0 + 6],
        f[C0:P0],
        iv[CLOCK : CLOCK + 2],
        f[P0:R0],
        f[R0:SIZE],
        h_ns,
        iv[I_DT_NS],
        iv[I_TS_NS],
        e0,
        ev,
        f[V0 + REEL_VR],
        f[V0 + DEPOWER_VR],
        f[V0 + N_IN : V0 + REEL_VR],
    )
    iv[I_STALE] = 0
    if status != dyn.STATUS_OK:
        iv[I_STATUS] = status
        return 3
    if f[C0 + dyn.C_OVERLOAD] != 0.0 and iv[I_OVERLOAD_REPORTED] == 0:
        return 1
    return 0


class NativeKite:
    """A :class:`KiteUnit` with FMI-shaped compiled entry points (module docstring).

    The unit's state arrays become views of the buffer, so the unit and the entry points
    always see the same state.

    Parameters
    ----------
    unit : KiteUnit
        The kite (its parameters); its state is reset by :meth:`start`.
    exit_point_m : (3,) sequence
        The exit-point position before any input is set [m].
    """

    variables: tuple[tuple[str, str, str | None], ...] = (
        *((p.name, "input", p.unit) for p in INPUTS),
        *((p.name, "output", p.unit) for p in OUTPUTS),
        *((p.name, "input", p.unit) for p in REELING_INPUTS),
    )

    def __init__(self, unit: KiteUnit, exit_point_m: Sequence[float] = (0.0, 0.0, 0.0)):
        self.unit = unit
        self.buffer = np.zeros(SIZE)
        ints = self.buffer.view(np.int64)
        self._ints = ints
        self.values = self.buffer[V0 : V0 + N_VALUES]
        # the unit works on views of the buffer from now on
        self.buffer[X0 : X0 + 6] = unit.x
        self.buffer[C0:P0] = unit.ctrl
        ints[CLOCK : CLOCK + 2] = unit.clock
        self.buffer[P0:R0] = unit._packed
        self.buffer[R0:SIZE] = unit._reel
        unit.x = self.buffer[X0 : X0 + 6]
        unit.ctrl = self.buffer[C0:P0]
        unit.clock = ints[CLOCK : CLOCK + 2]
        unit._packed = self.buffer[P0:R0]
        unit._reel = self.buffer[R0:SIZE]
        ints[I_DT_NS], ints[I_TS_NS] = unit.dt_ns, unit.ts_ns
        self.values[0:3] = exit_point_m
        self._refs = {name: i for i, (name, _, _) in enumerate(self.variables)}

    # --------------------------------------------------------------- the entry points
    @property
    def component(self) -> int:
        """The instance argument of the entry points (the buffer's address)."""
        return self.buffer.ctypes.data

    @staticmethod
    def entry_points() -> dict[str, int]:
        """Addresses of the ``fmi2SetReal``, ``fmi2GetReal`` and ``fmi2DoStep`` cfuncs."""
        return _entry_points()

    def value_reference(self, name: str) -> int:
        """The value reference of port ``name`` (KeyError if there is none)."""
        return self._refs[name]

    # --------------------------------------------------------------- the host's calls
    def start(self, t0_s: float) -> None:
        """Initial state at the exit point and velocity set so far, at time ``t0_s``."""
        v = self.values
        self.unit.reset(v[0:3].copy(), v[3:6].copy(), t0_s)
        v[N_IN:REEL_VR] = self.unit.outputs(v[0:3])
        self._ints[I_STALE] = 0
        self._ints[I_OVERLOAD_REPORTED] = 0

    def prepare_step(self, h: float) -> None:
        """Check the caller step ``h`` [s] once (a warning if it is not a multiple of the
        internal step)."""
        self.unit._step_ns(h)

    def _sync(self) -> None:
        v = self.values
        tau = self._step_s
        self.unit._exit_point = tuple(float(v[j] + v[j + 3] * tau) for j in range(3))
        self.unit._overload_reported = bool(self._ints[I_OVERLOAD_REPORTED])

    _step_s = 0.0  # the last step [s] (the exit point at its end, for the health check)

    def service(self, h: float) -> None:
        """After a step of ``h`` [s] returned a warning: report the overload (a logged
        warning), or raise :class:`RuntimeError` if ``overload_action`` is ``stop``."""
        self._step_s = h
        self._sync()
        try:
            self.unit._check_health()
        finally:
            self._ints[I_OVERLOAD_REPORTED] = int(self.unit._overload_reported)

    def failure(self, h: float) -> str:
        """Why the last step (of ``h`` [s]) failed, in words."""
        self._step_s = h
        self._sync()
        try:
            self.unit._check_health()
        except (RuntimeError, FloatingPointError) as exc:
            return str(exc)
        return "kite step failed"

    def get_state(self) -> Any:
        """A copy of the whole state (buffer)."""
        return self.buffer.copy()

    def set_state(self, state: Any) -> None:
        """Restore a state of :meth:`get_state`."""
        self.buffer[:] = state
        self._ints[I_STALE] = 1


@functools.cache
def _cfuncs() -> dict[str, Any]:
    # Compiled when first asked for, not at import; functools.cache keeps the cfunc
    # objects (and so their code) alive. Not cached on disk: numba checks only this file
    # for changes, not kite_unit.dynamics and the ports whose code and constants the entry points
    # compile in, so a cached copy could outlive an edit of the physics (the kernels
    # they call are cached in their own module; compiling the entry points takes about
    # a second per process).
    return {
        "fmi2SetReal": cfunc(_VALUES)(_set_real),
        "fmi2GetReal": cfunc(_VALUES)(_get_real),
        "fmi2DoStep": cfunc(_STEP)(_do_step),
    }


def _entry_points() -> dict[str, int]:
    return {name: f.address for name, f in _cfuncs().items()}


def compile_entry_points() -> None:
    """Compile the entry points (once per process)."""
    NativeKite.entry_points()


__all__ = [
    "DEPOWER_VR",
    "FORCE_VR",
    "N_IN",
    "N_VALUES",
    "REEL_VR",
    "NativeKite",
    "compile_entry_points",
]
