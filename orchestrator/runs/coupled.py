"""Coupled runner: the kite and the platform co-simulated by the master.

Builds the slaves (the builtin FMUs through fmpy, third-party FMUs through a port map, or
the in-process units), the connections (:func:`orchestrator.units.builtin.default_connections`
or the scenario's port map with unit scales), checks every connection before the run,
steps the system with :class:`orchestrator.master.execution.Execution`, and writes the time
series, the summary (kite metrics of docs/model.md, metrics, plus platform motion statistics,
eta, the coupling settings) and the plots.

Scheme ``monolithic``: both units in process, exchanged at every internal step of the
kite (Gauss-Seidel kite first, the platform fed the step mean of the force between the
two ends of the step, the kite its exit point at the step start and velocity): the
reference for coupling errors (run in a compiled loop: several thousand times real time).
"""

from __future__ import annotations

import dataclasses
import gc
import logging
import math
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from kite_unit.unit import OUTPUT_COLUMNS, OUTPUT_DOCS
from orchestrator.analysis import metrics as analysis
from orchestrator.analysis.results import (
    TimeSeriesWriter,
    read_rows,
    run_times,
    stream_block_rows,
)
from orchestrator.analysis.stream import RunDigest
from orchestrator.errors import Problem, RunError, RunInterrupted, ScenarioError
from orchestrator.master.archives import fmu_problem
from orchestrator.master.connections import (
    Connection,
    CouplingSettings,
    check_connections,
    expected_scale,
)
from orchestrator.master.execution import Execution, Recorder
from orchestrator.master.powerbond import PowerBond
from orchestrator.master.schemes import get_scheme, reference_scheme
from orchestrator.master.slaves import SlaveError
from orchestrator.runs import interrupt
from orchestrator.runs.checks import (
    finite_sink,
    first_nonfinite,
    nonfinite_message,
    size_problems,
    wave_repeat_warning,
)
from orchestrator.runs.events import recorder
from orchestrator.runs.onshore import (
    digest_metrics,
    kite_digest,
    kite_setup_problems,
    run_length_problems,
)
from orchestrator.runs.registry import progress_bar
from orchestrator.scenario.model import Scenario
from orchestrator.units.builtin import (
    DOF,
    EXIT_POINT_PORTS,
    KITE_OUTPUTS,
    TETHER_FORCE_PORTS,
    KiteSlave,
    PlatformSlave,
    default_connections,
)
from platform_unit import ports as platform_ports

log = logging.getLogger(__name__)

#: Canonical platform columns of a coupled time series: name -> (builtin variable, doc)
#: (the recorded outputs of platform_unit.ports).
PLATFORM_COLUMNS: dict[str, tuple[str, str]] = {
    c: (p.name, p.description) for c, p in platform_ports.COLUMNS.items()
}

#: Ports a third-party platform FMU must provide (the builtin interface).
PLATFORM_PORTS = (*TETHER_FORCE_PORTS, *EXIT_POINT_PORTS)

#: Optional ports of a third-party platform's port map that are only recorded (not
#: connected): builtin variable -> builtin unit.
RECORDED_PORTS: dict[str, str] = {
    p.name: p.unit for p in platform_ports.COLUMNS.values() if p.name not in PLATFORM_PORTS
}


def estimate_duration(scenario: Scenario) -> float:
    """Run length for ``figure_eights`` after the transient, from a quick onshore run [s]."""
    from orchestrator.runs.onshore import onshore_metrics

    sim = dataclasses.replace(scenario.simulation, figure_eights=5, duration_s=None)
    on = dataclasses.replace(scenario, kind="onshore", simulation=sim)
    f = onshore_metrics(on)["f_traj_hz"]
    duration = scenario.simulation.transient_s + (scenario.simulation.figure_eights + 1.5) / f
    interval = scenario.output.interval_s
    return math.ceil(duration * 1.03 / interval) * interval


def communication_step(scenario: Scenario) -> float:
    """H [s]: the kite's internal step for a scheme that exchanges at the internal step
    (``monolithic``), else ``coupling.step_s``."""
    if get_scheme(scenario.coupling.scheme).internal_step:
        return scenario.kite.internal_step_s
    return scenario.coupling.step_s


def _settings(scenario: Scenario, feedthrough: Mapping[str, bool]) -> CouplingSettings:
    """The master's settings: the scheme's, from ``coupling`` and the feedthrough units."""
    first = [u for u, direct in feedthrough.items() if direct]
    return get_scheme(scenario.coupling.scheme).settings(scenario.coupling, first)


def build_system(
    scenario: Scenario,
    duration_s: float,
    *,
    source: str = "<scenario>",
    base_dir: Path | None = None,
    fmu_paths: Mapping[str, Path] | None = None,
) -> dict[str, Any]:
    """Slaves, connections, parameters and recorder variables of a coupled scenario.

    ``fmu_paths`` (``{"AWEKite": path, "SparPlatform": path}``) replaces the builtin
    pythonfmu FMUs of the ``fmu`` backend, e.g. by the native ones
    (:mod:`orchestrator.interop.native_build`), which have the same variables.

    Raises
    ------
    ScenarioError
        If a connection or port map is wrong (each problem names the variable).
    """
    from platform_unit.cummins import CumminsModel

    inprocess = _inprocess(scenario)
    spec_k, spec_p = scenario.units.kite, scenario.units.platform
    problems = unit_problems(scenario, duration_s, base_dir=base_dir)
    if problems:
        raise ScenarioError(source, problems)
    slaves: dict[str, Any] = {}
    parameters: dict[str, dict[str, Any]] = {}
    if inprocess:
        slaves["kite"] = KiteSlave(
            "kite",
            scenario.kite,
            scenario.controller,
            scenario.planner,
            scenario.platform.exit_point_m,
        )
        if spec_p.fmu == "builtin":
            model = CumminsModel(scenario.platform, scenario.waves)
            slaves["platform"] = PlatformSlave("platform", model)
        else:
            slaves["platform"] = _fmu_slave("platform", _resolve(spec_p.fmu, base_dir), source)
            parameters["platform"] = dict(spec_p.parameters)
    else:
        paths: dict[str, Any] = {}
        if "builtin" in (spec_k.fmu, spec_p.fmu):
            try:
                from orchestrator.interop.fmu_build import builtin_parameters, ensure_fmus
            except ImportError as exc:
                if (
                    isinstance(exc, ModuleNotFoundError)
                    and exc.name != "orchestrator.interop.fmu_build"
                ):
                    raise
                unit = "kite" if spec_k.fmu == "builtin" else "platform"
                raise ScenarioError(
                    source,
                    [
                        Problem(
                            f"units.{unit}.fmu",
                            "the builtin FMUs are not available in this installation "
                            f"({exc}); use coupling.backend: inprocess or third-party FMUs",
                        )
                    ],
                ) from None
            paths = dict(fmu_paths) if fmu_paths else ensure_fmus()
        for name, spec, builtin in (
            ("kite", spec_k, "AWEKite"),
            ("platform", spec_p, "SparPlatform"),
        ):
            path = paths[builtin] if spec.fmu == "builtin" else _resolve(spec.fmu, base_dir)
            slaves[name] = _fmu_slave(name, path, source)
            slaves[name].stop_time = duration_s
            if spec.fmu == "builtin":
                parameters[name] = builtin_parameters(name, scenario, duration_s)
            else:
                parameters[name] = dict(spec.parameters)
    conns = connections(scenario, source)
    problems = check_connections(slaves, conns)
    if spec_p.fmu != "builtin":
        # name the port map entry the user wrote, besides the connection
        where = {
            f"connections[{c}]": f"units.platform.ports.{port}"
            for port, c in _port_connections(conns, spec_p.ports)
        }
        problems = [
            Problem(f"{where[pr.path]} ({pr.path[len('connections[') : -1]})", pr.message)
            if pr.path in where
            else pr
            for pr in problems
        ]
    for name, values in parameters.items():
        for key in values:
            if key not in slaves[name].variables:
                problems.append(
                    Problem(
                        f"units.{name}.parameters.{key}", f"unit {name!r} has no variable {key!r}"
                    )
                )
    if spec_p.fmu != "builtin":
        problems += check_recorded_ports(slaves["platform"], spec_p.ports)
    if problems:
        raise ScenarioError(source, problems)
    kite_vars = [n for n, _ in KITE_OUTPUTS if n != "kite.time"]
    if spec_p.fmu == "builtin":
        plat_cols = {c: v for c, (v, _) in PLATFORM_COLUMNS.items()}
        plat_scales = {c: 1.0 for c in plat_cols}
    else:
        ports = spec_p.ports
        plat_cols = {c: ports[v].variable for c, (v, _) in PLATFORM_COLUMNS.items() if v in ports}
        plat_scales = {
            c: ports[v].scale if ports[v].scale is not None else 1.0
            for c, (v, _) in PLATFORM_COLUMNS.items()
            if v in ports
        }
    return {
        "slaves": slaves,
        "connections": conns,
        "parameters": parameters,
        "kite_variables": kite_vars,
        "platform_columns": plat_cols,
        "platform_scales": plat_scales,
        "feedthrough": {"kite": True, "platform": False},
    }


def _inprocess(scenario: Scenario) -> bool:
    c = scenario.coupling
    return get_scheme(c.scheme).reference or c.backend == "inprocess"


def unit_problems(
    scenario: Scenario, duration_s: float | None, *, base_dir: Path | None = None
) -> list[Problem]:
    """The checks of a coupled scenario's units that need no unit loaded.

    The units a backend can step, the third-party FMU files and port map, the builtin
    platform's database and its wave record for a run of ``duration_s`` [s] (None: not
    known yet).
    """
    spec_k, spec_p = scenario.units.kite, scenario.units.platform
    problems: list[Problem] = []
    # in process: the builtin kite always; the builtin platform, or (backend
    # inprocess, not monolithic) a third-party platform FMU through its port map
    if _inprocess(scenario) and (
        spec_k.fmu != "builtin"
        or (spec_p.fmu != "builtin" and get_scheme(scenario.coupling.scheme).reference)
    ):
        problems.append(
            Problem(
                "coupling.backend",
                f"{reference_scheme().name} needs builtin units; inprocess needs the builtin kite",
            )
        )
    not_fmus: set[str] = set()  # files that are there and are not FMUs
    for name, spec in (("kite", spec_k), ("platform", spec_p)):
        if spec.fmu == "builtin":
            continue
        path = _resolve(spec.fmu, base_dir)
        if not path.is_file():
            problems.append(Problem(f"units.{name}.fmu", f"FMU file not found: {path}"))
        elif (why := fmu_problem(path)) is not None:
            not_fmus.add(name)
            problems.append(Problem(f"units.{name}.fmu", why))
    if spec_p.fmu == "builtin":
        from orchestrator.runs.platform import database_problems, wave_record_problems

        problems += database_problems(scenario)
        problems += wave_record_problems(scenario, duration_s)
    elif "platform" not in not_fmus:  # a port map is of an FMU
        problems += port_map_problems(spec_p.ports)
    return problems


def check_coupled(
    scenario: Scenario,
    *,
    source: str = "<scenario>",
    base_dir: Path | None = None,
    out_dir: Path | None = None,
) -> list[Problem]:
    """Every check a coupled run makes on the scenario's values (before it runs);
    ``out_dir``: the output folder, whose file system must hold the time series.

    The run length (:func:`orchestrator.runs.onshore.run_length_problems`) and
    :func:`unit_problems`; then the units that are FMUs are loaded to check every
    connection, port map entry and parameter against their model descriptions
    (:func:`build_system`); builtin units in process have a fixed interface.
    """
    problems = run_length_problems(scenario)
    problems += unit_problems(scenario, scenario.simulation.duration_s, base_dir=base_dir)
    if scenario.units.kite.fmu == "builtin":
        problems += kite_setup_problems(scenario.kite, scenario.controller, scenario.planner)
    sim = scenario.simulation
    h = communication_step(scenario)
    if sim.duration_s is not None and sim.duration_s < h:
        problems.append(
            Problem(
                "simulation.duration_s",
                f"got {sim.duration_s!r} s, expected at least one communication step ({h} s)",
            )
        )
    length = sim.duration_s if sim.duration_s is not None else sim.max_duration_s
    problems += size_problems(
        scenario,
        duration_s=length,
        duration_key="simulation.duration_s"
        if sim.duration_s is not None
        else "simulation.max_duration_s",
        columns=len(OUTPUT_COLUMNS) + len(PLATFORM_COLUMNS),
        waves=scenario.units.platform.fmu == "builtin",
        steps=[
            ("kite", length / scenario.kite.internal_step_s),
            ("platform", length / scenario.platform.internal_step_s),
            ("exchange", 2 * length / h),
        ],
        out_dir=out_dir,
    )
    spec_k, spec_p = scenario.units.kite, scenario.units.platform
    all_builtin = spec_k.fmu == spec_p.fmu == "builtin"
    if problems or (_inprocess(scenario) and all_builtin):
        return problems
    try:
        system = build_system(scenario, 100.0, source=source, base_dir=base_dir)
    except ScenarioError as exc:
        return list(exc.problems)
    for slave in system["slaves"].values():
        slave.terminate()
    return []


def _fmu_slave(name: str, path: Path, source: str) -> Any:
    from orchestrator.master.slaves import FMUSlave

    try:
        return FMUSlave(path, name)
    except SlaveError as exc:
        raise ScenarioError(source, [Problem(f"units.{name}.fmu", str(exc))]) from None


def check_recorded_ports(slave: Any, ports: dict[str, Any]) -> list[Problem]:
    """Check the record-only ports of a third-party platform's port map.

    Ports of :data:`RECORDED_PORTS` (platform motions, wave elevation) are not connected,
    only recorded into the time series in the builtin unit after ``scale``; their
    variable must exist, be a Real output, and the scale must match the units.
    """
    problems: list[Problem] = []
    for port, pm in ports.items():
        if port not in RECORDED_PORTS:
            continue
        where = f"units.platform.ports.{port}"
        info = slave.variables.get(pm.variable)
        if info is None:
            problems.append(Problem(where, f"unit 'platform' has no variable {pm.variable!r}"))
            continue
        if info.causality != "output" or info.type != "Real":
            problems.append(
                Problem(
                    where,
                    f"platform.{pm.variable} must be a Real output "
                    f"(causality {info.causality!r}, type {info.type})",
                )
            )
            continue
        want = RECORDED_PORTS[port]
        try:
            factor = expected_scale(info.unit, want)
        except ValueError as exc:
            problems.append(Problem(where, f"{pm.variable}: {exc}"))
            continue
        if info.unit and info.unit != want and pm.scale is None:
            problems.append(
                Problem(
                    where,
                    f"unit mismatch: platform.{pm.variable} is in {info.unit!r}, the port "
                    f"{port} in {want!r}; declare a scale",
                )
            )
        elif (
            pm.scale is not None
            and factor is not None
            and not math.isclose(pm.scale, factor, rel_tol=1e-9)
        ):
            problems.append(
                Problem(
                    where,
                    f"wrong unit scale {pm.scale:g} for platform.{pm.variable} "
                    f"{info.unit or 'no unit'!r} -> {want!r} (expected {factor:g})",
                )
            )
    return problems


def _port_connections(connections: list[Connection], ports: dict[str, Any]):
    """(port, connection) pairs of a port-mapped platform (port = builtin port name)."""
    connected = {p: pm for p, pm in ports.items() if p in PLATFORM_PORTS}
    for c in connections:
        var = c.output if c.source == "platform" else c.input
        name = next((p for p, pm in connected.items() if pm.variable == var), None)
        if name is not None:
            yield name, c


def _resolve(path: str, base_dir: Path | None) -> Path:
    p = Path(path)
    return p if p.is_absolute() or base_dir is None else base_dir / p


def port_map_problems(ports: dict[str, Any]) -> list[Problem]:
    """Missing and unknown ports of a third-party platform's port map."""
    missing = [p for p in PLATFORM_PORTS if p not in ports]
    unknown = [p for p in ports if p not in PLATFORM_PORTS and p not in RECORDED_PORTS]
    problems = [
        Problem(
            f"units.platform.ports.{p}",
            "missing (a third-party platform needs a port map for every port)",
        )
        for p in missing
    ]
    problems += [
        Problem(
            f"units.platform.ports.{p}",
            f"unknown port (connected: {', '.join(PLATFORM_PORTS)}; "
            f"recorded only: {', '.join(RECORDED_PORTS)})",
        )
        for p in unknown
    ]
    return problems


def connections(scenario: Scenario, source: str = "<scenario>") -> list[Connection]:
    """The connections of a coupled scenario (a third-party platform through its port map)."""
    spec = scenario.units.platform
    conns = default_connections()
    if spec.fmu == "builtin":
        return conns
    problems = port_map_problems(spec.ports)
    if problems:
        raise ScenarioError(source, problems)
    out = []
    for c in conns:
        if c.source == "platform":
            pm = spec.ports[c.output]
            out.append(
                dataclasses.replace(
                    c,
                    output=pm.variable,
                    scale=pm.scale or 1.0,
                    scale_declared=pm.scale is not None,
                )
            )
        else:
            pm = spec.ports[c.input]
            out.append(
                dataclasses.replace(
                    c, input=pm.variable, scale=pm.scale or 1.0, scale_declared=pm.scale is not None
                )
            )
    return out


def build_execution(
    scenario: Scenario,
    duration_s: float,
    *,
    source: str = "<scenario>",
    base_dir: Path | None = None,
    record_every: int | None = None,
    system: dict[str, Any] | None = None,
    sink: Callable[[np.ndarray], None] | None = None,
    **options: Any,
) -> tuple[Execution, Recorder, PowerBond, dict[str, Any]]:
    """The execution of a coupled scenario with its recorder and power bond.

    ``record_every`` is the recorder's interval in communication steps (default: the
    scenario's ``output.interval_s``); ``system``: of :func:`build_system` (default: built
    here); ``sink`` receives the records in blocks of
    :func:`~orchestrator.analysis.results.stream_block_rows` of ``output.block_rows``
    (see :class:`Recorder`); ``options`` go to :class:`Execution`
    (``compiled``, ``initial_inputs``...). Returns ``(execution, recorder, power bond,
    system)`` with the system of :func:`build_system`.
    """
    if system is None:
        system = build_system(scenario, duration_s, source=source, base_dir=base_dir)
    h = communication_step(scenario)
    if record_every is None:
        record_every = round(scenario.output.interval_s / h)
    rec = Recorder(
        {"kite": system["kite_variables"], "platform": list(system["platform_columns"].values())},
        every=record_every,
        sink=sink,
        block_rows=stream_block_rows(scenario.output.block_rows),
    )
    bond = PowerBond("kite", "platform")
    ex = Execution(
        system["slaves"],
        system["connections"],
        _settings(scenario, system["feedthrough"]),
        h,
        parameters=system["parameters"],
        feedthrough=system["feedthrough"],
        observers=[rec, bond],
        **options,
    )
    return ex, rec, bond, system


def simulate_coupled(
    scenario: Scenario,
    *,
    progress: bool = False,
    source: str = "<scenario>",
    base_dir: Path | None = None,
    open_sink: Callable[[list[str], float], Callable[[np.ndarray], None]] | None = None,
    fmu_paths: Mapping[str, Path] | None = None,
) -> dict[str, Any]:
    """Run a coupled scenario; return records, column names, stats and timing.

    ``fmu_paths``: FMUs to use instead of the builtin pythonfmu ones (``build_system``).

    ``open_sink(columns, duration_s)``, called once the system is built, returns the
    callable that receives the records block by block (in the columns' units); the
    records returned are then empty.

    Raises
    ------
    RunError
        A unit failed; ``partial`` holds the records up to the failure.
    """
    duration = scenario.simulation.duration_s or estimate_duration(scenario)
    system = build_system(scenario, duration, source=source, base_dir=base_dir, fmu_paths=fmu_paths)
    columns = ["t_s"] + [c for c in OUTPUT_COLUMNS if c != "t_s"] + list(system["platform_columns"])
    # a third-party platform's outputs are recorded in its own units: convert to the
    # builtin units of the columns with the port map's scales
    n_kite = len(columns) - len(system["platform_columns"])
    scaled = [
        (n_kite + j, system["platform_scales"][c])
        for j, c in enumerate(system["platform_columns"])
        if system["platform_scales"][c] != 1.0
    ]

    def convert(block: np.ndarray) -> np.ndarray:
        if block.shape[1] == len(columns):
            for j, scale in scaled:
                block[:, j] *= scale
        return block

    sink = None
    if open_sink is not None:
        # the first non-finite output ends the run; the blocks before it are kept
        target = finite_sink(open_sink(columns, duration), columns, "the co-simulation")

        def sink(block: np.ndarray) -> None:
            target(convert(block))

    ex, rec, bond, system = build_execution(
        scenario, duration, source=source, base_dir=base_dir, system=system, sink=sink
    )
    h = ex.step_s
    n_steps = round(duration / h)
    bar = progress_bar(scenario, duration, progress)
    per = max(1, round(10.0 / h))
    t_wall = time.perf_counter()
    error: Exception | None = None

    def advance(n: int) -> None:
        bar.update(round(n * h))
        interrupt.check(ex.time_at(ex.stats.steps))

    try:
        ex.run(n_steps, progress=advance, progress_every=per)
    except (SlaveError, RunError) as exc:  # a unit, an interrupt, a non-finite output
        error = exc
    finally:
        bar.close()
        ex.terminate()
    wall = time.perf_counter() - t_wall
    # streamed: the rows not handed on (none), not a view that keeps the block alive
    data = convert(rec.data() if sink is None else rec.data().copy())
    result = {
        "data": data,
        "columns": columns,
        "stats": ex.stats,
        "wall_time_s": wall,
        # the stepping alone: the units' instantiation and initialisation are set-up
        "stepping_started_s": t_wall + ex.stats.init_time_s,
        "stepping_time_s": max(0.0, ex.stats.wall_time_s - ex.stats.init_time_s),
        "duration_s": duration,
        "step_s": h,
        "n_steps": n_steps,
        "power_bond": bond.summary(),
    }
    bad = first_nonfinite(data) if data.shape[1] == len(columns) else None
    if bad is not None:  # a unit's output went non-finite before it (or without) failing
        row, _ = bad
        result["data"] = data[:row]
        error = RunError(
            nonfinite_message(data[row], columns, "the co-simulation"),
            time_s=float(data[row, 0]),
        )
    if isinstance(error, RunInterrupted):
        raise RunInterrupted(error.signal, time_s=error.time_s, partial=result) from None
    if error is not None:
        t = getattr(error, "time_s", None)
        message = str(error)
        if isinstance(error, RunError):
            message = message.split(": ", 1)[1]  # without RunError's "run stopped at" prefix
        raise RunError(
            message,
            time_s=t if t is not None else ex.time_at(ex.stats.steps),
            partial=result,
        ) from None
    return result


def _kite_array(data: np.ndarray) -> np.ndarray:
    """The kite columns in kite_unit.OUTPUT_COLUMNS order (time from the master)."""
    return data[:, : len(OUTPUT_COLUMNS)]


def platform_metrics(
    t: np.ndarray, cols: dict[str, np.ndarray], window: analysis.SteadyWindow, fy_peak_kn: float
) -> dict[str, Any]:
    """Motion statistics over the steady window; sway peak and eta; the mooring load
    (docs/model.md, metrics)."""
    sel = slice(window.i0, window.i1)
    out: dict[str, Any] = {}
    for d, unit in zip(DOF, ("m", "m", "m", "rad", "rad", "rad"), strict=True):
        key = f"{d}_{unit}"
        if key not in cols:
            continue
        x = cols[key]
        xs = x[sel]
        out[f"{d}_mean_{unit}"] = float(xs.mean())
        out[f"{d}_std_{unit}"] = float(xs.std())
        out[f"{d}_peak_{unit}"] = float(
            analysis.cycle_maxima(t, np.abs(x - xs.mean()), window).mean()
        )
        out[f"{d}_max_abs_{unit}"] = float(np.abs(xs).max())
    if "sway_m" in cols:
        out["eta_m_per_kN"] = out["sway_peak_m"] / fy_peak_kn if fy_peak_kn > 0 else math.nan
    if "wave_elevation_m" in cols:
        out["wave_hs_measured_m"] = float(4.0 * cols["wave_elevation_m"][sel].std())
    fx, fy, fz = (p.column for p in platform_ports.MOORING_OUTPUTS)
    if fx in cols and fy in cols:  # (a third-party platform may not output it)
        z = cols[fz][sel] if fz in cols else None
        out.update(analysis.mooring_force_metrics(cols[fx][sel], cols[fy][sel], z))
    return out


def coupled_validity(
    scenario: Scenario,
    t: np.ndarray,
    cols: dict[str, np.ndarray],
    window: analysis.SteadyWindow,
    duration_s: float,
) -> dict[str, Any]:
    """The platform's validity keys over the steady window
    (:func:`orchestrator.runs.platform.run_validity`); with the builtin platform the
    incident wave at the water line is the run's own realisation (same waves, database
    and internal step: the record does not depend on the run's duration) and a run of
    ``duration_s`` [s] longer than the record is warned about; with a third-party
    platform only the motions are checked."""
    from orchestrator.runs.platform import run_validity

    if not all(k in cols for k in ("heave_m", "roll_rad", "pitch_rad")):
        return {}
    sel = slice(window.i0, window.i1)
    builtin = scenario.units.platform.fmu == "builtin"
    return run_validity(
        t[sel],
        {k: v[sel] for k, v in cols.items()},
        platform=scenario.platform if builtin else None,
        waves=scenario.waves if builtin else None,
        duration_s=duration_s,
    )


def run_coupled(
    scenario: Scenario,
    out_dir: Path,
    *,
    progress: bool = True,
    source: str = "<scenario>",
    base_dir: Path | None = None,
) -> dict[str, Any]:
    """Run a coupled scenario; write the time series and plots; return the summary.

    The records are streamed to the time-series file and a
    :class:`~orchestrator.analysis.stream.RunDigest` (memory bounded by a block and the
    steady window, not by the run). The scenario is expected to have passed
    :func:`check_coupled`.

    Raises
    ------
    RunError
        If a unit failed (the time series computed so far is written).
    """
    started = time.perf_counter()
    out = scenario.output
    opened: dict[str, Any] = {}
    builtin_waves = scenario.units.platform.fmu == "builtin"

    def open_sink(columns: list[str], duration_s: float) -> Callable[[np.ndarray], None]:
        if builtin_waves:
            repeat = wave_repeat_warning(scenario.waves, duration_s)
            if repeat is not None:
                log.warning("%s: %s", scenario.name, repeat)
        writer = TimeSeriesWriter(
            out_dir, columns, _docs(), fmt=out.timeseries, block_rows=out.block_rows
        )
        # the head of the run (up to its steady window) is read back from a Parquet
        # file after the run instead of being held during it (the CSV is rounded)
        reader = None
        if out.timeseries == "parquet":

            def reader(rows: int) -> np.ndarray:
                return read_rows(writer.path, rows)

        digest = kite_digest(
            columns, scenario, duration_s, head_block_rows=out.block_rows, head_reader=reader
        )
        events = recorder(columns, scenario)
        opened.update(writer=writer, digest=digest)

        def sink(block: np.ndarray) -> None:
            writer.append(block)
            digest.add(block)
            events.add(block)

        return sink

    try:
        res = simulate_coupled(
            scenario, progress=progress, source=source, base_dir=base_dir, open_sink=open_sink
        )
    except BaseException:  # a failed unit (RunError), an interrupt: keep what was computed
        if "writer" in opened:
            opened["writer"].close(failed=True)
        raise
    opened["writer"].close()
    # the units (the platform's wave record and kinematics) sit in reference cycles of
    # the execution: free them before the analysis and the plots
    gc.collect()
    digest: RunDigest = opened["digest"]
    columns = res["columns"]
    data = digest.head
    cols = {c: data[:, i] for i, c in enumerate(columns)}
    t = cols["t_s"]
    t_end = float(digest.last[0])
    try:
        metrics = digest_metrics(digest, scenario, len(OUTPUT_COLUMNS))
    except ValueError as exc:
        raise RunError(f"cannot evaluate the metrics: {exc}", time_s=t_end) from None
    window = analysis.steady_window(
        t, cols["phi_rad"], scenario.simulation.transient_s, scenario.simulation.figure_eights
    )
    metrics.update(platform_metrics(t, cols, window, metrics["tether_force_y_peak_kN"]))
    metrics.update(coupled_validity(scenario, t, cols, window, res["duration_s"]))
    if "wave_hs_measured_m" in metrics:
        waves = scenario.waves
        metrics["wave_hs_target_m"] = waves.significant_height_m if waves.enabled else 0.0
    stats = res["stats"]
    summary: dict[str, Any] = {"status": "ok", "name": scenario.name, "kind": scenario.kind}
    summary.update(metrics)
    summary.update(
        {
            "sim_time_s": t_end,
            **run_times(started, res["stepping_started_s"], res["stepping_time_s"], t_end),
            "tether_length_m": scenario.kite.tether_length_m,
            "planner": scenario.planner.name,
            "coupling": {
                **dataclasses.asdict(scenario.coupling),
                "communication_step_s": res["step_s"],
                "steps": stats.steps,
                "iterations": stats.iterations,
                "steps_without_convergence": stats.max_iterations_hit,
            },
            "power_bond": res["power_bond"],
        }
    )
    from orchestrator.runs.figures import run_figures

    whole = {c: digest.envelope(c) for c in digest.envelope_columns}
    summary["spectra"], _ = run_figures(
        out_dir, cols, scenario, metrics, whole=whole, plot=out.plots, keep=False
    )
    summary["wall_time_s"] = time.perf_counter() - started
    summary["scenario"] = scenario.to_dict()
    return summary


def _docs() -> dict[str, str]:
    """The meaning of every column a coupled run can record."""
    docs = dict(OUTPUT_DOCS)
    docs.update({c: d for c, (_, d) in PLATFORM_COLUMNS.items()})
    return docs


__all__ = [
    "build_system",
    "check_coupled",
    "connections",
    "estimate_duration",
    "run_coupled",
    "simulate_coupled",
]
