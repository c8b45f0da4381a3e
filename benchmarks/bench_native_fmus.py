"""Speed of the native FMUs in this master and in libcosim (the pythonfmu FMUs' matrix of
hosts: ``bench_fmus.py``).

``python benchmarks/bench_native_fmus.py [--duration 600] [--repeat 3]``: the native FMUs
(built for wave A, L = 900 m) coupled at H = 0.05 s, side by side in one run: the
in-process loop (builtin units), this master on the native FMUs, and libcosim on the
exported native SSP (``CosimExecution.from_ssp_file``, fixed step; also in a process
confined to one CPU, ``os.sched_setaffinity``). Real-time factors of
the stepping only (set-up, instantiation and initialisation excluded; libcosim's first
step, which initialises, is excluded too); median and best of ``--repeat`` runs.

``--old-fmus DIR``: the native AWEKite.fmu and SparPlatform.fmu of another commit (built
there with ``build_native_fmus``), side by side with this build's and with the in-process
loop, interleaved run by run: this master's real-time factor by the CPU time on each
(median and best of ``--repeat``). Scenario parameters the old FMUs do not have are left
at their defaults (not set).

``--old-kite PATH``: another native AWEKite (e.g. one built from an earlier C kite) side
by side with this one, in the same run: the kite alone (``fmi2DoStep`` through fmpy,
fixed exit point; microseconds per 0.05 s step) and this master on it with this native
platform. ``--kite-only`` skips the coupled cases.
"""

from __future__ import annotations

import argparse
import logging
import time

log = logging.getLogger(__name__)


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
from bench_native_fmus import _libcosim_rtf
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
    from orchestrator.runs.export import export_scenario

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


def _kite_step_us(path, n_steps: int, h: float = 0.05) -> float:
    """Microseconds per ``fmi2DoStep`` of ``h`` of a kite FMU (fixed exit point)."""
    import shutil

    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(str(path))
    d = extract(str(path))
    fmu = FMU2Slave(
        guid=md.guid,
        unzipDirectory=d,
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName="kite",
    )
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    t0 = time.perf_counter()
    for k in range(n_steps):
        fmu.doStep(k * h, h)
    us = (time.perf_counter() - t0) / n_steps * 1e6
    fmu.terminate()
    fmu.freeInstance()
    shutil.rmtree(d, ignore_errors=True)
    return us


def bench_old_kite(
    old_kite: str, duration: float, repeat: int, coupled: bool
) -> dict[str, tuple[float, float]]:
    """The kite alone (median and best microseconds per step) and, if ``coupled``, this
    master's wall-clock real-time factor (median and best) with the old and the new native
    kite, interleaved run by run."""
    import statistics
    import tempfile

    from orchestrator.interop.native_build import build_native_fmus

    fmu = _wave_a(duration, ("coupling.backend=fmu",))
    n = round(duration / 0.05)
    out: dict[str, list[float]] = {"kite alone, old": [], "kite alone, new": []}
    if coupled:
        out.update({"master, old kite": [], "master, new kite": []})
    with tempfile.TemporaryDirectory(prefix="awe_bench_kites_") as tmp:
        paths = build_native_fmus(tmp, scenario=fmu)
        for _ in range(max(1, repeat)):
            out["kite alone, old"].append(_kite_step_us(old_kite, n))
            out["kite alone, new"].append(_kite_step_us(paths["AWEKite"], n))
            if coupled:
                old = {**paths, "AWEKite": old_kite}
                out["master, old kite"].append(_master_rtf(fmu, old)[0])
                out["master, new kite"].append(_master_rtf(fmu, paths)[0])
    best = {True: min, False: max}
    return {k: (statistics.median(v), best[k.startswith("kite")](v)) for k, v in out.items()}


def bench_old_fmus(old_dir: str, duration: float, repeat: int) -> dict[str, tuple[float, float]]:
    """This master's CPU-time real-time factor (median, best) on the native FMUs in
    ``old_dir``, on this build's and in process, interleaved run by run."""
    import statistics
    import tempfile
    import xml.etree.ElementTree as ET
    import zipfile
    from pathlib import Path

    import orchestrator.interop.fmu_build as fmu_build
    from orchestrator.interop.native_build import build_native_fmus

    old = {m: Path(old_dir) / f"{m}.fmu" for m in ("AWEKite", "SparPlatform")}
    known: set[str] = set()
    for path in old.values():
        with zipfile.ZipFile(path) as z:
            root = ET.fromstring(z.read("modelDescription.xml"))
        known |= {v.get("name") for v in root.iter("ScalarVariable")}
    fmu = _wave_a(duration, ("coupling.backend=fmu",))
    inproc = _wave_a(duration, ("coupling.backend=inprocess",))
    builtin_parameters = fmu_build.builtin_parameters

    def old_parameters(unit, scenario, duration_s):  # only what the old FMUs have
        return {
            k: v for k, v in builtin_parameters(unit, scenario, duration_s).items() if k in known
        }

    out: dict[str, list[float]] = {
        "old native FMUs": [],
        "this build's native FMUs": [],
        "in process": [],
    }
    with tempfile.TemporaryDirectory(prefix="awe_bench_old_fmus_") as tmp:
        new = build_native_fmus(tmp, scenario=fmu)
        for _ in range(max(1, repeat)):
            fmu_build.builtin_parameters = old_parameters
            try:
                out["old native FMUs"].append(_master_rtf(fmu, old)[1])
            finally:
                fmu_build.builtin_parameters = builtin_parameters
            out["this build's native FMUs"].append(_master_rtf(fmu, new)[1])
            out["in process"].append(_master_rtf(inproc)[1])
    return {k: (statistics.median(v), max(v)) for k, v in out.items()}


def main() -> None:
    """Print the native FMUs' real-time factors."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--duration", type=float, default=600.0, help="simulated run [s]")
    parser.add_argument("--repeat", type=int, default=3, help="runs per case")
    parser.add_argument("--old-kite", help="another native AWEKite FMU to compare with")
    parser.add_argument(
        "--old-fmus", help="a folder with another commit's native AWEKite and SparPlatform FMUs"
    )
    parser.add_argument(
        "--kite-only", action="store_true", help="with --old-kite: only the kites' cases"
    )
    args = parser.parse_args()
    logging.basicConfig(level=logging.WARNING)
    if args.old_fmus:
        res = bench_old_fmus(args.old_fmus, args.duration, args.repeat)
        print(
            f"wave A, L = 900 m, H = 0.05 s, {args.duration:g} s, this master, stepping only; "
            f"real-time factor by the CPU time (median / best of {max(1, args.repeat)})"
        )
        for name, (med, best) in res.items():
            print(f"  {name:26s} {med:8.0f}x / {best:8.0f}x")
        return
    if args.old_kite:
        kites = bench_old_kite(args.old_kite, args.duration, args.repeat, not args.kite_only)
        print(
            f"native AWEKite, {args.old_kite} (old) and this build (new), {args.duration:g} s "
            f"at 0.05 s, median / best of {max(1, args.repeat)}"
        )
        for name, (med, best) in kites.items():
            unit = "us per step" if name.startswith("kite") else "x real time"
            print(f"  {name:22s} {med:8.2f} / {best:8.2f} {unit}")
        if args.kite_only:
            return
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


if __name__ == "__main__":
    main()
