"""The native FMUs against the reference implementation, the Python units.

Each native FMU is driven through fmpy with the inputs its Python unit received in a
coupled run of the Python units (kite_unit.KiteUnit and platform_unit.CumminsModel,
Gauss-Seidel at the scenario's step, platform first). Both native FMUs are compiled from
their unit's own numba kernels (the platform's wave realisation included): their outputs
are bit for bit those of the unit, and of the pythonfmu FMU fed the same inputs. Wave A
and wave B, both planners; the platform also without viscous drag and with drag in still
water. Then 600 s coupled runs of this master on the native FMUs against the in-process units: every
summary metric within 1e-6 (a few seconds each). The reeling
kite: the native AWEKite against the Python unit over the inputs of a short pumping cycle,
and in this master with the builtin winch (bit for bit).
"""

from __future__ import annotations

import dataclasses
import json
import os
import shutil
import subprocess
import venv
from pathlib import Path

import numpy as np
import pytest
from fmu_helpers import Fmu, kept_callbacks

from kite_unit import ports as kp
from kite_unit.unit import KiteUnit
from orchestrator.interop.fmu_build import builtin_parameters
from orchestrator.interop.native_build import build_native_fmu
from orchestrator.scenario.model import load_scenario
from platform_unit import ports as pp
from platform_unit.cummins import CumminsModel

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = {
    "wave_a": ROOT / "scenarios/wave_a_L900.yaml",
    "wave_b": ROOT / "scenarios/wave_b_L900.yaml",
}
PLANNERS = ("baseline", "frequency_targeting")


def scenario(wave: str, planner: str = "baseline"):
    return load_scenario(SCENARIOS[wave], [f"planner.name={planner}"])


@pytest.fixture(scope="module")
def native_fmus(tmp_path_factory):
    """Native FMUs for each wave scenario (the platform's build-fixed parameters differ
    from the defaults: internal step 0.01 s)."""
    out = {}
    for wave in SCENARIOS:
        d = tmp_path_factory.mktemp(f"native_{wave}")
        sc = scenario(wave)
        out[wave] = {
            "AWEKite": build_native_fmu("AWEKite", d),
            "SparPlatform": build_native_fmu("SparPlatform", d, scenario=sc),
        }
    return out


def python_coupled_run(sc, duration_s: float):
    """The Python units coupled (Gauss-Seidel, platform first) at the scenario's step:
    the inputs and outputs of each unit at every step."""
    h = sc.coupling.step_s
    kite = KiteUnit(sc.kite, sc.controller, sc.planner)
    plat = CumminsModel(sc.platform, sc.waves)
    exit_state = plat.exit_state.copy()
    kite.reset(exit_state[:3], exit_state[3:])
    force = np.array(kite.tether_force(exit_state[:3])[1:])
    rec = {"kite_in": [], "kite_out": [], "plat_in": [], "plat_out": []}
    for _ in range(round(duration_s / h)):
        rec["plat_in"].append(force.copy())
        out = plat.step(h, force)
        row = [
            *plat.exit_state,
            *out.nu,
            *out.nu_dot,
            *out.mooring_force,
            out.wave_elevation,
            *out.excitation,
        ]
        rec["plat_out"].append(row)
        exit_state = plat.exit_state.copy()
        rec["kite_in"].append(exit_state.copy())
        # the exit point at the step start and its velocity over the step
        e0 = exit_state[:3] - exit_state[3:] * h
        krow = kite.step(h, e0, exit_state[3:]).copy()
        rec["kite_out"].append(krow)
        force = np.array(kite.tether_force(exit_state[:3])[1:])
    return {k: np.array(v) for k, v in rec.items()}, h


@pytest.fixture(scope="module")
def pythonfmu_fmus(tmp_path_factory):
    """The pythonfmu AWEKite and SparPlatform (the units in an embedded Python)."""
    from orchestrator.interop.fmu_build import ensure_fmus

    return ensure_fmus(tmp_path_factory.mktemp("pythonfmu"), names=["AWEKite", "SparPlatform"])


def platform_fmu_outputs(path, params, plat_in, h) -> np.ndarray:
    """A platform FMU's outputs (FMU_OUTPUTS order) fed the tether forces ``plat_in``."""
    plat = Fmu(path, params)
    vr_force = [plat.vr[p] for p in pp.TETHER_FORCE_PORTS]
    vr_out = [plat.vr[p.name] for p in pp.FMU_OUTPUTS]
    got = np.empty((plat_in.shape[0], len(vr_out)))
    for k, force in enumerate(plat_in):
        plat.fmu.setReal(vr_force, list(force))
        plat.fmu.doStep(k * h, h)
        got[k] = plat.fmu.getReal(vr_out)
    plat.close()
    return got


def kite_fmu_outputs(path, params, e_start, kite_in, h) -> np.ndarray:
    """A kite FMU's outputs fed the exit point of ``kite_in`` (position at the step end
    and velocity) at every step of ``h``."""
    kite = Fmu(path, params, e_start)
    vr_in = [kite.vr[p] for p in kp.EXIT_POINT_PORTS]
    vr_out = [kite.vr[p.name] for p in kp.OUTPUTS]
    got = np.empty((kite_in.shape[0], len(vr_out)))
    for k, e in enumerate(kite_in):
        kite.fmu.setReal(vr_in, [*(e[:3] - e[3:] * h), *e[3:]])
        kite.fmu.doStep(k * h, h)
        got[k] = kite.fmu.getReal(vr_out)
    kite.close()
    return got


def assert_bitwise_equal(got: np.ndarray, want: np.ndarray, names) -> None:
    """Every value of ``got`` is the same float64 as ``want``'s (first difference named)."""
    same = (got == want) | (np.isnan(got) & np.isnan(want))
    if not same.all():
        k, j = np.argwhere(~same)[0]
        raise AssertionError(
            f"{names[j]} differs at step {k}: {got[k, j]!r} != {want[k, j]!r} "
            f"({(~same).sum()} values differ)"
        )


@pytest.mark.parametrize("wave", list(SCENARIOS))
@pytest.mark.parametrize("planner", PLANNERS)
def test_native_fmus_equal_python_units_60s(native_fmus, pythonfmu_fmus, wave, planner):
    """60 s: every output of the native platform and kite, and of the pythonfmu platform
    and kite, bit for bit the unit's."""
    sc = scenario(wave, planner)
    duration = 60.0
    rec, h = python_coupled_run(sc, duration)

    out_names = [p.name for p in pp.FMU_OUTPUTS]
    assert len(out_names) == rec["plat_out"].shape[1]  # (the row above: FMU_OUTPUTS order)
    plat_params = builtin_parameters("platform", sc, duration)
    for path in (native_fmus[wave]["SparPlatform"], pythonfmu_fmus["SparPlatform"]):
        got = platform_fmu_outputs(path, plat_params, rec["plat_in"], h)
        assert_bitwise_equal(got, rec["plat_out"], out_names)
    # the mooring force is among the outputs compared, and it moves
    moor = [out_names.index(p) for p in pp.MOORING_FORCE_PORTS]
    assert np.all(np.ptp(rec["plat_out"][:, moor], axis=0) > 0.0)

    ref0 = CumminsModel(sc.platform, sc.waves).exit_state
    e_start = {name: ref0[i] for i, name in enumerate(kp.EXIT_POINT_PORTS)}
    params = builtin_parameters("kite", sc, duration)
    names = [p.name for p in kp.OUTPUTS]
    # the step's outputs are those at the exit point at the step end, as the unit's row
    native = kite_fmu_outputs(native_fmus[wave]["AWEKite"], params, e_start, rec["kite_in"], h)
    assert_bitwise_equal(native, rec["kite_out"], names)
    python = kite_fmu_outputs(pythonfmu_fmus["AWEKite"], params, e_start, rec["kite_in"], h)
    assert_bitwise_equal(python, rec["kite_out"], names)
    # the kite flew figure-eights (the comparison covers switching targets)
    assert np.ptp(rec["kite_out"][:, kp.COLUMN_INDEX["active_target"]]) == 2.0


# ---------------------------------------------------------------------- the FMUs as FMUs
@pytest.fixture(scope="module")
def default_fmus(tmp_path_factory):
    """Native FMUs with the default build-fixed parameters."""
    d = tmp_path_factory.mktemp("native_default")
    return {n: build_native_fmu(n, d) for n in ("AWEKite", "SparPlatform")}


@pytest.mark.parametrize("name", ["AWEKite", "SparPlatform"])
def test_native_fmus_validate(default_fmus, name):
    """fmpy's validation finds no problem in either model description."""
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(default_fmus[name])) == []


@pytest.mark.parametrize("name", ["AWEKite", "SparPlatform"])
def test_native_fmu_links_no_python(default_fmus, name):
    """Both FMUs, compiled from their unit's numba kernels, are binary only (no sources,
    no SourceFiles in the model description: the physics is not C). Neither binary
    links Python."""
    import zipfile

    with zipfile.ZipFile(default_fmus[name]) as z:
        files = set(z.namelist())
        lib = z.read(f"binaries/linux64/{name}.so")
        md = z.read("modelDescription.xml")
        info = json.loads(z.read("resources/build_info.json"))
    assert not any(f.startswith("sources/") for f in files) and b"SourceFiles" not in md
    assert info["compiled_from"] == f"{'kite' if name == 'AWEKite' else 'platform'}_unit.native_fmu"
    assert b"libpython" not in lib and b"Py_Initialize" not in lib


def test_native_fmu_state_round_trip(default_fmus):
    """fmi2GetFMUstate/SetFMUstate and the serialized state restore the kite exactly; a
    corrupted serialized state is refused."""
    kite = Fmu(default_fmus["AWEKite"], {})
    names = [p.name for p in kp.OUTPUTS]
    vrs = [kite.vr[n] for n in names]
    h = 0.05
    for k in range(100):
        kite.fmu.doStep(k * h, h)
    state = kite.fmu.getFMUstate()
    blob = kite.fmu.serializeFMUstate(state)
    for k in range(100, 160):
        kite.fmu.doStep(k * h, h)
    after = np.array(kite.fmu.getReal(vrs))
    kite.fmu.setFMUstate(state)
    for k in range(100, 160):
        kite.fmu.doStep(k * h, h)
    assert np.array_equal(np.array(kite.fmu.getReal(vrs)), after)
    restored = kite.fmu.deSerializeFMUstate(blob)
    kite.fmu.setFMUstate(restored)
    for k in range(100, 160):
        kite.fmu.doStep(k * h, h)
    assert np.array_equal(np.array(kite.fmu.getReal(vrs)), after)
    from fmpy.fmi1 import FMICallException

    bad = bytearray(blob)
    bad[0:8] = b"XXXXXXXX"
    with pytest.raises(FMICallException):
        kite.fmu.deSerializeFMUstate(bytes(bad))
    kite.fmu.freeFMUstate(state)
    kite.close()


def test_native_platform_refuses_other_build_fixed_parameters(default_fmus):
    """A build-fixed parameter set to another value fails the initialization with a
    message naming it (through the FMI logger)."""
    from fmpy import extract, read_model_description
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi2 import FMU2Slave

    path = str(default_fmus["SparPlatform"])
    md = read_model_description(path)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    d = extract(path)
    fmu = FMU2Slave(
        guid=md.guid, unzipDirectory=d, modelIdentifier="SparPlatform", instanceName="p"
    )
    messages = []
    fmu.instantiate(callbacks=kept_callbacks(messages))
    fmu.setupExperiment(startTime=0.0)
    fmu.setReal([vr["platform.internal_step_s"]], [0.02])
    fmu.enterInitializationMode()
    with pytest.raises(FMICallException):
        fmu.exitInitializationMode()
    text = "\n".join(messages)
    assert "platform.internal_step_s = 0.02" in text and "built for 0.05" in text
    fmu.freeInstance()
    shutil.rmtree(d, ignore_errors=True)


@pytest.mark.parametrize("blob", [np.zeros(40), np.array([1.0]), np.zeros(0)])
def test_native_platform_refuses_a_resource_blob_of_another_kind(default_fmus, tmp_path, blob):
    """resources/platform.bin replaced by a blob of another version, a blob shorter than
    its header or an empty file: the instantiation or the initialization fails with one
    message saying so (no crash)."""
    from fmpy import extract, read_model_description
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi2 import FMU2Slave

    path = str(default_fmus["SparPlatform"])
    md = read_model_description(path)
    d = extract(path, unzipdir=str(tmp_path / "unzip"))
    (Path(d) / "resources" / "platform.bin").write_bytes(blob.astype("<f8").tobytes())
    fmu = FMU2Slave(
        guid=md.guid, unzipDirectory=d, modelIdentifier="SparPlatform", instanceName="p"
    )
    messages = []
    # fmpy raises Exception for a failed instantiation, FMICallException for a call
    with pytest.raises(Exception, match=r"instantiate|fmi2ExitInitializationMode") as err:
        fmu.instantiate(callbacks=kept_callbacks(messages))
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
    assert err.type in (Exception, FMICallException)
    text = "\n".join(messages)
    assert "not those of this FMU" in text or "not a resource blob" in text, text


def _python_kite_fixed_exit(n_steps: int, h: float) -> np.ndarray:
    unit = KiteUnit()
    e = tuple(p.start for p in kp.INPUTS[:3])
    unit.reset(e)
    return np.array([unit.step(h, e).copy() for _ in range(n_steps)])


@pytest.mark.slow
def test_fresh_venv_with_only_fmpy_runs_the_native_fmus(default_fmus, tmp_path):
    """A new virtual environment with fmpy alone (no numpy of this project's choosing, no
    numba, not this project) simulates both native FMUs; the kite's result is bit for bit
    the Python unit's."""
    env_dir = tmp_path / "venv"
    venv.EnvBuilder(with_pip=True).create(env_dir)
    py = env_dir / "bin" / "python"
    pip = subprocess.run(
        [str(py), "-m", "pip", "install", "-q", "fmpy"], capture_output=True, text=True
    )
    if pip.returncode != 0:
        pytest.skip(f"pip install fmpy failed (no package index?): {pip.stderr[-500:]}")
    script = tmp_path / "run.py"
    script.write_text(
        "import sys, numpy as np\n"
        "from fmpy import simulate_fmu\n"
        "r = simulate_fmu(sys.argv[1], stop_time=10.0, step_size=0.05, output_interval=0.05,"
        " output=['kite.theta', 'tether_force.magnitude'])\n"
        "np.savetxt(sys.argv[3], np.column_stack([r['kite.theta'], r['tether_force.magnitude']]))\n"
        "p = simulate_fmu(sys.argv[2], stop_time=10.0, step_size=0.05, output_interval=0.05,"
        " start_values={'simulation.duration_s': 60.0}, output=['platform.heave'])\n"
        "print(len(p), float(np.abs(p['platform.heave']).max()))\n"
    )
    out = tmp_path / "kite.txt"
    env = {"PATH": os.environ.get("PATH", ""), "HOME": str(tmp_path)}
    proc = subprocess.run(
        [
            str(py),
            str(script),
            str(default_fmus["AWEKite"]),
            str(default_fmus["SparPlatform"]),
            str(out),
        ],
        capture_output=True,
        text=True,
        env=env,
        cwd=tmp_path,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    n, heave = proc.stdout.split()
    assert int(n) == 201 and float(heave) > 0.0
    got = np.loadtxt(out)[1:]
    want = _python_kite_fixed_exit(200, 0.05)
    cols = [kp.COLUMN_INDEX["theta_rad"], kp.COLUMN_INDEX["tether_force_N"]]
    assert np.array_equal(got, want[:, cols])  # (savetxt's %.18e round-trips a float64)


@pytest.mark.parametrize("record_s", [60.0, 60.01, 64 * 0.01 * 16])
def test_native_platform_wave_record_lengths(native_fmus, record_s):
    """The native platform's wave record is the Python realisation, bit for bit, for a
    record length with small prime factors (6000 samples: the mixed-radix transform of
    3000), one with a large prime factor (6002 samples: 3001 is prime, Bluestein) and a
    power of two (1024 samples)."""
    sc = scenario("wave_b")
    params = {**builtin_parameters("platform", sc, 60.0), "waves.record_length_s": record_s}
    fmu = Fmu(native_fmus["wave_b"]["SparPlatform"], params)
    ref = CumminsModel(
        sc.platform,
        dataclasses.replace(sc.waves, record_length_s=record_s),
    )
    names = ["wave.elevation", *(p.name for p in pp.EXCITATION_OUTPUTS)]
    vrs = [fmu.vr[n] for n in names]
    h = 0.05
    got, want = [], []
    for k in range(400):
        fmu.fmu.doStep(k * h, h)
        got.append(fmu.fmu.getReal(vrs))
        out = ref.step(h, (0.0, 0.0, 0.0))
        want.append([out.wave_elevation, *out.excitation])
    fmu.close()
    assert_bitwise_equal(np.array(got), np.array(want), names)


@pytest.mark.parametrize(
    "overrides",
    [
        ["platform.viscous_drag=false"],
        ["platform.drag_wave_kinematics=false"],
        ["waves.heading=30"],
    ],
    ids=["linear", "drag_in_still_water", "oblique_waves"],
)
def test_native_platform_equals_the_unit_without_drag_and_without_kinematics(tmp_path, overrides):
    """The linear platform (no viscous drag), the drag without the wave kinematics and
    waves at 30 degrees (X(omega) rotated, the drag's heading): the native FMU built for
    them gives the unit's outputs bit for bit (a tether force that moves, a caller step
    of five internal steps)."""
    sc = load_scenario(SCENARIOS["wave_b"], overrides)
    fmu = build_native_fmu("SparPlatform", tmp_path, scenario=sc)
    h, n = 0.05, 600
    t = h * np.arange(n)
    forces = np.column_stack([2e5 * np.sin(0.3 * t), 1e4 + 0 * t, 1e5 + 2e4 * np.cos(0.7 * t)])
    ref = CumminsModel(sc.platform, sc.waves)
    assert (ref.drag is None) == ("platform.viscous_drag=false" in overrides)
    want = []
    for f in forces:
        out = ref.step(h, f)
        want.append(
            [
                *ref.exit_state,
                *out.nu,
                *out.nu_dot,
                *out.mooring_force,
                out.wave_elevation,
                *out.excitation,
            ]
        )
    got = platform_fmu_outputs(fmu, builtin_parameters("platform", sc, 60.0), forces, h)
    assert_bitwise_equal(got, np.array(want), [p.name for p in pp.FMU_OUTPUTS])
    assert np.ptp(got[:, 9]) > 0.0  # the platform moved


def test_native_platform_state_round_trip(default_fmus):
    """fmi2GetFMUstate/SetFMUstate and the serialized state restore the platform exactly,
    also in a fresh instance (which realises its wave record from the restored
    parameters)."""
    plat = Fmu(default_fmus["SparPlatform"], {"simulation.duration_s": 60.0})
    vrs = [plat.vr[p.name] for p in pp.FMU_OUTPUTS]
    vr_force = [plat.vr[p] for p in pp.TETHER_FORCE_PORTS]
    h = 0.05
    plat.fmu.setReal(vr_force, [1e5, 0.0, 5e4])
    for k in range(100):
        plat.fmu.doStep(k * h, h)
    state = plat.fmu.getFMUstate()
    blob = plat.fmu.serializeFMUstate(state)
    for k in range(100, 160):
        plat.fmu.doStep(k * h, h)
    after = np.array(plat.fmu.getReal(vrs))
    plat.fmu.setFMUstate(state)
    for k in range(100, 160):
        plat.fmu.doStep(k * h, h)
    assert np.array_equal(np.array(plat.fmu.getReal(vrs)), after)
    plat.fmu.freeFMUstate(state)
    plat.close()
    # another seed: the restored parameters bring the first instance's record back
    fresh = Fmu(default_fmus["SparPlatform"], {"simulation.duration_s": 60.0, "waves.seed": 7})
    fresh.fmu.setFMUstate(fresh.fmu.deSerializeFMUstate(blob))
    for k in range(100, 160):
        fresh.fmu.doStep(k * h, h)
    assert np.array_equal(np.array(fresh.fmu.getReal(vrs)), after)
    fresh.close()


def test_native_platform_sea_does_not_depend_on_the_run_duration(native_fmus):
    """simulation.duration_s of 300, 900 and 8000 s: the native platform's wave elevation
    and excitation are the same at every step of the first 30 s, and those of the Python
    unit, which has no duration at all, bit for bit (the record is fixed by the seed and
    the sea state, realised by the same kernels)."""
    sc = scenario("wave_b")
    names = ["wave.elevation", *(p.name for p in pp.EXCITATION_OUTPUTS)]
    h, n = 0.05, 600
    runs = []
    for duration in (300.0, 900.0, 8000.0):
        fmu = Fmu(
            native_fmus["wave_b"]["SparPlatform"], builtin_parameters("platform", sc, duration)
        )
        vrs = [fmu.vr[x] for x in names]
        rows = []
        for k in range(n):
            fmu.fmu.doStep(k * h, h)
            rows.append(fmu.fmu.getReal(vrs))
        fmu.close()
        runs.append(np.array(rows))
    assert np.ptp(runs[0][:, 0]) > 0.5  # wave B is on
    for other in runs[1:]:
        assert np.array_equal(other, runs[0])
    ref = CumminsModel(sc.platform, sc.waves)
    want = []
    for _ in range(n):
        out = ref.step(h, (0.0, 0.0, 0.0))
        want.append([out.wave_elevation, *out.excitation])
    assert_bitwise_equal(runs[0], np.array(want), names)


def _summary_metrics(result, transient_s: float) -> dict[str, float]:
    from orchestrator.analysis import metrics as analysis
    from orchestrator.runs.coupled import platform_metrics

    cols = {c: result["data"][:, i] for i, c in enumerate(result["columns"])}
    t = cols["t_s"]
    out = analysis.tether_force_metrics(
        t,
        cols["tether_force_N"],
        cols["tether_force_y_N"],
        cols["phi_rad"],
        transient_s=transient_s,
    )
    window = analysis.steady_window(t, cols["phi_rad"], transient_s)
    out.update(platform_metrics(t, cols, window, out["tether_force_y_peak_kN"]))
    return {k: float(v) for k, v in out.items() if isinstance(v, float | int)}


@pytest.mark.parametrize("wave", list(SCENARIOS))
@pytest.mark.parametrize("planner", PLANNERS)
def test_native_fmus_in_the_master_600s_metrics(native_fmus, wave, planner):
    """600 s coupled runs: this master on the native FMUs against the in-process units
    (the numba kernels); every summary metric within 1e-6 relative (the yaw metrics, zero
    by the hull's symmetry, are rounding noise of 1e-16 rad in both: compared with an
    absolute 1e-12)."""
    from orchestrator.runs.coupled import simulate_coupled

    base = [f"planner.name={planner}", "simulation.duration_s=600"]
    ref = simulate_coupled(load_scenario(SCENARIOS[wave], [*base, "coupling.backend=inprocess"]))
    got = simulate_coupled(
        load_scenario(SCENARIOS[wave], [*base, "coupling.backend=fmu"]),
        fmu_paths=native_fmus[wave],
    )
    m_ref, m_got = _summary_metrics(ref, 200.0), _summary_metrics(got, 200.0)
    assert m_ref.keys() == m_got.keys() and len(m_ref) > 10
    for key, want in m_ref.items():
        assert m_got[key] == pytest.approx(want, rel=1e-6, abs=1e-12), key


# ---------------------------------------------------------------------- export, CLI
@pytest.mark.parametrize("tool", ["libcosim", "fmpy"])
def test_native_ssp_in_other_tools_matches_our_jacobi_run(tmp_path, native_fmus, tool):
    """``export --flavour native``: libcosim and fmpy's SSP simulator run the package with
    the native FMUs and agree with this master on the same FMUs (their conventions as in
    orchestrator.interop.hosts)."""
    import zipfile

    from orchestrator.interop.hosts import (
        relative_difference,
        run_fmpy_ssp,
        run_libcosim,
        run_master,
    )
    from orchestrator.interop.native_build import read_fixed_parameters
    from orchestrator.runs.coupled import build_system
    from orchestrator.runs.export import export_scenario

    if tool == "libcosim":
        pytest.importorskip("libcosimpy")
    sc = load_scenario(
        SCENARIOS["wave_a"],
        ["coupling.scheme=jacobi", "coupling.backend=fmu", "simulation.duration_s=30"],
    )
    ssp = export_scenario(sc, tmp_path / "wave_a.ssp", flavour="native")
    with zipfile.ZipFile(ssp) as z:
        z.extract("resources/SparPlatform.fmu", tmp_path)
    fixed = read_fixed_parameters(tmp_path / "resources" / "SparPlatform.fmu")
    assert fixed["platform.internal_step_s"] == 0.01  # built for the scenario
    h, n = 0.05, 600
    var = {
        "kite": ["kite.theta", "kite.phi", "tether_force.magnitude"],
        "platform": ["exit_point.x", "exit_point.y", "exit_point.z", "platform.pitch"],
    }
    system = build_system(sc, 30.0, fmu_paths=native_fmus["wave_a"])
    if tool == "libcosim":
        theirs = run_libcosim(ssp, h, n, var)
        ours = run_master(system, h, n, var)
    else:
        theirs = run_fmpy_ssp(ssp, h, n, var)
        ours = run_master(system, h, n, var, initial_inputs="zero")
    assert relative_difference(theirs, ours).max() < 1e-9


def test_cli_build_fmus_native(tmp_path, run_cli):
    """``build-fmus --native --scenario``: both FMUs, the platform built for the scenario;
    ``--scenario`` without ``--native`` is a usage error (exit 2)."""
    from orchestrator.interop.native_build import read_fixed_parameters

    code, out, _ = run_cli(
        "build-fmus", "--native", "--scenario", str(SCENARIOS["wave_b"]), "--out", str(tmp_path)
    )
    assert code == 0 and "SparPlatform" in out and "AWEKite" in out
    assert read_fixed_parameters(tmp_path / "SparPlatform.fmu")["platform.internal_step_s"] == 0.01
    code, _, err = run_cli("build-fmus", "--scenario", str(SCENARIOS["wave_b"]))
    assert code == 2 and "--native" in err


def test_cli_export_flavour(tmp_path, run_cli):
    """``export --flavour native`` packages the native FMUs: both binaries compiled from
    their unit's kernels (no sources)."""
    import zipfile

    out = tmp_path / "a.ssp"
    code, _, _ = run_cli(
        "export",
        str(SCENARIOS["wave_a"]),
        "--out",
        str(out),
        "--flavour",
        "native",
        "--set",
        "simulation.duration_s=30",
    )
    assert code == 0
    with zipfile.ZipFile(out) as z:
        z.extract("resources/AWEKite.fmu", tmp_path)
        z.extract("resources/SparPlatform.fmu", tmp_path)
    with zipfile.ZipFile(tmp_path / "resources" / "AWEKite.fmu") as z:
        assert "binaries/linux64/AWEKite.so" in z.namelist()
        assert "numba" in z.read("resources/build_info.json").decode()
    with zipfile.ZipFile(tmp_path / "resources" / "SparPlatform.fmu") as z:
        assert "binaries/linux64/SparPlatform.so" in z.namelist()
        assert not any(f.startswith("sources/") for f in z.namelist())
        assert "platform_unit.native_fmu" in z.read("resources/build_info.json").decode()


# ---------------------------------------------------------------------- reeling (pumping)
#: A short pumping cycle (as tests/test_pumping.py shortens it): 600 -> 630 m at 4 m/s, 4 s
#: transitions (depower over their halves), reel-in at 8 m/s, then reel-out again.
REEL_KITE = {"tether_length_m": 600.0, "wind_speed_m_s": 12.5}
# a speed-controlled short cycle (every phase in 28 s), the reel speeds given
REEL_WINCH = {
    "min_length_m": 600.0,
    "max_length_m": 630.0,
    "transition_time_s": 4.0,
    "reel_out_control": "speed",
    "reel_out_speed_m_s": 4.0,
    "reel_in_speed_m_s": 8.0,
}
REEL_DURATION_S = 28.0


def python_pumping_run(planner: str, duration_s: float = REEL_DURATION_S):
    """The Python kite and winch units coupled in process (winch first, at 0.05 s), the
    exit point fixed on the ground station: the kite's inputs (reel speed, depower) and
    outputs at every step, and the winch's phase."""
    from kite_unit.parameters import KiteParameters, PlannerParameters, WinchParameters
    from kite_unit.winch import WinchUnit

    h = 0.05
    kite = KiteUnit(KiteParameters(**REEL_KITE), planner=PlannerParameters(name=planner))
    winch = WinchUnit(WinchParameters(**REEL_WINCH))
    e = tuple(p.start for p in kp.INPUTS[:3])
    kite.reset(e)
    force = np.array(kite.tether_force(e))
    rec = {"reel": [], "kite_out": [], "phase": []}
    for _ in range(round(duration_s / h)):
        w = winch.step(h, np.array([*force, 0.0, 0.0, 0.0]))
        reel = (float(w[0]), float(w[2]))  # reel speed, depower
        row = kite.step(h, e, (0.0, 0.0, 0.0), *reel).copy()
        rec["reel"].append(reel)
        rec["kite_out"].append(row)
        rec["phase"].append(w[3])
        force = row[21:25]
    return {k: np.array(v) for k, v in rec.items()}, h


@pytest.mark.parametrize("planner", PLANNERS)
def test_native_kite_equals_python_kite_over_a_pumping_cycle(default_fmus, planner):
    """The native AWEKite fed the reel speed and depower history of a short pumping cycle
    of the Python kite and winch (reel-out, transition with depower, reel-in, transition,
    reel-out again): every output within 1e-9 of its scale. The FMU state saved while
    reeling restores the rest of the run exactly, also through serialization."""
    from kite_unit.parameters import KiteParameters

    rec, h = python_pumping_run(planner)
    assert {0.0, 1.0, 2.0, 3.0} <= set(np.unique(rec["phase"]))
    assert rec["reel"][:, 0].min() < -7.0 and rec["reel"][:, 1].max() == 1.0
    from orchestrator.interop.fmu_build import flatten_parameters

    params = {**flatten_parameters("kite", KiteParameters(**REEL_KITE)), "planner.name": planner}
    kite = Fmu(default_fmus["AWEKite"], params)
    vr_reel = [kite.vr[p] for p in kp.REELING_PORTS]
    names = [p.name for p in kp.OUTPUTS]
    vrs = [kite.vr[n] for n in names]
    n = rec["reel"].shape[0]
    got = np.empty((n, len(names)))
    middle = int(np.flatnonzero(rec["phase"] == 2.0)[0]) + 5  # reeling in, depowered
    for k in range(n):
        if k == middle:
            state = kite.fmu.getFMUstate()
            blob = kite.fmu.serializeFMUstate(state)
        kite.fmu.setReal(vr_reel, list(rec["reel"][k]))
        kite.fmu.doStep(k * h, h)
        got[k] = kite.fmu.getReal(vrs)
    assert_bitwise_equal(got, rec["kite_out"], names)
    for restored in (state, kite.fmu.deSerializeFMUstate(blob)):
        kite.fmu.setFMUstate(restored)
        for k in range(middle, n):
            kite.fmu.setReal(vr_reel, list(rec["reel"][k]))
            kite.fmu.doStep(k * h, h)
        assert np.array_equal(np.array(kite.fmu.getReal(vrs)), got[-1])
    kite.fmu.freeFMUstate(state)
    kite.close()
    # the retraction was flown: reeling in depowered, the kite pulls far less
    force = rec["kite_out"][:, kp.COLUMN_INDEX["tether_force_N"]]
    assert force[rec["phase"] == 2.0].mean() < 0.5 * force[rec["phase"] == 0.0].mean()


def test_native_kite_with_zero_reeling_inputs_is_the_fixed_length_kite(default_fmus):
    """Reel speed and depower set to 0 explicitly: bit for bit the native kite left alone."""
    a, b = Fmu(default_fmus["AWEKite"], {}), Fmu(default_fmus["AWEKite"], {})
    vr_reel = [b.vr[p] for p in kp.REELING_PORTS]
    vrs = [a.vr[p.name] for p in kp.OUTPUTS]
    for k in range(200):
        b.fmu.setReal(vr_reel, [0.0, 0.0])
        a.fmu.doStep(k * 0.05, 0.05)
        b.fmu.doStep(k * 0.05, 0.05)
    assert np.array_equal(np.array(a.fmu.getReal(vrs)), np.array(b.fmu.getReal(vrs)))
    a.close()
    b.close()


def test_native_kite_reeled_in_to_nothing_fails_the_step(default_fmus):
    """Reeling in past the drum (L <= 1 m) discards the step with the Python unit's message
    (through the FMI logger)."""
    from fmpy.fmi1 import FMICallException

    from kite_unit.parameters import KiteParameters

    e = tuple(p.start for p in kp.INPUTS[:3])
    unit = KiteUnit(KiteParameters(tether_length_m=5.0))
    unit.reset(e)
    with pytest.raises(RuntimeError) as python_error:
        unit.step(0.05, e, (0.0, 0.0, 0.0), -100.0, 0.0)
    kite = Fmu(default_fmus["AWEKite"], {"kite.tether_length_m": 5.0})
    kite.set("tether.reel_speed", -100.0)
    with pytest.raises(FMICallException):
        kite.fmu.doStep(0.0, 0.05)
    assert str(python_error.value) in "\n".join(kite.messages)  # "tether reeled in to 1.00 m"
    kite.close()


def pumping_system_run(kite_fmu: Path | None, planner: str, duration_s: float = 60.0):
    """The short pumping cycle in this master (Gauss-Seidel, winch first): the builtin
    winch with the builtin kite (``kite_fmu`` None) or with the native AWEKite."""
    from kite_unit.parameters import KiteParameters
    from orchestrator.interop.fmu_build import flatten_parameters
    from orchestrator.runs.system import simulate_system
    from orchestrator.scenario.system import system_from_data

    if kite_fmu is None:
        kite = {"name": "kite", "builtin": "kite"}
    else:
        params = flatten_parameters("kite", KiteParameters(**REEL_KITE))
        kite = {
            "name": "kite",
            "fmu": str(kite_fmu),
            "parameters": {**params, "planner.name": planner},
        }
    data = {
        "name": "pumping_native_kite",
        "kind": "system",
        "simulation": {"duration_s": duration_s},
        "kite": REEL_KITE,
        "planner": {"name": planner},
        "winch": REEL_WINCH,
        "units": [{"name": "winch", "builtin": "winch"}, kite],
        "connections": [
            {"from": "kite.tether_force.magnitude", "to": "winch.tether_force.magnitude"},
            *({"from": f"kite.tether_force.{c}", "to": f"winch.tether_force.{c}"} for c in "xyz"),
            {"from": "winch.winch.reel_speed", "to": "kite.tether.reel_speed"},
            {"from": "winch.winch.depower", "to": "kite.control.depower"},
        ],
        "coupling": {"scheme": "gauss_seidel", "step_s": 0.05, "sequence": ["winch", "kite"]},
        "output": {
            "record": [
                "winch.winch.tether_length",
                "winch.winch.reel_speed",
                "winch.winch.phase",
                "winch.winch.tether_power",
                "kite.tether_force.magnitude",
                "kite.kite.theta",
                "kite.kite.phi",
                "kite.kite.span",
            ]
        },
    }
    return simulate_system(system_from_data(data))


@pytest.mark.parametrize("planner", PLANNERS)
def test_native_kite_with_the_builtin_winch_in_the_master(default_fmus, planner):
    """60 s of the short pumping cycle (every phase, then reel-out again), the native kite
    with the builtin winch against both builtin units: every recorded series bit for bit
    (the native kite is the builtin kite's kernels compiled ahead of time)."""
    a = pumping_system_run(None, planner)
    b = pumping_system_run(default_fmus["AWEKite"], planner)
    assert a["columns"] == b["columns"]
    phase = a["data"][:, a["columns"].index("winch.winch.phase")]
    assert {0.0, 1.0, 2.0, 3.0} <= set(np.unique(phase))
    assert_bitwise_equal(b["data"], a["data"], a["columns"])


@pytest.mark.parametrize(
    ("params", "expected"),
    [
        (
            {"planner.target_minus[0]": 1.7},
            "planner: target_minus[0] = 1.7 rad: the elevation theta must lie in (0, pi/2)",
        ),
        (
            {"planner.target_plus[1]": -1.6},
            "planner: target_plus[1] = -1.6 rad: the azimuth phi must lie in (-pi/2, pi/2)",
        ),
        (
            {"planner.target_minus[1]": 0.5},
            "target_minus azimuth 0.5 must be below target_plus azimuth 0.4",
        ),
        (
            {"controller.sample_time_s": 0.015},
            "controller sample time 0.015 s is not a multiple of the internal step 0.01 s",
        ),
    ],
)
def test_native_kite_refuses_what_the_records_refuse(default_fmus, params, expected):
    """The set-up kernel repeats the planner record's own checks and the controller-sample
    check of the Python unit: the initialisation fails with the message, through the FMI
    logger (the Python side refuses the same values)."""
    from fmpy import extract, read_model_description
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi2 import FMU2Slave

    from kite_unit.parameters import ControllerParameters, PlannerParameters

    with pytest.raises(ValueError):
        planner = {"target_minus": [0.6, -0.4], "target_plus": [0.6, 0.4]}
        for name, value in params.items():
            if name.startswith("planner."):
                key, i = name[len("planner.") : -3], int(name[-2])
                planner[key][i] = value
        KiteUnit(
            controller=ControllerParameters(
                sample_time_s=params.get("controller.sample_time_s", 0.05)
            ),
            planner=PlannerParameters(**{k: tuple(v) for k, v in planner.items()}),
        )
    path = str(default_fmus["AWEKite"])
    md = read_model_description(path)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    d = extract(path)
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier="AWEKite", instanceName="k")
    messages = []
    fmu.instantiate(callbacks=kept_callbacks(messages))
    fmu.setupExperiment(startTime=0.0)
    for name, value in params.items():
        fmu.setReal([vr[name]], [value])
    fmu.enterInitializationMode()
    with pytest.raises(FMICallException):
        fmu.exitInitializationMode()
    assert expected in "\n".join(messages)
    fmu.freeInstance()
    shutil.rmtree(d, ignore_errors=True)


def test_native_kite_warns_once_about_a_step_that_is_not_a_multiple(default_fmus):
    """A caller step that is not a multiple of the internal step: one warning (as the
    Python unit's), then the steps go on."""
    kite = Fmu(default_fmus["AWEKite"], {})
    for k in range(3):
        kite.fmu.doStep(k * 0.025, 0.025)  # (fmpy raises on an error)
    text = "\n".join(kite.messages)
    assert text.count("step 0.025 s is not a multiple of the internal step 0.01 s") == 1
    assert "using 3 equal internal steps" in text
    kite.close()
