"""The MoorDyn mooring unit as a slave of the master (orchestrator.units.mooring)."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

pytest.importorskip("moordyn")

from orchestrator.errors import ScenarioError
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

    def get_state(self):
        return self.x, self.v

    def set_state(self, state):
        self.x, self.v = state
        self._out()

    @property
    def can_rollback(self):
        return True


@pytest.fixture(scope="module")
def design():
    return MooringDesign.from_database(load_database())


def _cosim(design, duration_s, h=0.05, scheme="gauss_seidel"):
    names = [p.name for p in MOTION_OUTPUTS]
    connections = [Connection("hull", n, "lines", n, mode="start") for n in names]
    connections.append(Connection("lines", "mooring.force.x", "hull", "mooring.force.x"))
    rec = Recorder({"hull": ["platform.surge"], "lines": ["mooring.tension.1"]}, every=1)
    ex = Execution(
        {"hull": SurgeMass("hull"), "lines": MoorDynSlave("lines", design)},
        connections,
        CouplingSettings(
            scheme=scheme, order=1, sequence=("lines", "hull"), max_iterations=20, tolerance=1e-6
        ),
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


def test_iterative_scheme_rolls_the_lines_back(design):
    """The iterative scheme repeats each step from MoorDyn's serialised state: the
    converged coupling has the direct one's period."""
    data = _cosim(design, 100.0, scheme="iterative")
    t, x = data[:, 0], data[:, 1]
    t_ref, x_ref, _ = surge_free_decay(design, MASS_KG, X0_M, 100.0)
    period = np.diff(upward_crossings(t, x))
    ref = np.diff(upward_crossings(t_ref, x_ref))
    assert len(period) == len(ref) >= 1
    assert period.mean() == pytest.approx(ref.mean(), rel=0.005)


def test_unknown_parameter_is_named(design):
    slave = MoorDynSlave("lines", design)
    try:
        with pytest.raises(SlaveError, match=r"unknown parameters \['platform.surf'\]"):
            slave.setup(0.0, {"platform.surf": 1.0})
    finally:
        slave.terminate()


class SteadyPull(PythonSlave):
    """A constant horizontal tether force [N] (the kite's place)."""

    _variables = {
        f"tether_force.{a}": VariableInfo(f"tether_force.{a}", "output", "Real", "N") for a in "xyz"
    }
    _index = {name: i for i, name in enumerate(_variables)}
    force_n = 10e3

    def setup(self, start_time, parameters):
        self.values[:] = (self.force_n, 0.0, 0.0)

    def initialize(self):
        pass

    def do_step(self, t, h):
        pass


def _platform_run(design, external, duration_s=60.0, h=0.05):
    from orchestrator.units.builtin import PlatformSlave
    from platform_unit.cummins import CumminsModel
    from platform_unit.parameters import PlatformParameters, WaveParameters
    from platform_unit.ports import MOORING_LOAD_INPUTS

    # the linear reference: K_m alone (no identified line inertia or damping)
    params = PlatformParameters(
        viscous_drag=False, mooring_damping=(0.0,) * 6, mooring_mass=(0.0,) * 6
    )
    model = CumminsModel(
        params,
        WaveParameters(enabled=False),
        db=load_database(),
        external_mooring=external,
    )
    slaves = {"pull": SteadyPull("pull"), "platform": PlatformSlave("platform", model)}
    conns = [Connection("pull", p, "platform", p) for p in SteadyPull._variables]
    if external:
        slaves["lines"] = MoorDynSlave("lines", design)
        conns += [
            Connection("platform", p.name, "lines", p.name, mode="start") for p in MOTION_OUTPUTS
        ]
        sources = [f"mooring.force.{a}" for a in "xyz"] + [f"mooring.moment.{a}" for a in "xyz"]
        conns += [
            Connection("lines", s, "platform", p.name)
            for s, p in zip(sources, MOORING_LOAD_INPUTS, strict=True)
        ]
    rec = Recorder({"platform": ["platform.surge", "platform.pitch"]}, every=1)
    ex = Execution(
        slaves,
        conns,
        CouplingSettings(scheme="jacobi", order=1),
        h,
        observers=[rec],
    )
    try:
        ex.run(round(duration_s / h))
    finally:
        if external:
            slaves["lines"].terminate()
    return rec.data()


def test_platform_on_moordyn_lines_follows_the_linear_mooring_at_small_offset(design):
    """A 10 kN pull (0.37 m of linear offset, where the catenary is nearly linear): the
    platform without K_m on the MoorDyn lines moves as the platform with K_m (and no
    identified line inertia or damping); MoorDyn adds the lines' inertia and drag."""
    linear = _platform_run(design, external=False)
    coupled = _platform_run(design, external=True)
    surge_lin, surge = linear[:, 1], coupled[:, 1]
    peak = np.max(np.abs(surge_lin))
    assert peak > 0.5  # the step load overshoots the static offset (about twice)
    assert np.max(np.abs(surge - surge_lin)) < 0.05 * peak
    # pitch: its mean (the pull's moment against K_h + K_m); its lightly damped
    # oscillation drifts in phase between the two
    assert coupled[:, 2].mean() == pytest.approx(linear[:, 2].mean(), rel=0.05)


EXAMPLE = (
    Path(__file__).resolve().parents[1] / "scenarios" / "examples" / "system_moordyn_wave_a.yaml"
)


def _example(duration_s: float) -> dict:
    data = yaml.safe_load(EXAMPLE.read_text(encoding="utf-8"))
    data["simulation"]["duration_s"] = duration_s
    return data


def test_example_system_runs_kite_platform_and_lines():
    from orchestrator.runs.system import simulate_system
    from orchestrator.scenario.model import scenario_from_data

    res = simulate_system(scenario_from_data(_example(10.0)))
    cols = {c: res["data"][:, i] for i, c in enumerate(res["columns"])}
    surge, force = cols["platform.platform.surge"], cols["lines.mooring.force.x"]
    assert surge[-1] > 0.05  # the kite pulls the platform downwind
    # the lines hold it back: their force opposes the offset
    assert force[-1] < 0
    assert np.all(cols["lines.mooring.tension.1"] > 0)


def test_a_missing_mooring_extra_is_one_problem_at_its_unit(monkeypatch):
    from orchestrator.runs.system import build
    from orchestrator.scenario.model import scenario_from_data

    monkeypatch.setitem(sys.modules, "moordyn", None)
    with pytest.raises(ScenarioError) as exc:
        build(scenario_from_data(_example(1.0)))
    text = str(exc.value)
    assert "units[2].builtin" in text and "pip install -e '.[mooring]'" in text


def test_pumping_example_is_the_linear_one_with_the_lines_added():
    from orchestrator.scenario.model import load_scenario

    root = Path(__file__).resolve().parents[1] / "scenarios"
    moordyn = load_scenario(root / "examples" / "pumping_moordyn_wave_a.yaml")
    linear = load_scenario(root / "pumping_wave_a.yaml")
    assert [u.builtin for u in moordyn.units] == [u.builtin for u in linear.units] + ["mooring"]
    added = {(c.source, c.target) for c in moordyn.connections} - {
        (c.source, c.target) for c in linear.connections
    }
    assert len(added) == 18  # 12 pose and velocity to the lines, 6 load components back
    for section in ("kite", "planner", "winch", "platform", "waves"):
        assert getattr(moordyn, section) == getattr(linear, section), section


def test_mooring_settings_come_from_the_scenario_and_are_checked():
    from orchestrator.runs.system import build
    from orchestrator.scenario.model import scenario_from_data

    data = _example(1.0)
    data["mooring"] = {"segments": 16}
    data["units"][2]["parameters"] = {"mooring.dt_s": 0.005}
    with pytest.raises(ScenarioError) as exc:
        build(scenario_from_data(data))
    assert "units[2] (mooring)" in str(exc.value)
    assert "(segments = 16)" in str(exc.value)
    data["units"][2]["parameters"] = {"mooring.dt_s": 0.002}
    system = build(scenario_from_data(data))
    try:
        lines = system.slaves["lines"]
        assert (lines.settings.segments, lines.settings.dt_s) == (16, 0.002)
    finally:
        for slave in system.slaves.values():
            slave.terminate()
