"""The MoorDyn lines behind compiled entry points of the FMI 2.0 shape (no FMI library).

:class:`NativeMoorDyn` wraps a :class:`platform_unit.moordyn_mooring.MoorDynMooring` (which
writes the input file, creates the MoorDyn system and solves its initial condition through
the ``moordyn`` package) and publishes numba ``cfunc`` entry points with the C signatures
of ``fmi2SetReal``, ``fmi2GetReal`` and ``fmi2DoStep`` whose instance argument is the
address of one float64 buffer. The step entry point calls MoorDyn's C functions
``MoorDyn_Step`` and ``MoorDyn_GetLineFairTen`` by address (those of the library the
``moordyn`` package loaded, so the same system the package created), with file descriptor
1 sent to the null device around the call (MoorDyn prints ``t = ...`` to the standard
output at every step whatever its verbosity) by the C library's ``fflush``, ``dup``,
``dup2`` and ``close``, also by address. A compiled master thus steps the lines without
the interpreter. In process only: the addresses are those of this process.

Buffer layout (float64 slots; the header as int64): the header (``I_*``, ``HEADER`` slots:
its own address, the function addresses, the system and null-device handles), the port
values (the 12 inputs, then the 6 force outputs and the tensions), the equilibrium force
(6), the c.o.g. height of the body's reference point, MoorDyn's x, v, f (6 each), t and dt,
then the line handles (int64, one per line).

Value references index the port values in :attr:`MoorDynMooring.variables` order. Status
codes: 0 (OK); 3 (error: MoorDyn's own error code or a force that is not finite,
:meth:`NativeMoorDyn.failure` says which). No direct feedthrough.
"""

from __future__ import annotations

import contextlib
import ctypes
import functools
import math
import os
from typing import Any

import numpy as np
from llvmlite import ir
from numba import carray, cfunc, types
from numba.extending import intrinsic

from platform_unit.moordyn_mooring import MoorDynMooring, MoorDynSettings, MooringDesign

# Header (int64 slots)
I_SIZE = 0  # buffer length (float64 slots)
I_SELF = 1  # the buffer's address
I_STEP, I_TEN = 2, 3  # addresses of MoorDyn_Step, MoorDyn_GetLineFairTen
I_FFLUSH, I_DUP, I_DUP2, I_CLOSE = 4, 5, 6, 7  # addresses of the C library's functions
I_SYSTEM = 8  # the MoorDyn system (its C handle)
I_NULL = 9  # file descriptor of the null device
I_LINES = 10  # lines
I_STATUS = 11  # why the last step failed (F_*)
I_ERROR = 12  # MoorDyn's error code of the last failed step
HEADER = 13
V0 = HEADER  # port values
N_IN = 12
F_MD, F_NAN = 1, 2  # failures: MoorDyn's error code, a non-finite force

_I8P = ir.IntType(8).as_pointer()
_I32 = ir.IntType(32)
_VALUES = types.int32(types.voidptr, types.voidptr, types.uintp, types.voidptr)
_STEP = types.int32(types.voidptr, types.float64, types.float64, types.int32)


@intrinsic
def _call_p6(typingctx, fn, a, b, c, d, e, f):
    """``int fn(void*, void*, void*, void*, void*, void*)`` at address ``fn`` (uint64s)."""
    sig = types.int32(*([types.uint64] * 7))

    def codegen(context, builder, signature, args):
        fnty = ir.FunctionType(_I32, [_I8P] * 6)
        p = builder.inttoptr(args[0], fnty.as_pointer())
        return builder.call(p, [builder.inttoptr(x, _I8P) for x in args[1:]])

    return sig, codegen


@intrinsic
def _call_p2(typingctx, fn, a, b):
    """``int fn(void*, void*)`` at address ``fn`` (uint64s)."""
    sig = types.int32(types.uint64, types.uint64, types.uint64)

    def codegen(context, builder, signature, args):
        fnty = ir.FunctionType(_I32, [_I8P] * 2)
        p = builder.inttoptr(args[0], fnty.as_pointer())
        return builder.call(p, [builder.inttoptr(x, _I8P) for x in args[1:]])

    return sig, codegen


@intrinsic
def _call_p1(typingctx, fn, a):
    """``int fn(void*)`` at address ``fn`` (uint64s)."""
    sig = types.int32(types.uint64, types.uint64)

    def codegen(context, builder, signature, args):
        fnty = ir.FunctionType(_I32, [_I8P])
        p = builder.inttoptr(args[0], fnty.as_pointer())
        return builder.call(p, [builder.inttoptr(args[1], _I8P)])

    return sig, codegen


@intrinsic
def _call_i1(typingctx, fn, a):
    """``int fn(int)`` at address ``fn``."""
    sig = types.int32(types.uint64, types.int32)

    def codegen(context, builder, signature, args):
        fnty = ir.FunctionType(_I32, [_I32])
        p = builder.inttoptr(args[0], fnty.as_pointer())
        return builder.call(p, [args[1]])

    return sig, codegen


@intrinsic
def _call_i2(typingctx, fn, a, b):
    """``int fn(int, int)`` at address ``fn``."""
    sig = types.int32(types.uint64, types.int32, types.int32)

    def codegen(context, builder, signature, args):
        fnty = ir.FunctionType(_I32, [_I32, _I32])
        p = builder.inttoptr(args[0], fnty.as_pointer())
        return builder.call(p, [args[1], args[2]])

    return sig, codegen


def _layout(n_lines: int) -> dict[str, int]:
    """Offsets of the blocks after the header and the port values (float64 slots)."""
    n_values = N_IN + 6 + n_lines
    eq = V0 + n_values
    cog = eq + 6
    x = cog + 1
    v, f = x + 6, x + 12
    t = x + 18
    lines = t + 2
    return {
        "n_values": n_values,
        "eq": eq,
        "cog": cog,
        "x": x,
        "v": v,
        "f": f,
        "t": t,
        "lines": lines,
        "size": lines + n_lines,
    }


def _entry_points(n_lines: int) -> dict[str, Any]:
    lay = _layout(n_lines)
    n_values, EQ, COG, X, V, F, T, LINES, SIZE = (
        lay[k] for k in ("n_values", "eq", "cog", "x", "v", "f", "t", "lines", "size")
    )
    O_FORCE = V0 + N_IN
    O_TEN = O_FORCE + 6

    def _set_real(c, vr, n, v):
        f = carray(c, SIZE, np.float64)
        refs = carray(vr, n, np.uint32)
        src = carray(v, n, np.float64)
        for i in range(n):
            if refs[i] >= N_IN:
                return 3
            f[V0 + refs[i]] = src[i]
        return 0

    def _get_real(c, vr, n, v):
        f = carray(c, SIZE, np.float64)
        refs = carray(vr, n, np.uint32)
        out = carray(v, n, np.float64)
        for i in range(n):
            if refs[i] >= n_values:
                return 3
            out[i] = f[V0 + refs[i]]
        return 0

    def _do_step(c, t, h, no_set_prior):
        f = carray(c, SIZE, np.float64)
        iv = carray(c, SIZE, np.int64)
        base = np.uint64(iv[I_SELF])
        for j in range(6):
            f[X + j] = f[V0 + j]
            f[V + j] = f[V0 + 6 + j]
        f[X + 2] += f[COG]
        f[T] = t
        f[T + 1] = h
        null = np.int32(iv[I_NULL])
        zero = np.uint64(0)
        _call_p1(np.uint64(iv[I_FFLUSH]), zero)
        saved = _call_i1(np.uint64(iv[I_DUP]), np.int32(1))
        if saved >= 0:
            _call_i2(np.uint64(iv[I_DUP2]), null, np.int32(1))
        err = _call_p6(
            np.uint64(iv[I_STEP]),
            np.uint64(iv[I_SYSTEM]),
            base + np.uint64(8 * X),
            base + np.uint64(8 * V),
            base + np.uint64(8 * F),
            base + np.uint64(8 * T),
            base + np.uint64(8 * (T + 1)),
        )
        _call_p1(np.uint64(iv[I_FFLUSH]), zero)
        if saved >= 0:
            _call_i2(np.uint64(iv[I_DUP2]), saved, np.int32(1))
            _call_i1(np.uint64(iv[I_CLOSE]), saved)
        if err != 0:
            iv[I_STATUS] = F_MD
            iv[I_ERROR] = err
            return 3
        for j in range(6):
            if not math.isfinite(f[F + j]):
                iv[I_STATUS] = F_NAN
                return 3
        for j in range(6):
            f[O_FORCE + j] = f[F + j] - f[EQ + j]
        for i in range(iv[I_LINES]):
            _call_p2(
                np.uint64(iv[I_TEN]),
                np.uint64(iv[LINES + i]),
                base + np.uint64(8 * (O_TEN + i)),
            )
        return 0

    return {
        "fmi2SetReal": cfunc(_VALUES)(_set_real),
        "fmi2GetReal": cfunc(_VALUES)(_get_real),
        "fmi2DoStep": cfunc(_STEP)(_do_step),
    }


@functools.cache
def _cfuncs(n_lines: int) -> dict[str, Any]:
    # Compiled when first asked for, per line count (the layout is compiled in);
    # functools.cache keeps the cfunc objects (and their code) alive.
    return _entry_points(n_lines)


@functools.cache
def _c_functions() -> dict[str, int]:
    """Addresses of MoorDyn's and the C library's functions the step entry point calls.

    MoorDyn's are looked up through the ``moordyn`` package's extension module, so they
    are those of the library that created the system.
    """
    import cmoordyn

    md = ctypes.CDLL(cmoordyn.__file__)
    libc = ctypes.CDLL(None)

    def address(lib: Any, name: str) -> int:
        return int(ctypes.cast(getattr(lib, name), ctypes.c_void_p).value)

    return {
        "step": address(md, "MoorDyn_Step"),
        "tension": address(md, "MoorDyn_GetLineFairTen"),
        "fflush": address(libc, "fflush"),
        "dup": address(libc, "dup"),
        "dup2": address(libc, "dup2"),
        "close": address(libc, "close"),
    }


def _capsule_pointer(capsule: Any) -> int:
    """The C handle in a ``cmoordyn`` capsule."""
    api = ctypes.pythonapi
    api.PyCapsule_GetName.restype = ctypes.c_char_p
    api.PyCapsule_GetName.argtypes = [ctypes.py_object]
    api.PyCapsule_GetPointer.restype = ctypes.c_void_p
    api.PyCapsule_GetPointer.argtypes = [ctypes.py_object, ctypes.c_char_p]
    return int(api.PyCapsule_GetPointer(capsule, api.PyCapsule_GetName(capsule)))


class NativeMoorDyn:
    """The MoorDyn lines of a design with FMI-shaped compiled entry points (module docstring).

    Parameters
    ----------
    design : MooringDesign
        The lines (:meth:`MooringDesign.from_database`).
    settings : MoorDynSettings, optional
        Discretisation and solver options.
    """

    def __init__(self, design: MooringDesign, settings: MoorDynSettings | None = None):
        self.unit = MoorDynMooring(design, settings)
        self.variables = self.unit.variables
        n_lines = design.n_lines
        self._lay = _layout(n_lines)
        self.buffer = np.zeros(self._lay["size"])
        iv = self._ints = self.buffer.view(np.int64)
        iv[I_SIZE] = self._lay["size"]
        iv[I_SELF] = self.buffer.ctypes.data
        iv[I_LINES] = n_lines
        fns = _c_functions()
        iv[I_STEP], iv[I_TEN] = fns["step"], fns["tension"]
        iv[I_FFLUSH], iv[I_DUP], iv[I_DUP2], iv[I_CLOSE] = (
            fns["fflush"],
            fns["dup"],
            fns["dup2"],
            fns["close"],
        )
        iv[I_SYSTEM] = _capsule_pointer(self.unit._system)
        self._null: int | None = os.open(os.devnull, os.O_WRONLY)
        iv[I_NULL] = self._null
        self.buffer[self._lay["cog"]] = design.cog_z_m
        self.values = self.buffer[V0 : V0 + self._lay["n_values"]]
        self._refs = {name: i for i, (name, _, _) in enumerate(self.variables)}

    @property
    def component(self) -> int:
        """The instance argument of the entry points (the buffer's address)."""
        return self.buffer.ctypes.data

    def entry_points(self) -> dict[str, int]:
        """Addresses of the ``fmi2SetReal``, ``fmi2GetReal`` and ``fmi2DoStep`` cfuncs."""
        return {name: f.address for name, f in _cfuncs(int(self._ints[I_LINES])).items()}

    def value_reference(self, name: str) -> int:
        """The value reference of port ``name`` (KeyError if there is none)."""
        return self._refs[name]

    # --------------------------------------------------------------- the host's calls
    def start(self, t0_s: float) -> None:
        """The lines' initial condition at the pose and velocity set so far (t = 0).

        Raises
        ------
        ValueError
            ``t0_s`` is not 0.
        RuntimeError
            MoorDyn's initial-condition solve failed.
        """
        if t0_s != 0.0:
            raise ValueError("the mooring unit starts at t = 0")
        self.unit.start(self.values[0:6].copy(), self.values[6:N_IN].copy())
        lay = self._lay
        self.buffer[lay["eq"] : lay["eq"] + 6] = self.unit.equilibrium_force
        lines = [_capsule_pointer(line) for line in self.unit._lines]
        self._ints[lay["lines"] : lay["lines"] + len(lines)] = lines
        self.values[N_IN:] = self.unit.output_values()

    def prepare_step(self, h: float) -> None:
        """Nothing to prepare (MoorDyn splits any step into its internal steps)."""

    def service(self, h: float) -> None:
        """No warnings to serve."""

    def failure(self, h: float) -> str:
        """Why the last step failed, in words."""
        if self._ints[I_STATUS] == F_MD:
            return f"MoorDyn's step failed (error code {int(self._ints[I_ERROR])})"
        return "MoorDyn returned a non-finite force"

    def get_state(self) -> Any:
        """A copy of the whole state: MoorDyn's serialised system and the buffer."""
        return self.unit.get_state(), self.buffer.copy()

    def set_state(self, state: Any) -> None:
        """Restore a state of :meth:`get_state`."""
        self.unit.set_state(state[0])
        self.buffer[:] = state[1]

    @property
    def force(self) -> np.ndarray:
        """The last force and moment output (6,) from equilibrium [N, N m]."""
        return self.values[N_IN : N_IN + 6].copy()

    @property
    def tensions(self) -> np.ndarray:
        """The last fairlead tensions [N]."""
        return self.values[N_IN + 6 :].copy()

    def close(self) -> None:
        """Close the MoorDyn system and the null device (idempotent)."""
        self.unit.close()
        if self._null is not None:
            os.close(self._null)
            self._null = None

    def __del__(self) -> None:
        with contextlib.suppress(Exception):
            self.close()


__all__ = ["NativeMoorDyn"]
