"""The kite unit's spec (:mod:`kite_unit`): a pumping kite, its tether and controller.

Ports of :mod:`kite_unit.ports`: inputs the tether exit point and its velocity, outputs
the kite's state and the tether force on the platform (the flow side of the power bond:
force out, exit-point velocity in). Sections ``kite``, ``controller``, ``planner``; direct
feedthrough of the tether force.
"""

from __future__ import annotations

from typing import Any

from kite_unit import ports as kite_ports
from orchestrator.errors import Problem
from orchestrator.units.spec import (
    FmuRecipe,
    PowerBondPorts,
    UnitContext,
    UnitSpec,
    ports_of,
)

#: Exit point of the tether when a system has no platform section [m].
DEFAULT_EXIT_POINT_M = (0.0, 0.0, 7.8475)


def _multiple(value: float, step: float) -> bool:
    ratio = value / step
    return round(ratio) >= 1 and abs(ratio - round(ratio)) <= 1e-9 * max(1.0, ratio)


def _slave(ctx: UnitContext) -> Any:
    from orchestrator.units.builtin import KiteSlave

    s = ctx.sections
    platform = getattr(ctx.scenario, "platform", None)
    exit_point = DEFAULT_EXIT_POINT_M if platform is None else platform.exit_point_m
    return KiteSlave(ctx.name, s["kite"], s["controller"], s["planner"], exit_point)


def _check(ctx: UnitContext, where: str) -> list[Problem]:
    """The controller samples on the kite's internal steps."""
    dt = ctx.sections["kite"].internal_step_s
    sample = ctx.sections["controller"].sample_time_s
    if _multiple(sample, dt):
        return []
    return [
        Problem(
            where,
            f"controller.sample_time_s = {sample} s "
            f"must be an integer multiple of kite.internal_step_s = {dt} s",
        )
    ]


def _setup(kite: Any, controller: Any, planner: Any) -> Any:
    from kite_unit.unit import KiteUnit

    return KiteUnit(kite, controller, planner)


SPEC = UnitSpec(
    name="kite",
    description="pumping kite: point mass, elastic tether, controller (kite_unit)",
    sections=dict(kite_ports.PARAMETER_GROUPS),
    inputs=ports_of(kite_ports.INPUTS, "input"),
    outputs=ports_of(kite_ports.OUTPUTS, "output"),
    slave=_slave,
    feedthrough=True,
    internal_step="kite.internal_step_s",
    # the kite's RK4 step: about 140,000 per second measured in compiled batches
    steps_per_s=20_000.0,
    check=_check,
    setup=_setup,
    native=("kite_unit.native:NativeKite",),
    fmu=FmuRecipe("AWEKite", native_builder="orchestrator.interop.native_build:build_native_fmu"),
    power_bond=PowerBondPorts(
        force=tuple(kite_ports.TETHER_FORCE_PORTS),  # type: ignore[arg-type]
        position=tuple(kite_ports.EXIT_POINT_PORTS[kite_ports.EXIT_POSITION]),  # type: ignore[arg-type]
        velocity=tuple(kite_ports.EXIT_POINT_PORTS[kite_ports.EXIT_VELOCITY]),  # type: ignore[arg-type]
    ),
    columns={p.column: p.name for p in kite_ports.OUTPUTS if p.column is not None},
    figures=("kite_path.png", "tether_force.png", "tether_force_spectrum.png"),
    metrics="orchestrator.analysis.metrics:tether_force_metrics",
    order=10,
)

__all__ = ["SPEC"]
