"""A completed run exits 0, every time (docs/reliability.md, rule (k)).

pythonfmu's library (0.7) releases its global Python state twice at the exit of any
process that loaded it: the C++ destructor of the global frees the state, then the
library's destructor function ``finalizePythonInterpreter`` decrements a count inside the
freed block. That write into the heap's free lists aborted about one coupled FMU run in
7 to 20 after its summary was printed ("corrupted double-linked list", exit 134), found
by whoever freed memory next (scipy's OpenBLAS joining its threads at the exit). The
loader of the builtin FMUs (``fmus/pythonfmu_loader.c``, item 6) and the master's FMU
slave (:func:`orchestrator.master.slaves.release_pythonfmu_state_at_exit`) release the
state once, from an exit handler that runs before both.

valgrind shows the write every time, whatever the heap's layout: the tests run a tiny
pythonfmu slave through the loader and through the master's FMU slave under valgrind
and look for any invalid access in pythonfmu's code. The native C FMUs run under
valgrind in the C test host. The figures' forked copy must leave without running the
parent's exit handlers. The slow test runs the short coupled run 200 times in process
and 200 times through the FMUs, with the environment as a user has it (no
``OPENBLAS_NUM_THREADS``), and wants exit code 0 from every run.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
COUPLED = ROOT / "scenarios" / "wave_a_L900.yaml"
#: Runs per backend of the slow test.
RUNS = 200

needs_valgrind = pytest.mark.skipif(
    shutil.which("valgrind") is None, reason="valgrind is not installed"
)
needs_gcc_on_linux = pytest.mark.skipif(
    shutil.which("gcc") is None or not sys.platform.startswith("linux"),
    reason="needs gcc on Linux",
)

#: A pythonfmu slave that imports nothing but pythonfmu (fast under valgrind).
TINY_SLAVE = '''
from pythonfmu import Fmi2Causality, Fmi2Slave, Real


class ExitProbe(Fmi2Slave):
    """y = t (an output and a step, nothing else)."""

    author = "offshore-awe-cosim tests"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.y = 0.0
        self.register_variable(Real("y", causality=Fmi2Causality.output))

    def do_step(self, current_time, step_size):
        self.y = current_time + step_size
        return True
'''

#: Instantiate the FMU library argv[1] (resources argv[2]) through ctypes, step it once,
#: free it, and end the process the usual way (exit handlers, library destructors).
CTYPES_HOST = """
import ctypes, sys
from fmpy import fmi2
lib = ctypes.CDLL(sys.argv[1])
cb = fmi2.fmi2CallbackFunctions()
cb.logger = fmi2.fmi2CallbackLoggerTYPE(lambda *a: None)
cb.allocateMemory = fmi2.fmi2CallbackAllocateMemoryTYPE(fmi2.calloc)
cb.freeMemory = fmi2.fmi2CallbackFreeMemoryTYPE(fmi2.free)
lib.fmi2Instantiate.restype = ctypes.c_void_p
lib.fmi2Instantiate.argtypes = [ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p,
                                ctypes.c_char_p, ctypes.c_void_p, ctypes.c_int, ctypes.c_int]
for name in ("fmi2EnterInitializationMode", "fmi2ExitInitializationMode",
             "fmi2Terminate", "fmi2FreeInstance"):
    getattr(lib, name).argtypes = [ctypes.c_void_p]
lib.fmi2DoStep.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int]
c = lib.fmi2Instantiate(b"probe", 1, b"", ("file://" + sys.argv[2]).encode(),
                        ctypes.addressof(cb), 0, 0)
assert c, "fmi2Instantiate failed"
assert lib.fmi2EnterInitializationMode(c) == 0
assert lib.fmi2ExitInitializationMode(c) == 0
assert lib.fmi2DoStep(c, 0.0, 0.1, 1) == 0
assert lib.fmi2Terminate(c) == 0
lib.fmi2FreeInstance(c)
print("freed", flush=True)
"""

#: The same through the master's FMU slave (fmpy) on the FMU argv[1].
SLAVE_HOST = """
import sys
from orchestrator.master.slaves import FMUSlave
s = FMUSlave(sys.argv[1], "probe")
s.setup(0.0, {})
s.initialize()
s.terminate()
print("freed", flush=True)
"""


def valgrind_errors(log: str, where: str | None = None) -> list[str]:
    """The error reports of a valgrind log (one string each); ``where``: only those
    whose stack or block history mentions it."""
    blocks, current = [], []
    for line in log.splitlines():
        body = re.sub(r"^==\d+== ?", "", line)
        if re.match(r"(Invalid|Conditional|Use of|Mismatched|Syscall|Source and)", body):
            current = [body]
            blocks.append(current)
        elif current and body.strip():
            current.append(body)
        else:
            current = []
    reports = ["\n".join(b) for b in blocks]
    return [r for r in reports if where is None or where in r]


def run_under_valgrind(args: list[str], tmp_path: Path, **kwargs) -> tuple[int, str, str]:
    """Run ``args`` under valgrind memcheck; return (exit code, stdout, valgrind log)."""
    log = tmp_path / "valgrind.log"
    cmd = ["valgrind", "--tool=memcheck", f"--log-file={log}", "--num-callers=20", *args]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=900, **kwargs)
    return proc.returncode, proc.stdout, log.read_text(errors="replace")


def _pythonfmu_library() -> Path:
    import pythonfmu

    lib = Path(pythonfmu.__file__).parent / "resources" / "binaries" / "linux64"
    return lib / "libpythonfmu-export.so"


def _probe_resources(tmp_path: Path) -> Path:
    res = tmp_path / "resources"
    res.mkdir()
    (res / "exit_probe_slave.py").write_text(TINY_SLAVE)
    (res / "slavemodule.txt").write_text("exit_probe_slave")
    return res


def _env() -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith(("OPENBLAS", "PYTHONMALLOC"))}
    env["PYTHONPATH"] = str(ROOT)
    return env


@needs_valgrind
@needs_gcc_on_linux
def test_the_loader_releases_pythonfmus_state_once_at_the_exit(tmp_path):
    from orchestrator.interop import fmu_build

    binaries = tmp_path / "binaries"
    binaries.mkdir()
    loader = binaries / "ExitProbe.so"
    if fmu_build.compile_loader(loader, 1, []) is None:
        pytest.skip("the loader cannot be built here (no shared libpython)")
    shutil.copy(_pythonfmu_library(), binaries / fmu_build.PYTHONFMU_LIBRARY)
    res = _probe_resources(tmp_path)
    host = [sys.executable, "-c", CTYPES_HOST, str(loader), str(res)]
    code, out, log = run_under_valgrind(host, tmp_path, env=_env())
    assert code == 0 and "freed" in out, log[-3000:]
    bad = valgrind_errors(log, "libpythonfmu-export")
    assert not bad, "pythonfmu's library touched invalid memory:\n" + "\n\n".join(bad)


@needs_valgrind
@pytest.mark.fmu
def test_the_fmu_slave_releases_pythonfmus_state_once_at_the_exit(tmp_path):
    from pythonfmu.builder import FmuBuilder

    script = tmp_path / "src" / "exit_probe_slave.py"
    script.parent.mkdir()
    script.write_text(TINY_SLAVE)
    fmu = FmuBuilder.build_FMU(script, dest=tmp_path)  # pythonfmu's library, no loader
    host = [sys.executable, "-c", SLAVE_HOST, str(fmu)]
    code, out, log = run_under_valgrind(host, tmp_path, env=_env())
    assert code == 0 and "freed" in out, log[-3000:]
    bad = valgrind_errors(log, "ExitProbe.so")
    assert not bad, "pythonfmu's library touched invalid memory:\n" + "\n\n".join(bad)


@needs_valgrind
@needs_gcc_on_linux
@pytest.mark.parametrize(
    ("name", "step", "sets", "gets"),
    [
        ("AWEKite", 0.05, {}, ["kite.theta", "tether_force.magnitude"]),
        (
            "SparPlatform",
            0.1,
            {"tether_force.x": 1e5, "tether_force.z": 5e4, "simulation.duration_s": 30.0},
            ["platform.surge", "wave.elevation"],
        ),
    ],
)
def test_native_fmus_make_no_invalid_access_under_valgrind(tmp_path, host, name, step, sets, gets):
    from fmpy import extract, read_model_description

    from orchestrator.interop.native_build import build_native_fmu

    fmu = build_native_fmu(name, tmp_path)
    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzip = Path(extract(str(fmu), unzipdir=str(tmp_path / "unzip")))
    lib = unzip / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"
    args = [str(host), str(lib), md.guid, (unzip / "resources").as_uri(), repr(step), "200"]
    for key, value in sets.items():
        args += ["set", f"{vr[key]}={value!r}"]
    for key in gets:
        args += ["get", str(vr[key])]
    code, out, log = run_under_valgrind(args, tmp_path, env={})
    assert code == 0, log[-3000:]
    assert len(out.splitlines()) == 201  # every communication point printed
    bad = valgrind_errors(log)
    assert not bad, f"{name}: invalid memory accesses:\n" + "\n\n".join(bad)
    assert re.search(r"ERROR SUMMARY: 0 errors", log), log[-2000:]


@pytest.fixture(scope="module")
def host(tmp_path_factory) -> Path:
    """The C test host (tests/host/host.c), compiled."""
    sys.path.insert(0, str(ROOT / "tests" / "thirdparty"))
    from build import fmi_headers

    exe = tmp_path_factory.mktemp("host") / "host"
    cmd = ["gcc", "-std=c99", "-D_GNU_SOURCE", "-O1", "-g", f"-I{fmi_headers()}"]
    cmd += [str(ROOT / "tests" / "host" / "host.c"), "-o", str(exe), "-ldl"]
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    assert proc.returncode == 0, proc.stderr
    return exe


FORKED = """
import atexit, os, sys
from orchestrator.runs.figures import _can_fork, draw_figures
log = sys.argv[1]
parent = os.getpid()

def note(text):
    with open(log, "a") as f:
        f.write(text + "\\n")

atexit.register(note, "exit handler in " + ("parent" if os.getpid() == parent else "child"))

class Figure:  # what a job returns: freed once written
    canvas = None
    def clear(self):
        pass

def job():
    note("drawn in " + ("parent" if os.getpid() == parent else "child"))
    return Figure()

assert _can_fork(), "no fork here"
draw_figures([job, job], keep=False, here=lambda: [job])
"""


@pytest.mark.skipif(
    not sys.platform.startswith("linux") or len(os.sched_getaffinity(0)) < 2,
    reason="the figures are drawn in a forked copy on Linux with two or more CPUs",
)
def test_the_figures_forked_copy_runs_none_of_the_parents_exit_code(tmp_path):
    log = tmp_path / "log.txt"
    proc = subprocess.run(
        [sys.executable, "-c", FORKED, str(log)],
        capture_output=True,
        text=True,
        timeout=300,
        env=_env(),
    )
    assert proc.returncode == 0, proc.stderr
    lines = log.read_text().splitlines()
    assert lines.count("drawn in child") == 2  # the copy drew the jobs
    assert lines.count("drawn in parent") == 1
    assert [x for x in lines if x.startswith("exit")] == ["exit handler in parent"]


@pytest.mark.slow
@pytest.mark.fmu
@pytest.mark.parametrize("backend", ["inprocess", "fmu"])
def test_every_completed_coupled_run_exits_0(tmp_path, backend):
    """:data:`RUNS` short coupled runs, each in a new process with the user's environment: each
    must complete and exit 0 (before the fix about one FMU run in 7 to 20 aborted after
    its summary)."""
    codes: dict[int, int] = {}
    failures = []
    for i in range(RUNS):
        out = tmp_path / "run"
        args = ["run", str(COUPLED), "--out", str(out), "--force"]
        args += ["--set", f"coupling.backend={backend}", "--set", "simulation.duration_s=300"]
        args += ["--set", "simulation.transient_s=200"]
        proc = subprocess.run(
            [sys.executable, "-m", "orchestrator.cli.main", *args],
            capture_output=True,
            text=True,
            timeout=900,
            env=_env(),
        )
        codes[proc.returncode] = codes.get(proc.returncode, 0) + 1
        status = json.loads((out / "summary.json").read_text())["status"]
        if status == "ok" and proc.returncode != 0:
            failures.append(f"run {i}: exit {proc.returncode}: {proc.stderr[-500:]}")
        assert status == "ok", proc.stderr[-2000:]
    assert not failures, f"exit codes {codes}:\n" + "\n".join(failures[:5])
