"""The MoorDyn mooring unit's spec (:mod:`platform_unit.moordyn_mooring`, the ``mooring``
extra): the lines of the platform's database as a unit of their own.

Inputs the platform's pose and velocity, outputs the lines' force and moment on the
platform and one fairlead tension per line (``mooring.tension.<i>``, as many as the design
has lines: not among the fixed ports below). Section ``mooring``; the design is the
database of the system's ``platform`` section. No feedthrough; its internal step is
MoorDyn's own (checked against the design when the unit is built).
"""

from __future__ import annotations

from typing import Any

from orchestrator.units.spec import FmuRecipe, UnitBuildError, UnitContext, UnitSpec, ports_of
from platform_unit import moordyn_mooring as lines


def _slave(ctx: UnitContext) -> Any:
    from orchestrator.units.mooring import mooring_slave

    platform = getattr(ctx.scenario, "platform", None)
    database = None if platform is None else platform.database
    try:
        return mooring_slave(ctx.name, database, ctx.sections["mooring"])
    except ValueError as exc:  # the discretisation against the design
        raise UnitBuildError(str(exc)) from None


SPEC = UnitSpec(
    name="mooring",
    description="the MoorDyn lines of the platform's database (the mooring extra); the "
    "system's builtin platforms leave K_m, B_m, M_m out and take mooring_load.<dof>",
    sections={"mooring": lines.MoorDynSettings},
    inputs=ports_of(lines.INPUTS, "input"),
    outputs=ports_of(lines.FORCE_OUTPUTS, "output"),
    slave=_slave,
    feedthrough=False,
    # an internal step of 4 lines of 8 segments: about 90,000 per second measured
    steps_per_s=10_000.0,
    counted_step="mooring.dt_s",
    # the pythonfmu FMU of the lines, built when asked for (awe-cosim build-fmus MooringLines)
    fmu=FmuRecipe("MooringLines"),
    extra="mooring",
    order=40,
)

__all__ = ["SPEC"]
