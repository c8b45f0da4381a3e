"""What a coupling scheme is: its exchange plan, what it needs, its options.

A scheme is a :class:`Scheme` record in a module of its own (``jacobi.py``,
``gauss_seidel.py``, ...), entered by name in :data:`orchestrator.master.schemes.SCHEMES`.
It builds the exchange plan of one communication step (:meth:`Scheme.rows`, the table of
``SET`` / ``STEP`` / ``READ`` / ``POINT`` actions that both backends of
:class:`~orchestrator.master.execution.Execution` execute), and declares what it needs:
whether every source counts as ahead (``all_ahead``), whether it repeats steps with
rollback (``needs_rollback``: the units must save and restore their state; the step is
its own :meth:`Scheme.step` in the Python backend), whether the compiled loop can run it
(``compiled``), and its options with their defaults, units and bounds (``options``), from
which the scenario schema takes its fields. Nothing outside the scheme modules and the
registry tests a scheme's name.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from orchestrator.master.connections import CouplingSettings
from orchestrator.master.plan import POINT, READ, SET, STEP, ExchangePlan

#: Words of the input approximation orders in the names of study variants.
ORDER_WORDS = ("zoh", "linear", "quadratic")


@dataclass(frozen=True)
class Option:
    """An option of a scheme, a field of ``coupling`` in a scenario.

    Attributes
    ----------
    name : str
        The key under ``coupling`` (and the :class:`CouplingSettings` field).
    default : bool, int or float
        The scenario's default.
    unit : str
        Its unit (``-``: none).
    doc : str
        What it means.
    bounds : mapping
        ``min``, ``max``, ``exclusive_min`` as in the scenario's field metadata.
    """

    name: str
    default: Any
    unit: str
    doc: str
    bounds: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Scheme:
    """A coupling scheme (see the module docstring).

    Attributes
    ----------
    name : str
        Its name (``coupling.scheme``), the key of the registry.
    summary : str
        One line for the scenario reference and ``--help``.
    all_ahead : bool
        Every source counts as ahead of every target (its newest sample is at t + H: the
        iterative scheme's guessed step-end outputs).
    keeps_reads : bool
        Keep every ``READ`` (else a feedthrough unit's ``READ`` that its ``POINT``
        re-reads before any ``SET`` uses it is left out).
    needs_rollback : bool
        The scheme repeats steps: every unit must save and restore its state.
    iterates : bool
        Each step is iterated to convergence (strong coupling): the run reports its
        iterations, and the coupling study seeks no stability limit of it.
    compiled : bool
        The compiled loop can execute it (the plan once per step, no repetition).
    options : tuple of Option
        Its options (fields of ``coupling``).
    study_orders : tuple of int
        The input approximation orders the coupling study compares (one: the variant
        is named as the scheme; several: ``<name>_zoh``, ``<name>_linear``, ...).
    plot_style : mapping
        Matplotlib line keywords of its curves in the study's figure (``color`` absent:
        one colour per order).
    reference : bool
        The monolithic reference of a coupled kite-platform scenario: the builtin units in
        process, exchanged at every internal step (``internal_step``), with the plan and
        approximation of :meth:`settings`; no scheme of a ``kind: system`` scenario.
    internal_step : bool
        The communication step is the internal step of the units (``coupling.step_s``
        is not used).
    exported_as : str or None
        The scheme written into an exported SSP package (None: this one).
    """

    name: str
    summary: str
    all_ahead: bool = False
    keeps_reads: bool = False
    needs_rollback: bool = False
    iterates: bool = False
    compiled: bool = True
    options: tuple[Option, ...] = ()
    study_orders: tuple[int, ...] = (0, 1, 2)
    plot_style: Mapping[str, Any] = field(default_factory=dict)
    reference: bool = False
    internal_step: bool = False
    exported_as: str | None = None

    # ------------------------------------------------------------------ the plan
    def rows(
        self,
        names: Sequence[str],
        targets: Sequence[str],
        sources: Sequence[str],
        points: Sequence[str],
    ) -> list[tuple[int, int]]:
        """The actions of one step before any ``READ`` is left out.

        Parameters
        ----------
        names : sequence of str
            Every unit in stepping order (indices of the rows).
        targets : sequence of str
            The units with inputs (they get a ``SET``).
        sources : sequence of str
            The units whose outputs someone uses (they get a ``READ``).
        points : sequence of str
            The feedthrough units with inputs (they get a ``POINT``).

        Returns
        -------
        list of (action, unit index)
        """
        raise NotImplementedError(f"scheme {self.name!r} builds no plan")

    def plan(
        self,
        units: Sequence[str],
        sources_of: Mapping[str, Sequence[str]],
        feedthrough: Sequence[str] = (),
    ) -> ExchangePlan:
        """The exchange plan of this scheme for ``units`` (in stepping order).

        Parameters
        ----------
        units : sequence of str
            Every unit, in the order they are stepped or listed.
        sources_of : mapping of target -> source units
            Which units feed each target's inputs (targets with no inputs may be omitted).
        feedthrough : sequence of str
            Units with direct feedthrough (those with inputs get a ``POINT`` action).
        """
        names = list(units)
        is_source = {s for srcs in sources_of.values() for s in srcs}
        targets = [u for u in names if sources_of.get(u)]
        points = [u for u in names if u in set(feedthrough) and u in targets]
        sources = [u for u in names if u in is_source]
        rows = self.rows(names, targets, sources, points)
        if not self.keeps_reads:
            rows = drop_refreshed_reads(rows, names, sources_of, points)
        actions = np.array(rows, dtype=np.int64).reshape(-1, 2)
        return ExchangePlan(self.name, tuple(names), actions, all_ahead=self.all_ahead)

    # ------------------------------------------------------------------ the run
    def step(self, execution: Any, k: int) -> None:
        """One communication step from step index ``k`` in the Python backend: the plan
        once (a scheme that repeats steps overrides this)."""
        execution.execute_plan(k, shift=True)

    def settings(self, coupling: Any, feedthrough: Sequence[str] = ()) -> CouplingSettings:
        """The master's settings of a scenario's ``coupling`` section.

        Parameters
        ----------
        coupling : record
            With ``extrapolation_order``, ``sequence`` and this scheme's options.
        feedthrough : sequence of str
            The feedthrough units of the system (for a scheme that orders by them).
        """
        values = {o.name: getattr(coupling, o.name) for o in self.options}
        return CouplingSettings(
            scheme=self.name,
            order=coupling.extrapolation_order,
            sequence=tuple(coupling.sequence),
            **values,
        )

    def variants(self) -> dict[str, tuple[str, int]]:
        """The coupling study's variants of this scheme: key -> (scheme, order)."""
        if len(self.study_orders) == 1:
            return {self.name: (self.name, self.study_orders[0])}
        return {f"{self.name}_{ORDER_WORDS[o]}": (self.name, o) for o in self.study_orders}

    def option_field(self, name: str) -> Any:
        """The scenario field of option ``name`` (default, unit, doc, bounds)."""
        o = next((o for o in self.options if o.name == name), None)
        if o is None:
            raise KeyError(f"scheme {self.name!r} has no option {name!r}")
        meta = {"unit": o.unit, "doc": f"{self.name}: {o.doc}", **o.bounds}
        return dataclasses.field(default=o.default, metadata=meta)


def sequential_rows(
    names: Sequence[str], targets: Sequence[str], sources: Sequence[str]
) -> list[tuple[int, int]]:
    """For each unit in order: ``SET`` (if it has inputs), ``STEP``, ``READ`` (if used)."""
    rows: list[tuple[int, int]] = []
    for i, u in enumerate(names):
        if u in targets:
            rows.append((SET, i))
        rows.append((STEP, i))
        if u in sources:
            rows.append((READ, i))
    return rows


def parallel_rows(
    names: Sequence[str], targets: Sequence[str], sources: Sequence[str]
) -> list[tuple[int, int]]:
    """Every ``SET`` first, then for each unit ``STEP`` and ``READ`` (if used)."""
    rows = [(SET, i) for i, u in enumerate(names) if u in targets]
    for i, u in enumerate(names):
        rows.append((STEP, i))
        if u in sources:
            rows.append((READ, i))
    return rows


def point_rows(names: Sequence[str], points: Sequence[str]) -> list[tuple[int, int]]:
    """A ``POINT`` of each feedthrough unit with inputs, in unit order."""
    return [(POINT, i) for i, u in enumerate(names) if u in points]


def drop_refreshed_reads(
    rows: list[tuple[int, int]],
    names: Sequence[str],
    sources_of: Mapping[str, Sequence[str]],
    points: Sequence[str],
) -> list[tuple[int, int]]:
    """Leave out a feedthrough unit's READ when its POINT re-reads the outputs before any
    SET uses them."""
    out = []
    for i, (code, u) in enumerate(rows):
        if code == READ and names[u] in points:
            used = False
            for c2, v in rows[i + 1 :]:
                if c2 == POINT and v == u:
                    break
                if c2 in (SET, POINT) and names[u] in sources_of.get(names[v], ()):
                    used = True
                    break
            if not used:
                continue
        out.append((code, u))
    return out


__all__ = [
    "ORDER_WORDS",
    "Option",
    "Scheme",
    "drop_refreshed_reads",
    "parallel_rows",
    "point_rows",
    "sequential_rows",
]
