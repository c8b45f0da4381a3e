"""Speed of the FMUs in every host of the test matrix, side by side in one run.

Run: ``python benchmarks/bench_fmus.py [--duration 60] [--repeat 3]``. Wave A, L = 900 m,
H = 0.05 s, Jacobi with zero-order hold (the scheme of the exported SSP package). Each row
is one host running the FMUs of one flavour; the table prints, per row, the best and the
median real-time factor (simulated seconds per wall second) of ``--repeat`` runs and what
was timed:

* ``stepping``: the stepping loop only (set-up, loading, instantiation and initialisation
  excluded), as the master reports it;
* ``call``: the whole call (loading, instantiation and initialisation included), for hosts
  that do not expose their loop (``fmpy.simulate_fmu``, ``simulate_ssp``, the C host).

Rows are :class:`Row` records in :data:`ROWS` (a flavour, a host, a function returning
the seconds timed); another FMU flavour adds its own rows to the list. The native FMUs'
speeds in this master and in libcosim: ``bench_native_fmus.py``.
"""

from __future__ import annotations

import argparse
import dataclasses
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "scenarios" / "wave_a_L900.yaml"
H = 0.05


@dataclasses.dataclass(frozen=True)
class Row:
    """One host running one flavour's FMUs: ``run(ctx, duration)`` returns the seconds
    timed (``timed``: "stepping" or "call") for ``duration`` simulated seconds."""

    flavour: str
    host: str
    timed: str
    run: Callable[[dict, float], float]


# ---------------------------------------------------------------------- python flavour
def _scenario(duration: float, backend: str):
    from orchestrator.scenario.model import load_scenario

    return load_scenario(
        SCENARIO,
        [
            f"simulation.duration_s={duration}",
            "coupling.scheme=jacobi",
            f"coupling.step_s={H}",
            f"coupling.backend={backend}",
        ],
    )


def master(backend: str) -> Callable[[dict, float], float]:
    """This project's master (``simulate_coupled``): its stepping time."""

    def run(ctx: dict, duration: float) -> float:
        from orchestrator.runs.coupled import simulate_coupled

        r = simulate_coupled(_scenario(duration, backend))
        return r["wall_time_s"] - r["stats"].init_time_s

    return run


def python_ssp(ctx: dict, duration: float) -> Path:
    """The exported SSP package of the python flavour (built once per run)."""
    key = ("python_ssp", duration)
    if key not in ctx:
        from orchestrator.runs.export import export_scenario

        ctx[key] = export_scenario(_scenario(duration, "fmu"), ctx["tmp"] / f"py_{duration}.ssp")
    return ctx[key]


def libcosim(ssp_of: Callable[[dict, float], Path], observe: bool):
    """libcosim's fixed-step algorithm on the package; with ``observe`` a last-value
    observer (which reads every variable of every FMU at every step)."""

    def run(ctx: dict, duration: float) -> float:
        from libcosimpy.CosimExecution import CosimExecution
        from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
        from libcosimpy.CosimObserver import CosimObserver

        log_output_level(CosimLogLevel.WARNING)
        ex = CosimExecution.from_ssp_file(str(ssp_of(ctx, duration)), step_size=round(H * 1e9))
        if observe:
            ex.add_observer(CosimObserver.create_last_value())
        ex.step(1)  # instantiation and initialisation
        n = round(duration / H) - 1
        t0 = time.perf_counter()
        if not ex.step(n):
            raise RuntimeError("libcosim: a step failed")
        return time.perf_counter() - t0

    return run


def fmpy_ssp(ssp_of: Callable[[dict, float], Path]):
    """``fmpy.ssp.simulation.simulate_ssp`` (the whole call)."""

    def run(ctx: dict, duration: float) -> float:
        from orchestrator.interop.hosts import run_fmpy_ssp

        ssp = ssp_of(ctx, duration)
        t0 = time.perf_counter()
        run_fmpy_ssp(ssp, H, round(duration / H), {"kite": ["tether_force.x"]})
        return time.perf_counter() - t0

    return run


def python_fmus(ctx: dict) -> dict[str, Path]:
    if "python_fmus" not in ctx:
        from orchestrator.interop.fmu_build import ensure_fmus

        ctx["python_fmus"] = ensure_fmus(ctx["tmp"] / "python_fmus")
    return ctx["python_fmus"]


def simulate_fmu(fmus_of: Callable[[dict], dict[str, Path]], name: str):
    """``fmpy.simulate_fmu`` on one FMU alone (constant inputs; the whole call)."""

    def run(ctx: dict, duration: float) -> float:
        from fmpy import simulate_fmu as simulate

        t0 = time.perf_counter()
        simulate(str(fmus_of(ctx)[name]), stop_time=duration, output_interval=H)
        return time.perf_counter() - t0

    return run


def c_host(fmus_of: Callable[[dict], dict[str, Path]], name: str):
    """``tests/host/host.c`` on one FMU alone, with no environment variables (the whole
    process: loading libpython, numpy and the package, then the steps)."""

    def run(ctx: dict, duration: float) -> float:
        import fmpy
        from fmpy import extract, read_model_description

        exe = ctx["tmp"] / "host"
        if not exe.is_file():
            headers = Path(fmpy.__file__).resolve().parent / "c-code"
            src = ROOT / "tests" / "host" / "host.c"
            cmd = ["gcc", "-std=c99", "-D_GNU_SOURCE", "-O2", f"-I{headers}", str(src)]
            subprocess.run([*cmd, "-o", str(exe), "-ldl"], check=True)
        fmu = fmus_of(ctx)[name]
        md = read_model_description(str(fmu))
        unzip = Path(extract(str(fmu)))
        lib = unzip / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"
        args = [str(exe), str(lib), md.guid, (unzip / "resources").as_uri(), repr(H)]
        args += [str(round(duration / H))]
        t0 = time.perf_counter()
        subprocess.run(args, check=True, env={}, stdout=subprocess.DEVNULL)
        elapsed = time.perf_counter() - t0
        shutil.rmtree(unzip, ignore_errors=True)
        return elapsed

    return run


ROWS: list[Row] = [
    Row("-", "in-process loop (no FMUs)", "stepping", master("inprocess")),
    Row("python", "this master", "stepping", master("fmu")),
    Row("python", "libcosim", "stepping", libcosim(python_ssp, observe=False)),
    Row("python", "libcosim, last-value observer", "stepping", libcosim(python_ssp, True)),
    Row("python", "fmpy simulate_ssp", "call", fmpy_ssp(python_ssp)),
    Row("python", "fmpy simulate_fmu, AWEKite alone", "call", simulate_fmu(python_fmus, "AWEKite")),
    Row(
        "python",
        "fmpy simulate_fmu, SparPlatform alone",
        "call",
        simulate_fmu(python_fmus, "SparPlatform"),
    ),
    Row("python", "C host, AWEKite alone", "call", c_host(python_fmus, "AWEKite")),
    Row("python", "C host, SparPlatform alone", "call", c_host(python_fmus, "SparPlatform")),
]


def available(row: Row) -> str | None:
    """Why a row cannot run here, or None."""
    import importlib.util

    if "libcosim" in row.host and importlib.util.find_spec("libcosimpy") is None:
        return "libcosimpy not installed"
    if "C host" in row.host and (shutil.which("gcc") is None or sys.platform != "linux"):
        return "needs gcc on Linux"
    return None


def main() -> None:
    """Print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=60.0, help="simulated time [s]")
    parser.add_argument("--repeat", type=int, default=3, help="runs per row (best, median)")
    parser.add_argument("--only", default="", help="run only rows whose host contains this")
    args = parser.parse_args()
    from orchestrator.interop.fmu_build import prepare_host

    prepare_host()  # the numba kernels of the in-process units, compiled once
    with tempfile.TemporaryDirectory(prefix="bench_fmus_") as tmp:
        ctx: dict = {"tmp": Path(tmp)}
        print(f"wave A, L = 900 m, H = {H} s, jacobi ZOH, {args.duration:g} s simulated")
        print(f"{'flavour':8} {'host':40} {'timed':9} {'best':>8} {'median':>8}")
        for row in ROWS:
            if args.only not in row.host:
                continue
            reason = available(row)
            if reason:
                print(f"{row.flavour:8} {row.host:40} {'-':9} skipped: {reason}")
                continue
            row.run(ctx, min(args.duration, 5.0))  # warm: builds, exports, caches
            rtf = [args.duration / row.run(ctx, args.duration) for _ in range(args.repeat)]
            print(
                f"{row.flavour:8} {row.host:40} {row.timed:9} {max(rtf):7.0f}x "
                f"{statistics.median(rtf):7.0f}x",
                flush=True,
            )


if __name__ == "__main__":
    main()
