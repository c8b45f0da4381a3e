"""A non-Python host: ``tests/host/host.c`` loads an FMU's shared library with dlopen,
instantiates it, sets inputs, steps it and reads its outputs.

First on the C platform FMU (no Python anywhere); then on a plain pythonfmu FMU, which
needs libpython preloaded, PYTHONHOME / PYTHONPATH and ``OPENBLAS_NUM_THREADS=1``; then on
the builtin ``AWEKite.fmu`` and ``SparPlatform.fmu``, whose loader library needs none of
that: they run with an empty environment (``docs/interoperability.md``).
"""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "thirdparty"))

pytestmark = [
    pytest.mark.fmu,
    pytest.mark.skipif(
        shutil.which("gcc") is None or not sys.platform.startswith("linux"),
        reason="needs gcc on Linux",
    ),
]


@pytest.fixture(scope="module")
def host(tmp_path_factory) -> Path:
    from build import fmi_headers

    exe = tmp_path_factory.mktemp("host") / "host"
    cmd = ["gcc", "-std=c99", "-D_GNU_SOURCE", "-Wall", "-Wextra", "-O2"]
    cmd += [f"-I{fmi_headers()}", str(ROOT / "tests" / "host" / "host.c"), "-o", str(exe), "-ldl"]
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    assert proc.returncode == 0, proc.stderr
    return exe


def run_host(
    exe: Path,
    fmu: Path,
    step: float,
    n_steps: int,
    sets: dict[str, float],
    gets: list[str],
    *,
    env: dict[str, str] | None = None,
    fast_exit: bool = False,
) -> np.ndarray:
    """Extract ``fmu``, run the host on its library, return the CSV rows."""
    from fmpy import extract, read_model_description

    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzip = Path(extract(str(fmu)))
    ident = md.coSimulation.modelIdentifier
    lib = unzip / "binaries" / "linux64" / f"{ident}.so"
    args = [str(exe), str(lib), md.guid, (unzip / "resources").as_uri(), repr(step), str(n_steps)]
    for name, value in sets.items():
        args += ["set", f"{vr[name]}={value!r}"]
    for name in gets:
        args += ["get", str(vr[name])]
    if fast_exit:
        args.append("fast-exit")
    proc = subprocess.run(args, capture_output=True, text=True, env=env, check=False, timeout=300)
    shutil.rmtree(unzip, ignore_errors=True)
    assert proc.returncode == 0, f"host exited with {proc.returncode}:\n{proc.stderr[-3000:]}"
    return np.loadtxt(proc.stdout.splitlines(), delimiter=",", ndmin=2)


def test_c_host_runs_the_c_platform_fmu(tmp_path, host):
    from build import build_fmu

    fmu = build_fmu(tmp_path)
    m, c, k = 1.71e6, 1.2034e5, 2.7e4
    rows = run_host(
        host, fmu, 0.5, 400, {"F_x_kN": 100.0, "F_z_kN": 50.0}, ["surge_mm", "pos_z_mm"]
    )
    t = rows[:, 0]
    assert t[-1] == 200.0
    wn, zeta = math.sqrt(k / m), c / (2 * math.sqrt(k * m))
    s, wd = zeta * wn, wn * math.sqrt(1 - zeta**2)
    exact = 1e5 / k * (1 - np.exp(-s * t) * (np.cos(wd * t) + s / wd * np.sin(wd * t)))
    assert np.allclose(rows[:, 1], 1000 * exact, rtol=0, atol=1e-6)
    assert rows[-1, 2] == pytest.approx(7847.5 + 1000 * 5e4 / 7.897e5, rel=1e-3)


def python_fmu_environment() -> dict[str, str]:
    """What a C host needs to run a pythonfmu FMU (docs/interoperability.md)."""
    libdir = sysconfig.get_config_var("LIBDIR")
    ldlib = sysconfig.get_config_var("LDLIBRARY")
    libpython = Path(libdir) / ldlib
    if not libpython.is_file():
        pytest.skip(f"no shared libpython at {libpython}")
    env = dict(os.environ)
    env["LD_PRELOAD"] = str(libpython)
    env["PYTHONHOME"] = sys.base_prefix
    env["PYTHONPATH"] = os.pathsep.join(p for p in sys.path if p and Path(p).is_dir())
    env["OPENBLAS_NUM_THREADS"] = "1"
    return env


def test_c_host_runs_a_pythonfmu_fmu(tmp_path, host):
    from pythonfmu.builder import FmuBuilder

    fmu = FmuBuilder.build_FMU(ROOT / "tests" / "host" / "interop_probe_slave.py", dest=tmp_path)
    env = python_fmu_environment()
    rows = run_host(host, Path(fmu), 0.1, 50, {"u": 2.0}, ["y"], env=env, fast_exit=True)
    assert rows[-1, 0] == pytest.approx(5.0)
    assert np.allclose(rows[:, 1], 2.0 * rows[:, 0], atol=1e-12)
    # without libpython preloaded the library cannot even be loaded
    env.pop("LD_PRELOAD")
    from fmpy import extract, read_model_description

    md = read_model_description(str(fmu))
    unzip = Path(extract(str(fmu)))
    lib = unzip / "binaries" / "linux64" / "InteropProbe.so"
    args = [str(host), str(lib), md.guid, (unzip / "resources").as_uri(), "0.1", "1"]
    proc = subprocess.run(args, capture_output=True, text=True, env=env, check=False)
    shutil.rmtree(unzip, ignore_errors=True)
    assert proc.returncode == 2
    assert "undefined symbol" in proc.stderr


def builtin_fmu(tmp_path_factory, name: str) -> Path:
    """The builtin FMU ``name`` (built once per test session), or skip."""
    fmu_build = pytest.importorskip(
        "orchestrator.interop.fmu_build", reason="the builtin FMUs are not on this branch yet"
    )
    fmus = fmu_build.ensure_fmus(tmp_path_factory.getbasetemp() / "builtin_fmus")
    if name not in fmus:
        pytest.skip(f"{name}.fmu is not available yet")
    return Path(fmus[name])


#: The environment of the builtin FMUs in the C host: none (the loader in the FMU's
#: binary finds libpython, the standard library and the site-packages itself).
NO_ENVIRONMENT: dict[str, str] = {}


def test_c_host_runs_the_kite_fmu(tmp_path_factory, host):
    from fmpy import simulate_fmu

    fmu = builtin_fmu(tmp_path_factory, "AWEKite")
    names = ["tether_force.x", "tether_force.z", "kite.theta"]
    # a normal exit (the host returns from main): the loader keeps the interpreter's
    # shutdown from crashing (docs/interoperability.md)
    rows = run_host(host, fmu, 0.05, 200, {}, names, env=NO_ENVIRONMENT)
    ref = simulate_fmu(str(fmu), stop_time=10.0, step_size=0.05, output_interval=0.05, output=names)
    assert rows[-1, 0] == pytest.approx(10.0)
    assert len(ref) == len(rows)
    for j, name in enumerate(names, start=1):
        assert np.allclose(rows[:, j], ref[name], rtol=1e-12, atol=0), name
    assert 5e4 < rows[-1, 1] < 5e5  # a tether force of a few hundred kN


def test_c_host_runs_the_pythonfmu_platform(tmp_path_factory, host):
    fmu = builtin_fmu(tmp_path_factory, "SparPlatform")
    rows = run_host(
        host,
        Path(fmu),
        0.05,
        200,
        {"tether_force.x": 1.0e5},
        ["exit_point.x", "exit_point.z", "platform.surge"],
        env=NO_ENVIRONMENT,
    )
    assert rows[-1, 0] == pytest.approx(10.0)
    assert np.all(np.isfinite(rows[:, 1:]))
    assert rows[0, 2] == pytest.approx(7.8475, abs=0.05)
    assert rows[-1, 3] > rows[0, 3]  # pushed downwind by the force
    # the in-process model under the same held force (the FMU's default parameters)
    from platform_unit.cummins import CumminsModel
    from platform_unit.parameters import PlatformParameters, WaveParameters

    model = CumminsModel(PlatformParameters(), WaveParameters())
    out = model.outputs()
    ref = [[out.exit_point[0], out.exit_point[2], out.nu[0]]]
    for _ in range(200):
        out = model.step(0.05, (1.0e5, 0.0, 0.0))
        ref.append([out.exit_point[0], out.exit_point[2], out.nu[0]])
    np.testing.assert_allclose(rows[:, 1:], np.array(ref), rtol=1e-9, atol=1e-12)


def test_the_builtin_fmus_report_a_missing_python_library(tmp_path_factory, host, tmp_path):
    """Without the shared libpython the loader says what is missing (through the FMI
    logger, which the host prints) instead of failing to load."""
    import zipfile

    fmu = builtin_fmu(tmp_path_factory, "AWEKite")
    with zipfile.ZipFile(fmu) as z:
        info = json.loads(z.read("resources/build_info.json"))
    if "loader" not in info:
        pytest.skip("the FMU was built without the loader")
    # the loader of a libpython that does not exist: rename it in a copy of the library
    from fmpy import extract, read_model_description

    md = read_model_description(str(fmu))
    unzip = Path(extract(str(fmu)))
    lib = unzip / "binaries" / "linux64" / "AWEKite.so"
    data = lib.read_bytes()
    real = info["loader"]["libpython"].encode()
    fake = real.replace(b"libpython", b"libpythXn")
    soname = info["loader"]["soname"].encode()
    data = data.replace(real, fake).replace(
        b"\0" + soname + b"\0", b"\0" + soname.replace(b"libpython", b"libpythXn") + b"\0"
    )
    lib.write_bytes(data)
    args = [str(host), str(lib), md.guid, (unzip / "resources").as_uri(), "0.05", "1"]
    proc = subprocess.run(args, capture_output=True, text=True, env={}, check=False, timeout=60)
    shutil.rmtree(unzip, ignore_errors=True)
    assert proc.returncode != 0
    assert "cannot load the Python library" in proc.stderr, proc.stderr
