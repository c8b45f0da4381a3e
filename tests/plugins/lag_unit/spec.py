"""The lag unit's adapter: its slave and its spec (the one file a plug-in adds besides
its physics package, registered by an entry point)."""

from __future__ import annotations

from typing import Any

import numpy as np

from lag_unit.physics import Lag, LagParameters
from orchestrator.master.slaves import PythonSlave, VariableInfo
from orchestrator.units.spec import Port, UnitContext, UnitSpec

INPUTS = (Port("lag.u", None, "input", "the lag's input"),)
OUTPUTS = (Port("lag.y", None, "output", "the lag's output"),)


class LagSlave(PythonSlave):
    """The lag as an in-process slave (no feedthrough)."""

    def __init__(self, name: str, p: LagParameters):
        ports = (*INPUTS, *OUTPUTS)
        self._variables = {q.name: VariableInfo(q.name, q.causality, "Real", q.unit) for q in ports}
        self._index = {q.name: i for i, q in enumerate(ports)}
        self.lag = Lag(p)
        super().__init__(name)

    def setup(self, start_time: float, parameters: Any) -> None:
        pass

    def initialize(self) -> None:
        self.values[1] = self.lag.y

    def do_step(self, t: float, h: float) -> None:
        self.values[1] = self.lag.step(float(self.values[0]), h)

    def get_state(self) -> Any:
        return self.lag.y, self.values.copy()

    def set_state(self, state: Any) -> None:
        self.lag.y, values = state
        self.values[:] = np.asarray(values)

    @property
    def can_rollback(self) -> bool:
        return True

    def terminate(self) -> None:
        pass


def _slave(ctx: UnitContext) -> LagSlave:
    return LagSlave(ctx.name, ctx.sections["lag"])


SPEC = UnitSpec(
    name="lag",
    description="a first-order lag (a test plug-in)",
    sections={"lag": LagParameters},
    inputs=INPUTS,
    outputs=OUTPUTS,
    slave=_slave,
    internal_step="lag.internal_step_s",
    steps_per_s=1e6,
)

#: Broken plug-ins for the error tests.
NOT_A_SPEC = {"name": "lag"}
CLASHING = UnitSpec(
    name="clash",
    description="a section named like a field of every system scenario",
    sections={"units": LagParameters},
    inputs=INPUTS,
    outputs=OUTPUTS,
    slave=_slave,
)
