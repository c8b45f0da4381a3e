"""The exchange plan: the schedule of one communication step, derived in one place.

A coupling scheme fixes, for one communication step [t, t + H], which unit's inputs are
set, which unit is stepped and whose outputs are read, in which order. :func:`make_plan`
derives that schedule once, as a table of actions (``SET``, ``STEP``, ``READ``,
``POINT``) over unit indices; every backend of :class:`orchestrator.master.execution.Execution`
(the Python reference and the compiled loop) executes the table and nothing else encodes
the order. The same table also fixes what each input sees: a source whose ``STEP`` comes
before a target's ``SET`` is *ahead* (its newest sample is at t + H, so the input is
interpolated), otherwise the input is extrapolated from samples at t, t - H, t - 2H.

:class:`Layout` places every exchanged value in two flat arrays (the sample history of all
sources, the inputs of all targets) and :func:`input_matrices` turns the plan and the
connections into the matrices M with ``inputs = M @ history`` for each action.

Actions
-------
``SET u``
    Compute ``u``'s inputs over the step from the history and set them.
``STEP u``
    Advance ``u`` from t by H; shift ``u``'s output history by one sample.
``READ u``
    Read ``u``'s exchanged outputs as its newest sample (at t + H).
``POINT u``
    A unit with direct feedthrough, at the communication point t + H: set its inputs to
    the sources' newest samples and re-read its outputs, so that the newest samples are
    consistent before anyone uses them.

Schemes
-------
Each coupling scheme builds its own table: a module of :mod:`orchestrator.master.schemes`
(``jacobi``, ``gauss_seidel``, ``iterative``, ...), found by name in its registry
:data:`~orchestrator.master.schemes.SCHEMES`. A ``READ`` right after a feedthrough unit's
``STEP`` is left out when no ``SET`` uses that unit's outputs before its ``POINT``
re-reads them (the values are the same; one call less), unless the scheme keeps every
``READ`` (the iterative scheme: its residual needs them).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from orchestrator.master.connections import Connection, approximation_weights

SET, STEP, READ, POINT = 0, 1, 2, 3
ACTION_NAMES = ("set", "step", "read", "point")

HISTORY = 3  # samples kept per source output (order 2 needs three)
#: Warm-up phases: the matrices of step k are those of phase min(k, PHASES - 1) (the
#: sources hold 1, 2, then HISTORY samples at the start of steps 0, 1, 2...).
PHASES = HISTORY


@dataclass(frozen=True)
class ExchangePlan:
    """The actions of one communication step (see the module docstring).

    Attributes
    ----------
    scheme : str
        The name of the scheme that built it.
    units : tuple of str
        The units in stepping order; actions refer to them by index.
    actions : (n, 2) int64 array
        Rows ``(action, unit index)``, executed in order.
    all_ahead : bool
        Every source counts as ahead of every target (the iterative scheme: the guessed
        step-end outputs stand in the history).
    """

    scheme: str
    units: tuple[str, ...]
    actions: np.ndarray
    all_ahead: bool = False

    def ahead(self, target: str, source: str) -> bool:
        """Whether ``source`` has stepped when ``target``'s inputs are set (always when
        :attr:`all_ahead`)."""
        if self.all_ahead:
            return True
        t, s = self.units.index(target), self.units.index(source)
        stepped = False
        for code, u in self.actions:
            if code == STEP and u == s:
                stepped = True
            if code == SET and u == t:
                return stepped
        return stepped

    def describe(self) -> list[str]:
        """The actions as text, e.g. ``["set platform", "step platform", ...]``."""
        return [f"{ACTION_NAMES[c]} {self.units[u]}" for c, u in self.actions]

    def units_with(self, action: int) -> list[str]:
        """The units that have ``action`` in the table, in table order."""
        return [self.units[u] for c, u in self.actions if c == action]


def make_plan(
    scheme: str,
    units: Sequence[str],
    sources_of: Mapping[str, Sequence[str]],
    feedthrough: Sequence[str] = (),
) -> ExchangePlan:
    """The exchange plan of the scheme called ``scheme`` for ``units`` (in stepping order).

    Parameters
    ----------
    scheme : str
        A name of :data:`orchestrator.master.schemes.SCHEMES`.
    units : sequence of str
        Every unit, in the order they are stepped (Gauss-Seidel) or listed.
    sources_of : mapping of target -> source units
        Which units feed each target's inputs (targets with no inputs may be omitted).
    feedthrough : sequence of str
        Units with direct feedthrough that have inputs (they get a ``POINT`` action).

    Raises
    ------
    ValueError
        An unknown scheme.
    """
    from orchestrator.master.schemes import get_scheme  # (the schemes build on this module)

    return get_scheme(scheme).plan(units, sources_of, feedthrough)


@dataclass(frozen=True)
class Layout:
    """Where every exchanged value lives in the master's flat arrays.

    ``outputs[u]`` are the outputs read from source ``u`` (unique, in connection order),
    at columns ``out_cols[u]`` = (lo, hi) of the history; ``inputs[u]`` the inputs of
    target ``u``, at ``in_cols[u]`` of the input array; ``sources[u]`` the units that feed
    target ``u`` (in connection order).
    """

    outputs: dict[str, list[str]]
    inputs: dict[str, list[str]]
    out_cols: dict[str, tuple[int, int]]
    in_cols: dict[str, tuple[int, int]]
    sources: dict[str, list[str]]

    @property
    def n_outputs(self) -> int:
        return sum(len(v) for v in self.outputs.values())

    @property
    def n_inputs(self) -> int:
        return sum(len(v) for v in self.inputs.values())


def make_layout(connections: Sequence[Connection]) -> Layout:
    """The layout of the exchanged values of ``connections``."""
    outputs: dict[str, list[str]] = {}
    inputs: dict[str, list[str]] = {}
    sources: dict[str, list[str]] = {}
    for c in connections:
        outs = outputs.setdefault(c.source, [])
        if c.output not in outs:
            outs.append(c.output)
        inputs.setdefault(c.target, []).append(c.input)
        srcs = sources.setdefault(c.target, [])
        if c.source not in srcs:
            srcs.append(c.source)
    return Layout(outputs, inputs, _columns(outputs), _columns(inputs), sources)


def _columns(groups: Mapping[str, list[str]]) -> dict[str, tuple[int, int]]:
    cols, c0 = {}, 0
    for u, names in groups.items():
        cols[u] = (c0, c0 + len(names))
        c0 += len(names)
    return cols


def input_matrices(
    plan: ExchangePlan,
    layout: Layout,
    connections: Sequence[Connection],
    order: int,
) -> tuple[np.ndarray, np.ndarray]:
    """The exchange matrices of a plan.

    Returns ``(m_step, m_point)``: ``m_step[p]`` (PHASES, n_inputs, HISTORY * n_outputs)
    gives every target's inputs over a step of warm-up phase ``p`` as ``m_step[p] @
    history.ravel()`` (rows of a target at its ``in_cols``); ``m_point`` the
    communication-point inputs of the feedthrough units (each source's newest sample).

    A ``mean`` input is the step mean of the polynomial of degree ``order`` (or fewer, while
    the source has fewer samples) through the source's newest samples; a ``start`` input
    its value at the step start, which for a source that is ahead is its sample at t itself.
    """
    n_out = layout.n_outputs
    m_step = np.zeros((PHASES, layout.n_inputs, HISTORY * n_out))
    m_point = np.zeros((layout.n_inputs, HISTORY * n_out))
    for c in connections:
        row = layout.in_cols[c.target][0] + layout.inputs[c.target].index(c.input)
        col = layout.out_cols[c.source][0] + layout.outputs[c.source].index(c.output)
        ahead = plan.ahead(c.target, c.source)
        for phase in range(PHASES):
            # samples held at the target's SET: one per step so far, one more if ahead
            n_held = min(phase + 1 + int(ahead), HISTORY)
            n = min(n_held, order + 1)
            if c.mode == "start" and ahead and n_held >= 2:
                w = np.array([0.0, 1.0])
            elif n == 1:
                w = np.array([1.0])
            else:
                first = 1 if ahead else 0
                w = approximation_weights(tuple(first - j for j in range(n)), c.mode)
            for j, wj in enumerate(w):
                m_step[phase, row, j * n_out + col] += c.scale * wj
        m_point[row, col] += c.scale
    return m_step, m_point


__all__ = [
    "ACTION_NAMES",
    "HISTORY",
    "POINT",
    "READ",
    "SET",
    "STEP",
    "ExchangePlan",
    "Layout",
    "input_matrices",
    "make_layout",
    "make_plan",
]
