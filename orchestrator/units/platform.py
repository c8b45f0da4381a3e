"""The platform unit's spec (:mod:`platform_unit`): the moored spar buoy (Cummins model).

Ports of :mod:`platform_unit.ports`: input the tether force at the exit point, outputs the
exit point, the motions, the linear mooring's force and the wave elevation. Sections
``platform``, ``waves``; no feedthrough. In a system with the MoorDyn lines as a unit of
their own (:mod:`orchestrator.units.mooring_spec`) the platform leaves its linear mooring
out and takes the lines' load (``mooring_load.<dof>``).
"""

from __future__ import annotations

from typing import Any

from orchestrator.units.spec import FmuRecipe, UnitContext, UnitSpec, Validity, ports_of
from platform_unit import ports as platform_ports

#: The outputs the run validity reads (:func:`orchestrator.runs.platform.run_validity`),
#: by the column name it takes them under: heave, roll, pitch and the exit point height.
VALIDITY_PORTS = {
    "heave_m": platform_ports.MOTION_OUTPUTS[2].name,
    "roll_rad": platform_ports.MOTION_OUTPUTS[3].name,
    "pitch_rad": platform_ports.MOTION_OUTPUTS[4].name,
    "exit_point_z_m": platform_ports.EXIT_OUTPUTS[2].name,
}


def _slave(ctx: UnitContext) -> Any:
    from orchestrator.units import mooring_spec
    from orchestrator.units.builtin import PlatformSlave
    from platform_unit.cummins import CumminsModel

    # the lines as a unit of their own (builtin, or an FMU connected to the platform's
    # mooring load inputs) replace the linear mooring
    loads = {p.name for p in platform_ports.MOORING_LOAD_INPUTS}
    external = mooring_spec.SPEC.name in ctx.kinds or any(
        c.target[0] == ctx.name and c.target[1] in loads
        for c in getattr(ctx.scenario, "connections", ())
    )
    model = CumminsModel(ctx.sections["platform"], ctx.sections["waves"], external_mooring=external)
    return PlatformSlave(ctx.name, model)


SPEC = UnitSpec(
    name="platform",
    description="moored spar buoy: Cummins equation, viscous drag, JONSWAP waves (platform_unit)",
    sections=dict(platform_ports.PARAMETER_GROUPS),
    inputs=ports_of(platform_ports.INPUTS, "input"),
    outputs=ports_of(platform_ports.OUTPUTS, "output"),
    slave=_slave,
    feedthrough=False,
    internal_step="platform.internal_step_s",
    # about 4,000 per second in the platform runner's Python loop, far more compiled
    steps_per_s=1_000.0,
    starts_at_zero=True,
    problems="orchestrator.runs.platform:unit_problems",
    validity=Validity(
        ports=VALIDITY_PORTS,
        required=("heave_m", "roll_rad", "pitch_rad"),
        check="orchestrator.runs.platform:run_validity",
        records={"platform": "platform", "waves": "waves"},
    ),
    wave_record={"platform": "platform", "waves": "waves"},
    native=("platform_unit.native:NativePlatform",),
    fmu=FmuRecipe(
        "SparPlatform",
        native_builder="orchestrator.interop.native_build:build_native_fmu",
        duration_parameter=platform_ports.DURATION_PARAMETER.name,
    ),
    columns={c: p.name for c, p in platform_ports.COLUMNS.items()},
    figures=("platform_motions.png", "platform_spectra.png"),
    metrics="orchestrator.analysis.metrics:mooring_force_metrics",
    order=20,
)

__all__ = ["SPEC", "VALIDITY_PORTS"]
