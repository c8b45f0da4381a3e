"""The MoorDyn mooring unit as a slave of the master (orchestrator.units.mooring)."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("moordyn")

from orchestrator.master.connections import Connection, CouplingSettings
from orchestrator.master.execution import Execution, Recorder
from orchestrator.master.slaves import PythonSlave, SlaveError, VariableInfo
from orchestrator.units.mooring import MoorDynSlave
from platform_unit.database import load_database
from platform_unit.moordyn_mooring import MooringDesign, surge_free_decay, upward_crossings
from platform_unit.ports import MOTION_OUTPUTS

MASS_KG = 1236813.0  # hull plus surge added mass near the surge period (database)
X0_M = 0.5


class SurgeMass(PythonSlave):
    """A rigid mass in surge driven by ``mooring.force.x``: velocity Verlet with the force
    at the step's start (the mooring's output at t) held over the step."""

    _variables = {
        "mooring.force.x": VariableInfo("mooring.force.x", "input", "Real", "N"),
        **{p.name: VariableInfo(p.name, "output", "Real", p.unit) for p in MOTION_OUTPUTS},
    }
    _index = {name: i for i, name in enumerate(_variables)}

    def setup(self, start_time, parameters):
        self.x, self.v = X0_M, 0.0

    def initialize(self):
        self._out()

    def _out(self):
        self.values[1] = self.x
        self.values[7] = self.v

    def do_step(self, t, h):
        a = self.values[0] / MASS_KG
        self.x += h * self.v + 0.5 * h * h * a
        self.v += h * a
        self._out()


@pytest.fixture(scope="module")
def design():
    return MooringDesign.from_database(load_database())


def _cosim(design, duration_s, h=0.05):
    names = [p.name for p in MOTION_OUTPUTS]
    connections = [Connection("hull", n, "lines", n, mode="start") for n in names]
    connections.append(Connection("lines", "mooring.force.x", "hull", "mooring.force.x"))
    rec = Recorder({"hull": ["platform.surge"], "lines": ["mooring.tension.1"]}, every=1)
    ex = Execution(
        {"hull": SurgeMass("hull"), "lines": MoorDynSlave("lines", design)},
        connections,
        CouplingSettings(scheme="gauss_seidel", order=1, sequence=("lines", "hull")),
        h,
        parameters={"lines": {"platform.surge": X0_M}},
        observers=[rec],
    )
    try:
        ex.run(round(duration_s / h))
    finally:
        ex.slaves["lines"].terminate()
    return rec.data()


def test_master_runs_the_lines_as_a_slave_with_the_direct_period(design):
    data = _cosim(design, 135.0)
    t, x = data[:, 0], data[:, 1]
    periods = np.diff(upward_crossings(t, x))
    t_ref, x_ref, _ = surge_free_decay(design, MASS_KG, X0_M, 135.0)
    ref = np.diff(upward_crossings(t_ref, x_ref))
    assert len(periods) >= 2
    # the master's coupling (force held from the step start) against the direct one
    assert periods.mean() == pytest.approx(ref.mean(), rel=0.005)
    assert np.max(np.abs(x)) <= X0_M * 1.001  # the lines take energy, never give it
    assert np.all(data[:, 2] > 0)  # fairlead tension recorded, the chain in tension


def test_unknown_parameter_is_named(design):
    slave = MoorDynSlave("lines", design)
    try:
        with pytest.raises(SlaveError, match=r"unknown parameters \['platform.surf'\]"):
            slave.setup(0.0, {"platform.surf": 1.0})
    finally:
        slave.terminate()
