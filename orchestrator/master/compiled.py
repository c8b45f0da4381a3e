"""Compiled backend of the master: the exchange plan of any number of units in one numba call.

:func:`run_plan` executes the action table of an :class:`~orchestrator.master.plan.ExchangePlan`
for a batch of communication steps: the input products over the sample history, the
history shift, and ``fmi2SetReal`` / ``fmi2DoStep`` / ``fmi2GetReal`` through C function
pointers, for every unit whatever it is: an FMU (its shared library's functions) or a
native unit (numba ``cfunc`` entry points of the same signatures, see
:mod:`orchestrator.master.native`). The per-step trace and a recorder are filled inside
the loop. Nothing here knows which units run.

The functions are passed as plain addresses (a table per unit) and called through a small
numba intrinsic that casts an address to the FMI 2.0 C signature, so that the arguments
are arrays and integers only (cheap to dispatch). They travel as one :class:`LoopRecord`,
built once per run; the kernel is compiled once and cached on disk, and
:meth:`CompiledLoop.warm_up` loads it for that record during a run's set-up. It releases
the GIL while it runs (it touches no Python object; an FMU built with pythonfmu takes the
GIL itself in each call, as it must when a host calls it from any thread), so that other
threads of the process, such as the time-series writer's, run meanwhile.

A step that returns ``fmi2Warning`` is completed; the batch then ends so that the host
can call the unit's :meth:`~orchestrator.master.slaves.Slave.service` (``flags``). A status
above ``fmi2Warning`` ends the batch at once.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic

from orchestrator.master.plan import POINT, READ, SET, STEP

#: Calls named in a failure: index returned by :func:`run_plan`.
CALLS = (
    "fmi2SetReal",
    "fmi2DoStep",
    "fmi2GetReal",
    "fmi2SetReal",
    "fmi2GetReal",
    "fmi2GetReal",
)
CALL_SET, CALL_STEP, CALL_READ, CALL_POINT_SET, CALL_POINT_READ, CALL_RECORD = range(6)
MESSAGES = (  # (a refused step: the slave's own failure message)
    "could not set inputs",
    None,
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


# Columns of the unit table ``units`` (int64, one row per unit of the plan).
U_IN_LO, U_IN_HI, U_OUT_LO, U_OUT_HI = range(4)
# Columns of the address table ``addresses`` (uint64, one row per unit): the instance,
# the value references of its inputs and outputs, its three functions.
A_COMPONENT, A_IN_VR, A_OUT_VR, A_SET, A_GET, A_STEP = range(6)


@njit(cache=True)
def _send(m, hflat, values, p_values, ad, lo, hi):
    """values[lo:hi] = (m @ hflat)[lo:hi], then fmi2SetReal of them (``ad``: address row)."""
    _product(m, hflat, values, lo, hi)
    n = np.uint64(hi - lo)
    return _fmi_values(ad[A_SET], ad[A_COMPONENT], ad[A_IN_VR], n, p_values + np.uint64(8 * lo))


@njit(cache=True)
def _fetch(ad, lo, hi, p_hist):
    """fmi2GetReal of a unit's exchanged outputs into row 0 of the history, columns lo:hi."""
    n = np.uint64(hi - lo)
    return _fmi_values(ad[A_GET], ad[A_COMPONENT], ad[A_OUT_VR], n, p_hist + np.uint64(8 * lo))


class LoopRecord(NamedTuple):
    """Everything :func:`run_plan` reads or fills that stays the same for a whole run,
    in one record (numba passes a named tuple of arrays and numbers as one argument).

    Built once per run by :class:`CompiledLoop`, it is what :meth:`CompiledLoop.warm_up` compiles
    :func:`run_plan` for and what every batch of steps is run with, so the two cannot
    disagree on a type.

    Attributes
    ----------
    start_ns, step_ns : int
        Start time t0 and communication step H [ns]: t = (start_ns + k step_ns) / 1e9 s.
    actions : (n, 2) int64 array
        The plan's table (:class:`~orchestrator.master.plan.ExchangePlan`).
    deep : bool
        Whether the history keeps three samples (order 2) rather than two.
    units : (n_units, 4) int64 array
        Per unit of the plan its input and output columns (``U_*``).
    addresses : (n_units, 6) uint64 array
        Per unit its instance, value-reference arrays and functions (``A_*``).
    m_step : (phases, n_inputs, HISTORY * n_outputs) array
        The input matrices of each warm-up phase (step k uses phase
        min(k, phases - 1)); ``m_point`` the communication-point ones.
    hist, hflat : arrays
        The sample history (HISTORY, n_outputs) and the same memory raveled.
    inputs, point_inputs : (n_inputs,) arrays
        The inputs held over the last step and those of the last communication point.
    flags : (n_units,) int64 array
        Set to 1 for a unit whose step returned ``fmi2Warning``.
    trace_s, trace_i : arrays
        The samples and inputs of each step (no rows: no trace).
    rec_every : int
        A recorder samples after every step k that is a multiple of it (0: none).
    rec_table : (n, 3) int64 array
        Per recorded unit: unit index, first column, count; with the value-reference
        array addresses ``rec_vr`` [uint64] and the rows ``rec_data`` (time first).
    """

    start_ns: int
    step_ns: int
    actions: np.ndarray
    deep: bool
    units: np.ndarray
    addresses: np.ndarray
    m_step: np.ndarray
    m_point: np.ndarray
    hist: np.ndarray
    hflat: np.ndarray
    inputs: np.ndarray
    point_inputs: np.ndarray
    flags: np.ndarray
    trace_s: np.ndarray
    trace_i: np.ndarray
    rec_every: int
    rec_table: np.ndarray
    rec_vr: np.ndarray
    rec_data: np.ndarray


@njit(cache=True, nogil=True)
def run_plan(k0, m, trace_pos, rec_row, loop):
    """Advance ``m`` steps from step index ``k0`` with the arrays of ``loop``
    (a :class:`LoopRecord`; t = (start_ns + k step_ns) / 1e9).

    The plan's actions of every step run over the unit tables; the trace receives the
    samples and inputs of each step from row ``trace_pos`` on; the recorder writes its
    rows from row ``rec_row`` of ``loop.rec_data`` on: the time and, per ``rec_table``
    row, the unit's variables read straight into the row.

    Returns ``(done, unit, call, status, rows)``: the steps completed, for a failure the
    unit index, the index into :data:`CALLS` and the status (``unit = -1``: none), and the
    recorder rows written.
    """
    start_ns, step_ns, actions, deep = loop.start_ns, loop.step_ns, loop.actions, loop.deep
    units, addresses, m_step, m_point = loop.units, loop.addresses, loop.m_step, loop.m_point
    hist, hflat, inputs, point_inputs = loop.hist, loop.hflat, loop.inputs, loop.point_inputs
    flags, trace_s, trace_i, rec_every = loop.flags, loop.trace_s, loop.trace_i, loop.rec_every
    rec_table, rec_vr, rec_data = loop.rec_table, loop.rec_vr, loop.rec_data
    h = step_ns / 1e9
    p_in = np.uint64(inputs.ctypes.data)
    p_pt = np.uint64(point_inputs.ctypes.data)
    p_hist = np.uint64(hist.ctypes.data)
    p_rec = np.uint64(rec_data.ctypes.data)
    row_bytes = np.uint64(8 * rec_data.shape[1])
    last_phase = m_step.shape[0] - 1
    rows = 0
    for i in range(m):
        k = k0 + i
        t = (start_ns + k * step_ns) / 1e9
        phase = k if k < last_phase else last_phase
        warned = False
        for a in range(actions.shape[0]):
            code, u = actions[a, 0], actions[a, 1]
            ad = addresses[u]
            if code == SET:
                lo, hi = units[u, U_IN_LO], units[u, U_IN_HI]
                st = _send(m_step[phase], hflat, inputs, p_in, ad, lo, hi)
                if st > 1:
                    return i, u, CALL_SET, st, rows
            elif code == STEP:
                st = _fmi_do_step(ad[A_STEP], ad[A_COMPONENT], t, h)
                if st > 1:
                    return i, u, CALL_STEP, st, rows
                if st == 1:
                    flags[u] = 1
                    warned = True
                _shift(hist, units[u, U_OUT_LO], units[u, U_OUT_HI], deep)
            elif code == READ:
                st = _fetch(ad, units[u, U_OUT_LO], units[u, U_OUT_HI], p_hist)
                if st > 1:
                    return i, u, CALL_READ, st, rows
            elif code == POINT:
                lo, hi = units[u, U_IN_LO], units[u, U_IN_HI]
                st = _send(m_point, hflat, point_inputs, p_pt, ad, lo, hi)
                if st > 1:
                    return i, u, CALL_POINT_SET, st, rows
                st = _fetch(ad, units[u, U_OUT_LO], units[u, U_OUT_HI], p_hist)
                if st > 1:
                    return i, u, CALL_POINT_READ, st, rows
        if trace_s.shape[0] > 0:
            trace_s[trace_pos + i, :] = hist[0, :]
            trace_i[trace_pos + i, :] = inputs
        k += 1
        if rec_every > 0 and k % rec_every == 0 and rec_row + rows < rec_data.shape[0]:
            r = rec_row + rows
            rec_data[r, 0] = (start_ns + k * step_ns) / 1e9
            p_row = p_rec + np.uint64(r) * row_bytes
            for j in range(rec_table.shape[0]):
                u, col, n = rec_table[j, 0], rec_table[j, 1], rec_table[j, 2]
                ad = addresses[u]
                st = _fmi_values(
                    ad[A_GET], ad[A_COMPONENT], rec_vr[j], np.uint64(n), p_row + np.uint64(8 * col)
                )
                if st > 1:  # (the step itself is complete)
                    return i + 1, u, CALL_RECORD, st, rows
            rows += 1
        if warned:
            return i + 1, -1, -1, 1, rows
    return m, -1, -1, 0, rows


class CompiledLoop:
    """The :class:`LoopRecord` of one execution and the runs of :func:`run_plan` on it.

    Parameters
    ----------
    execution : Execution
        Its plan, layout, matrices, arrays and slaves (every slave must offer
        ``direct_functions()``).
    recorder : Recorder or None
        Sampled inside the loop (its buffer, allocated by its ``start``, and row count).
    trace_s, trace_i : arrays
        The execution's trace blocks (no rows: no trace).
    """

    def __init__(
        self,
        execution: Any,
        recorder: Any | None = None,
        trace_s: np.ndarray | None = None,
        trace_i: np.ndarray | None = None,
    ):
        ex = execution
        plan, layout = ex.plan, ex.layout
        names = list(plan.units)
        self.names = names
        self.slaves = [ex.slaves[u] for u in names]  # (keeps the instances referenced)
        units = np.zeros((len(names), 4), dtype=np.int64)
        addresses = np.zeros((len(names), 6), dtype=np.uint64)
        self._keep: list[Any] = []  # value-reference arrays referenced by address
        for i, (u, slave) in enumerate(zip(names, self.slaves, strict=True)):
            d = slave.direct_functions()
            addresses[i, A_COMPONENT] = d["component"]
            addresses[i, A_SET] = d["fmi2SetReal"]
            addresses[i, A_GET] = d["fmi2GetReal"]
            addresses[i, A_STEP] = d["fmi2DoStep"]
            if u in layout.inputs:
                units[i, U_IN_LO], units[i, U_IN_HI] = layout.in_cols[u]
                vr = slave.value_references(layout.inputs[u])
                self._keep.append(vr)
                addresses[i, A_IN_VR] = vr.ctypes.data
            if u in layout.outputs:
                units[i, U_OUT_LO], units[i, U_OUT_HI] = layout.out_cols[u]
                vr = slave.value_references(layout.outputs[u])
                self._keep.append(vr)
                addresses[i, A_OUT_VR] = vr.ctypes.data
        self.recorder = recorder
        rec_every = 0
        rec_table = np.zeros((0, 3), dtype=np.int64)
        rec_vr = np.zeros(0, dtype=np.uint64)
        rec_data = np.zeros((0, 1))
        if recorder is not None:
            table, vrs, col = [], [], 1
            for u, variables in recorder.variables.items():
                vr = ex.slaves[u].value_references(list(variables))
                self._keep.append(vr)
                table.append((names.index(u), col, len(variables)))
                vrs.append(vr.ctypes.data)
                col += len(variables)
            rec_every = int(recorder.every)
            rec_table = np.array(table, dtype=np.int64).reshape(-1, 3)
            rec_vr = np.array(vrs, dtype=np.uint64)
            rec_data = recorder.buffer
        no_trace = np.zeros((0, 1))
        self.record = LoopRecord(
            start_ns=int(ex.start_ns),
            step_ns=int(ex.step_ns),
            actions=ex.plan.actions,
            deep=bool(ex.settings.order >= 2),
            units=units,
            addresses=addresses,
            m_step=ex.m_step,
            m_point=ex.m_point,
            hist=ex.hist_all,
            hflat=ex.hflat,
            inputs=ex.inputs_all,
            point_inputs=ex.point_inputs,
            flags=np.zeros(len(names), dtype=np.int64),
            trace_s=no_trace if trace_s is None else trace_s,
            trace_i=no_trace if trace_i is None else trace_i,
            rec_every=rec_every,
            rec_table=rec_table,
            rec_vr=rec_vr,
            rec_data=rec_data,
        )
        self.flags = self.record.flags

    def warm_up(self) -> None:
        """Compile (or load from numba's cache) :func:`run_plan` for this record's types
        (part of a run's set-up, not of its stepping time): a call of no step."""
        run_plan(0, 0, 0, 0, self.record)

    def run(self, k0: int, m: int, pos: int) -> tuple:
        """:func:`run_plan` of steps k0 .. k0 + m - 1, the trace from row ``pos``; the
        recorder's row count is updated."""
        rec_row = self.recorder.rows if self.recorder is not None else 0
        result = run_plan(k0, m, pos, rec_row, self.record)
        if self.recorder is not None:
            self.recorder.rows = rec_row + result[4]
        return result


__all__ = ["CALLS", "MESSAGES", "CompiledLoop", "LoopRecord", "run_plan"]
