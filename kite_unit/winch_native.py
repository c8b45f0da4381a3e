"""The winch unit behind compiled entry points of the FMI 2.0 shape (as :mod:`kite_unit.native`).

:class:`NativeWinch` keeps the winch's state, constants, clock and port values in one
float64 buffer whose address is the instance argument of three numba ``cfunc`` entry
points with the C signatures of ``fmi2SetReal``, ``fmi2GetReal`` and ``fmi2DoStep``.
Value references index the port values: the inputs, then the outputs
(:data:`kite_unit.ports.WINCH_INPUTS`, :data:`kite_unit.ports.WINCH_OUTPUTS`). No direct
feedthrough. Status codes: 0 (OK), 3 (error: a bad value reference, a step that is not
positive, or a state that is not finite).
"""

from __future__ import annotations

import functools
import math
from typing import Any

import numpy as np
from numba import carray, cfunc, types

from kite_unit import winch as w
from kite_unit.ports import WINCH_INPUTS, WINCH_OUTPUTS
from kite_unit.winch import WinchUnit

N_IN = len(WINCH_INPUTS)
N_VALUES = N_IN + len(WINCH_OUTPUTS)
I_TIME_NS = 0  # the clock [ns] (int64)
I_DT_NS = 1  # internal step [ns] (int64)
V0 = 2  # port values
S0 = V0 + N_VALUES  # state
K0 = S0 + w.N_STATE  # constants
SIZE = K0 + w.N_CONST

_VALUES = types.int32(types.voidptr, types.voidptr, types.uintp, types.voidptr)
_STEP = types.int32(types.voidptr, types.float64, types.float64, types.int32)


def _set_real(c, vr, n, v):
    f = carray(c, SIZE, np.float64)
    refs = carray(vr, n, np.uint32)
    src = carray(v, n, np.float64)
    for i in range(n):
        if refs[i] >= N_VALUES:
            return 3
        f[V0 + refs[i]] = src[i]
    return 0


def _get_real(c, vr, n, v):
    f = carray(c, SIZE, np.float64)
    refs = carray(vr, n, np.uint32)
    out = carray(v, n, np.float64)
    for i in range(n):
        if refs[i] >= N_VALUES:
            return 3
        out[i] = f[V0 + refs[i]]
    return 0


def _do_step(c, t, h, no_set_prior):
    f = carray(c, SIZE, np.float64)
    iv = carray(c, SIZE, np.int64)
    h_ns = np.int64(h * 1e9 + 0.5)
    if h_ns <= 0:
        return 3
    n = max(np.int64(1), (h_ns + iv[I_DT_NS] // 2) // iv[I_DT_NS])
    s = f[S0:K0]
    k = f[K0:SIZE]
    w.advance(
        s,
        k,
        f[V0],
        f[V0 + 1],
        f[V0 + 2],
        f[V0 + 3],
        f[V0 + 4],
        f[V0 + 5],
        f[V0 + 6],
        h_ns * 1e-9,
        n,
    )
    iv[I_TIME_NS] += h_ns
    w.write_outputs(s, k, f[V0], iv[I_TIME_NS] * 1e-9, f[V0 + N_IN : V0 + N_VALUES])
    if not math.isfinite(s[w.S_V] + s[w.S_L]):
        return 3
    return 0


class NativeWinch:
    """A :class:`kite_unit.winch.WinchUnit` with FMI-shaped compiled entry points.

    Parameters
    ----------
    unit : WinchUnit
    """

    variables: tuple[tuple[str, str, str | None], ...] = (
        *((p.name, "input", p.unit) for p in WINCH_INPUTS),
        *((p.name, "output", p.unit) for p in WINCH_OUTPUTS),
    )

    def __init__(self, unit: WinchUnit):
        self.unit = unit
        self.buffer = np.zeros(SIZE)
        self._ints = self.buffer.view(np.int64)
        self.values = self.buffer[V0 : V0 + N_VALUES]
        self.buffer[K0:SIZE] = unit.constants
        self._ints[I_DT_NS] = round(unit.dt_s * 1e9)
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

    def start(self, t0_s: float) -> None:
        """The initial state at ``t0_s`` [s] with the inputs set so far."""
        self.unit.reset(t0_s)
        self.buffer[S0:K0] = self.unit.state
        self._ints[I_TIME_NS] = self.unit.time_ns
        self.values[N_IN:] = self.unit.outputs(float(self.values[0]))

    def prepare_step(self, h: float) -> None:
        """Nothing to prepare (any positive step is split into internal steps)."""

    def service(self, h: float) -> None:
        """No warnings to serve."""

    def failure(self, h: float) -> str:
        """Why the last step failed, in words."""
        if not h > 0.0:
            return f"winch step of {h} s is not positive"
        return "winch state is not finite"

    def get_state(self) -> Any:
        """A copy of the whole state (buffer)."""
        return self.buffer.copy()

    def set_state(self, state: Any) -> None:
        """Restore a state of :meth:`get_state`."""
        self.buffer[:] = state


@functools.cache
def _cfuncs() -> dict[str, Any]:
    # compiled on first use (see kite_unit.native for why not on disk)
    return {
        "fmi2SetReal": cfunc(_VALUES)(_set_real),
        "fmi2GetReal": cfunc(_VALUES)(_get_real),
        "fmi2DoStep": cfunc(_STEP)(_do_step),
    }


__all__ = ["N_IN", "N_VALUES", "NativeWinch"]
