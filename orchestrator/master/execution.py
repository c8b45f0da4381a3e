"""The execution: owns simulation time and the run loop of a coupled system.

Separated as in libcosim: the *slaves* (:mod:`orchestrator.master.slaves`,
:mod:`orchestrator.master.native`) compute; the *algorithm* (the connections and input
approximation of :mod:`orchestrator.master.connections`, the schedule of
:mod:`orchestrator.master.plan`) decides what is exchanged and in which order; the
*execution* (this module) owns time and the loop and runs the plan with one of two
backends, the Python reference or the compiled loop of :mod:`orchestrator.master.compiled`
(every unit an FMU or a native unit); *observers* (:class:`Recorder`) sample outputs.
Time is ``t = t0 + k H`` from an integer step counter, never accumulated.

The hot loop uses only preallocated arrays and prepared value-reference handles.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from orchestrator.master.connections import Connection, CouplingSettings
from orchestrator.master.plan import (
    HISTORY,
    PHASES,
    POINT,
    READ,
    SET,
    STEP,
    input_matrices,
    make_layout,
)
from orchestrator.master.schemes import get_scheme
from orchestrator.master.slaves import Slave, SlaveError, status_name

log = logging.getLogger(__name__)

TRACE_ROWS = 1024  # steps per block handed to trace observers


@dataclass
class Recorder:
    """Observer: records variables of the units every ``every`` communication steps.

    ``variables`` maps a unit name to the variable names to record. Without a ``sink``
    the whole run is kept: after the run, :meth:`columns` and :meth:`data` give the
    records (time first), trimmed to what was actually recorded (also after a failure).
    With a ``sink`` the records go into a block of ``block_rows`` rows that is handed to
    ``sink`` whenever it is full (the execution ends a batch of steps there) and once
    more at the end of the run, also after a failure: memory is bounded by the block.
    """

    variables: Mapping[str, Sequence[str]]
    every: int = 1
    #: called with each block of records, an (n, len(columns())) array valid during the call
    sink: Callable[[np.ndarray], None] | None = None
    #: rows of the block handed to ``sink``
    block_rows: int = 65536
    #: the records (allocated by :meth:`start`; rows beyond ``rows`` are unused)
    buffer: np.ndarray = field(default_factory=lambda: np.zeros((0, 1)), init=False)
    #: rows recorded in ``buffer`` so far
    rows: int = field(default=0, init=False)
    #: rows handed to ``sink`` so far
    flushed: int = field(default=0, init=False)
    _handles: dict[str, Any] = field(default_factory=dict, init=False)
    _buffers: dict[str, np.ndarray] = field(default_factory=dict, init=False)
    _fetch: list[Any] = field(default_factory=list, init=False)

    def start(self, slaves: Mapping[str, Slave], n_steps: int) -> None:
        n_cols = 1 + sum(len(v) for v in self.variables.values())
        n_rows = n_steps // self.every + 1
        if self.sink is not None:
            n_rows = min(n_rows, max(1, int(self.block_rows)))
        self.buffer = np.full((n_rows, n_cols), np.nan)
        self.rows = self.flushed = 0
        self._fetch = []
        for unit, names in self.variables.items():
            self._handles[unit] = handle = slaves[unit].prepare_outputs(list(names))
            self._buffers[unit] = buf = np.zeros(len(names))
            self._fetch.append((slaves[unit].bind_outputs(handle, buf), buf))

    def observe(self, k: int, t: float, slaves: Mapping[str, Slave]) -> None:
        if k % self.every:
            return
        if self.rows >= len(self.buffer):
            if self.sink is None:
                return
            self.flush()
        row = self.buffer[self.rows]
        row[0] = t
        j = 1
        for fetch, buf in self._fetch:
            fetch()
            row[j : j + len(buf)] = buf
            j += len(buf)
        self.rows += 1

    def free_rows(self) -> int:
        """Rows left in the block before it must be handed to the sink."""
        return len(self.buffer) - self.rows

    def flush(self) -> None:
        """Hand the rows recorded so far to the sink (nothing without a sink)."""
        if self.sink is not None and self.rows:
            self.sink(self.buffer[: self.rows])
            self.flushed += self.rows
            self.rows = 0

    def columns(self) -> list[str]:
        return ["t_s"] + [f"{u}.{n}" for u, names in self.variables.items() for n in names]

    def data(self) -> np.ndarray:
        """The records kept (with a sink: those not yet handed to it)."""
        return self.buffer[: self.rows]


@dataclass
class RunStats:
    """What a run did: steps, iterations, wall time."""

    steps: int = 0
    iterations: int = 0
    max_iterations_hit: int = 0
    wall_time_s: float = 0.0
    init_time_s: float = 0.0  # part of wall_time_s spent instantiating and initialising


class Execution:
    """A coupled system of slaves advanced with a fixed communication step.

    Parameters
    ----------
    slaves : mapping of name -> Slave
    connections : sequence of Connection
    settings : CouplingSettings
    step_s : float
        Communication step H [s].
    parameters : mapping of unit name -> {variable: value}
        Parameter values set before initialisation.
    feedthrough : mapping of unit name -> bool
        Units whose outputs depend directly on their inputs (re-read after inputs change).
    start_s : float
        Start time t0 [s].
    observers : sequence
        Objects with ``start(slaves, n_steps)`` and ``observe(k, t, slaves)``, called
        after initialisation (k = 0) and after every step k that is a multiple of their
        ``every`` attribute (default 1); optionally ``attach(execution)`` (called when
        the execution is built) and ``trace(samples, inputs)``, which receives every
        step's exchanged outputs (rows of ``hist_all[0]``) and held inputs (rows of
        ``inputs_all``) in blocks of consecutive steps instead of ``observe`` calls.
    initial_inputs : {"outputs", "zero"}
        What the inputs hold over the first step: the sources' outputs after
        initialisation (default) or 0.0 (fmpy's ``simulate_ssp`` convention, to compare).
    compiled : bool
        Run the steps of a scheme the compiled loop can execute (``Scheme.compiled``) in
        the compiled backend (:mod:`orchestrator.master.compiled`) when every unit
        offers direct entry points (FMUs, native units); False keeps the Python backend
        (the reference: the same plan and matrices, the products summed by numpy).

    Attributes
    ----------
    scheme : Scheme
        The coupling scheme of ``settings.scheme`` (:mod:`orchestrator.master.schemes`).
    plan : ExchangePlan
        The schedule of a step, built by the scheme (:mod:`orchestrator.master.plan`).
    backend : str
        ``"python"`` or ``"compiled"`` (known after :meth:`initialize`).
    """

    def __init__(
        self,
        slaves: Mapping[str, Slave],
        connections: Sequence[Connection],
        settings: CouplingSettings,
        step_s: float,
        *,
        parameters: Mapping[str, Mapping[str, Any]] | None = None,
        feedthrough: Mapping[str, bool] | None = None,
        start_s: float = 0.0,
        observers: Sequence[Any] = (),
        initial_inputs: str = "outputs",
        compiled: bool = True,
    ):
        self.slaves = dict(slaves)
        self.connections = list(connections)
        self.settings = settings
        self.step_ns = round(step_s * 1e9)
        if self.step_ns <= 0:
            raise ValueError(f"communication step must be positive, got {step_s} s")
        self.start_ns = round(start_s * 1e9)
        self.parameters = {k: dict(v) for k, v in (parameters or {}).items()}
        self.feedthrough = dict(feedthrough or {})
        self.observers = list(observers)
        if initial_inputs not in ("outputs", "zero"):
            raise ValueError(f"initial_inputs must be 'outputs' or 'zero', got {initial_inputs!r}")
        self.initial_inputs = initial_inputs
        self.compiled = compiled
        self.backend = "python"
        self._loop: Any = None
        self.stats = RunStats()
        order = list(settings.sequence) or list(self.slaves)
        unknown = [u for u in order if u not in self.slaves]
        if unknown:
            raise ValueError(f"coupling.sequence names unknown units: {unknown}")
        self.sequence = order + [u for u in self.slaves if u not in order]
        self.layout = layout = make_layout(self.connections)
        fts = [u for u in self.sequence if self.feedthrough.get(u, False)]
        self.scheme = get_scheme(settings.scheme)
        self.plan = self.scheme.plan(self.sequence, layout.sources, fts)
        self.m_step, self.m_point = input_matrices(
            self.plan, layout, self.connections, settings.order
        )
        # names kept for observers: outputs read from each source, inputs of each target
        # and where they live in the flat arrays
        self.source_outputs = layout.outputs
        self.target_inputs = layout.inputs
        self.columns = layout.out_cols
        self.input_columns = layout.in_cols
        # All sources' samples in one array, newest first: row j holds every source's
        # sample j; one product gives a target's inputs. The units write their outputs
        # straight into row 0.
        self.hist_all = np.zeros((HISTORY, layout.n_outputs))
        self.hflat = self.hist_all.reshape(-1)
        self.history = {u: self.hist_all[:, a:b] for u, (a, b) in layout.out_cols.items()}
        # inputs each unit held over its last do_step, all targets in one array
        # (observers read them after the step); communication-point inputs apart
        self.inputs_all = np.zeros(layout.n_inputs)
        self.point_inputs = np.zeros(layout.n_inputs)
        for obs in self.observers:
            attach = getattr(obs, "attach", None)
            if attach is not None:
                attach(self)

    def time_at(self, k: int) -> float:
        """t = t0 + k H [s] from the integer step counter."""
        return (self.start_ns + k * self.step_ns) / 1e9

    @property
    def step_s(self) -> float:
        return self.step_ns / 1e9

    # ------------------------------------------------------------------ set-up
    def initialize(self) -> None:
        """Set up every slave, initialise, and make the first exchange at t0."""
        t0 = self.time_at(0)
        lay = self.layout
        if self.scheme.needs_rollback:
            for name, slave in self.slaves.items():
                if not slave.can_rollback:
                    raise SlaveError(
                        name,
                        "get_state",
                        f"the {self.scheme.name} scheme repeats steps, and this unit "
                        "cannot save and restore its state",
                    )
        for name, slave in self.slaves.items():
            slave.setup(t0, self.parameters.get(name, {}))
        in_handles = {u: self.slaves[u].prepare_inputs(v) for u, v in lay.inputs.items()}
        out_handles = {u: self.slaves[u].prepare_outputs(v) for u, v in lay.outputs.items()}
        for slave in self.slaves.values():
            slave.initialize()
        for slave in self.slaves.values():
            slave.prepare_step(self.step_s)
        # Bound calls of the Python backend: values go straight between the units and
        # the master's arrays (inputs_all / point_inputs, row 0 of hist_all).
        views = {u: self.inputs_all[a:b] for u, (a, b) in lay.in_cols.items()}
        points = {u: self.point_inputs[a:b] for u, (a, b) in lay.in_cols.items()}
        self._send = {u: self.slaves[u].bind_inputs(h, views[u]) for u, h in in_handles.items()}
        self._send_point = {
            u: self.slaves[u].bind_inputs(self.slaves[u].prepare_inputs(lay.inputs[u]), points[u])
            for u in self.plan.units_with(POINT)
        }
        self._fetch = {
            u: self.slaves[u].bind_outputs(h, self.history[u][0]) for u, h in out_handles.items()
        }
        self._do_step = {u: s.bind_step() for u, s in self.slaves.items()}
        self._views, self._points = views, points
        # per warm-up phase and target: its rows of the matrices (contiguous)
        self._m_rows = [
            {u: np.ascontiguousarray(self.m_step[p, a:b]) for u, (a, b) in lay.in_cols.items()}
            for p in range(PHASES)
        ]
        self._m_point_rows = {
            u: np.ascontiguousarray(self.m_point[a:b]) for u, (a, b) in lay.in_cols.items()
        }
        self._actions = [(int(c), self.plan.units[u]) for c, u in self.plan.actions]
        for u in lay.outputs:
            self._fetch[u]()
        if self._use_compiled():
            self.backend = "compiled"  # (loaded in :meth:`run`, set-up time)
        if self.initial_inputs == "zero":
            # the convention of fmpy.ssp.simulation.simulate_ssp: every connected input
            # is 0.0 over the first step (docs/interoperability.md)
            self.hist_all[:] = 0.0
            return
        self._communication_point()

    def _use_compiled(self) -> bool:
        """Whether the compiled backend can run this system."""
        from numba import config

        if not self.compiled or config.DISABLE_JIT:
            return False
        if not self.scheme.compiled:
            return False
        return all(
            getattr(s, "direct_functions", lambda: None)() is not None for s in self.slaves.values()
        )

    # ------------------------------------------------------------------ run
    def run(
        self,
        n_steps: int,
        *,
        progress: Callable[[int], None] | None = None,
        progress_every: int = 1000,
    ) -> RunStats:
        """Initialise, then advance ``n_steps`` communication steps.

        Raises
        ------
        SlaveError
            A unit failed; ``self.stats.steps`` tells how far the run got and the
            observers hold the records up to the failure (a recorder with a sink has
            handed them all to it).
        """
        wall0 = time.perf_counter()
        self.initialize()
        self.stats.init_time_s = time.perf_counter() - wall0
        for obs in self.observers:
            obs.start(self.slaves, n_steps)
            obs.observe(0, self.time_at(0), self.slaves)
        step = self._step
        # Observers with a ``trace`` method receive every step's samples in blocks; the
        # others are called at the multiples of their ``every`` (default 1). The steps
        # between two such points run as one batch.
        traced = [obs for obs in self.observers if hasattr(obs, "trace")]
        sampled = [
            (obs, max(1, int(getattr(obs, "every", 1))))
            for obs in self.observers
            if not hasattr(obs, "trace")
        ]
        streamed: Recorder | None = None
        rows = TRACE_ROWS if traced else 0
        self._trace_s = np.zeros((rows, self.hist_all.shape[1]))
        self._trace_i = np.zeros((rows, self.inputs_all.size))
        self._trace_n = 0
        if self.backend == "compiled":
            from orchestrator.master.compiled import CompiledLoop

            # the first recorder is sampled inside the compiled loop (the others from Python)
            recorder = next((o for o in self.observers if isinstance(o, Recorder)), None)
            wall1 = time.perf_counter()
            self._loop = CompiledLoop(self, recorder, self._trace_s, self._trace_i)
            self._loop.warm_up()  # load the compiled loop now (set-up), not in the first step
            self.stats.init_time_s += time.perf_counter() - wall1
            sampled = [(o, e) for o, e in sampled if o is not recorder]
            # a streamed recorder's block must not overflow inside the compiled loop:
            # a batch ends where the block is full, and the block is handed on
            if recorder is not None and recorder.sink is not None:
                streamed = recorder
        streamed_every = max(1, int(streamed.every)) if streamed is not None else 1
        k = 0
        try:
            while k < n_steps:
                m = n_steps - k
                for _, every in sampled:
                    m = min(m, every - k % every)
                if progress is not None:
                    m = min(m, progress_every - k % progress_every)
                if traced:
                    m = min(m, rows - self._trace_n)
                if streamed is not None:
                    if streamed.free_rows() == 0:
                        streamed.flush()
                    e = streamed_every
                    m = min(m, (k // e + streamed.free_rows()) * e - k)
                if self._loop is not None:
                    self._run_compiled(k, m)
                else:
                    for i in range(k, k + m):
                        step(i)
                        self.stats.steps = i + 1
                        if traced:
                            self._trace_s[self._trace_n] = self.hist_all[0]
                            self._trace_i[self._trace_n] = self.inputs_all
                            self._trace_n += 1
                k += m
                self.stats.steps = k
                if traced and self._trace_n == rows:
                    self._flush_trace(traced)
                t = self.time_at(k)
                for obs, every in sampled:
                    if k % every == 0:
                        obs.observe(k, t, self.slaves)
                if progress is not None and k % progress_every == 0:
                    progress(progress_every)
        finally:
            if traced:
                self._flush_trace(traced)
            for obs in self.observers:
                if isinstance(obs, Recorder):
                    obs.flush()
            self.stats.wall_time_s = time.perf_counter() - wall0
        return self.stats

    def _flush_trace(self, traced: Sequence[Any]) -> None:
        n = self._trace_n
        if n:
            for obs in traced:
                obs.trace(self._trace_s[:n], self._trace_i[:n])
        self._trace_n = 0

    def _run_compiled(self, k: int, m: int) -> None:
        """Steps k .. k + m - 1 in the compiled loop (in several calls when a unit asks
        for service after a step)."""
        from orchestrator.master.compiled import CALL_STEP, CALLS, MESSAGES

        loop, h = self._loop, self.step_s
        end = k + m
        while k < end:
            done, unit, call, status, rows = loop.run(k, end - k, self._trace_n)
            self._trace_n += done
            k += done
            self.stats.steps = k
            if unit >= 0:
                slave = loop.slaves[unit]
                t = self.time_at(k)
                if call == CALL_STEP:
                    raise slave.failure(t, h, status)
                raise SlaveError(
                    slave.name, CALLS[call], MESSAGES[call], time_s=t, status=status_name(status)
                )
            if status == 1:  # units that asked for service after step k - 1
                for u in np.flatnonzero(loop.flags):
                    loop.flags[u] = 0
                    try:
                        loop.slaves[u].service(self.time_at(k - 1), h)
                    except SlaveError:
                        # the step does not count (as when a Python step raises)
                        k -= 1
                        self.stats.steps = k
                        self._trace_n = max(0, self._trace_n - 1)
                        rec = loop.recorder
                        if rec is not None and rows and (k + 1) % rec.every == 0:
                            rec.rows -= 1
                        raise

    def terminate(self) -> None:
        for slave in self.slaves.values():
            try:
                slave.terminate()
            except SlaveError as exc:
                log.warning("%s", exc)

    # ------------------------------------------------------------------ Python backend
    def _communication_point(self) -> None:
        """The plan's POINT actions: make the newest samples of the feedthrough units
        consistent at a communication point (their outputs follow their inputs)."""
        for code, u in self._actions:
            if code == POINT:
                self._point(u)

    def _point(self, u: str) -> None:
        np.dot(self._m_point_rows[u], self.hflat, out=self._points[u])
        self._send_point[u]()
        self._fetch[u]()

    def _shift(self, u: str) -> None:
        hist = self.history.get(u)
        if hist is not None:
            if self.settings.order >= 2:
                hist[2] = hist[1]
            hist[1] = hist[0]

    def _step(self, k: int) -> None:
        """One step of the scheme in Python (the plan once, or the scheme's own step)."""
        self.scheme.step(self, k)

    def execute_plan(self, k: int, *, shift: bool) -> None:
        """The plan's actions for the step from step index ``k``; ``shift``: a STEP shifts
        the unit's output history (the iterative scheme places its samples itself)."""
        t, h = self.time_at(k), self.step_s
        rows = self._m_rows[min(k, PHASES - 1)]
        for code, u in self._actions:
            if code == SET:
                np.dot(rows[u], self.hflat, out=self._views[u])
                self._send[u]()
            elif code == STEP:
                self._do_step[u](t, h)
                if shift:
                    self._shift(u)
            elif code == READ:
                self._fetch[u]()
            else:
                self._point(u)
