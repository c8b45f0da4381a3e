"""The MoorDyn mooring unit (:mod:`platform_unit.moordyn_mooring`) as an in-process slave.

Inputs are the platform's pose and velocity (``platform.<dof>``, ``platform.<dof>_rate``:
the names of the platform's outputs, so a connection is name to name), outputs the lines'
force and moment on the platform about the c.o.g. from the still-water equilibrium
(``mooring.force.*``, ``mooring.moment.*``) and the fairlead tensions
(``mooring.tension.<i>``). No direct feedthrough: a step's outputs (at t + H) follow from
the inputs at t, which MoorDyn extrapolates linearly over the step.

Two slaves of the same ports: :class:`NativeMoorDynSlave` (the one a system uses), a
:class:`~orchestrator.master.native.NativeSlave` over compiled entry points that call
MoorDyn's C functions (:mod:`platform_unit.moordyn_native`), so the compiled backend of the
master steps it; and :class:`MoorDynSlave`, a
:class:`~orchestrator.master.slaves.PythonSlave` over the ``moordyn`` package's Python
calls (the reference of the native one; a system with it runs on the Python backend).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from orchestrator.master.native import NativeSlave
from orchestrator.master.slaves import PythonSlave, SlaveError, VariableInfo
from platform_unit.moordyn_mooring import (
    FORCE_OUTPUTS,
    MoorDynMooring,
    MoorDynSettings,
    MooringDesign,
)
from platform_unit.moordyn_mooring import INPUTS as LINE_INPUTS
from platform_unit.ports import MOORING_LOAD_INPUTS

if TYPE_CHECKING:
    from orchestrator.master.connections import Connection


class MoorDynSlave(PythonSlave):
    """The MoorDyn lines of a design as a slave.

    Parameters
    ----------
    name : str
        Unit name in the system.
    design : MooringDesign
        The lines (:meth:`MooringDesign.from_database`).
    settings : MoorDynSettings, optional
        Discretisation and solver options.
    """

    def __init__(self, name: str, design: MooringDesign, settings: MoorDynSettings | None = None):
        self.design = design
        self.settings = settings or MoorDynSettings()
        self.unit: MoorDynMooring | None = MoorDynMooring(design, self.settings)
        ports = [(p, "input") for p in self.unit.inputs] + [
            (p, "output") for p in self.unit.outputs
        ]
        self._variables = {
            p.name: VariableInfo(p.name, causality, "Real", p.unit) for p, causality in ports
        }
        self._index = {p.name: i for i, (p, _) in enumerate(ports)}
        self._n_in = len(self.unit.inputs)
        super().__init__(name)

    @property
    def variables(self) -> Mapping[str, VariableInfo]:
        return self._variables

    def setup(self, start_time: float, parameters: Mapping[str, Any]) -> None:
        """Parameters named like an input are its start value (the initial pose and
        velocity of the lines' initial condition; default 0, the still-water state)."""
        if start_time != 0.0:
            raise SlaveError(self.name, "setup", "the mooring unit starts at t = 0")
        unknown = sorted(set(parameters) - set(self._index))
        if unknown:
            raise SlaveError(self.name, "setup", f"unknown parameters {unknown}")
        for name, value in parameters.items():
            self.values[self._index[name]] = float(value)

    def initialize(self) -> None:
        """The lines' initial condition at the pose set so far (at rest)."""
        n = self._n_in
        pose = self.values[0:6].copy()
        try:
            self.unit.start(pose, self.values[6:n].copy())
        except RuntimeError as exc:
            raise SlaveError(self.name, "initialize", str(exc)) from None
        self.values[n:] = self.unit.output_values()

    def do_step(self, t: float, h: float) -> None:
        n = self._n_in
        try:
            self.unit.step(t, h, self.values[0:6], self.values[6:n])
        except RuntimeError as exc:
            raise SlaveError(
                self.name, "fmi2DoStep", str(exc), time_s=t, status="fmi2Error"
            ) from None
        self.values[n:] = self.unit.output_values()

    def get_state(self) -> Any:
        return self.unit.get_state(), self.values.copy()

    def set_state(self, state: Any) -> None:
        self.unit.set_state(state[0])
        self.values[:] = state[1]

    @property
    def can_rollback(self) -> bool:
        return True

    def terminate(self) -> None:
        if self.unit is not None:
            self.unit.close()

    @property
    def force(self) -> np.ndarray:
        """The last force and moment output (6,) [N, N m]."""
        return self.values[self._n_in : self._n_in + 6].copy()


class NativeMoorDynSlave(NativeSlave):
    """The MoorDyn lines of a design as a slave over compiled entry points.

    Parameters
    ----------
    name : str
        Unit name in the system.
    design : MooringDesign
        The lines (:meth:`MooringDesign.from_database`).
    settings : MoorDynSettings, optional
        Discretisation and solver options.
    """

    def __init__(self, name: str, design: MooringDesign, settings: MoorDynSettings | None = None):
        from platform_unit.moordyn_native import NativeMoorDyn

        self.design = design
        self.settings = settings or MoorDynSettings()
        super().__init__(name, NativeMoorDyn(design, self.settings))

    def setup(self, start_time: float, parameters: Mapping[str, Any]) -> None:
        """Parameters named like an input are its start value (the initial pose and
        velocity of the lines' initial condition; default 0, the still-water state)."""
        inputs = {n for n, v in self.variables.items() if v.causality == "input"}
        unknown = sorted(set(parameters) - inputs)
        if unknown:
            raise SlaveError(self.name, "setup", f"unknown parameters {unknown}")
        if start_time != 0.0:
            raise SlaveError(self.name, "setup", "the mooring unit starts at t = 0")
        super().setup(start_time, {})
        for name, value in parameters.items():
            self.native.values[self.native.value_reference(name)] = float(value)

    def terminate(self) -> None:
        self.native.close()

    @property
    def force(self) -> np.ndarray:
        """The last force and moment output (6,) [N, N m]."""
        return self.native.force


def mooring_slave(
    name: str,
    database: str | None = None,
    settings: MoorDynSettings | None = None,
    *,
    native: bool = True,
) -> MoorDynSlave | NativeMoorDynSlave:
    """The MoorDyn lines of a database's design (default: the committed one) as a slave:
    over compiled entry points (``native``, the default) or the package's Python calls.

    Raises
    ------
    ImportError
        The ``mooring`` extra is not installed (one line).
    ValueError
        The settings do not fit the design (an internal step above the stability limit).
    """
    from platform_unit.database import load_database

    design = MooringDesign.from_database(load_database(database))
    cls = NativeMoorDynSlave if native else MoorDynSlave
    return cls(name, design, settings)


def mooring_connections(platform: str = "platform", lines: str = "mooring") -> list[Connection]:
    """The connections of the lines to a platform with ``external_mooring``.

    The platform's pose and velocity go to the lines at the step start (MoorDyn moves the
    fairleads linearly from the state at the step's start); the lines' force and moment
    come back as the platform's ``mooring_load.<dof>`` (the step mean).
    """
    from orchestrator.master.connections import Connection

    conns = [Connection(platform, p.name, lines, p.name, mode="start") for p in LINE_INPUTS]
    conns += [
        Connection(lines, p.name, platform, q.name)
        for p, q in zip(FORCE_OUTPUTS, MOORING_LOAD_INPUTS, strict=True)
    ]
    return conns


__all__ = [
    "MoorDynSlave",
    "NativeMoorDynSlave",
    "mooring_connections",
    "mooring_slave",
]
