"""A third-party platform FMU (C source, other names and units) in our master.

``tests/thirdparty/spar3dof.c`` is compiled with gcc into ``Spar3DOF.fmu`` (forces in kN,
positions in mm); the kite runs against it through the port map of
``scenarios/examples/thirdparty_platform.yaml``. Also the error paths of the port map
(wrong unit scale, unknown variable, output to output) and of a unit that fails.
"""

from __future__ import annotations

import math
import shutil
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "scenarios" / "examples" / "thirdparty_platform.yaml"
sys.path.insert(0, str(ROOT / "tests" / "thirdparty"))

pytestmark = [
    pytest.mark.fmu,
    pytest.mark.skipif(shutil.which("gcc") is None, reason="gcc not available"),
]


@pytest.fixture(scope="module")
def spar_fmu(tmp_path_factory) -> Path:
    from build import build_fmu

    return build_fmu(tmp_path_factory.mktemp("spar3dof"))


def scenario_file(tmp_path: Path, fmu: Path, edit=None, **top) -> Path:
    """The example scenario next to a copy of the FMU, optionally edited."""
    data = yaml.safe_load(EXAMPLE.read_text(encoding="utf-8"))
    shutil.copy(fmu, tmp_path / "Spar3DOF.fmu")
    data["output"]["plots"] = False
    for key, value in top.items():
        data[key].update(value)
    if edit is not None:
        edit(data["units"]["platform"])
    path = tmp_path / "scenario.yaml"
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    return path


def test_fmu_validates_and_integrates_exactly(spar_fmu):
    from fmpy import simulate_fmu
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(spar_fmu)) == []
    # step of 100 kN in x from rest: x(t) = F/k (1 - e^{-s t}(cos wd t + s/wd sin wd t))
    m, c, k = 1.71e6, 1.2034e5, 2.7e4
    inputs = np.array(
        [(0.0, 100.0, 0.0, 0.0), (200.0, 100.0, 0.0, 0.0)],
        dtype=[("time", float), ("F_x_kN", float), ("F_y_kN", float), ("F_z_kN", float)],
    )
    res = simulate_fmu(
        str(spar_fmu), stop_time=200.0, step_size=0.5, output_interval=0.5, input=inputs
    )
    t = res["time"]
    wn, zeta = math.sqrt(k / m), c / (2 * math.sqrt(k * m))
    s, wd = zeta * wn, wn * math.sqrt(1 - zeta**2)
    exact = 1e5 / k * (1 - np.exp(-s * t) * (np.cos(wd * t) + s / wd * np.sin(wd * t)))
    assert np.allclose(res["surge_mm"], 1000 * exact, rtol=0, atol=1e-6)
    assert np.allclose(res["pos_z_mm"], 7847.5)
    assert wn / (2 * math.pi) == pytest.approx(0.020, rel=0.02)  # docs/model.md, mooring
    assert zeta == pytest.approx(0.28, rel=0.01)


def test_kite_runs_against_the_third_party_platform(tmp_path, spar_fmu):
    from orchestrator.runs.coupled import simulate_coupled
    from orchestrator.scenario.model import load_scenario

    path = scenario_file(tmp_path, spar_fmu, simulation={"duration_s": 400.0})
    scenario = load_scenario(path)
    res = simulate_coupled(scenario, base_dir=path.parent)
    cols = {c: res["data"][:, i] for i, c in enumerate(res["columns"])}
    t = cols["t_s"]
    assert t[-1] == pytest.approx(400.0)
    sel = t > 200.0
    force = cols["tether_force_N"][sel]
    assert 1.5e5 < force.mean() < 3.0e5  # a few hundred kN, as onshore
    # recorded in m after the port map's scale, although the FMU speaks mm
    assert cols["exit_point_z_m"][0] == pytest.approx(7.8475)
    # quasi-static surge and heave: mean offset = mean force / stiffness
    fx, fz = cols["tether_force_x_N"][sel].mean(), cols["tether_force_z_N"][sel].mean()
    assert cols["surge_m"][sel].mean() == pytest.approx(fx / 2.7e4, rel=0.03)
    assert cols["heave_m"][sel].mean() == pytest.approx(fz / 7.897e5, rel=0.03)
    assert np.allclose(cols["exit_point_x_m"], cols["surge_m"], atol=1e-6)
    # sway: a few metres at the figure-eight frequency, symmetric about zero
    sway = cols["sway_m"][sel]
    assert 0.5 < np.abs(sway).max() < 20.0
    assert abs(sway.mean()) < 0.2 * np.abs(sway).max()


def test_example_scenario_runs_from_the_cli(tmp_path, spar_fmu, run_cli):
    import json

    path = scenario_file(tmp_path, spar_fmu, simulation={"duration_s": 600.0})
    code, _, err = run_cli("run", path, "--out", tmp_path / "out", "--no-progress")
    assert code == 0, err
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["sway_peak_m"] > 0.5
    assert summary["eta_m_per_kN"] > 0


def _set(port: str, **fields):
    def edit(platform):
        platform["ports"][port].update(fields)

    return edit


@pytest.mark.parametrize("command", ["validate", "run"])
def test_wrong_unit_scale_is_rejected(tmp_path, spar_fmu, run_cli, command):
    path = scenario_file(tmp_path, spar_fmu, _set("tether_force.x", scale=1000.0))
    extra = ["--out", tmp_path / "out"] if command == "run" else []
    code, _, err = run_cli(command, path, *extra)
    assert code == 2
    assert "units.platform.ports.tether_force.x (kite.tether_force.x -> platform.F_x_kN)" in err
    assert "wrong unit scale 1000 for 'N' -> 'kN' (expected 0.001)" in err


def test_missing_scale_and_wrong_recorded_scale_are_rejected(tmp_path, spar_fmu, run_cli):
    def edit(platform):
        platform["ports"]["exit_point.y"].pop("scale")
        platform["ports"]["platform.sway"]["scale"] = 1.0

    code, _, err = run_cli("validate", scenario_file(tmp_path, spar_fmu, edit))
    assert code == 2
    assert "platform.pos_y_mm is in 'mm'" in err and "declare a scale" in err
    assert "units.platform.ports.platform.sway" in err and "sway_mm" in err


def test_unknown_variable_is_rejected(tmp_path, spar_fmu, run_cli):
    path = scenario_file(tmp_path, spar_fmu, _set("exit_point.x", variable="pos_q_mm"))
    code, _, err = run_cli("validate", path)
    assert code == 2
    assert "units.platform.ports.exit_point.x" in err
    assert "unit 'platform' has no variable 'pos_q_mm'" in err


def test_output_connected_to_output_is_rejected(tmp_path, spar_fmu, run_cli):
    path = scenario_file(tmp_path, spar_fmu, _set("tether_force.z", variable="pos_z_mm"))
    code, _, err = run_cli("validate", path)
    assert code == 2
    assert "platform.pos_z_mm is not an input (causality 'output')" in err


def test_monolithic_needs_builtin_units(tmp_path, spar_fmu, run_cli):
    path = scenario_file(tmp_path, spar_fmu, coupling={"scheme": "monolithic"})
    code, _, err = run_cli("validate", path)
    assert code == 2
    assert "coupling.backend" in err and "monolithic needs builtin units" in err


def test_failing_fmu_stops_the_run_and_keeps_partial_results(tmp_path, spar_fmu, run_cli):
    import json

    from orchestrator.analysis.results import read_timeseries, timeseries_file

    def edit(platform):
        platform["parameters"]["fail_at_time"] = 50.0

    path = scenario_file(tmp_path, spar_fmu, edit)
    out = tmp_path / "out"
    code, _, err = run_cli("run", path, "--out", out, "--no-progress")
    assert code == 3  # a run that failed
    assert "unit 'platform'" in err
    assert "fmi2DoStep failed at t = 50 s" in err
    assert "status fmi2Error" in err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "failed"
    assert summary["sim_time_s"] == pytest.approx(50.0)
    ts = read_timeseries(timeseries_file(out))
    assert ts["t_s"][-1] == pytest.approx(50.0)
    assert np.all(np.isfinite(ts["tether_force_N"]))
    assert ts["exit_point_z_m"][0] == pytest.approx(7.8475)


def test_iterative_scheme_rolls_back_the_c_fmu(tmp_path, spar_fmu):
    from orchestrator.runs.coupled import simulate_coupled
    from orchestrator.scenario.model import load_scenario

    def run(scheme: str, h: float):
        path = scenario_file(
            tmp_path,
            spar_fmu,
            simulation={"duration_s": 120.0},
            coupling={"scheme": scheme, "step_s": h, "extrapolation_order": 1},
        )
        res = simulate_coupled(load_scenario(path), base_dir=path.parent)
        cols = {c: res["data"][:, i] for i, c in enumerate(res["columns"])}
        return res["stats"], cols

    stats, it = run("iterative", 0.1)
    assert stats.max_iterations_hit == 0
    assert stats.iterations > stats.steps  # some steps needed more than one pass
    _, fine = run("gauss_seidel", 0.01)
    _, coarse = run("gauss_seidel", 0.1)
    assert np.allclose(fine["t_s"], it["t_s"]) and np.allclose(coarse["t_s"], it["t_s"])
    # on the common output grid (0.1 s), iterative at H = 0.1 s is closer to the
    # fine Gauss-Seidel run than Gauss-Seidel at the same H
    d_it = np.abs(it["sway_m"] - fine["sway_m"]).max()
    d_gs = np.abs(coarse["sway_m"] - fine["sway_m"]).max()
    assert d_it < d_gs


def test_kite_fmu_against_the_third_party_platform(tmp_path, spar_fmu):
    """backend fmu: the builtin AWEKite FMU and the C platform FMU, both through fmpy,
    agree with the in-process kite against the same FMU."""
    pytest.importorskip("orchestrator.interop.fmu_build")
    from orchestrator.runs.coupled import simulate_coupled
    from orchestrator.scenario.model import load_scenario

    runs = {}
    for backend in ("fmu", "inprocess"):
        path = scenario_file(
            tmp_path, spar_fmu, simulation={"duration_s": 100.0}, coupling={"backend": backend}
        )
        res = simulate_coupled(load_scenario(path), base_dir=path.parent)
        runs[backend] = {c: res["data"][:, i] for i, c in enumerate(res["columns"])}
    fmu, inproc = runs["fmu"], runs["inprocess"]
    assert np.abs(fmu["sway_m"]).max() > 0.1
    scale = np.abs(inproc["tether_force_N"]).max()
    assert np.abs(fmu["tether_force_N"] - inproc["tether_force_N"]).max() < 1e-6 * scale


@pytest.mark.parametrize("scheme", ["gauss_seidel", "jacobi"])
def test_failure_in_the_compiled_loop_is_reported_as_in_the_python_loop(tmp_path, spar_fmu, scheme):
    """A unit failing inside the compiled hot loop: same unit, call, time, status, steps
    and records as with the Python loop."""
    from orchestrator.master.slaves import SlaveError
    from orchestrator.runs.coupled import build_execution
    from orchestrator.scenario.model import load_scenario

    def edit(platform):
        platform["parameters"]["fail_at_time"] = 5.0

    path = scenario_file(
        tmp_path,
        spar_fmu,
        edit,
        simulation={"duration_s": 20.0},
        coupling={"scheme": scheme, "step_s": 0.05, "backend": "fmu"},
    )
    s = load_scenario(path)
    outcomes = {}
    for compiled in (True, False):
        ex, rec, _, _ = build_execution(
            s, 20.0, base_dir=path.parent, record_every=3, compiled=compiled
        )
        with pytest.raises(SlaveError) as info:
            ex.run(400)
        ex.terminate()
        assert (ex.backend == "compiled") == compiled
        e = info.value
        outcomes[compiled] = (e.unit, e.call, e.time_s, e.status, ex.stats.steps, rec.data())
    a, b = outcomes[True], outcomes[False]
    assert a[:4] == b[:4] == ("platform", "fmi2DoStep", pytest.approx(5.0), "fmi2Error")
    assert a[4] == b[4] == 100
    np.testing.assert_allclose(a[5], b[5], rtol=1e-9)
    assert a[5][-1, 0] == pytest.approx(4.95)
