"""Units as plug-ins: the registry of ``offshore_awe_cosim.units`` entry points.

* the builtin units are registered through the package's own entry points, and their
  specs agree with their physics packages' ports and the in-process slaves;
* a third-party unit (``tests/plugins/lag_unit``: a physics package and one spec,
  registered by an entry point) runs in a ``kind: system`` scenario through the command
  line, its section and kind in the schema, its output the lag's exact solution;
* a plug-in that cannot be used is one clear error naming the entry point.
"""

from __future__ import annotations

import json
import math
from importlib.metadata import EntryPoint
from pathlib import Path

import numpy as np
import pytest
import yaml

from orchestrator.errors import ScenarioError, UnitPluginError
from orchestrator.units import registry
from orchestrator.units.registry import ENTRY_POINT_GROUP, load_registry, unit_registry
from orchestrator.units.spec import resolve

PLUGINS = Path(__file__).resolve().parent / "plugins"
BUILTIN = ("kite", "platform", "winch", "mooring")


@pytest.fixture
def with_plugins(monkeypatch):
    """Install entry points besides the package's own (``with_plugins(name=value)``)."""
    monkeypatch.syspath_prepend(str(PLUGINS))
    own = list(registry._entry_points())

    def install(**values: str) -> None:
        extra = [EntryPoint(n, v, ENTRY_POINT_GROUP) for n, v in values.items()]
        monkeypatch.setattr(registry, "_entry_points", lambda: [*own, *extra])
        registry.clear_cache()

    yield install
    registry.clear_cache()


# ------------------------------------------------------------------ the builtin units


def test_builtin_units_come_from_the_package_entry_points():
    own = {ep.name: ep.value for ep in registry._entry_points()}
    assert set(BUILTIN) <= set(own)
    reg = unit_registry()
    for name in BUILTIN:
        assert reg[name].name == name
        assert reg.where[name].startswith(f"unit plug-in {name} = ")


def test_builtin_specs_agree_with_their_packages():
    from kite_unit import ports as kp
    from platform_unit import ports as pp

    reg = unit_registry()
    kite, platform, winch = reg["kite"], reg["platform"], reg["winch"]
    assert [p.name for p in kite.inputs] == list(kp.EXIT_POINT_PORTS)
    assert [p.name for p in kite.outputs] == [p.name for p in kp.OUTPUTS]
    assert [p.name for p in platform.inputs] == list(pp.TETHER_FORCE_PORTS)
    assert [p.name for p in platform.outputs] == [p.name for p in pp.OUTPUTS]
    assert [p.name for p in winch.outputs] == [p.name for p in kp.WINCH_OUTPUTS]
    # the power bond: the kite's force out, the exit point in (what the platform outputs)
    bond = kite.power_bond
    assert bond is not None
    assert set(bond.force) == set(pp.TETHER_FORCE_PORTS)
    assert (*bond.position, *bond.velocity) == pp.EXIT_POINT_PORTS
    assert reg.power_bond() is kite
    # the validity reads the platform's heave, roll, pitch and exit-point height
    outputs = {p.name for p in platform.outputs}
    assert set(platform.validity.ports.values()) <= outputs
    assert platform.validity.ports["heave_m"] == "platform.heave"
    assert platform.validity.ports["pitch_rad"] == "platform.pitch"
    assert reg.by_model_name("SparPlatform") is platform
    assert reg.by_model_name("NoSuchModel") is None
    assert kite.feedthrough and not platform.feedthrough and not winch.feedthrough


def test_every_reference_of_the_builtin_specs_resolves():
    """A mistyped "module:attribute" in a spec fails here, not in a run."""
    for spec in unit_registry().values():
        refs = [*spec.native, spec.problems, spec.metrics]
        if spec.validity is not None:
            refs.append(spec.validity.check)
        if spec.fmu is not None:
            refs += [spec.fmu.builder, spec.fmu.parameters, spec.fmu.native_builder]
        for ref in refs:
            if ref is not None:
                assert callable(resolve(ref)), (spec.name, ref)


def test_the_fmu_recipes_name_the_builders_models():
    """Each unit's FMU is one the builders know, with a native build where one exists."""
    from orchestrator.interop.fmu_build import FMU_SPECS
    from orchestrator.interop.native_build import NATIVE_MODELS

    recipes = {n: s.fmu for n, s in unit_registry().items() if s.fmu is not None}
    assert {r.model_name for r in recipes.values()} == set(FMU_SPECS)
    for recipe in recipes.values():
        assert (recipe.native_builder is not None) == (recipe.model_name in NATIVE_MODELS)
    assert recipes["mooring"].model_name == "MooringLines"  # a pythonfmu FMU only


def test_builtin_slaves_have_the_ports_their_specs_declare():
    from orchestrator.scenario.model import scenario_from_data
    from orchestrator.scenario.system import unit_context

    data = {
        "kind": "system",
        "units": [{"name": n, "builtin": n} for n in ("kite", "platform", "winch")],
        "simulation": {"duration_s": 1.0},
        "winch": {"initial_length_m": 900.0},  # the kite's default tether length
    }
    scenario = scenario_from_data(data)
    for unit in scenario.units:
        spec = unit_registry()[unit.builtin]
        slave = spec.slave(unit_context(scenario, unit, scenario.sections(unit)))
        try:
            for port in (*spec.inputs, *spec.outputs):
                info = slave.variables[port.name]
                assert info.causality == port.causality, port
                assert (info.unit or None) == (port.unit or None), port
        finally:
            slave.terminate()


def test_the_schema_kinds_are_the_registered_units():
    from orchestrator.scenario.model import scenario_from_data

    data = {
        "kind": "system",
        "units": [{"name": "a", "builtin": "kitten"}],
        "simulation": {"duration_s": 1.0},
    }
    with pytest.raises(ScenarioError) as err:
        scenario_from_data(data)
    text = str(err.value)
    assert "units[0].builtin" in text
    # the kinds in the registry's order: the builtin units first, as they always were
    assert text.endswith("got 'kitten', expected one of 'kite', 'platform', 'winch', 'mooring'")
    assert tuple(unit_registry()) == BUILTIN


# ------------------------------------------------------------------ a third-party unit


def lag_system(tau_a: float, step_s: float) -> dict:
    """Two lags in series: a starts at 1 with no input (exp(-t / tau_a)), b follows a."""
    return {
        "kind": "system",
        "units": [
            {"name": "a", "builtin": "lag", "parameters": {"lag.tau_s": tau_a, "lag.start": 1.0}},
            {"name": "b", "builtin": "lag"},
        ],
        "connections": [{"from": "a.lag.y", "to": "b.lag.u"}],
        "coupling": {"scheme": "gauss_seidel", "step_s": step_s},
        "simulation": {"duration_s": 6.0},
        "output": {"record": ["a.lag.y", "b.lag.y"], "timeseries": "csv"},
        "lag": {"tau_s": 2.0, "internal_step_s": 0.01},
    }


def test_a_plugin_unit_runs_in_a_system_scenario(tmp_path, run_cli, with_plugins):
    with_plugins(lag="lag_unit.spec:SPEC")
    assert tuple(unit_registry()) == (*BUILTIN, "lag")  # after the builtin units
    path = tmp_path / "lags.yaml"
    path.write_text(yaml.safe_dump(lag_system(1.5, 0.05)), encoding="utf-8")
    code, _, err = run_cli("run", path, "--out", tmp_path / "out", "--no-progress")
    assert code == 0, err
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["units"] == {
        "a": {"builtin": "lag", "feedthrough": False},
        "b": {"builtin": "lag", "feedthrough": False},
    }
    assert summary["scenario"]["lag"]["tau_s"] == 2.0
    from orchestrator.api import load_run

    data = load_run(tmp_path / "out").data  # a DataFrame
    t = data["t_s"].to_numpy()
    a, b = data["a.lag.y"].to_numpy(), data["b.lag.y"].to_numpy()
    # a: no input, exact steps -> exp(-t / tau) to rounding
    assert np.allclose(a, np.exp(-t / 1.5), rtol=0, atol=1e-7)
    # b driven by a (held over each 0.05 s step): 3 (exp(-t/2) - exp(-t/1.5)) to O(H)
    exact = 1.5 / (1.5 - 2.0) * (np.exp(-t / 1.5) - np.exp(-t / 2.0))
    assert np.max(np.abs(b - exact)) < 0.02
    assert b[0] == 0.0 and math.isclose(float(b.max()), exact.max(), rel_tol=0.05)


def test_a_plugin_unit_is_checked_like_a_builtin(tmp_path, run_cli, with_plugins):
    """Its section is validated by the schema and its internal step by the system."""
    from orchestrator.scenario.model import scenario_from_data

    with_plugins(lag="lag_unit.spec:SPEC")
    data = lag_system(1.5, 0.055)  # not a multiple of lag.internal_step_s = 0.01
    data["lag"]["tau_z"] = 1.0
    with pytest.raises(ScenarioError) as err:
        scenario_from_data(data)
    assert "lag.tau_z" in str(err.value)
    del data["lag"]["tau_z"]
    with pytest.raises(ScenarioError, match=r"coupling.step_s.*lag.internal_step_s"):
        scenario_from_data(data)


def test_without_the_plugin_its_kind_is_unknown(tmp_path, run_cli):
    path = tmp_path / "lags.yaml"
    path.write_text(yaml.safe_dump(lag_system(1.5, 0.05)), encoding="utf-8")
    code, _, err = run_cli("validate", path)
    assert code == 2
    assert "units[0].builtin" in err and "'lag'" in err
    assert "Traceback" not in err


# ------------------------------------------------------------------ bad plug-ins


@pytest.mark.parametrize(
    ("name", "value", "expected"),
    [
        ("lag", "lag_unit.no_such_module:SPEC", "cannot be loaded (ModuleNotFoundError"),
        ("lag", "lag_unit.spec:NO_SUCH", "cannot be loaded (AttributeError"),
        ("lag", "lag_unit.spec:NOT_A_SPEC", "expected a UnitSpec"),
        ("other", "lag_unit.spec:SPEC", "the spec is named 'lag'; expected the entry point's"),
        ("kite", "lag_unit.spec:SPEC", "the spec is named 'lag'"),
    ],
)
def test_a_bad_plugin_is_one_error_naming_its_entry_point(with_plugins, name, value, expected):
    with_plugins(**{name: value})
    with pytest.raises(UnitPluginError) as err:
        unit_registry()
    message = str(err.value)
    assert f"unit plug-in {name} = {value!r}" in message
    assert expected in message
    assert "\n" not in message


def test_a_unit_registered_twice_is_refused(with_plugins):
    own = list(registry._entry_points())
    kite = next(ep for ep in own if ep.name == "kite")
    with pytest.raises(UnitPluginError, match="unit 'kite' is already unit plug-in kite"):
        load_registry([*own, kite])


def test_a_section_named_like_a_scenario_field_is_refused(with_plugins, tmp_path, run_cli):
    with_plugins(clash="lag_unit.spec:CLASHING")
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(lag_system(1.5, 0.05)), encoding="utf-8")
    code, _, err = run_cli("validate", path)
    assert code == 2
    assert "unit plug-in clash = 'lag_unit.spec:CLASHING'" in err
    assert "section 'units' is a field of every system scenario" in err
    assert "Traceback" not in err


def test_spec_problems_name_what_is_wrong():
    import dataclasses

    lag = pytest.importorskip("lag_unit.spec", reason="needs tests/plugins on the path")
    spec = lag.SPEC
    cases = {
        "name 'la g'": dataclasses.replace(spec, name="la g"),
        "declared twice": dataclasses.replace(spec, outputs=(*spec.outputs, *spec.outputs)),
        "internal_step 'lag.dt'": dataclasses.replace(spec, internal_step="lag.dt"),
        "section 'lag': expected a dataclass": dataclasses.replace(spec, sections={"lag": int}),
    }
    for expected, bad in cases.items():
        with pytest.raises(UnitPluginError, match=expected):
            registry.UnitRegistry([bad])


@pytest.fixture(autouse=True)
def _plugins_path(monkeypatch):
    monkeypatch.syspath_prepend(str(PLUGINS))


def test_a_system_scenario_pickles():
    """The records of the registry's scenario type travel to worker processes (sweeps)."""
    import pickle

    from orchestrator.scenario.model import scenario_from_data
    from orchestrator.scenario.system import SystemScenario

    data = {
        "kind": "system",
        "units": [{"name": "w", "builtin": "winch", "parameters": {"winch.drum_radius_m": 0.5}}],
        "simulation": {"duration_s": 1.0},
    }
    scenario = scenario_from_data(data)
    back = pickle.loads(pickle.dumps(scenario))
    assert isinstance(back, SystemScenario) and type(back) is type(scenario)
    assert back == scenario and back.sections(back.units[0])["winch"].drum_radius_m == 0.5


def test_a_stale_installation_is_one_line_to_reinstall(monkeypatch, tmp_path, run_cli):
    """Without the package's entry points (metadata of an older install) a system scenario
    is refused with what to do, not a KeyError."""
    monkeypatch.setattr(registry, "_entry_points", lambda: [])
    registry.clear_cache()
    try:
        path = tmp_path / "s.yaml"
        path.write_text(yaml.safe_dump(lag_system(1.5, 0.05)), encoding="utf-8")
        code, _, err = run_cli("validate", path)
    finally:
        registry.clear_cache()
    assert code == 2
    assert "no unit is registered under the entry point group offshore_awe_cosim.units" in err
    assert "pip install -e ." in err and "Traceback" not in err


def test_a_unit_without_an_internal_step_is_sized_and_validated(run_cli):
    """The MoorDyn lines declare no internal step of the scenario (MoorDyn's own): the
    size check counts the other units' steps and the example validates (it failed with
    an AttributeError when the size check assumed every builtin unit's section has one)."""
    pytest.importorskip("moordyn")
    from orchestrator.runs.checks import wall_time_s
    from orchestrator.runs.system import system_size_problems

    example = Path(__file__).resolve().parents[1] / "scenarios/examples/system_moordyn_wave_a.yaml"
    assert unit_registry()["mooring"].internal_step is None
    code, out, err = run_cli("validate", example)
    assert code == 0, err
    assert "ok (system scenario" in out
    from orchestrator.scenario.model import load_scenario

    assert system_size_problems(load_scenario(example)) == []
    # the units are counted at the rate they declare: the lines' steps of mooring.dt_s
    assert wall_time_s([("kite", 20_000.0)]) == pytest.approx(1.0)
    assert unit_registry()["mooring"].counted_step == "mooring.dt_s"
    assert wall_time_s([("mooring", 10_000.0)]) == pytest.approx(1.0)
