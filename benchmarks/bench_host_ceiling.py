"""Each host's own ceiling: the real-time factor of libcosim and of fmpy on FMUs that do
nothing, beside the same hosts on our FMUs.

``python benchmarks/bench_host_ceiling.py [--duration 600] [--repeat 3]``: the wave A
system (L = 900 m, H = 0.05 s) exported as SSP packages with the native FMUs and with the
pythonfmu FMUs; for each, a twin package whose FMUs have the same model description
(model identifiers, variables, value references, parameters) but a binary that does
nothing (``noop_fmu.c``: values kept in arrays, ``fmi2DoStep`` returns at once). A host's
real-time factor on the twin is its ceiling for that interface: what it costs per step
to call the FMUs and move the connected values, with no physics. Printed: the median and
best real-time factor of each host on each package, and ours over the ceiling. libcosim
steps its FMUs in worker threads; it is also run in a process confined to one CPU.

libcosim: ``CosimExecution.from_ssp_file``, fixed step, the stepping only (its first
step, which initialises, excluded). fmpy: ``simulate_ssp`` (Jacobi, zero-order hold),
its simulation loop only (timed from the first step to the last; the instantiation and
initialisation, the wave realisation included, excluded).
"""

from __future__ import annotations

import argparse
import logging
import statistics
import subprocess
import sys
import tempfile
import time
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from bench_native_fmus import _libcosim_pinned_rtf, _libcosim_rtf, _wave_a  # noqa: E402

_TYPES = {"Real": "N_REAL", "Integer": "N_INTEGER", "Boolean": "N_BOOLEAN", "String": "N_STRING"}


def noop_twin(fmu: bytes, work: Path) -> bytes:
    """An FMU with the model description of ``fmu`` and a binary that does nothing."""
    from orchestrator.interop.native_build import fmi_headers_dir
    from orchestrator.interop.numba_native import find_c_compiler

    with zipfile.ZipFile(__import__("io").BytesIO(fmu)) as z:
        xml = z.read("modelDescription.xml")
    root = ET.fromstring(xml)
    model = root.find("CoSimulation").get("modelIdentifier")
    counts = dict.fromkeys(_TYPES.values(), 1)
    for sv in root.iter("ScalarVariable"):
        vr = int(sv.get("valueReference"))
        for child in sv:
            if child.tag in _TYPES:
                counts[_TYPES[child.tag]] = max(counts[_TYPES[child.tag]], vr + 1)
    lib = work / f"{model}.so"
    cmd = [
        find_c_compiler(model),
        "-std=c99",
        "-O2",
        "-fPIC",
        "-shared",
        f"-I{fmi_headers_dir()}",
        *(f"-D{k}={v}" for k, v in counts.items()),
        str(HERE / "noop_fmu.c"),
        "-o",
        str(lib),
    ]
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    buf = __import__("io").BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("modelDescription.xml", xml)
        z.write(lib, f"binaries/linux64/{model}.so")
    return buf.getvalue()


def noop_package(ssp: Path, out: Path, work: Path) -> Path:
    """The SSP package ``ssp`` with every FMU replaced by its :func:`noop_twin`."""
    with zipfile.ZipFile(ssp) as src, zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as dst:
        for info in src.infolist():
            data = src.read(info)
            if info.filename.endswith(".fmu"):
                data = noop_twin(data, work)
            dst.writestr(info.filename, data)
    return out


def _fmpy_rtf(ssp: Path, duration: float, h: float, parameter_set) -> float:
    """fmpy's real-time factor of its simulation loop: from the first unit's first
    ``do_step`` to its last (the instantiation and initialisation, the wave realisation
    included, left out)."""
    import fmpy.ssp.simulation as sim

    starts: list[float] = []
    first = {}
    do_step = sim.do_step

    def timed(component, time_, step_size):
        if not first:
            first["name"] = component.name
        if component.name == first["name"]:
            starts.append(time.perf_counter())
        return do_step(component, time_, step_size)

    sim.do_step = timed
    try:
        sim.simulate_ssp(str(ssp), stop_time=duration, step_size=h, parameter_set=parameter_set)
    finally:
        sim.do_step = do_step
    return (len(starts) - 1) * h / (starts[-1] - starts[0])


def bench(duration: float, repeat: int) -> dict[str, dict[str, tuple[float, float]]]:
    """Median and best real-time factors: host -> package -> (median, best)."""
    from orchestrator.interop.ssp import fmpy_parameter_set
    from orchestrator.runs.export import export_scenario

    h = 0.05
    scenario = _wave_a(duration, ("coupling.backend=fmu", "coupling.scheme=jacobi"))
    runs: dict[str, dict[str, list[float]]] = {"libcosim": {}, "libcosim, one CPU": {}, "fmpy": {}}
    with tempfile.TemporaryDirectory(prefix="awe_bench_ceiling_") as tmp:
        t = Path(tmp)
        packages = {}
        for flavour in ("native", "python"):
            ssp = export_scenario(scenario, t / f"{flavour}.ssp", flavour=flavour)
            packages[flavour] = ssp
            packages[f"{flavour}, no-op twin"] = noop_package(ssp, t / f"{flavour}_noop.ssp", t)
        params = {name: fmpy_parameter_set(p) for name, p in packages.items()}
        for _ in range(max(1, repeat)):
            for name, ssp in packages.items():
                runs["libcosim"].setdefault(name, []).append(_libcosim_rtf(ssp, duration, h)[0])
                runs["libcosim, one CPU"].setdefault(name, []).append(
                    _libcosim_pinned_rtf(ssp, duration, h)[0]
                )
                runs["fmpy"].setdefault(name, []).append(_fmpy_rtf(ssp, duration, h, params[name]))
    return {
        host: {k: (statistics.median(v), max(v)) for k, v in by.items()}
        for host, by in runs.items()
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--duration", type=float, default=600.0, help="simulated run [s]")
    parser.add_argument("--repeat", type=int, default=3, help="runs per case")
    args = parser.parse_args()
    logging.basicConfig(level=logging.WARNING)
    res = bench(args.duration, args.repeat)
    print(
        f"wave A, L = 900 m, H = 0.05 s, {args.duration:g} s, Jacobi; real-time factor "
        f"(median / best of {args.repeat})"
    )
    for host, by in res.items():
        for name, (med, best) in by.items():
            print(f"  {host:17s} {name:22s} {med:9.0f}x / {best:9.0f}x")
        for flavour in ("native", "python"):
            ceiling = by[f"{flavour}, no-op twin"][0]
            print(f"  {host:17s} {flavour} FMUs / their ceiling: {by[flavour][0] / ceiling:.2f}")


if __name__ == "__main__":
    main()
