"""Compiled hot loop of the master for FMUs: Jacobi / Gauss-Seidel steps in one numba call.

Once the general exchange of :class:`orchestrator.execution.Execution` has warmed up, the
inputs of each target are one fixed matrix product over the sample array, and a step is
a fixed sequence of FMI calls. When every unit is an FMU whose C functions can be called
directly, :func:`run_steps` runs a whole batch of steps (up to the next observer sample)
in compiled code: the products, the history shift, ``fmi2SetReal`` / ``fmi2DoStep`` /
``fmi2GetReal`` through their C function pointers, the communication-point update of
feedthrough units and the per-step trace, with no Python between the FMI calls. The
values are exactly those of the Python fast path up to the summation order of the
products (tested).

The FMI functions are passed as plain addresses (a table per unit) and called through a
small numba intrinsic that casts an address to the FMI 2.0 C signature, so that the
arguments are arrays and integers only (cheap to dispatch). The kernel is compiled once
and cached on disk; :func:`warm_up` loads it during a run's set-up.
"""

from __future__ import annotations

import ctypes
from typing import Any

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic

#: Calls named in a failure: index returned by :func:`run_steps`.
CALLS = (
    "fmi2SetReal",
    "fmi2DoStep",
    "fmi2GetReal",
    "fmi2SetReal",
    "fmi2GetReal",
    "fmi2GetReal",
)
MESSAGES = (
    "could not set inputs",
    "step refused",
    "could not read outputs",
    "could not set the communication-point inputs",
    "could not read outputs",
    "could not read the recorded outputs",
)


_I8P = ir.IntType(8).as_pointer()
_VALUES_FN = ir.FunctionType(ir.IntType(32), [_I8P, _I8P, ir.IntType(64), _I8P])
_STEP_FN = ir.FunctionType(ir.IntType(32), [_I8P, ir.DoubleType(), ir.DoubleType(), ir.IntType(32)])


@intrinsic
def _fmi_values(typingctx, fn, component, vr, n, values):
    """Call ``fmi2SetReal`` / ``fmi2GetReal`` at address ``fn`` (all arguments uint64)."""
    sig = types.int32(types.uint64, types.uint64, types.uint64, types.uint64, types.uint64)

    def codegen(context, builder, signature, args):
        f = builder.inttoptr(args[0], _VALUES_FN.as_pointer())
        c, v, n_, x = args[1:]
        return builder.call(
            f, [builder.inttoptr(c, _I8P), builder.inttoptr(v, _I8P), n_, builder.inttoptr(x, _I8P)]
        )

    return sig, codegen


@intrinsic
def _fmi_do_step(typingctx, fn, component, t, h):
    """Call ``fmi2DoStep(component, t, h, fmi2True)`` at address ``fn``."""
    sig = types.int32(types.uint64, types.uint64, types.float64, types.float64)

    def codegen(context, builder, signature, args):
        f = builder.inttoptr(args[0], _STEP_FN.as_pointer())
        one = ir.Constant(ir.IntType(32), 1)
        return builder.call(f, [builder.inttoptr(args[1], _I8P), args[2], args[3], one])

    return sig, codegen


@njit(cache=True)
def _product(m, hflat, out, lo, hi):
    n = hflat.shape[0]
    for r in range(lo, hi):
        s = 0.0
        for j in range(n):
            s += m[r, j] * hflat[j]
        out[r] = s


@njit(cache=True)
def _shift(hist, lo, hi, deep):
    for c in range(lo, hi):
        if deep:
            hist[2, c] = hist[1, c]
        hist[1, c] = hist[0, c]


# Columns of the unit table ``units`` (int64, one row per unit in sequence order).
U_IN_LO, U_IN_HI, U_OUT_LO, U_OUT_HI, U_FETCH = range(5)
# Columns of the address table ``addresses`` (uint64, one row per unit): the instance,
# the value references of its inputs and outputs, its three FMI functions.
A_COMPONENT, A_IN_VR, A_OUT_VR, A_SET, A_GET, A_STEP = range(6)


@njit(cache=True)
def run_steps(
    k0,
    m,
    start_ns,
    step_ns,
    jacobi,
    deep,
    units,
    addresses,
    points,
    m_step,
    m_point,
    hist,
    hflat,
    inputs,
    point_inputs,
    trace_s,
    trace_i,
    trace_pos,
    rec_every,
    rec_table,
    rec_vr,
    rec_data,
    rec_row,
):
    """Advance ``m`` steps from step index ``k0`` (t = (start_ns + k step_ns) / 1e9).

    ``units`` and ``addresses`` are the unit tables (columns ``U_*``, ``A_*``; units in
    sequence order); ``points`` the feedthrough units updated at the communication
    point; ``m_step`` / ``m_point`` the input matrices over ``hflat`` (= ``hist``
    raveled); ``trace_s`` / ``trace_i`` receive the samples and inputs of each step
    from row ``trace_pos`` on (no rows: no trace). A recorder (``rec_every`` > 0) samples
    after every step k that is a multiple of ``rec_every``: row ``rec_row`` on of
    ``rec_data`` gets the time and, per ``rec_table`` row (unit, first column, count)
    with value references at ``rec_vr``, the unit's variables read straight into the
    row. Returns ``(done, unit, call, status, rows)``: the steps completed, for a failure
    the unit index, the index into :data:`CALLS` and the FMI status (``unit = -1``:
    none), and the recorder rows written.
    """
    n_units = units.shape[0]
    h = step_ns / 1e9
    p_in = np.uint64(inputs.ctypes.data)
    p_pt = np.uint64(point_inputs.ctypes.data)
    p_hist = np.uint64(hist.ctypes.data)
    p_rec = np.uint64(rec_data.ctypes.data)
    row_bytes = np.uint64(8 * rec_data.shape[1])
    rows = 0
    for i in range(m):
        t = (start_ns + (k0 + i) * step_ns) / 1e9
        for u in range(n_units):
            lo, hi = units[u, U_IN_LO], units[u, U_IN_HI]
            if hi > lo:
                st = _send(m_step, hflat, inputs, p_in, addresses[u], lo, hi)
                if st > 1:
                    return i, u, 0, st, rows
            if not jacobi:  # Gauss-Seidel: step and read each unit in turn
                st, call = _step_and_read(u, t, h, deep, units, addresses, hist, p_hist)
                if st > 1:
                    return i, u, call, st, rows
        if jacobi:
            for u in range(n_units):
                st, call = _step_and_read(u, t, h, deep, units, addresses, hist, p_hist)
                if st > 1:
                    return i, u, call, st, rows
        for j in range(points.shape[0]):
            u = points[j]
            st = _send(
                m_point,
                hflat,
                point_inputs,
                p_pt,
                addresses[u],
                units[u, U_IN_LO],
                units[u, U_IN_HI],
            )
            if st > 1:
                return i, u, 3, st, rows
            st = _fetch(addresses[u], units[u, U_OUT_LO], units[u, U_OUT_HI], p_hist)
            if st > 1:
                return i, u, 4, st, rows
        if trace_s.shape[0] > 0:
            trace_s[trace_pos + i, :] = hist[0, :]
            trace_i[trace_pos + i, :] = inputs
        k = k0 + i + 1
        if rec_every > 0 and k % rec_every == 0 and rec_row + rows < rec_data.shape[0]:
            r = rec_row + rows
            rec_data[r, 0] = (start_ns + k * step_ns) / 1e9
            p_row = p_rec + np.uint64(r) * row_bytes
            for j in range(rec_table.shape[0]):
                u, col, n = rec_table[j, 0], rec_table[j, 1], rec_table[j, 2]
                a = addresses[u]
                st = _fmi_values(
                    a[A_GET], a[A_COMPONENT], rec_vr[j], np.uint64(n), p_row + np.uint64(8 * col)
                )
                if st > 1:  # (the step itself is complete)
                    return i + 1, u, 5, st, rows
            rows += 1
    return m, -1, -1, 0, rows


@njit(cache=True)
def _send(m, hflat, values, p_values, a, lo, hi):
    """values[lo:hi] = (m @ hflat)[lo:hi], then fmi2SetReal of them (``a``: address row)."""
    _product(m, hflat, values, lo, hi)
    n = np.uint64(hi - lo)
    return _fmi_values(a[A_SET], a[A_COMPONENT], a[A_IN_VR], n, p_values + np.uint64(8 * lo))


@njit(cache=True)
def _fetch(a, lo, hi, p_hist):
    """fmi2GetReal of the unit's exchanged outputs into row 0 of the history, columns lo:hi."""
    n = np.uint64(hi - lo)
    return _fmi_values(a[A_GET], a[A_COMPONENT], a[A_OUT_VR], n, p_hist + np.uint64(8 * lo))


@njit(cache=True)
def _step_and_read(u, t, h, deep, units, addresses, hist, p_hist):
    """Step unit ``u``, shift its history and read its outputs; (status, call index)."""
    a = addresses[u]
    st = _fmi_do_step(a[A_STEP], a[A_COMPONENT], t, h)
    if st > 1:
        return st, 1
    lo, hi = units[u, U_OUT_LO], units[u, U_OUT_HI]
    if hi > lo:
        _shift(hist, lo, hi, deep)
        if units[u, U_FETCH]:
            st = _fetch(a, lo, hi, p_hist)
            if st > 1:
                return st, 2
    return st, -1


class CompiledLoop:
    """The arguments of :func:`run_steps` for one execution, built from its fast plan."""

    def __init__(self, execution: Any, units: list[Any], jacobi: bool, recorder: Any | None = None):
        ex = execution
        names = [u[0] for u in units]
        self.names = names
        direct = [ex.slaves[u].direct_functions() for u in names]
        self.units = np.zeros((len(names), 5), dtype=np.int64)
        self.addresses = np.zeros((len(names), 6), dtype=np.uint64)
        n_cols = ex.hist_all.size
        m_step = np.zeros((ex.inputs_all.size, n_cols))
        m_point = np.zeros((ex.inputs_all.size, n_cols))
        self._keep: list[Any] = []  # value-reference arrays referenced by address
        for i, (u, m, _, _, _, _, fetch) in enumerate(units):
            d = direct[i]
            self.addresses[i, A_COMPONENT] = d["component"]
            for col, name in (
                (A_SET, "fmi2SetReal"),
                (A_GET, "fmi2GetReal"),
                (A_STEP, "fmi2DoStep"),
            ):
                self.addresses[i, col] = ctypes.cast(d[name], ctypes.c_void_p).value
            if m is not None:
                lo, hi = ex.input_columns[u]
                self.units[i, U_IN_LO], self.units[i, U_IN_HI] = lo, hi
                m_step[lo:hi] = m
                vr = ex.slaves[u].value_references(ex.target_inputs[u])
                self._keep.append(vr)
                self.addresses[i, A_IN_VR] = vr.ctypes.data
            if u in ex.columns:
                lo, hi = ex.columns[u]
                self.units[i, U_OUT_LO], self.units[i, U_OUT_HI] = lo, hi
                vr = ex.slaves[u].value_references(ex.source_outputs[u])
                self._keep.append(vr)
                self.addresses[i, A_OUT_VR] = vr.ctypes.data
                self.units[i, U_FETCH] = fetch is not None
        self.points = np.array([names.index(u) for u in ex._feedthrough_units], dtype=np.int64)
        for u, (m, _, _, _) in zip(ex._feedthrough_units, ex._fast[1], strict=True):
            lo, hi = ex.input_columns[u]
            m_point[lo:hi] = m
        self.m_step, self.m_point = m_step, m_point
        self.start_ns, self.step_ns = ex.start_ns, ex.step_ns
        self.jacobi, self.deep = jacobi, ex.settings.order >= 2
        self.hist, self.hflat, self.inputs = ex.hist_all, ex._hflat, ex.inputs_all
        self.point_inputs = np.zeros(ex.inputs_all.size)
        self.slaves = [ex.slaves[u] for u in names]  # (keeps the instances referenced)
        # the recorder sampled inside the loop (None: recorders are called from Python)
        self.recorder = recorder
        self.rec_every = 0
        self.rec_table = np.zeros((0, 3), dtype=np.int64)
        self.rec_vr = np.zeros(0, dtype=np.uint64)
        self.rec_data = np.zeros((0, 1))
        if recorder is not None:
            table, vrs, col = [], [], 1
            for u, variables in recorder.variables.items():
                vr = ex.slaves[u].value_references(list(variables))
                self._keep.append(vr)
                table.append((names.index(u), col, len(variables)))
                vrs.append(vr.ctypes.data)
                col += len(variables)
            self.rec_every = int(recorder.every)
            self.rec_table = np.array(table, dtype=np.int64).reshape(-1, 3)
            self.rec_vr = np.array(vrs, dtype=np.uint64)
            self.rec_data = recorder._data

    def run(self, k0: int, m: int, trace_s: np.ndarray, trace_i: np.ndarray, pos: int) -> tuple:
        """:func:`run_steps` for this execution; the recorder's row count is updated."""
        rec_row = self.recorder._n if self.recorder is not None else 0
        result = run_steps(
            k0,
            m,
            self.start_ns,
            self.step_ns,
            self.jacobi,
            self.deep,
            self.units,
            self.addresses,
            self.points,
            self.m_step,
            self.m_point,
            self.hist,
            self.hflat,
            self.inputs,
            self.point_inputs,
            trace_s,
            trace_i,
            pos,
            self.rec_every,
            self.rec_table,
            self.rec_vr,
            self.rec_data,
            rec_row,
        )
        if self.recorder is not None:
            self.recorder._n = rec_row + result[4]
        return result


def warm_up() -> None:
    """Compile (or load from numba's cache) :func:`run_steps` for the types it is called
    with (part of a run's set-up, not of its stepping time)."""
    z2, z1 = np.zeros((1, 1)), np.zeros(1)
    run_steps(
        0,
        0,
        0,
        1,
        False,
        False,
        np.zeros((1, 5), dtype=np.int64),
        np.zeros((1, 6), dtype=np.uint64),
        np.zeros(0, dtype=np.int64),
        z2,
        z2,
        z2,
        z1,
        z1,
        z1,
        z2,
        z2,
        0,
        0,
        np.zeros((0, 3), dtype=np.int64),
        np.zeros(0, dtype=np.uint64),
        z2,
        0,
    )


__all__ = ["CALLS", "MESSAGES", "CompiledLoop", "run_steps", "warm_up"]
