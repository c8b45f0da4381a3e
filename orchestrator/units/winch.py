"""The winch unit's spec (:mod:`kite_unit.winch`): the ground station and its
pumping-cycle controller.

Ports of :mod:`kite_unit.ports` (``WINCH_INPUTS``, ``WINCH_OUTPUTS``); section ``winch``;
no feedthrough. With a builtin kite in the same system both start with the same tether
length.
"""

from __future__ import annotations

from typing import Any

from kite_unit import ports as kite_ports
from orchestrator.errors import Problem
from orchestrator.units import kite as kite_spec
from orchestrator.units.spec import FmuRecipe, UnitContext, UnitSpec, ports_of

_SECTION = kite_ports.WINCH_PARAMETER_GROUPS[0][0]


def _slave(ctx: UnitContext) -> Any:
    from orchestrator.units.builtin import WinchSlave

    return WinchSlave(ctx.name, ctx.sections[_SECTION])


def _check(ctx: UnitContext, where: str) -> list[Problem]:
    """A builtin winch and the builtin kite start with the same tether length."""
    if ctx.kinds.count(SPEC.name) != 1 or ctx.kinds.count(kite_spec.SPEC.name) != 1:
        return []
    kite_sections = ctx.sections_of(kite_spec.SPEC.name)
    if kite_sections is None:
        return []
    kite = kite_sections[next(iter(kite_spec.SPEC.sections))]
    winch = ctx.sections[_SECTION]
    if abs(winch.start_length_m() - kite.tether_length_m) <= 1e-9:
        return []
    return [
        Problem(
            _SECTION,
            f"the winch starts at {winch.start_length_m():g} m (initial_length_m, or "
            f"min_length_m when null) but kite.tether_length_m is "
            f"{kite.tether_length_m:g} m; expected them equal",
        )
    ]


def _setup(winch: Any) -> Any:
    from kite_unit.winch import WinchUnit

    return WinchUnit(winch)


SPEC = UnitSpec(
    name="winch",
    description="ground station: drum, generator and pumping-cycle controller (kite_unit.winch)",
    sections=dict(kite_ports.WINCH_PARAMETER_GROUPS),
    inputs=ports_of(kite_ports.WINCH_INPUTS, "input"),
    outputs=ports_of(kite_ports.WINCH_OUTPUTS, "output"),
    slave=_slave,
    feedthrough=False,
    internal_step="winch.internal_step_s",
    steps_per_s=20_000.0,
    check=_check,
    setup=_setup,
    native=("kite_unit.winch_native:NativeWinch",),
    fmu=FmuRecipe("AWEWinch"),
    columns={p.column: p.name for p in kite_ports.WINCH_OUTPUTS if p.column is not None},
    metrics="orchestrator.analysis.cycle:cycle_metrics",
    order=30,
)

__all__ = ["SPEC"]
