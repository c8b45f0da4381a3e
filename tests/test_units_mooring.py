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
from orchestrator.units.mooring import MoorDynSlave, NativeMoorDynSlave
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


@pytest.mark.parametrize("cls", [MoorDynSlave, NativeMoorDynSlave])
def test_unknown_parameter_is_named(design, cls):
    slave = cls("lines", design)
    try:
        with pytest.raises(SlaveError, match=r"unknown parameters \['platform.surf'\]"):
            slave.setup(0.0, {"platform.surf": 1.0})
    finally:
        slave.terminate()


def _drive(slave, n_steps, h=0.05, rollback_at=None):
    """Outputs (n_steps + 1, n_out) of the lines under a prescribed surge, pitch and heave
    motion from an initial surge of 0.3 m; with ``rollback_at`` the step from that index is
    done, undone from the saved state and done again."""
    slave.setup(0.0, {"platform.surge": 0.3})
    slave.initialize()
    inputs = [n for n, v in slave.variables.items() if v.causality == "input"]
    outputs = [n for n, v in slave.variables.items() if v.causality == "output"]
    h_in, h_out = slave.prepare_inputs(inputs), slave.prepare_outputs(outputs)
    if hasattr(slave, "prepare_step"):
        slave.prepare_step(h)
    rows = np.zeros((n_steps + 1, len(outputs)))
    slave.get_outputs(h_out, rows[0])
    for k in range(n_steps):
        t = k * h
        x = np.zeros(12)
        x[0], x[6] = 0.3 * np.cos(0.3 * t), -0.09 * np.sin(0.3 * t)  # surge and its rate
        x[2], x[8] = 0.05 * np.sin(t), 0.05 * np.cos(t)  # heave
        x[4], x[10] = 0.01 * np.sin(0.7 * t), 0.007 * np.cos(0.7 * t)  # pitch
        slave.set_inputs(h_in, x)
        if k == rollback_at:
            state = slave.get_state()
            slave.set_inputs(h_in, 2.0 * x)  # a different step, then undone
            slave.do_step(t, h)
            slave.set_state(state)
            slave.set_inputs(h_in, x)
        slave.do_step(t, h)
        slave.get_outputs(h_out, rows[k + 1])
    return outputs, rows


def test_native_lines_give_the_python_slaves_outputs(design, capfd):
    """The compiled entry points call the same MoorDyn functions as the package's Python
    calls: the same outputs, also across a rollback, and nothing printed to stdout."""
    ref_slave, native_slave = MoorDynSlave("lines", design), NativeMoorDynSlave("lines", design)
    try:
        names, ref = _drive(ref_slave, 120)
        capfd.readouterr()
        names_native, native = _drive(native_slave, 120, rollback_at=60)
        printed = capfd.readouterr().out
    finally:
        ref_slave.terminate()
        native_slave.terminate()
    assert names_native == names
    assert np.all(np.isfinite(native))
    # the surge moves the lines by tens of kN, the tensions sit near 60 kN
    assert np.ptp(native[:, names.index("mooring.force.x")]) > 1e3
    np.testing.assert_allclose(native, ref, rtol=1e-12, atol=1e-9)
    assert "t = " not in printed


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


def test_example_system_with_the_lines_runs_compiled_as_on_the_python_backend(monkeypatch):
    """Kite, platform and MoorDyn: every unit has compiled entry points, so the system
    runs on the compiled backend, with the records of the Python backend (the lines as
    a Python slave)."""
    import orchestrator.units.mooring as mooring_units
    from orchestrator.runs.system import simulate_system
    from orchestrator.scenario.model import scenario_from_data

    compiled = simulate_system(scenario_from_data(_example(5.0)))
    python_slave = mooring_units.mooring_slave
    monkeypatch.setattr(
        mooring_units,
        "mooring_slave",
        lambda *a, **k: python_slave(*a, **{**k, "native": False}),
    )
    python = simulate_system(scenario_from_data(_example(5.0)))
    assert (compiled["backend"], python["backend"]) == ("compiled", "python")
    assert compiled["columns"] == python["columns"]
    np.testing.assert_allclose(compiled["data"], python["data"], rtol=1e-9, atol=1e-6)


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


@pytest.fixture(scope="module")
def lines_fmu(tmp_path_factory):
    from orchestrator.interop.fmu_build import ensure_fmus

    out = tmp_path_factory.mktemp("mooring_fmu")
    return ensure_fmus(out, names=["MooringLines"], prepare=False)["MooringLines"]


@pytest.mark.fmu
def test_lines_fmu_gives_the_in_process_units_outputs(design, lines_fmu):
    """The MooringLines FMU steps the same MoorDyn lines as the native unit: the same
    outputs under the same motion, also across a rollback through the FMU state."""
    from orchestrator.master.slaves import FMUSlave

    fmu, native = FMUSlave(lines_fmu, "lines"), NativeMoorDynSlave("lines", design)
    try:
        names, from_fmu = _drive(fmu, 80, rollback_at=40)
        names_native, in_process = _drive(native, 80)
    finally:
        fmu.terminate()
        native.terminate()
    assert names == names_native
    assert np.ptp(in_process[:, names.index("mooring.force.x")]) > 1e3
    np.testing.assert_allclose(from_fmu, in_process, rtol=1e-12, atol=1e-9)


@pytest.mark.fmu
def test_system_with_the_lines_fmu_runs_as_with_the_builtin_lines(lines_fmu):
    """The example system with ``lines: {fmu: MooringLines.fmu}``: the builtin platform
    takes the lines' load (its mooring_load inputs are connected) and the records are
    those of the builtin lines."""
    from orchestrator.runs.system import build, simulate_system
    from orchestrator.scenario.model import scenario_from_data

    builtin = simulate_system(scenario_from_data(_example(3.0)))
    data = _example(3.0)
    data["units"][2] = {"name": "lines", "fmu": str(lines_fmu)}
    scenario = scenario_from_data(data)
    system = build(scenario)
    try:
        assert system.slaves["platform"].model.external_mooring
    finally:
        system.terminate()
    with_fmu = simulate_system(scenario)
    assert with_fmu["columns"] == builtin["columns"]
    np.testing.assert_allclose(with_fmu["data"], builtin["data"], rtol=1e-9, atol=1e-6)


@pytest.fixture(scope="module")
def platform_fmu(tmp_path_factory):
    from orchestrator.interop.fmu_build import ensure_fmus

    out = tmp_path_factory.mktemp("platform_fmu")
    return ensure_fmus(out, names=["SparPlatform"])["SparPlatform"]


@pytest.mark.fmu
def test_platform_fmu_refuses_the_moordyn_mooring(platform_fmu):
    """The platform FMU has the linear mooring only: ``platform.mooring: moordyn`` fails
    the FMU at initialisation (its first step is refused with the reason), it does not
    run on the linear mooring."""
    from orchestrator.master.slaves import FMUSlave

    slave = FMUSlave(platform_fmu, "platform")
    try:
        slave.setup(0.0, {"platform.mooring": "moordyn", "simulation.duration_s": 10.0})
        slave.initialize()
        slave.prepare_step(0.05)
        with pytest.raises(SlaveError, match="this FMU has the linear mooring"):
            slave.do_step(0.0, 0.05)
    finally:
        slave.terminate()


@pytest.mark.fmu
def test_lines_fmu_in_an_ssp_package_runs_as_the_yaml_system(lines_fmu, platform_fmu, tmp_path):
    """The platform FMU (its linear mooring) drives the MooringLines FMU, which gives the
    fairlead tensions of that motion: the SSP package of the two FMUs and their
    connections (modes kept) runs as the same system written as a scenario."""
    from orchestrator.interop.ssp import SspComponent, load_ssp, write_ssp
    from orchestrator.master.connections import Connection
    from orchestrator.runs.system import simulate_system
    from orchestrator.scenario.model import scenario_from_data

    names = [p.name for p in MOTION_OUTPUTS]
    conns = [Connection("platform", n, "lines", n, mode="start") for n in names]
    record = ["lines.mooring.force.x", "lines.mooring.tension.1", "lines.mooring.tension.3"]
    pkg = write_ssp(
        tmp_path / "lines.ssp",
        "lines",
        [SspComponent("platform", platform_fmu), SspComponent("lines", lines_fmu)],
        conns,
        stop_s=4.0,
        step_s=0.05,
        scheme="gauss_seidel",
        coupling={"sequence": ["platform", "lines"], "extrapolation_order": 0},
    )
    from_ssp = simulate_system(load_ssp(pkg, [f"output.record={record}"]))
    data = {
        "name": "lines",
        "kind": "system",
        "simulation": {"duration_s": 4.0},
        "units": [
            {"name": "platform", "fmu": str(platform_fmu)},
            {"name": "lines", "fmu": str(lines_fmu)},
        ],
        "connections": [
            {"from": f"platform.{n}", "to": f"lines.{n}", "mode": "start"} for n in names
        ],
        "coupling": {"scheme": "gauss_seidel", "step_s": 0.05, "extrapolation_order": 0},
        "output": {"record": record},
    }
    from_yaml = simulate_system(scenario_from_data(data))
    assert from_ssp["columns"] == from_yaml["columns"]
    assert np.array_equal(from_ssp["data"], from_yaml["data"])
    tension = from_yaml["data"][:, from_yaml["columns"].index("lines.mooring.tension.1")]
    assert np.all(tension > 0) and np.ptp(tension) > 0  # the wave motion moves the line


def test_a_system_with_the_lines_passes_the_checks_before_the_run():
    """The run's checks size the lines' internal steps by their ``dt_s`` (a MoorDyn unit
    has no ``internal_step_s``): the example system has no problem, and a run far too
    long for the lines' steps is refused before it starts."""
    from orchestrator.runs.system import check_system_run
    from orchestrator.scenario.model import scenario_from_data

    assert check_system_run(scenario_from_data(_example(10.0))) == []
    data = _example(1e9)
    data["output"]["interval_s"] = 1e6
    problems = check_system_run(scenario_from_data(data))
    assert any(p.path == "simulation.duration_s" for p in problems)
