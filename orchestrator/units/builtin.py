"""The builtin units as slaves, in the master's process, with the same ports as the FMUs.

Each is a :class:`~orchestrator.master.native.NativeSlave` over the unit's own compiled
entry points (:mod:`kite_unit.native`, :mod:`platform_unit.native`), so the compiled
backend of the master drives them as it drives FMUs. The ``monolithic`` scheme (both
units exchanged at every internal step) and the ``inprocess`` backend use them. Port and
output names are those of the FMUs (docs/model.md, coupling interface;
``docs/fmus.md``), so recorders and analysis do not care which backend produced a run.
"""

from __future__ import annotations

from kite_unit import ports as kite_ports
from kite_unit.native import NativeKite
from kite_unit.parameters import (
    ControllerParameters,
    KiteParameters,
    PlannerParameters,
    WinchParameters,
)
from kite_unit.unit import KiteUnit
from kite_unit.winch import WinchUnit
from kite_unit.winch_native import NativeWinch
from orchestrator.master.native import NativeSlave
from platform_unit import ports as platform_ports
from platform_unit.cummins import CumminsModel
from platform_unit.native import NativePlatform

# The ports are defined by the units (kite_unit.ports, platform_unit.ports); these names
# are re-exported for the runners and the master.
EXIT_POINT_PORTS = kite_ports.EXIT_POINT_PORTS
TETHER_FORCE_PORTS = kite_ports.TETHER_FORCE_PORTS

KITE_OUTPUTS: tuple[tuple[str, str | None], ...] = tuple(
    (p.name, p.unit) for p in kite_ports.OUTPUTS
)

DOF = platform_ports.DOF
PLATFORM_OUTPUTS: tuple[tuple[str, str], ...] = tuple(
    (p.name, p.unit) for p in platform_ports.OUTPUTS
)


class KiteSlave(NativeSlave):
    """The kite unit as a slave: its compiled entry points (:mod:`kite_unit.native`), direct
    feedthrough of the tether force."""

    def __init__(
        self,
        name: str,
        kite: KiteParameters,
        controller: ControllerParameters,
        planner: PlannerParameters,
        exit_point_m=(0.0, 0.0, 7.8475),
    ):
        self.unit = KiteUnit(kite, controller, planner)
        super().__init__(name, NativeKite(self.unit, exit_point_m))


class PlatformSlave(NativeSlave):
    """The platform unit (Cummins model) as a slave: its compiled entry points
    (:mod:`platform_unit.native`), no feedthrough. A model built with
    ``external_mooring`` has the inputs ``mooring_load.<dof>`` as well (the lines as a
    unit of their own, :class:`orchestrator.units.mooring.MoorDynSlave`)."""

    def __init__(self, name: str, model: CumminsModel):
        self.model = model
        super().__init__(name, NativePlatform(model))


class WinchSlave(NativeSlave):
    """The winch (ground station) and its pumping-cycle controller as a slave: its compiled
    entry points (:mod:`kite_unit.winch_native`), no feedthrough."""

    def __init__(self, name: str, winch: WinchParameters):
        self.unit = WinchUnit(winch)
        super().__init__(name, NativeWinch(self.unit))


def default_connections(kite: str = "kite", platform: str = "platform"):
    """The builtin port map: exit point platform -> kite, tether force kite -> platform.

    The kite integrates its exit point over a step with the exit-point velocity it is
    given, so the position is fed at the step start (``mode: start``) and the velocity
    as the step mean of its approximation; the platform holds the force (step mean).
    """
    from orchestrator.master.connections import Connection

    conns = [Connection(platform, p, kite, p, mode="start") for p in EXIT_POINT_PORTS[:3]]
    conns += [Connection(platform, p, kite, p, mode="mean") for p in EXIT_POINT_PORTS[3:]]
    conns += [Connection(kite, p, platform, p, mode="mean") for p in TETHER_FORCE_PORTS]
    return conns


__all__ = [
    "DOF",
    "EXIT_POINT_PORTS",
    "KITE_OUTPUTS",
    "PLATFORM_OUTPUTS",
    "TETHER_FORCE_PORTS",
    "KiteSlave",
    "PlatformSlave",
    "WinchSlave",
    "default_connections",
]
