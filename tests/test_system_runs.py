"""General systems (``kind: system``) and SSP packages run by our master.

In process: a three-unit system of builtin units (a second platform fed the kite's force
is a passive copy of the first), the example system against the coupled scenario, the
loader's messages with their YAML paths. The SSP reader on hand-written packages (plain
SSP 1.0 as other tools write it, and what it refuses). FMU layer (marked ``fmu``): the
wave-A scenario exported with ``awe-cosim export`` and run with ``awe-cosim run x.ssp``
against the coupled scenario through the FMU backend, and a plain package of the C test
FMUs with unit conversions and a system-level ``.ssv``.
"""

from __future__ import annotations

import json
import shutil
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
import yaml

from orchestrator.errors import ScenarioError
from orchestrator.runs.system import simulate_system
from orchestrator.scenario.model import load_scenario, scenario_from_data

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "scenarios" / "examples" / "system_wave_a.yaml"
DURATION = 20.0


def example_data(**changes) -> dict:
    data = yaml.safe_load(EXAMPLE.read_text(encoding="utf-8"))
    data["simulation"]["duration_s"] = DURATION
    data.update(changes)
    return data


def columns(res: dict) -> dict[str, np.ndarray]:
    return {c: res["data"][:, i] for i, c in enumerate(res["columns"])}


# ------------------------------------------------------------------ builtin units


def test_example_system_equals_the_coupled_scenario_in_process():
    """The example is wave A as a system: bit-identical to the coupled in-process run."""
    from orchestrator.runs.coupled import simulate_coupled

    coupled = load_scenario(
        ROOT / "scenarios" / "wave_a_L900.yaml",
        [f"simulation.duration_s={DURATION}", "coupling.backend=inprocess"],
    )
    a = columns(simulate_coupled(coupled))
    b = columns(simulate_system(scenario_from_data(example_data())))
    assert np.array_equal(a["t_s"], b["t_s"])
    for ours, theirs in (
        ("kite.tether_force.y", "tether_force_y_N"),
        ("kite.kite.phi", "phi_rad"),
        ("platform.platform.sway", "sway_m"),
        ("platform.wave.elevation", "wave_elevation_m"),
    ):
        assert np.array_equal(b[ours], a[theirs]), ours
    assert np.abs(b["platform.platform.sway"]).max() > 1e-4


def test_a_scheme_defined_in_the_tests_runs_a_system(monkeypatch):
    """A scheme entered in the registry from the tests is accepted by the system loader
    and run by the system runner through the master: Gauss-Seidel backwards over
    (platform, kite) is Gauss-Seidel over (kite, platform), value for value."""
    from scheme_helpers import register

    register(monkeypatch)

    def system(scheme: str, sequence: list[str]):
        data = example_data()
        data["coupling"].update(scheme=scheme, sequence=sequence, extrapolation_order=1)
        return scenario_from_data(data)

    backward = system("backward_sweep", ["platform", "kite"])
    forward = system("gauss_seidel", ["kite", "platform"])
    a, b = columns(simulate_system(backward)), columns(simulate_system(forward))
    assert a.keys() == b.keys()
    for c in a:
        assert np.array_equal(a[c], b[c]), c
    assert np.abs(a["platform.platform.sway"]).max() > 1e-4
    # (the order matters: Gauss-Seidel over the sequence as given is another run)
    other = columns(simulate_system(system("gauss_seidel", ["platform", "kite"])))
    assert not np.array_equal(other["kite.tether_force.y"], a["kite.tether_force.y"])


def three_units(seed_b: int | None) -> dict:
    """Kite and platform coupled, a second platform fed the kite's force only."""
    data = example_data()
    b = {"name": "spare", "builtin": "platform"}
    if seed_b is not None:
        b["parameters"] = {"waves.seed": seed_b}
    data["units"].append(b)
    data["connections"] += [
        {"from": f"kite.tether_force.{a}", "to": f"spare.tether_force.{a}"} for a in "xyz"
    ]
    data["coupling"]["sequence"] = ["platform", "spare", "kite"]
    data["output"]["record"] += ["spare.platform.sway", "spare.wave.elevation"]
    return data


def test_three_units_a_passive_copy_moves_like_the_coupled_platform():
    two = columns(simulate_system(scenario_from_data(example_data())))
    same = columns(simulate_system(scenario_from_data(three_units(None))))
    other = columns(simulate_system(scenario_from_data(three_units(2))))
    for key in ("kite.tether_force.x", "platform.platform.sway"):
        # the third unit only listens: the coupled pair is unchanged, bit for bit
        assert np.array_equal(same[key], two[key])
        assert np.array_equal(other[key], two[key])
    # the same platform under the same force (stepped before the kite, as the first)
    assert np.array_equal(same["spare.platform.sway"], same["platform.platform.sway"])
    # the per-unit override: another sea state
    assert not np.allclose(other["spare.wave.elevation"], other["platform.wave.elevation"])


def test_system_run_writes_unit_columns_and_statistics(tmp_path, run_cli):
    path = tmp_path / "system.yaml"
    path.write_text(yaml.safe_dump(three_units(2)), encoding="utf-8")
    code, _, err = run_cli("run", path, "--out", tmp_path / "out", "--no-progress")
    assert code == 0, err
    cols = json.loads((tmp_path / "out" / "columns.json").read_text())
    assert cols["spare.platform.sway"]["unit"] == "m"
    assert cols["kite.tether_force.x"]["unit"] == "N"
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["status"] == "ok" and summary["kind"] == "system"
    assert list(summary["units"]) == ["kite", "platform", "spare"]
    assert summary["units"]["kite"]["feedthrough"] is True
    assert summary["units"]["spare"]["feedthrough"] is False
    assert len(summary["connections"]) == 12
    assert summary["coupling"]["steps"] == round(DURATION / 0.05)
    stats = summary["variables"]["kite.tether_force.x"]
    assert stats["min"] <= stats["mean"] <= stats["max"] and stats["std"] > 0
    assert summary["scenario"]["connections"][0]["from"] == "platform.exit_point.x"


VALIDITY_KEYS = ("pitch_max_abs_deg", "roll_max_abs_deg", "heave_max_abs_m", "freeboard_m")


def test_system_run_with_a_platform_checks_its_validity(tmp_path, run_cli, caplog):
    """A system with the builtin platform in a sea beyond the linear model (Hs 4 m on the
    spar's 1 m freeboard): the summary has the validity keys of a coupled run, over the
    whole run, with warnings, and the command line reports them. The check reads the
    platform's roll and pitch although the user records neither (they are not written)."""
    data = example_data(waves={"significant_height_m": 4.0, "peak_period_s": 9.0, "seed": 1})
    data["simulation"]["duration_s"] = 60.0
    path = tmp_path / "rough.yaml"
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    code, out, err = run_cli("run", path, "--out", tmp_path / "out", "--no-progress")
    assert code == 0, err
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert all(k in summary for k in VALIDITY_KEYS)
    assert summary["freeboard_m"] == pytest.approx(1.0, abs=0.5)
    assert summary["deck_wetting_fraction"] > 0.0  # the incident wave is checked too
    assert summary["wave_record_length_s"] == pytest.approx(7200.0)
    warnings = summary["validity_warnings"]
    assert any("deck awash" in w for w in warnings)
    # the command line counts them; each is a logged warning, printed once on stderr
    # (tests/test_cli_ux.py, test_each_warning_is_printed_once)
    assert f"validity warnings: {len(warnings)} (on stderr)" in out
    assert all(any(w in r.getMessage() for r in caplog.records) for w in warnings)
    cols = json.loads((tmp_path / "out" / "columns.json").read_text())
    assert "platform.platform.pitch" not in cols and "platform.platform.roll" not in cols
    # the largest heave is that of the recorded series (the whole run)
    from orchestrator.analysis.results import read_timeseries, timeseries_file

    heave = read_timeseries(timeseries_file(tmp_path / "out"))["platform.platform.heave"]
    assert summary["heave_max_abs_m"] == pytest.approx(np.abs(heave).max(), rel=1e-12)


def test_system_run_within_the_limits_has_the_keys_and_no_warnings(tmp_path, run_cli):
    """Wave A (Hs 0.5 m), the example system: every validity key, no warning, and the
    command line says so."""
    path = tmp_path / "calm.yaml"
    path.write_text(yaml.safe_dump(example_data()), encoding="utf-8")
    code, out, err = run_cli("run", path, "--out", tmp_path / "out", "--no-progress")
    assert code == 0, err
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert all(k in summary for k in VALIDITY_KEYS)
    assert summary["deck_wetting_fraction"] == 0.0
    assert summary["validity_warnings"] == []
    assert "validity warnings: none" in out


def test_system_without_a_platform_has_no_validity_keys():
    """A kite alone (no platform outputs): nothing to check, no keys."""
    data = example_data()
    data["units"] = [u for u in data["units"] if u["name"] == "kite"]
    data["connections"] = []
    data["coupling"]["sequence"] = ["kite"]
    data["output"]["record"] = ["kite.kite.phi"]
    res = simulate_system(scenario_from_data(data))
    assert res["platform_check"] is None


# ------------------------------------------------------------------ errors


def problems_of(data: dict) -> list[str]:
    with pytest.raises(ScenarioError) as info:
        scenario_from_data(data, "s.yaml")
    return [str(p) for p in info.value.problems]


def test_schema_problems_are_reported_together_with_their_paths():
    data = example_data()
    data["units"][0]["fmu"] = "x.fmu"  # both fmu: and builtin:
    data["units"].append({"builtin": "platform"})  # no name
    data["connections"][0] = {"form": "platform.exit_point.x", "to": "kite.exit_point.x"}
    data["connections"][1]["from"] = "platform"
    data["connections"][2]["mode"] = "middle"
    data["coupling"]["step_s"] = -1
    problems = problems_of(data)
    expected = [
        "units[0]: unit 'kite': give exactly one of fmu: or builtin:",
        "units[2].name: missing required key",
        "connections[0].form: unknown key (did you mean 'from'? known keys: from, mode, scale, to)",
        "connections[0].from: missing required key",
        "connections[1]: from: got 'platform', expected unit.variable",
        "connections[2].mode: got 'middle', expected one of 'mean', 'start'",
        "coupling.step_s: got -1.0, expected a value > 0 s",
    ]
    for text in expected:
        assert text in problems, (text, problems)
    assert len(problems) == len(expected)


def test_cross_checks_name_the_yaml_path():
    data = example_data()
    data["units"][0]["parameters"] = {"kite.tether_lenght_m": 1.0, "waves.seed": 3}
    data["units"][1]["parameters"] = {"waves.significant_height_m": -1.0}
    data["connections"][3]["to"] = "kyte.exit_point.vx"
    data["coupling"]["scheme"] = "monolithic"
    data["coupling"]["sequence"] = ["platform"]
    data["output"]["interval_s"] = 0.07
    problems = problems_of(data)
    for text in (
        "units[0].parameters.kite.tether_lenght_m: unknown key",
        "units[0].parameters.waves.seed: a builtin kite takes section.field[index] of kite, "
        "controller, planner",
        "units[1].parameters.waves.significant_height_m: got -1.0, expected a value > 0 m",
        "connections[3].to: no unit named 'kyte' (units: kite, platform)",
        "coupling.scheme: got 'monolithic'",
        "coupling.sequence: got ['platform'], expected every unit once (kite, platform)",
        "output.interval_s: 0.07 s must be an integer multiple of coupling.step_s = 0.05 s",
    ):
        assert any(p.startswith(text) for p in problems), (text, problems)


def test_connection_and_record_problems_exit_2_with_their_paths(tmp_path, run_cli):
    data = example_data()
    data["connections"][0]["from"] = "platform.exit_point.q"
    data["connections"][6]["scale"] = 1000.0  # N -> N
    data["connections"][7]["to"] = "platform.exit_point.y"  # an output
    data["output"]["record"] = ["kite.kite.nope"]
    data["units"].append({"name": "ext", "fmu": "missing.fmu"})
    data["coupling"]["sequence"].append("ext")
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    code, _, err = run_cli("validate", path)
    assert code == 2
    assert f"units[2].fmu: {tmp_path / 'missing.fmu'}: file not found" in err
    del data["units"][2]
    data["coupling"]["sequence"].pop()
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    code, _, err = run_cli("validate", path)
    assert code == 2
    for text in (
        "connections[0] (platform.exit_point.q -> kite.exit_point.x): unit 'platform' has "
        "no variable 'exit_point.q'",
        "connections[6] (kite.tether_force.x -> platform.tether_force.x): wrong unit scale "
        "1000 for 'N' -> 'N' (expected 1)",
        "connections[7] (kite.tether_force.y -> platform.exit_point.y): platform.exit_point.y "
        "is not an input (causality 'output')",
        "output.record[0]: unit 'kite' has no variable 'kite.nope'",
    ):
        assert text in err, (text, err)
    assert "Traceback" not in err


# ------------------------------------------------------------------ SSP reader


def _ssd(elements: str, connections: str = "", extra: str = "", experiment: str = "") -> str:
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription version="1.0" name="plain"
    xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
    xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"
    xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues"
    xmlns:osp="http://opensimulationplatform.com/SSP/OSPAnnotations">
  <ssd:System name="plain">
    <ssd:Elements>{elements}</ssd:Elements>
    <ssd:Connections>{connections}</ssd:Connections>
    {extra}
  </ssd:System>
  <ssd:Units>
    <ssc:Unit name="N"><ssc:BaseUnit kg="1" m="1" s="-2"/></ssc:Unit>
    <ssc:Unit name="kN"><ssc:BaseUnit kg="1" m="1" s="-2" factor="1000"/></ssc:Unit>
    <ssc:Unit name="degC"><ssc:BaseUnit K="1" offset="273.15"/></ssc:Unit>
    <ssc:Unit name="K"><ssc:BaseUnit K="1"/></ssc:Unit>
  </ssd:Units>
  {experiment}
</ssd:SystemStructureDescription>"""


def _component(name: str, source: str, connectors: str, inner: str = "", attrs: str = "") -> str:
    return (
        f'<ssd:Component name="{name}" source="{source}" {attrs}>'
        f"<ssd:Connectors>{connectors}</ssd:Connectors>{inner}</ssd:Component>"
    )


def _connector(name: str, kind: str, unit: str | None = None) -> str:
    u = f' unit="{unit}"' if unit else ""
    return f'<ssd:Connector name="{name}" kind="{kind}"><ssc:Real{u}/></ssd:Connector>'


PLAIN_ELEMENTS = _component(
    "spring",
    "resources/TetherSpring.fmu",
    _connector("tether_force.x", "output", "N") + _connector("exit_point.x", "input", "m"),
) + _component(
    "buoy",
    "resources/Spar3DOF.fmu",
    _connector("F_x_kN", "input", "kN") + _connector("pos_x_mm", "output"),
    inner="""<ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues>
      <ssv:ParameterSet version="1.0" name="p"><ssv:Parameters>
        <ssv:Parameter name="damping_x"><ssv:Real value="1.3e5"/></ssv:Parameter>
        <ssv:Parameter name="fail_at_time"><ssv:Real value="-1"/></ssv:Parameter>
      </ssv:Parameters></ssv:ParameterSet>
    </ssd:ParameterValues></ssd:ParameterBinding></ssd:ParameterBindings>""",
)

# the end connector first: the direction comes from the kinds; units converted
PLAIN_CONNECTIONS = """
  <ssd:Connection startElement="buoy" startConnector="F_x_kN"
                  endElement="spring" endConnector="tether_force.x"/>
  <ssd:Connection startElement="buoy" startConnector="pos_x_mm"
                  endElement="spring" endConnector="exit_point.x">
    <ssc:LinearTransformation factor="0.001"/>
  </ssd:Connection>"""

SYSTEM_BINDING = """<ssd:ParameterBindings>
  <ssd:ParameterBinding source="resources/system.ssv" prefix="spring."/>
</ssd:ParameterBindings>"""

SSV = """<?xml version="1.0"?>
<ssv:ParameterSet version="1.0" name="s"
    xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues">
  <ssv:Parameters>
    <ssv:Parameter name="stiffness"><ssv:Real value="2.5" unit="kN"/></ssv:Parameter>
    <ssv:Parameter name="label"><ssv:String value="a"/></ssv:Parameter>
    <ssv:Parameter name="on"><ssv:Boolean value="true"/></ssv:Parameter>
  </ssv:Parameters>
</ssv:ParameterSet>"""

OSP_EXPERIMENT = """<ssd:DefaultExperiment startTime="0" stopTime="30">
  <ssd:Annotations><ssc:Annotation type="com.opensimulationplatform">
    <osp:Algorithm><osp:FixedStepAlgorithm baseStepSize="0.05"/></osp:Algorithm>
  </ssc:Annotation></ssd:Annotations>
</ssd:DefaultExperiment>"""


def write_package(path: Path, ssd: str, fmus: dict[str, Path | bytes], **files: str) -> Path:
    with zipfile.ZipFile(path, "w") as zf:
        zf.writestr("SystemStructure.ssd", ssd)
        for name, fmu in fmus.items():
            if isinstance(fmu, Path):
                zf.write(fmu, f"resources/{name}")
            else:
                zf.writestr(f"resources/{name}", fmu)
        for name, text in files.items():
            zf.writestr(f"resources/{name}", text)
    return path


DUMMY = {"TetherSpring.fmu": b"not read", "Spar3DOF.fmu": b"not read"}


def test_reader_turns_a_plain_ssp_into_a_system(tmp_path, monkeypatch):
    """Unit conversions, transformations, direction by kind, .ssv with prefix, OSP step."""
    from orchestrator.interop import ssp

    class _Var:
        def __init__(self, name, unit):
            self.name, self.unit, self.declaredType = name, unit, None

    class _MD:
        modelVariables = [_Var("stiffness", "N/m")]

    monkeypatch.setattr(ssp, "_model_description", lambda fmu: _MD())
    ssd = _ssd(PLAIN_ELEMENTS, PLAIN_CONNECTIONS, SYSTEM_BINDING, OSP_EXPERIMENT)
    ssd = ssd.replace('name="K"><ssc:BaseUnit K="1"/>', 'name="N/m"><ssc:BaseUnit kg="1" s="-2"/>')
    ssd = ssd.replace(
        '<ssc:Unit name="kN">',
        '<ssc:Unit name="kN/m"><ssc:BaseUnit kg="1" s="-2" factor="1000"/></ssc:Unit>'
        '<ssc:Unit name="kN">',
    )
    pkg = write_package(
        tmp_path / "plain.ssp", ssd, DUMMY, **{"system.ssv": SSV.replace('"kN"', '"kN/m"')}
    )
    data = ssp.read_ssp(pkg, tmp_path / "x")
    assert [u["name"] for u in data["units"]] == ["spring", "buoy"]
    assert Path(data["units"][0]["fmu"]).read_bytes() == b"not read"
    assert data["units"][0]["parameters"] == {"stiffness": 2500.0, "label": "a", "on": True}
    assert data["units"][1]["parameters"] == {"damping_x": 1.3e5, "fail_at_time": -1.0}
    assert data["connections"] == [
        {"from": "spring.tether_force.x", "to": "buoy.F_x_kN", "scale": 0.001},
        {"from": "buoy.pos_x_mm", "to": "spring.exit_point.x", "scale": 0.001},
    ]
    assert data["simulation"] == {"duration_s": 30.0}
    assert data["coupling"] == {"step_s": 0.05, "scheme": "jacobi"}


def test_reader_refuses_what_it_does_not_support(tmp_path):
    from orchestrator.interop.ssp import read_ssp

    elements = (
        PLAIN_ELEMENTS
        + '<ssd:System name="sub"/>'
        + _component("me", "resources/TetherSpring.fmu", "", attrs='implementation="ModelExchange"')
        + _component("web", "http://example.org/a.fmu", "")
        + '<ssd:Component name="table" type="text/csv" source="resources/t.csv"/>'
    )
    connections = """
      <ssd:Connection startElement="spring" startConnector="tether_force.x"
                      endElement="buoy" endConnector="F_x_kN">
        <ssc:LinearTransformation factor="1" offset="2"/></ssd:Connection>
      <ssd:Connection startElement="spring" startConnector="tether_force.x"
                      endElement="buoy" endConnector="F_x_kN">
        <ssc:BooleanMappingTransformation/></ssd:Connection>
      <ssd:Connection startConnector="u" endElement="buoy" endConnector="F_x_kN"/>
      <ssd:Connection startElement="spring" startConnector="nothing"
                      endElement="buoy" endConnector="F_x_kN"/>
      <ssd:Connection startElement="spring" startConnector="exit_point.x"
                      endElement="buoy" endConnector="F_x_kN"/>"""
    pkg = write_package(tmp_path / "bad.ssp", _ssd(elements, connections), DUMMY)
    with pytest.raises(ScenarioError) as info:
        read_ssp(pkg, tmp_path / "x")
    text = str(info.value)
    for expected in (
        "System/Elements/System 'sub': nested systems are not supported",
        "System/Elements/Component 'me': implementation 'ModelExchange' is not supported",
        "System/Elements/Component 'web': source 'http://example.org/a.fmu': only files "
        "inside the package are supported",
        "System/Elements/Component 'table': type 'text/csv' is not supported",
        "System/Connection[0] (spring.tether_force.x -> buoy.F_x_kN): LinearTransformation "
        "offset 2.0 is not supported",
        "System/Connection[1] (spring.tether_force.x -> buoy.F_x_kN): "
        "ssc:BooleanMappingTransformation is not supported",
        "System/Connection[2] (None.u -> buoy.F_x_kN): connections to the system's own "
        "connectors are not supported",
        "System/Connection[3] (spring.nothing -> buoy.F_x_kN): component 'spring' declares "
        "no connector 'nothing'",
        "System/Connection[4] (spring.exit_point.x -> buoy.F_x_kN): connector kinds "
        "('input', 'input')",
    ):
        assert expected in text, (expected, text)
    pkg = write_package(
        tmp_path / "v2.ssp", _ssd(PLAIN_ELEMENTS).replace('version="1.0"', 'version="2.0"'), DUMMY
    )
    with pytest.raises(ScenarioError, match=r"SSP version '2.0' is not supported"):
        read_ssp(pkg, tmp_path / "y")


def test_ssp_problems_and_overrides_from_the_cli(tmp_path, run_cli):
    pkg = write_package(tmp_path / "nostop.ssp", _ssd(PLAIN_ELEMENTS, PLAIN_CONNECTIONS), DUMMY)
    code, _, err = run_cli("validate", pkg)
    assert code == 2
    assert "simulation.duration_s: the package has no DefaultExperiment stopTime" in err
    code, _, err = run_cli("validate", pkg, "--set", "simulation.duration_s=10")
    assert code == 2  # the dummy FMUs cannot be loaded: reported with the unit's path
    assert "units[0].fmu:" in err and "Traceback" not in err
    code, _, err = run_cli("validate", tmp_path / "none.ssp")
    assert code == 2 and "SSP package not found" in err
    (tmp_path / "text.ssp").write_text("no zip")
    code, _, err = run_cli("validate", tmp_path / "text.ssp")
    assert code == 2 and "not a zip archive" in err


# ------------------------------------------------------------------ FMU layer


def _coupled_variables() -> dict[str, list[str]]:
    from orchestrator.runs.coupled import PLATFORM_COLUMNS
    from orchestrator.units.builtin import KITE_OUTPUTS

    return {
        "kite": [n for n, _ in KITE_OUTPUTS if n != "kite.time"],
        "platform": [v for v, _ in PLATFORM_COLUMNS.values()],
    }


@pytest.mark.fmu
def test_exported_wave_a_runs_from_the_ssp_as_the_coupled_scenario(tmp_path, run_cli):
    """Acceptance: export -> ``awe-cosim run x.ssp`` equals the coupled FMU-backend run.

    Same FMUs, parameters, connections (order, modes), scheme, sequence, order and H, and
    the master's exchange is the same sequence of operations: bit-identical records.
    """
    pytest.importorskip("orchestrator.interop.fmu_build")
    from orchestrator.interop.ssp import load_ssp
    from orchestrator.runs.coupled import simulate_coupled

    scenario_file = ROOT / "scenarios" / "wave_a_L900.yaml"
    pkg = tmp_path / "wave_a.ssp"
    sets = ["--set", f"simulation.duration_s={DURATION}"]
    code, _, err = run_cli("export", scenario_file, "--out", pkg, *sets)
    assert code == 0, err
    variables = _coupled_variables()
    record = [f"{u}.{v}" for u, names in variables.items() for v in names]
    overrides = ["output.interval_s=0.1", f"output.record={json.dumps(record)}"]
    out = tmp_path / "run"
    args = [a for o in overrides for a in ("--set", o)]
    code, _, err = run_cli("run", pkg, "--out", out, "--no-progress", *args)
    assert code == 0, err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["coupling"]["scheme"] == "gauss_seidel"
    assert summary["coupling"]["sequence"] == ["platform", "kite"]
    assert summary["coupling"]["steps"] == round(DURATION / 0.05)
    assert summary["units"]["kite"]["feedthrough"] is True  # from the model structure
    assert summary["units"]["platform"]["feedthrough"] is False
    assert sum("[start]" in c for c in summary["connections"]) == 3
    # the builtin platform as an FMU: its validity with the incident wave of its records
    # (wave A is within the limits; rule (n))
    assert summary["validity_warnings"] == [] and summary["deck_wetting_fraction"] == 0.0
    assert summary["wave_record_length_s"] == pytest.approx(7200.0)
    coupled = load_scenario(scenario_file, [f"simulation.duration_s={DURATION}"])
    ref = simulate_coupled(coupled)
    ours = simulate_system(load_ssp(pkg, overrides))
    assert ours["data"].shape == ref["data"].shape == (round(DURATION / 0.1) + 1, 1 + len(record))
    assert np.array_equal(ours["data"], ref["data"])  # bit for bit
    assert np.abs(columns(ref)["sway_m"]).max() > 1e-4
    # the CLI's file holds the same numbers (Parquet: float64, bit for bit)
    from orchestrator.analysis.results import read_timeseries, timeseries_file

    written = read_timeseries(timeseries_file(out))
    assert np.array_equal(np.column_stack(list(written.values())), ref["data"])
    header = list(written)
    assert header[:2] == ["t_s", "kite.kite.x"]
    assert json.loads((out / "columns.json").read_text())["platform.platform.sway"]["unit"] == "m"


@pytest.mark.fmu
@pytest.mark.skipif(shutil.which("gcc") is None, reason="gcc not available")
def test_a_plain_ssp_of_c_fmus_runs_like_the_port_mapped_scenario(tmp_path):
    """Plain SSP 1.0 (unit conversions by ssd:Units, OSP step, no annotations of ours)
    against the coupled scenario with the port map of the same FMUs."""
    sys.path.insert(0, str(ROOT / "tests" / "thirdparty"))
    from build import build_fmu

    from orchestrator.interop.ssp import load_ssp
    from orchestrator.master.connections import CouplingSettings
    from orchestrator.master.execution import Execution, Recorder
    from orchestrator.runs.coupled import build_system
    from orchestrator.units.builtin import EXIT_POINT_PORTS, TETHER_FORCE_PORTS

    fmus = {m: build_fmu(tmp_path / "fmus", m) for m in ("Spar3DOF", "TetherSpring")}
    data = yaml.safe_load((ROOT / "scenarios/examples/thirdparty_platform.yaml").read_text())
    ports = data["units"]["platform"]["ports"]
    data["units"] = {
        "kite": {"fmu": str(fmus["TetherSpring"])},
        "platform": {"fmu": str(fmus["Spar3DOF"]), "ports": ports},
    }
    data["coupling"].update(scheme="jacobi", backend="fmu")
    data["simulation"]["duration_s"] = 30.0
    scenario = scenario_from_data(data)
    var = {"kite": list(TETHER_FORCE_PORTS), "platform": ["pos_x_mm", "pos_y_mm", "vel_z_mm_s"]}
    built = build_system(scenario, 30.0)
    rec = Recorder(var, every=1)
    ex = Execution(
        built["slaves"],
        built["connections"],
        CouplingSettings(scheme="jacobi", sequence=("platform", "kite")),
        0.05,
        parameters=built["parameters"],
        feedthrough=built["feedthrough"],
        observers=[rec],
    )
    try:
        ex.run(600)
    finally:
        ex.terminate()

    unit_of = {"m": "mm", "m/s": "mm/s", "N": "kN"}
    spring = "".join(
        _connector(p, "input", u)
        for p, u in zip(EXIT_POINT_PORTS, ["m"] * 3 + ["m/s"] * 3, strict=True)
    ) + "".join(_connector(p, "output", "N") for p in TETHER_FORCE_PORTS)
    buoy, conns = "", ""
    for c in ex.connections:
        if c.source == "platform":
            buoy += _connector(c.output, "output", "mm" if "pos" in c.output else "mm/s")
            conns += (
                f'<ssd:Connection startElement="platform" startConnector="{c.output}" '
                f'endElement="kite" endConnector="{c.input}"/>'
            )
        else:
            buoy += _connector(c.input, "input", unit_of["N"])
            conns += (
                f'<ssd:Connection startElement="kite" startConnector="{c.output}" '
                f'endElement="platform" endConnector="{c.input}"/>'
            )
    units = "".join(
        f'<ssc:Unit name="{u}"><ssc:BaseUnit {b}/></ssc:Unit>'
        for u, b in (
            ("m", 'm="1"'),
            ("mm", 'm="1" factor="0.001"'),
            ("m/s", 'm="1" s="-1"'),
            ("mm/s", 'm="1" s="-1" factor="0.001"'),
        )
    )
    elements = _component("kite", "resources/TetherSpring.fmu", spring) + _component(
        "platform", "resources/Spar3DOF.fmu", buoy
    )
    ssd = _ssd(elements, conns, experiment=OSP_EXPERIMENT).replace(
        "<ssd:Units>", f"<ssd:Units>{units}"
    )
    pkg = write_package(
        tmp_path / "plain.ssp",
        ssd,
        {"TetherSpring.fmu": fmus["TetherSpring"], "Spar3DOF.fmu": fmus["Spar3DOF"]},
    )
    system = load_ssp(
        pkg, [f"output.record={json.dumps([f'{u}.{v}' for u in var for v in var[u]])}"]
    )
    assert [c.scale for c in system.connections] == [0.001] * 9
    ours = simulate_system(system)["data"]
    ref = rec.data()
    assert ours.shape == ref.shape
    # the scales: 0.001 from the port map, 0.001 / 1 and 1 / 1000 from ssd:Units, the same
    # double (a correctly rounded division): the same exchange, bit for bit
    assert np.array_equal(ours, ref)
    assert np.abs(ref[:, 4]).max() > 1.0  # the platform sways (mm)
