"""The FMUs as built artifacts: model descriptions, stand-alone runs through fmpy, parameters,
direct feedthrough, state save/restore, the content-hash rebuild logic and two FMUs in one
process. The FMUs are built once per session."""

from __future__ import annotations

import contextlib
import importlib.util
import json
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

pytestmark = pytest.mark.fmu

EXIT_POINT = (0.0, 0.0, 7.8475)
ROOT = Path(__file__).resolve().parents[1]
HAS_PLATFORM = importlib.util.find_spec("platform_unit.cummins") is not None
needs_platform = pytest.mark.skipif(
    not HAS_PLATFORM, reason="platform_unit.cummins not on this branch yet"
)


@pytest.fixture(scope="session")
def fmus(tmp_path_factory) -> dict[str, Path]:
    from orchestrator.interop.fmu_build import ensure_fmus

    return ensure_fmus(tmp_path_factory.mktemp("fmus"))


@pytest.fixture(scope="session")
def kite_fmu(fmus) -> Path:
    return fmus["AWEKite"]


@pytest.fixture(scope="session")
def platform_fmu(fmus) -> Path:
    if "SparPlatform" not in fmus:
        pytest.skip("platform_unit.cummins not on this branch yet")
    return fmus["SparPlatform"]


def _run_python(args: list, env: dict, cwd: Path) -> dict:
    """Run ``python ARGS`` in a fresh process; the JSON object its last line prints."""
    proc = subprocess.run(
        [sys.executable, *map(str, args)],
        capture_output=True,
        text=True,
        env=env,
        check=True,
        cwd=cwd,
    )
    return json.loads(proc.stdout.strip().splitlines()[-1])


@contextlib.contextmanager
def open_slave(path: Path, instance: str = "unit", start_values: dict | None = None):
    """An initialised FMU2Slave and a name -> value-reference map."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(str(path))
    unzipdir = extract(str(path))
    fmu = FMU2Slave(
        guid=md.guid,
        unzipDirectory=unzipdir,
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName=instance,
    )
    variables = {v.name: v for v in md.modelVariables}
    vr = {name: v.valueReference for name, v in variables.items()}
    fmu.instantiate(loggingOn=True)
    try:
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        for name, value in (start_values or {}).items():
            if variables[name].type == "String":
                fmu.setString([vr[name]], [value])
            else:
                fmu.setReal([vr[name]], [value])
        fmu.exitInitializationMode()
        yield fmu, vr
        fmu.terminate()
    finally:
        fmu.freeInstance()
        shutil.rmtree(unzipdir, ignore_errors=True)


def _kite_reference(n_steps: int, h: float, exit_point=EXIT_POINT, **kite_kw) -> np.ndarray:
    from kite_unit.parameters import KiteParameters
    from kite_unit.unit import KiteUnit

    unit = KiteUnit(KiteParameters(**kite_kw))
    unit.reset(exit_point)
    rows = [unit.outputs()]
    for _ in range(n_steps):
        rows.append(unit.step(h, exit_point).copy())
    return np.array(rows)


# ---------------------------------------------------------------------- model descriptions
def test_kite_fmu_validates(kite_fmu):
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(kite_fmu)) == []


def test_kite_model_description_ports_parameters_units(kite_fmu):
    from fmpy import read_model_description

    md = read_model_description(str(kite_fmu))
    v = {x.name: x for x in md.modelVariables}
    for name, unit in [
        ("exit_point.x", "m"),
        ("exit_point.z", "m"),
        ("exit_point.vx", "m/s"),
        ("exit_point.vz", "m/s"),
    ]:
        assert v[name].causality == "input" and v[name].unit == unit
    for name, unit in [
        ("tether_force.x", "N"),
        ("tether_force.y", "N"),
        ("tether_force.z", "N"),
        ("tether_force.magnitude", "N"),
        ("kite.theta", "rad"),
        ("kite.phi_dot", "rad/s"),
        ("kite.speed", "m/s"),
        ("kite.x", "m"),
        ("kite.time", "s"),
        ("kite.delta", "m"),
    ]:
        assert v[name].causality == "output" and v[name].unit == unit, name
    assert v["kite.active_target"].unit is None
    # parameters: generated from the dataclass fields, named by scenario key
    from dataclasses import fields

    from kite_unit.parameters import ControllerParameters, KiteParameters, PlannerParameters

    params = {x.name for x in md.modelVariables if x.causality == "parameter"}
    for prefix, cls in [
        ("kite", KiteParameters),
        ("controller", ControllerParameters),
        ("planner", PlannerParameters),
    ]:
        for f in fields(cls):
            assert f"{prefix}.{f.name}" in params or f"{prefix}.{f.name}[0]" in params
    assert v["kite.tether_length_m"].unit == "m" and float(v["kite.tether_length_m"].start) == 900.0
    assert v["kite.tether_length_m"].variability == "fixed"
    assert v["planner.name"].type == "String" and v["planner.name"].start == "baseline"
    assert float(v["planner.target_plus[1]"].start) == 0.4
    assert float(v["kite.initial_speed_m_s"].start) < 0  # null sentinel
    # direct feedthrough: tether force depends on the exit-point position only
    deps = {u.variable.name: {d.name for d in u.dependencies} for u in md.outputs}
    assert deps["tether_force.x"] == {"exit_point.x", "exit_point.y", "exit_point.z"}
    assert deps["kite.theta"] == set()


# ---------------------------------------------------------------------- runs through fmpy
def test_kite_constant_exit_point_matches_in_process(kite_fmu):
    from fmpy import simulate_fmu

    h, t_end = 0.05, 300.0
    res = simulate_fmu(
        str(kite_fmu),
        start_time=0.0,
        stop_time=t_end,
        output_interval=h,
        output=["tether_force.x", "tether_force.y", "tether_force.z", "kite.time"],
    )
    ref = _kite_reference(round(t_end / h), h)
    from kite_unit.unit import COLUMN_INDEX

    assert len(res) == len(ref)
    np.testing.assert_allclose(res["kite.time"], ref[:, COLUMN_INDEX["t_s"]], atol=1e-12)
    for axis in "xyz":
        np.testing.assert_allclose(
            res[f"tether_force.{axis}"],
            ref[:, COLUMN_INDEX[f"tether_force_{axis}_N"]],
            rtol=0,
            atol=1e-9 * 5e5,
        )
    assert res["tether_force.x"][-1] > 1e5  # flying, pulling


def test_kite_parameter_set_through_fmi_takes_effect(kite_fmu):
    from fmpy import simulate_fmu

    from kite_unit.unit import COLUMN_INDEX

    h, n = 0.05, 200
    res = simulate_fmu(
        str(kite_fmu),
        stop_time=n * h,
        output_interval=h,
        start_values={"kite.tether_length_m": 1100.0, "controller.steering_limit_m": 2.0},
        output=["tether_force.magnitude", "kite.r"],
    )
    from kite_unit.parameters import ControllerParameters, KiteParameters
    from kite_unit.unit import KiteUnit

    unit = KiteUnit(
        KiteParameters(tether_length_m=1100.0), ControllerParameters(steering_limit_m=2.0)
    )
    unit.reset(EXIT_POINT)
    ref = np.array([unit.outputs()] + [unit.step(h, EXIT_POINT).copy() for _ in range(n)])
    np.testing.assert_allclose(
        res["tether_force.magnitude"], ref[:, COLUMN_INDEX["tether_force_N"]], atol=1e-4
    )
    assert res["kite.r"][0] > 1100.0
    default = _kite_reference(n, h)
    assert abs(default[-1, COLUMN_INDEX["r_m"]] - res["kite.r"][-1]) > 100.0


def test_kite_string_parameter_and_invalid_values(kite_fmu, capfd):
    from fmpy.fmi1 import FMICallException

    with open_slave(kite_fmu, start_values={"planner.name": "frequency_targeting"}) as (fmu, vr):
        assert fmu.getString([vr["planner.name"]]) == [b"frequency_targeting"]
        fmu.doStep(0.0, 0.05)
    # errors are logged (status error) and the step is refused; the slave never raises
    # into pythonfmu (its exception path corrupts the heap, see docs/fmus.md)
    for name, value in [("kite.tether_length_m", -5.0), ("planner.name", "no_such_planner")]:
        with open_slave(kite_fmu, start_values={name: value}) as (fmu, vr):
            assert np.isnan(fmu.getReal([vr["tether_force.x"]])[0])
            with pytest.raises(FMICallException, match="discard"):
                fmu.doStep(0.0, 0.05)
        # printed by fmpy's default logger, or kept by the logger registered last in this
        # process (fmpy's proxy keeps one): the master's, or a test's kept callbacks
        from fmu_helpers import ALL_MESSAGES

        from orchestrator.master.slaves import _FMU_MESSAGES

        kept = [t for q in _FMU_MESSAGES.values() for _, t in q] + ALL_MESSAGES
        assert name in capfd.readouterr().out or any(name in t for t in kept)


def test_kite_direct_feedthrough(kite_fmu):
    from kite_unit.unit import COLUMN_INDEX, KiteUnit

    out = ["tether_force.x", "tether_force.y", "tether_force.z"]
    with open_slave(kite_fmu) as (fmu, vr):
        fmu.doStep(0.0, 0.05)
        before = fmu.getReal([vr[n] for n in out])
        fmu.setReal([vr["exit_point.z"]], [9.0])
        after = fmu.getReal([vr[n] for n in out])
    unit = KiteUnit()
    unit.reset(EXIT_POINT)
    unit.step(0.05, EXIT_POINT)
    ref = unit.outputs((0.0, 0.0, 9.0))
    assert after != before
    cols = [COLUMN_INDEX[f"tether_force_{a}_N"] for a in "xyz"]
    np.testing.assert_allclose(after, ref[cols], rtol=1e-12)


def test_kite_state_save_restore(kite_fmu):
    out = ["tether_force.x", "tether_force.y", "kite.theta", "kite.phi", "kite.delta", "kite.time"]
    h = 0.05

    def run(fmu, vr, t0, n, vz=0.0):
        rows = []
        fmu.setReal([vr["exit_point.vz"]], [vz])
        for k in range(n):
            fmu.doStep(t0 + k * h, h)
            rows.append(fmu.getReal([vr[x] for x in out]))
        return np.array(rows)

    with open_slave(kite_fmu) as (fmu, vr):
        run(fmu, vr, 0.0, 400)
        state = fmu.getFMUstate()
        first = run(fmu, vr, 20.0, 400, vz=0.01)
        fmu.setFMUstate(state)
        second = run(fmu, vr, 20.0, 400, vz=0.01)
        blob = fmu.serializeFMUstate(state)
        fmu.freeFMUstate(state)
        restored = fmu.deSerializeFMUstate(blob)
        fmu.setFMUstate(restored)
        third = run(fmu, vr, 20.0, 400, vz=0.01)
        fmu.freeFMUstate(restored)
    assert np.array_equal(first, second)
    assert np.array_equal(first, third)
    assert first[0, -1] == pytest.approx(20.05)


# ---------------------------------------------------------------------- build logic
def test_ensure_fmus_reuses_fresh_and_rebuilds_stale(kite_fmu, tmp_path, caplog):
    from orchestrator.interop.fmu_build import (
        FMU_SPECS,
        ensure_fmus,
        fmu_status,
        read_build_info,
        source_hash,
    )

    spec = FMU_SPECS["AWEKite"]
    target = tmp_path / "AWEKite.fmu"
    assert fmu_status(spec, target) == "missing"
    shutil.copy2(kite_fmu, target)
    assert fmu_status(spec, target) == "fresh"
    mtime = target.stat().st_mtime_ns
    assert ensure_fmus(tmp_path, names=["AWEKite"]) == {"AWEKite": target}
    assert target.stat().st_mtime_ns == mtime  # not rebuilt

    # an FMU built from other sources (its recorded hash differs) is rebuilt
    stale = tmp_path / "stale.fmu"
    with zipfile.ZipFile(target) as src, zipfile.ZipFile(stale, "w") as dst:
        for item in src.infolist():
            data = src.read(item.filename)
            if item.filename == "resources/build_info.json":
                info = json.loads(data)
                info["source_hash"] = "0" * 64
                data = json.dumps(info).encode()
            dst.writestr(item, data)
    os.replace(stale, target)
    assert fmu_status(spec, target) == "stale"
    ensure_fmus(tmp_path, names=["AWEKite"])
    assert fmu_status(spec, target) == "fresh"
    assert read_build_info(target)["source_hash"] == source_hash(spec)

    # a corrupt file is stale, too
    target.write_bytes(b"not a zip")
    assert fmu_status(spec, target) == "stale"


def test_source_hash_covers_package_files(monkeypatch, tmp_path):
    from orchestrator.interop import fmu_build

    spec = fmu_build.FMU_SPECS["AWEKite"]
    h0 = fmu_build.source_hash(spec)
    pkg = tmp_path / "kite_unit"
    shutil.copytree(
        fmu_build.package_dir("kite_unit"), pkg, ignore=shutil.ignore_patterns("__pycache__")
    )
    monkeypatch.setattr(fmu_build, "package_dir", lambda name: pkg)
    assert fmu_build.source_hash(spec) == h0
    (pkg / "unit.py").write_text((pkg / "unit.py").read_text() + "\n# changed\n")
    assert fmu_build.source_hash(spec) != h0


def test_parse_unit():
    from orchestrator.interop.fmu_build import parse_unit

    assert parse_unit("m/s^2") == {"m": 1, "s": -2}
    assert parse_unit("N") == {"kg": 1, "m": 1, "s": -2}
    assert parse_unit("kg m^2") == {"kg": 1, "m": 2}
    assert parse_unit("N m/rad") == {"kg": 1, "m": 2, "s": -2, "rad": -1}
    assert parse_unit("Hz") == {"s": -1}
    assert parse_unit("-") is None
    assert parse_unit("N s/m, N m s/rad") is None


def test_build_fmus_cli(run_cli, kite_fmu):
    out = kite_fmu.parent
    code, stdout, _ = run_cli("build-fmus", "--out", out, "AWEKite")
    assert code == 0
    assert "AWEKite" in stdout and "up to date" in stdout
    code, _, err = run_cli("build-fmus", "--out", out, "NoSuchFmu")
    assert code == 2 and "NoSuchFmu" in err


def test_kite_fmu_bundled_copy_gives_same_result(kite_fmu, tmp_path):
    """Force the FMU's bundled (renamed) kite_unit copy, in a fresh process."""
    script = tmp_path / "run.py"
    script.write_text(
        "import json, sys\n"
        "from fmpy import simulate_fmu\n"
        "r = simulate_fmu(sys.argv[1], stop_time=5.0, output_interval=0.05,"
        " output=['tether_force.x'])\n"
        "import awe_kite_slave\n"
        "print(json.dumps({'fx': r['tether_force.x'][-1].item(),"
        " 'origin': awe_kite_slave.PACKAGE_ORIGIN,"
        " 'kite_unit_loaded': 'kite_unit' in sys.modules}))\n"
    )
    env = dict(os.environ, AWE_COSIM_FMU_FORCE_BUNDLED="1", NUMBA_CACHE_DIR=str(tmp_path / "nb"))
    result = _run_python([script, kite_fmu], env, tmp_path)
    assert result["origin"] == "bundled"
    assert not result["kite_unit_loaded"]
    ref = _kite_reference(100, 0.05)
    from kite_unit.unit import COLUMN_INDEX

    assert result["fx"] == pytest.approx(ref[-1, COLUMN_INDEX["tether_force_x_N"]], abs=1e-6)


# ---------------------------------------------------------------------- platform FMU
@needs_platform
def test_platform_fmu_validates(platform_fmu):
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(platform_fmu)) == []


FORCE = (2.0e5, 1.5e4, 6.0e4)


def _platform_reference(n_steps: int, h: float, duration: float) -> np.ndarray:
    from platform_unit.cummins import CumminsModel
    from platform_unit.parameters import PlatformParameters, WaveParameters

    model = CumminsModel(PlatformParameters(), WaveParameters())
    rows = []
    out = model.outputs()
    rows.append([*out.exit_point, *out.nu, out.wave_elevation])
    for _ in range(n_steps):
        out = model.step(h, FORCE)
        rows.append([*out.exit_point, *out.nu, out.wave_elevation])
    return np.array(rows)


@needs_platform
def test_platform_constant_force_matches_in_process(platform_fmu):
    from fmpy import read_model_description, simulate_fmu

    md = read_model_description(str(platform_fmu))
    v = {x.name: x for x in md.modelVariables}
    assert v["tether_force.x"].causality == "input" and v["tether_force.x"].unit == "N"
    assert v["exit_point.vz"].unit == "m/s" and v["platform.pitch"].unit == "rad"
    assert v["waves.seed"].type == "Integer" and v["platform.radiation_method"].type == "String"
    assert all(not u.dependencies for u in md.outputs)  # admittance: no feedthrough

    h, t_end, duration = 0.05, 100.0, 300.0
    dtype = [("time", float)] + [(f"tether_force.{a}", float) for a in "xyz"]
    inputs = np.array([(0.0, *FORCE), (t_end, *FORCE)], dtype=dtype)
    names = ["exit_point.x", "exit_point.y", "exit_point.z"]
    names += [f"platform.{d}" for d in ("surge", "sway", "heave", "roll", "pitch", "yaw")]
    names += ["wave.elevation"]
    res = simulate_fmu(
        str(platform_fmu),
        stop_time=t_end,
        output_interval=h,
        input=inputs,
        start_values={"simulation.duration_s": duration},
        output=names,
    )
    ref = _platform_reference(round(t_end / h), h, duration)
    got = np.column_stack([res[n] for n in names])
    assert got.shape == ref.shape
    np.testing.assert_allclose(got, ref, rtol=1e-9, atol=1e-12)
    assert np.ptp(res["wave.elevation"]) > 0.1  # waves are on


@needs_platform
def test_platform_state_save_restore(platform_fmu):
    out = ["exit_point.x", "exit_point.y", "platform.heave", "wave.elevation"]
    h = 0.05
    with open_slave(platform_fmu, start_values={"simulation.duration_s": 600.0}) as (fmu, vr):
        fmu.setReal([vr[f"tether_force.{a}"] for a in "xyz"], list(FORCE))

        def run(t0, n):
            rows = []
            for k in range(n):
                fmu.doStep(t0 + k * h, h)
                rows.append(fmu.getReal([vr[x] for x in out]))
            return np.array(rows)

        run(0.0, 200)
        state = fmu.getFMUstate()
        first = run(10.0, 300)
        fmu.setFMUstate(state)
        second = run(10.0, 300)
        fmu.freeFMUstate(state)
    assert np.array_equal(first, second)


def _platform_fmu_waves(platform_fmu: Path, duration_s: float, t_end: float):
    """The wave outputs (elevation, excitation) of the platform FMU with
    ``simulation.duration_s`` = ``duration_s``, stepped up to ``t_end``, and its FMI log."""
    from fmpy import simulate_fmu

    from platform_unit.ports import EXCITATION_OUTPUTS

    messages = []

    def logger(component, instance, status, category, message):
        messages.append(message.decode())

    names = ["wave.elevation", *(p.name for p in EXCITATION_OUTPUTS)]
    res = simulate_fmu(
        str(platform_fmu),
        stop_time=t_end,
        step_size=0.05,
        output_interval=0.05,
        start_values={"simulation.duration_s": duration_s},
        output=names,
        logger=logger,
        debug_logging=True,
    )
    return np.column_stack([res[n] for n in names]), messages


@needs_platform
def test_platform_fmu_sea_does_not_depend_on_the_run_duration(platform_fmu):
    """simulation.duration_s of 300, 900 and 8000 s: the same wave elevation and
    excitation at every step of the first minute, bit for bit (the record is fixed by
    the seed and the sea state, the same numbers in the same order whatever the
    duration); only the run longer than the 7200 s record is warned about."""
    from platform_unit.waves import DEFAULT_RECORD_S

    base, quiet = _platform_fmu_waves(platform_fmu, 300.0, 60.0)
    assert np.ptp(base[:, 0]) > 0.1  # waves are on
    for duration in (900.0, 8000.0):
        got, messages = _platform_fmu_waves(platform_fmu, duration, 60.0)
        assert np.array_equal(got, base), duration
        warned = [m for m in messages if "longer than its wave record" in m]
        assert len(warned) == (duration > DEFAULT_RECORD_S), (duration, messages)
    assert not any("longer than its wave record" in m for m in quiet)


@needs_platform
def test_two_fmus_in_one_process_do_not_collide(kite_fmu, platform_fmu):
    """Kite and platform loaded together, coupled Gauss-Seidel (platform first)."""
    import sys as _sys

    h = 0.05
    with (
        open_slave(kite_fmu, "kite") as (kite, kvr),
        open_slave(platform_fmu, "platform", {"simulation.duration_s": 600.0}) as (plat, pvr),
    ):
        exit_names = [f"exit_point.{c}" for c in ("x", "y", "z", "vx", "vy", "vz")]
        force_names = [f"tether_force.{a}" for a in "xyz"]
        force = kite.getReal([kvr[n] for n in force_names])
        for k in range(200):
            plat.setReal([pvr[n] for n in force_names], force)
            plat.doStep(k * h, h)
            e = plat.getReal([pvr[n] for n in exit_names])
            kite.setReal([kvr[n] for n in exit_names], e)
            kite.doStep(k * h, h)
            force = kite.getReal([kvr[n] for n in force_names])
        assert force[0] > 1e5
        assert plat.getReal([pvr["platform.surge"]])[0] > 0.0  # pulled downwind
    assert "awe_kite_fmi_support" in _sys.modules and "spar_platform_fmi_support" in _sys.modules
    assert _sys.modules["awe_kite_slave"].AWEKite is not None
    assert _sys.modules["spar_platform_slave"].SparPlatform is not None


@needs_platform
def test_builtin_parameters_exist_in_the_fmus(kite_fmu, platform_fmu):
    from fmpy import read_model_description

    from orchestrator.interop.fmu_build import builtin_parameters
    from orchestrator.scenario.model import scenario_from_data

    scenario = scenario_from_data({})
    for unit, path in (("kite", kite_fmu), ("platform", platform_fmu)):
        params = {
            v.name: v
            for v in read_model_description(str(path)).modelVariables
            if v.causality == "parameter"
        }
        values = builtin_parameters(unit, scenario, 900.0)
        assert values and set(values) <= set(params), set(values) - set(params)


@needs_platform
def test_prepared_host_compiles_nothing_inside_the_fmus(fmus, tmp_path):
    """After prepare_host() the FMUs use the host's compiled kernels: a coupled run through
    both FMUs adds no compiled signature (no in-memory compile inside pythonfmu calls,
    where numba's cache must not be used)."""
    script = tmp_path / "run.py"
    script.write_text(
        "import json, sys\n"
        "from numba.core.dispatcher import Dispatcher\n"
        "from orchestrator.interop.fmu_build import prepare_host\n"
        "import kite_unit.dynamics as d, platform_unit.kernel as k\n"
        "prepare_host()\n"
        "def sigs():\n"
        "    return {f'{m.__name__}.{n}': len(v.signatures) for m in (d, k)\n"
        "            for n, v in vars(m).items() if isinstance(v, Dispatcher)}\n"
        "before = sigs()\n"
        "from orchestrator.runs.coupled import simulate_coupled\n"
        "from orchestrator.scenario.model import load_scenario\n"
        "s = load_scenario(sys.argv[1], ['simulation.duration_s=2', 'coupling.step_s=0.05'])\n"
        "r = simulate_coupled(s)\n"
        "after = sigs()\n"
        "print(json.dumps({'new': sorted(n for n in after if after[n] != before[n]),"
        " 'steps': r['stats'].steps}))\n"
    )
    env = dict(os.environ, AWE_COSIM_FMU_DIR=str(fmus["AWEKite"].parent))
    result = _run_python([script, ROOT / "scenarios" / "wave_a_L900.yaml"], env, tmp_path)
    assert result["steps"] == 40
    assert result["new"] == []


def test_installed_layout_builds_fmus_from_the_packaged_slave_scripts(tmp_path):
    """A wheel installs the slave scripts (fmus/) as orchestrator/fmu_sources (pyproject);
    in that layout the FMUs are built from there into the user cache, not site-packages."""
    tomllib = pytest.importorskip("tomllib")
    config = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["tool"]
    assert "orchestrator.fmu_sources" in config["setuptools"]["packages"]
    assert config["setuptools"]["package-dir"]["orchestrator.fmu_sources"] == "fmus"
    site = tmp_path / "site"
    for package in ("kite_unit", "platform_unit", "orchestrator"):
        shutil.copytree(
            ROOT / package, site / package, ignore=shutil.ignore_patterns("__pycache__")
        )
    scripts = site / "orchestrator" / "fmu_sources"
    scripts.mkdir()
    data = config["setuptools"]["package-data"]["orchestrator.fmu_sources"]  # the C loader
    for pattern in ("*.py", *data):
        for script in (ROOT / "fmus").glob(pattern):
            shutil.copy2(script, scripts / script.name)
    code = (
        "import json\n"
        "import orchestrator.interop.fmu_build as fb\n"
        "paths = fb.ensure_fmus(names=['AWEKite'], prepare=False)\n"
        "print(json.dumps({'src': str(fb.fmu_source_dir()), 'fmu': str(paths['AWEKite'])}))\n"
    )
    env = dict(os.environ, PYTHONPATH=str(site), XDG_CACHE_HOME=str(tmp_path / "cache"))
    env.pop("AWE_COSIM_FMU_DIR", None)
    result = _run_python(["-c", code], env, tmp_path)
    assert Path(result["src"]) == scripts
    fmu = Path(result["fmu"])
    assert fmu.is_file() and fmu.parent == tmp_path / "cache" / "offshore-awe-cosim" / "fmus"
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(fmu)) == []


# ---------------------------------------------------------------------- robustness
@needs_platform
def test_platform_off_grid_steps_warn_once_and_do_not_drift(platform_fmu, capfd):
    """fmpy's default communication step (stop time / 500) is not a multiple of the
    platform's internal step: one FMI warning, nothing per step on stderr, and the outputs
    at the points on the internal grid are those of the in-process model."""
    from fmpy import simulate_fmu

    messages = []

    def logger(component, instance, status, category, message):
        messages.append(message.decode())

    t_end = 2.0  # communication step 0.004 s; internal step 0.05 s
    res = simulate_fmu(
        str(platform_fmu),
        stop_time=t_end,
        step_size=0.05,
        start_values={"simulation.duration_s": 300.0},
        output=["exit_point.x", "exit_point.z"],
        logger=logger,
        debug_logging=True,
    )
    err = capfd.readouterr().err
    assert "not a multiple" not in err
    warnings = [m for m in messages if "not a multiple" in m]
    assert len(warnings) == 1 and "whole internal steps" in warnings[0]
    from platform_unit.cummins import CumminsModel
    from platform_unit.parameters import PlatformParameters, WaveParameters

    model = CumminsModel(PlatformParameters(), WaveParameters())
    dt = model.dt
    ref = {0: model.outputs().exit_point.copy()}
    for k in range(1, round(t_end / dt) + 1):
        ref[k] = model.step(dt, (0.0, 0.0, 0.0)).exit_point.copy()
    # the output at each communication point is that of the last internal step before it
    for t, x, z in zip(res["time"], res["exit_point.x"], res["exit_point.z"], strict=True):
        k = int(np.floor(t / dt + 1e-6))
        np.testing.assert_allclose([x, z], ref[k][[0, 2]], rtol=1e-12, atol=1e-15)


def relative_difference(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Per column: max |a - b| over max |b|, the latter at least 1e-6 of the largest value
    of all columns (a column that is round-off, like the sway without a side force, is
    compared at the scale of the others)."""
    peak = np.abs(b).max(axis=0)
    return np.abs(a - b).max(axis=0) / np.maximum(peak, 1e-6 * peak.max())


#: A blocker of numba for a fresh interpreter (the kernels then run as plain Python).
NO_NUMBA = """
import importlib.abc, sys
class NoNumba(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name == "numba" or name.startswith("numba."):
            raise ModuleNotFoundError(f"No module named {name!r} (hidden)", name=name)
        return None
sys.meta_path.insert(0, NoNumba())
"""

UNITS_RUN = """
import json
import numpy as np
from kite_unit import _jit as kjit
from platform_unit import _jit as pjit
from kite_unit.unit import KiteUnit
from platform_unit.cummins import CumminsModel
from platform_unit.parameters import PlatformParameters, WaveParameters
e = (0.0, 0.0, 7.8475)
unit = KiteUnit()
unit.reset(e)
kite = [unit.step(0.05, e).tolist() for _ in range(200)]
model = CumminsModel(PlatformParameters(), WaveParameters())
platform = [model.step(0.05, (1.0e5, 0.0, 5.0e4)).exit_point.tolist() for _ in range(200)]
print(json.dumps({"numba": [kjit.HAVE_NUMBA, pjit.HAVE_NUMBA], "kite": kite,
                  "platform": platform}))
"""


def test_units_run_without_numba(tmp_path):
    """With numba hidden both units run their kernels as plain Python and give the compiled
    kernels' outputs to round-off (10 s of kite flight, 10 s of platform motion)."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    plain = _run_python(["-c", NO_NUMBA + UNITS_RUN], env, tmp_path)
    compiled = _run_python(["-c", UNITS_RUN], env, tmp_path)
    assert plain["numba"] == [False, False] and compiled["numba"] == [True, True]
    for key in ("kite", "platform"):
        a, b = np.array(plain[key]), np.array(compiled[key])
        assert np.all(relative_difference(a, b) < 1e-9), key


FMU_RUN = """
import json, sys
from fmpy import simulate_fmu
messages = []
def logger(component, instance, status, category, message):
    messages.append(message.decode())
try:
    res = simulate_fmu(sys.argv[1], stop_time=5.0, output_interval=0.05, output=sys.argv[2:],
                       logger=logger)
    rows = [list(map(float, r)) for r in res]
except Exception as exc:
    rows = None
    messages.append(f"exception: {exc}")
print(json.dumps({"rows": rows, "messages": messages}))
"""


@pytest.mark.slow
def test_the_fmus_in_a_fresh_environment_without_numba(fmus, tmp_path):
    """A virtual environment with only fmpy, pythonfmu and numpy (then scipy), not this
    project: the platform first names the missing scipy and what to install; then both
    FMUs run (interpreted kernels, one warning each) and give the outputs they give here."""
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    python = venv / "bin" / "python"
    pip = [str(python), "-m", "pip", "install", "-q", "--disable-pip-version-check"]
    subprocess.run([*pip, "fmpy", "pythonfmu", "numpy"], check=True, timeout=900)
    env = {"PATH": os.environ.get("PATH", ""), "OPENBLAS_NUM_THREADS": "1"}
    script = tmp_path / "run.py"
    script.write_text(FMU_RUN)
    outputs = {
        "AWEKite": ["tether_force.x", "tether_force.z", "kite.theta"],
        "SparPlatform": ["exit_point.x", "exit_point.z", "platform.surge"],
    }

    def run(python_exe: Path, name: str) -> dict:
        proc = subprocess.run(
            [str(python_exe), str(script), str(fmus[name]), *outputs[name]],
            capture_output=True,
            text=True,
            env=env,
            cwd=tmp_path,
            timeout=900,
            check=True,
        )
        return json.loads(proc.stdout.strip().splitlines()[-1])

    missing = run(python, "SparPlatform")
    assert missing["rows"] is None
    text = "\n".join(missing["messages"])
    assert "lacks scipy" in text and "pip install 'scipy" in text, text
    subprocess.run([*pip, "scipy"], check=True, timeout=900)
    for name in outputs:
        fresh = run(python, name)
        here = run(Path(sys.executable), name)
        assert fresh["rows"] is not None, fresh["messages"]
        assert sum("numba is not installed" in m for m in fresh["messages"]) == 1
        a, b = np.array(fresh["rows"]), np.array(here["rows"])
        assert a.shape == b.shape
        assert np.all(relative_difference(a, b) < 1e-9), name


def test_kept_parameter_values_follow_a_reset(kite_fmu):
    """The FMU's library answers reads of fixed parameters after initialisation itself;
    they are the values Python holds, mixed reads put every value in its place, and
    after fmi2Reset new parameter values are read, not the kept ones."""
    start = {"kite.tether_length_m": 800.0, "planner.name": "frequency_targeting"}
    with open_slave(kite_fmu, start_values=start) as (fmu, vr):
        names = ["tether_force.x", "kite.tether_length_m", "tether_force.z", "exit_point.z"]
        refs = [vr[n] for n in names]
        first = fmu.getReal(refs)  # asks Python, keeps the parameter
        again = fmu.getReal(refs)  # the parameter from the kept value
        assert first == again and first[1] == 800.0 and first[3] == EXIT_POINT[2]
        assert fmu.getReal([vr["kite.tether_length_m"]]) == [800.0]
        for _ in range(2):
            assert fmu.getString([vr["planner.name"]]) == [b"frequency_targeting"]
        fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.05)
        stepped = fmu.getReal(refs)
        assert stepped[1] == 800.0 and stepped[0] != first[0]  # the force moved on
        fmu.reset()
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.setReal([vr["kite.tether_length_m"]], [900.0])
        fmu.setString([vr["planner.name"]], ["baseline"])
        fmu.exitInitializationMode()
        assert fmu.getReal([vr["kite.tether_length_m"]]) == [900.0]
        assert fmu.getString([vr["planner.name"]]) == [b"baseline"]
