"""Per-step cost of the FMUs through fmpy with preallocated ctypes arguments, and the
speed of the native FMUs in this master and in libcosim.

Run: ``python benchmarks/bench_fmus.py [--steps N] [--h H]``. Builds (or reuses) the FMUs
with :func:`orchestrator.interop.fmu_build.ensure_fmus`, then times set inputs + doStep + get
outputs per communication step, the loop a master runs.

``python benchmarks/bench_fmus.py --native [--duration 600] [--repeat 3]``: the native FMUs
(built for wave A, L = 900 m) coupled at H = 0.05 s, side by side in one run: the
in-process loop (builtin units), this master on the native FMUs, and libcosim on the
exported native SSP (``CosimExecution.from_ssp_file``, fixed step; also in a process
confined to one CPU, ``os.sched_setaffinity``). Real-time factors of
the stepping only (set-up, instantiation and initialisation excluded; libcosim's first
step, which initialises, is excluded too); median and best of ``--repeat`` runs.
"""

from __future__ import annotations

import argparse
import ctypes
import logging
import shutil
import time

log = logging.getLogger(__name__)


def bench_kite(path, n_steps: int, h: float) -> dict[str, float]:
    """Seconds per step of AWEKite: setReal(6 inputs) + doStep + getReal(3 forces)."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave, fmi2Real, fmi2ValueReference

    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzipdir = extract(str(path))
    fmu = FMU2Slave(
        guid=md.guid, unzipDirectory=unzipdir, modelIdentifier="AWEKite", instanceName="kite"
    )
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    from kite_unit.ports import INPUTS, TETHER_FORCE_PORTS

    names_in = [p.name for p in INPUTS]
    names_out = list(TETHER_FORCE_PORTS)
    vin = (fmi2ValueReference * 6)(*[vr[n] for n in names_in])
    xin = (fmi2Real * 6)(*[p.start for p in INPUTS])
    vout = (fmi2ValueReference * 3)(*[vr[n] for n in names_out])
    xout = (fmi2Real * 3)()
    set_real, get_real, do_step, c = fmu.fmi2SetReal, fmu.fmi2GetReal, fmu.fmi2DoStep, fmu.component
    t0 = time.perf_counter()
    for k in range(n_steps):
        set_real(c, vin, 6, xin)
        do_step(c, k * h, h, 1)
        get_real(c, vout, 3, xout)
    dt = time.perf_counter() - t0
    # the physics alone, in process
    from kite_unit.unit import KiteUnit

    unit = KiteUnit()
    unit.reset((0.0, 0.0, 7.8475))
    t1 = time.perf_counter()
    for _ in range(n_steps):
        unit.step(h, (0.0, 0.0, 7.8475), (0.0, 0.0, 0.0))
    du = time.perf_counter() - t1
    fmu.terminate()
    fmu.freeInstance()
    shutil.rmtree(unzipdir, ignore_errors=True)
    return {
        "fmu_us_per_step": dt / n_steps * 1e6,
        "unit_us_per_step": du / n_steps * 1e6,
        "fx_end_N": xout[0],
    }


def _wave_a(duration: float, overrides: tuple[str, ...] = ()):
    from pathlib import Path

    from orchestrator.scenario.model import load_scenario

    root = Path(__file__).resolve().parents[1]
    return load_scenario(
        root / "scenarios" / "wave_a_L900.yaml",
        [f"simulation.duration_s={duration}", "coupling.step_s=0.05", *overrides],
    )


def _master_rtf(scenario, fmu_paths=None) -> tuple[float, float]:
    """Real-time factors of the stepping: by the wall clock, and by the CPU time (the
    stepping's wall time times the process's CPU share over the run: on a shared machine
    the process is not always running)."""
    from orchestrator.runs.coupled import simulate_coupled

    c0, w0 = time.process_time(), time.perf_counter()
    r = simulate_coupled(scenario, fmu_paths=fmu_paths)
    share = (time.process_time() - c0) / (time.perf_counter() - w0)
    stepping = r["wall_time_s"] - r["stats"].init_time_s
    rtf = scenario.simulation.duration_s / stepping
    return rtf, rtf / min(1.0, share)


def _libcosim_rtf(ssp, duration: float, h: float) -> tuple[float, float]:
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level

    log_output_level(CosimLogLevel.WARNING)
    ex = CosimExecution.from_ssp_file(str(ssp), step_size=round(h * 1e9))
    ex.step(1)  # initialisation (the wave realisation) and the first step
    n = round(duration / h) - 1
    c0, t0 = time.process_time(), time.perf_counter()
    if not ex.step(n):
        raise RuntimeError("libcosim: a step failed")
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    # CPU time of all its threads (the worker threads' waiting included)
    return n * h / wall, n * h / max(cpu, 1e-9)


_PINNED = """
import os, sys
os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
sys.path.insert(0, sys.argv[4])
from bench_fmus import _libcosim_rtf
print(*_libcosim_rtf(sys.argv[1], float(sys.argv[2]), float(sys.argv[3])))
"""


def _libcosim_pinned_rtf(ssp, duration: float, h: float) -> tuple[float, float]:
    """:func:`_libcosim_rtf` in a child process confined to one CPU (its worker threads
    then hand each step over on one core instead of waking another)."""
    import subprocess
    import sys
    from pathlib import Path

    here = str(Path(__file__).resolve().parent)
    args = [sys.executable, "-c", _PINNED, str(ssp), str(duration), str(h), here]
    out = subprocess.run(args, capture_output=True, text=True, check=True).stdout.split()
    return float(out[-2]), float(out[-1])


def bench_native(duration: float, repeat: int) -> dict[str, tuple[float, float, float]]:
    """Median and best wall-clock real-time factors and the median CPU-time one: in
    process, this master on the native FMUs, libcosim on the native SSP (wave A,
    L = 900 m, H = 0.05 s)."""
    import statistics
    import tempfile
    from pathlib import Path

    from orchestrator.interop.native_build import build_native_fmus
    from orchestrator.interop.ssp import export_scenario

    inproc = _wave_a(duration, ("coupling.backend=inprocess",))
    fmu = _wave_a(duration, ("coupling.backend=fmu",))
    out: dict[str, list[tuple[float, float]]] = {
        "in process": [],
        "master, native FMUs": [],
        "libcosim": [],
        "libcosim, one CPU": [],
    }
    with tempfile.TemporaryDirectory(prefix="awe_bench_native_") as tmp:
        paths = build_native_fmus(tmp, scenario=fmu)
        ssp = export_scenario(fmu, Path(tmp) / "wave_a.ssp", flavour="native")
        for _ in range(max(1, repeat)):
            out["in process"].append(_master_rtf(inproc))
            out["master, native FMUs"].append(_master_rtf(fmu, paths))
            out["libcosim"].append(_libcosim_rtf(ssp, duration, 0.05))
            out["libcosim, one CPU"].append(_libcosim_pinned_rtf(ssp, duration, 0.05))
    return {
        k: (
            statistics.median(w for w, _ in v),
            max(w for w, _ in v),
            statistics.median(c for _, c in v),
        )
        for k, v in out.items()
    }


def main() -> None:
    """Print the per-step costs."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--steps", type=int, default=20000)
    parser.add_argument("--h", type=float, default=0.05)
    parser.add_argument("--native", action="store_true", help="the native FMUs' speeds")
    parser.add_argument("--duration", type=float, default=600.0, help="--native: run [s]")
    parser.add_argument("--repeat", type=int, default=3, help="--native: runs per case")
    args = parser.parse_args()
    logging.basicConfig(level=logging.WARNING if args.native else logging.INFO)
    if args.native:
        res = bench_native(args.duration, args.repeat)
        print(
            f"wave A, L = 900 m, H = 0.05 s, {args.duration:g} s, stepping only; real-time "
            f"factor by the wall clock (median / best of {max(1, args.repeat)}) and by the "
            "CPU time (median)"
        )
        for name, (med, best, cpu) in res.items():
            print(f"  {name:22s} {med:8.0f}x / {best:8.0f}x   CPU {cpu:8.0f}x")
        for i, what in ((0, "wall"), (2, "CPU")):
            ratio = res["in process"][i] / res["master, native FMUs"][i]
            print(f"  in process / master on native FMUs ({what}): {ratio:.2f} (target <= 1.5)")
        print(
            f"  libcosim (target >= 5000x): wall {res['libcosim'][0]:.0f}x, CPU "
            f"{res['libcosim'][2]:.0f}x; confined to one CPU {res['libcosim, one CPU'][0]:.0f}x"
        )
        return
    from orchestrator.interop.fmu_build import ensure_fmus

    fmus = ensure_fmus()
    r = bench_kite(fmus["AWEKite"], args.steps, args.h)
    print(
        f"AWEKite, H = {args.h} s: {r['fmu_us_per_step']:.1f} us/step through fmpy "
        f"(KiteUnit.step in process: {r['unit_us_per_step']:.1f} us/step); "
        f"real-time factor of the FMU alone {args.h / r['fmu_us_per_step'] * 1e6:.0f}x"
    )
    _ = ctypes


if __name__ == "__main__":
    main()
