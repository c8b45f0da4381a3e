"""SSP 1.0 export, and the exported system run in libcosim and in fmpy's SSP simulator.

The test systems are C FMUs built in the tests (``tests/thirdparty``): a tether spring
with the builtin kite ports (direct feedthrough) against the 3-DOF platform with the
builtin ports in SI, or with the kN / mm ports through the scenario's port map. Both
tools must agree with our ``jacobi`` zero-order-hold run at the same H to 1e-9 (relative)
after aligning the conventions (``orchestrator.interop.hosts``, ``docs/interoperability.md``).
The same checks on the builtin FMUs run once ``orchestrator.interop.fmu_build`` is available.
"""

from __future__ import annotations

import shutil
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
import yaml

from orchestrator.runs.coupled import PLATFORM_PORTS
from orchestrator.units.builtin import TETHER_FORCE_PORTS

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "thirdparty"))

pytestmark = [
    pytest.mark.fmu,
    pytest.mark.skipif(shutil.which("gcc") is None, reason="gcc not available"),
]

H = 0.05
N_STEPS = 2000  # 100 s
PORTS = PLATFORM_PORTS
KITE_VARS = list(TETHER_FORCE_PORTS)


@pytest.fixture(scope="module")
def fmus(tmp_path_factory) -> dict[str, Path]:
    from build import MODELS, build_fmu

    d = tmp_path_factory.mktemp("c_fmus")
    return {m: build_fmu(d, m) for m in MODELS}


def scenario_data(fmus: dict[str, Path], platform: str = "Spar3DOF_SI") -> dict:
    data = yaml.safe_load((ROOT / "scenarios/examples/thirdparty_platform.yaml").read_text())
    data["name"] = f"tether_{platform}"
    data["coupling"].update(scheme="jacobi", backend="fmu")
    data["simulation"]["duration_s"] = N_STEPS * H
    if platform == "Spar3DOF_SI":
        ports = {p: {"variable": p} for p in PORTS}
    else:
        ports = data["units"]["platform"]["ports"]
    data["units"] = {
        "kite": {"fmu": str(fmus["TetherSpring"]), "parameters": {"stiffness": 2500.0}},
        "platform": {
            "fmu": str(fmus[platform]),
            "ports": ports,
            "parameters": {"damping_x": 1.3e5},
        },
    }
    return data


def write_scenario(tmp_path: Path, data: dict) -> Path:
    path = tmp_path / "scenario.yaml"
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    return path


def platform_vars(platform: str) -> list[str]:
    if platform == "Spar3DOF_SI":
        return ["exit_point.x", "exit_point.y", "exit_point.z", "exit_point.vy"]
    return ["pos_x_mm", "pos_y_mm", "pos_z_mm", "vel_y_mm_s"]


def exported(tmp_path: Path, fmus: dict[str, Path], platform: str):
    from orchestrator.runs.coupled import build_system
    from orchestrator.runs.export import export_scenario
    from orchestrator.scenario.model import scenario_from_data

    scenario = scenario_from_data(scenario_data(fmus, platform))
    ssp = export_scenario(scenario, tmp_path / "system.ssp")
    return scenario, ssp, lambda: build_system(scenario, N_STEPS * H)


def test_export_cli_writes_a_valid_ssp(tmp_path, fmus, run_cli):
    from fmpy.ssp.ssd import find_components, get_connections, read_ssd

    path = write_scenario(tmp_path, scenario_data(fmus, "Spar3DOF"))
    out = tmp_path / "system.ssp"
    code, stdout, err = run_cli("export", path, "--out", out)
    assert code == 0, err
    assert "wrote" in stdout
    ssd = read_ssd(str(out))  # validates against the SSP 1.0 schema
    comps = {c.name: c for c in find_components(ssd.system)}
    assert set(comps) == {"kite", "platform"}
    assert comps["platform"].source == "resources/Spar3DOF.fmu"
    assert len(get_connections(ssd.system)) == 9
    names = zipfile.ZipFile(out).namelist()
    assert {"SystemStructure.ssd", "resources/Spar3DOF.fmu", "resources/TetherSpring.fmu"} <= set(
        names
    )
    params = {
        p.name: float(p.value)
        for b in comps["platform"].parameterBindings
        for s in b.parameterValues
        for p in s.parameters
    }
    assert params == {"damping_x": 1.3e5}
    xml = zipfile.ZipFile(out).read("SystemStructure.ssd").decode()
    assert 'startConnector="tether_force.x" endElement="platform" endConnector="F_x_kN"' in xml
    assert '<ssc:LinearTransformation factor="0.001" offset="0.0"' in xml
    assert 'suppressUnitConversion="true"' in xml
    # an existing file is kept unless --force
    code, _, err = run_cli("export", path, "--out", out)
    assert code == 2 and "--force" in err
    assert run_cli("export", path, "--out", out, "--force")[0] == 0


def test_export_rejects_a_non_coupled_scenario(tmp_path, run_cli):
    code, _, err = run_cli(
        "export", ROOT / "scenarios" / "onshore_L900.yaml", "--out", tmp_path / "x.ssp"
    )
    assert code == 2
    assert "only coupled scenarios can be exported" in err


@pytest.mark.parametrize("platform", ["Spar3DOF_SI", "Spar3DOF"])
def test_libcosim_matches_our_jacobi_run(tmp_path, fmus, platform):
    pytest.importorskip("libcosimpy")
    from orchestrator.interop.hosts import relative_difference, run_libcosim, run_master

    _, ssp, system = exported(tmp_path, fmus, platform)
    var = {"kite": KITE_VARS, "platform": platform_vars(platform)}
    theirs = run_libcosim(ssp, H, N_STEPS, var)
    ours = run_master(system(), H, N_STEPS, var)
    assert np.abs(ours[:, 5]).max() > 0.1  # the platform sways (m or mm)
    assert relative_difference(theirs, ours).max() < 1e-9
    # our default refreshes the feedthrough kite at communication points: an O(H)
    # difference from the tools' convention, documented
    refreshed = run_master(system(), H, N_STEPS, var, feedthrough={"kite": True})
    assert relative_difference(refreshed, theirs).max() > 1e-6


def test_fmpy_ssp_matches_our_jacobi_run_with_its_initial_convention(tmp_path, fmus):
    from orchestrator.interop.hosts import relative_difference, run_fmpy_ssp, run_master

    _, ssp, system = exported(tmp_path, fmus, "Spar3DOF_SI")
    var = {"kite": KITE_VARS, "platform": platform_vars("Spar3DOF_SI")}
    theirs = run_fmpy_ssp(ssp, H, N_STEPS, var)
    ours = run_master(system(), H, N_STEPS, var, initial_inputs="zero")
    assert relative_difference(theirs, ours).max() < 1e-9
    # fmpy starts every input at 0.0 (the exit point at z = 0 instead of 7.85 m)
    usual = run_master(system(), H, N_STEPS, var)
    assert relative_difference(theirs, usual).max() > 1e-3


def builtin_fmus(tmp_path_factory) -> dict[str, Path]:
    fmu_build = pytest.importorskip(
        "orchestrator.interop.fmu_build", reason="builtin FMUs not on this branch yet"
    )
    return fmu_build.ensure_fmus(tmp_path_factory.getbasetemp() / "builtin_fmus")


@pytest.mark.parametrize("tool", ["libcosim", "fmpy"])
def test_the_kite_fmu_in_other_tools_matches_our_jacobi_run(tmp_path, tmp_path_factory, fmus, tool):
    """The builtin AWEKite FMU (pythonfmu) against the C platform (builtin ports, SI)."""
    from orchestrator.interop.hosts import (
        relative_difference,
        run_fmpy_ssp,
        run_libcosim,
        run_master,
    )
    from orchestrator.runs.coupled import build_system
    from orchestrator.runs.export import export_scenario
    from orchestrator.scenario.model import scenario_from_data

    kite = builtin_fmus(tmp_path_factory).get("AWEKite")
    if kite is None:
        pytest.skip("AWEKite.fmu not available")
    if tool == "libcosim":
        pytest.importorskip("libcosimpy")
    data = scenario_data(fmus, "Spar3DOF_SI")
    data["simulation"]["duration_s"] = 60.0
    data["units"]["kite"] = {"fmu": str(kite), "parameters": {"kite.tether_length_m": 900.0}}
    scenario = scenario_from_data(data)
    ssp = export_scenario(scenario, tmp_path / "kite.ssp")
    n = round(60.0 / H)
    var = {"kite": [*KITE_VARS, "kite.theta"], "platform": platform_vars("Spar3DOF_SI")}
    if tool == "libcosim":
        theirs = run_libcosim(ssp, H, n, var)
        ours = run_master(build_system(scenario, 60.0), H, n, var)
    else:
        theirs = run_fmpy_ssp(ssp, H, n, var)
        ours = run_master(build_system(scenario, 60.0), H, n, var, initial_inputs="zero")
    assert 5e4 < np.abs(ours[:, 1]).max() < 5e5
    assert np.abs(ours[:, 6]).max() > 0.1  # the platform sways
    assert relative_difference(theirs, ours).max() < 1e-9


def builtin_scenario(tmp_path_factory):
    fmu_build = pytest.importorskip(
        "orchestrator.interop.fmu_build", reason="builtin FMUs not on this branch yet"
    )
    if "SparPlatform" not in builtin_fmus(tmp_path_factory) or not hasattr(
        fmu_build, "builtin_parameters"
    ):
        pytest.skip("SparPlatform.fmu / builtin_parameters not available yet")
    from orchestrator.scenario.model import load_scenario

    return load_scenario(
        ROOT / "scenarios" / "wave_a_L900.yaml",
        ["coupling.scheme=jacobi", "coupling.backend=fmu", "simulation.duration_s=60"],
    )


@pytest.mark.parametrize("tool", ["libcosim", "fmpy"])
def test_builtin_fmus_in_other_tools_match_our_jacobi_run(tmp_path, tmp_path_factory, tool):
    from orchestrator.interop.hosts import (
        relative_difference,
        run_fmpy_ssp,
        run_libcosim,
        run_master,
    )
    from orchestrator.runs.coupled import build_system, communication_step
    from orchestrator.runs.export import export_scenario

    scenario = builtin_scenario(tmp_path_factory)
    if tool == "libcosim":
        pytest.importorskip("libcosimpy")
    ssp = export_scenario(scenario, tmp_path / "wave_a.ssp")
    h = communication_step(scenario)
    n = round(60.0 / h)
    var = {"kite": KITE_VARS, "platform": ["exit_point.x", "exit_point.y", "exit_point.z"]}
    system = build_system(scenario, 60.0)
    if tool == "libcosim":
        theirs = run_libcosim(ssp, h, n, var)
        ours = run_master(system, h, n, var)
    else:
        theirs = run_fmpy_ssp(ssp, h, n, var)
        ours = run_master(system, h, n, var, initial_inputs="zero")
    assert relative_difference(theirs, ours).max() < 1e-9


def test_export_without_the_fmu_layer_exits_2(tmp_path, run_cli):
    import importlib.util

    if importlib.util.find_spec("orchestrator.interop.fmu_build") is not None:
        pytest.skip("the FMU layer is installed")
    code, _, err = run_cli(
        "export",
        ROOT / "scenarios" / "wave_a_L900.yaml",
        "--out",
        tmp_path / "x.ssp",
        "--set",
        "simulation.duration_s=60",
    )
    assert code == 2
    assert "units.kite.fmu: the builtin FMUs are not available" in err


def test_a_pythonfmu_fmu_in_libcosim_and_fmpy(tmp_path, fmus):
    """A pythonfmu FMU (numpy inside) driven by the C tether through a scaled connection.

    libcosim applies the connection's LinearTransformation; fmpy 0.3's simulate_ssp
    ignores it (and holds 0.0 over the first step): both measured here, as documented.
    """
    from pythonfmu.builder import FmuBuilder

    from orchestrator.interop.hosts import run_fmpy_ssp
    from orchestrator.interop.ssp import SspComponent, write_ssp
    from orchestrator.master.connections import Connection

    probe = Path(
        FmuBuilder.build_FMU(ROOT / "tests" / "host" / "interop_probe_slave.py", dest=tmp_path)
    )
    conns = [Connection("kite", "tether_force.x", "probe", "u", scale=1e-3, scale_declared=True)]
    ssp = write_ssp(
        tmp_path / "probe.ssp",
        "probe",
        [SspComponent("kite", fmus["TetherSpring"]), SspComponent("probe", probe)],
        conns,
        stop_s=10.0,
    )
    var = {"probe": ["y"], "kite": ["tether_force.x"]}
    f0 = 1.8e5  # the tether's force with its exit point at its anchor [N]
    fm = run_fmpy_ssp(ssp, 0.1, 100, var)
    assert fm[-1, 1] == pytest.approx(f0 * 9.9, rel=1e-12)  # unscaled, first step at 0
    pytest.importorskip("libcosimpy")
    from orchestrator.interop.hosts import run_libcosim

    lc = run_libcosim(ssp, 0.1, 100, var)
    assert lc[-1, 1] == pytest.approx(1e-3 * f0 * 10.0, rel=1e-12)  # y = int 0.001 F dt
