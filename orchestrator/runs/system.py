"""System runner: any number of units and connections (``kind: system`` or an SSP package).

Builds the slaves of a :class:`~orchestrator.scenario.system.SystemScenario` (FMUs through
fmpy, or the builtin kite and platform units in process), its connections (checked like a
coupled scenario's: variables exist, output to input, Real, units equal or converted by a
declared scale that matches them), the parameter values and the recorder, steps the
system with :class:`orchestrator.master.execution.Execution`, and writes the time series
(columns ``unit.variable``, their units in ``columns.json``) and a summary: units,
connections, coupling statistics, wall time and the mean, std, min and max of every
recorded variable; with a winch unit also the pumping-cycle metrics and plots
(:mod:`orchestrator.analysis.cycle`).
"""

from __future__ import annotations

import dataclasses
import logging
import time
from collections.abc import Callable
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np

from orchestrator.analysis.cycle import (
    CYCLE_HELD_COLUMNS,
    FIXED_LENGTH_TRANSIENT_S,
    CycleRecorder,
    cycle_metrics,
    cycle_plots,
    fixed_length_metrics,
)
from orchestrator.analysis.results import TimeSeriesWriter, run_times
from orchestrator.analysis.stream import ColumnStatistics
from orchestrator.errors import Problem, RunError, RunInterrupted, ScenarioError
from orchestrator.master.connections import Connection, CouplingSettings, check_connections
from orchestrator.master.execution import Execution, Recorder
from orchestrator.master.schemes import get_scheme
from orchestrator.master.slaves import SlaveError
from orchestrator.runs import interrupt
from orchestrator.runs.checks import (
    finite_sink,
    first_nonfinite,
    nonfinite_message,
    setup_problems,
    size_problems,
)
from orchestrator.runs.registry import progress_bar
from orchestrator.scenario.system import SystemScenario, SystemUnit, apply_overrides

log = logging.getLogger(__name__)

#: Causalities whose value can be set before initialisation.
SETTABLE = ("parameter", "input")


@dataclasses.dataclass
class System:
    """What the execution of a system needs, built and checked.

    Attributes
    ----------
    slaves : dict
        Unit name -> slave, in the order of ``units``.
    connections : list of Connection
    parameters, feedthrough : dict
        Per unit.
    record : dict
        Unit -> variables to record.
    """

    slaves: dict[str, Any]
    connections: list[Connection]
    parameters: dict[str, dict[str, Any]]
    feedthrough: dict[str, bool]
    record: dict[str, list[str]]

    def terminate(self) -> None:
        """Free the slaves (FMU instances and their extracted files)."""
        for slave in self.slaves.values():
            slave.terminate()


def _resolve(path: str, base_dir: Path | None) -> Path:
    p = Path(path)
    return p if p.is_absolute() or base_dir is None else base_dir / p


def _builtin_slave(scenario: SystemScenario, unit: SystemUnit, duration_s: float) -> Any:
    from orchestrator.units.builtin import KiteSlave, PlatformSlave

    problems: list[Problem] = []
    s = apply_overrides(scenario, unit, "", problems)
    if problems:  # checked by the loader; a record built in Python may still be wrong
        raise ValueError("; ".join(map(str, problems)))
    if unit.builtin == "winch":
        from orchestrator.units.builtin import WinchSlave

        return WinchSlave(unit.name, s["winch"])
    if unit.builtin == "kite":
        return KiteSlave(
            unit.name, s["kite"], s["controller"], s["planner"], scenario.platform.exit_point_m
        )
    if unit.builtin == "mooring":
        from orchestrator.units.mooring import mooring_slave

        return mooring_slave(unit.name, scenario.platform.database, s["mooring"])
    from platform_unit.cummins import CumminsModel

    # the lines as a unit of their own (builtin: mooring) replace the linear mooring
    external = any(u.builtin == "mooring" for u in scenario.units)
    model = CumminsModel(s["platform"], s["waves"], external_mooring=external)
    return PlatformSlave(unit.name, model)


#: The platform outputs the validity check of a system run reads (the names of
#: :mod:`platform_unit.ports`), by the column name :func:`~orchestrator.runs.platform.run_validity`
#: takes them under: heave, roll, pitch and the exit point height.
VALIDITY_PORTS = {
    "heave_m": "platform.heave",
    "roll_rad": "platform.roll",
    "pitch_rad": "platform.pitch",
    "exit_point_z_m": "exit_point.z",
}


@dataclasses.dataclass(frozen=True)
class PlatformCheck:
    """The platform unit of a system whose validity a run checks.

    Attributes
    ----------
    unit : str
        Its name.
    ports : dict
        Column name of :data:`VALIDITY_PORTS` -> the unit's variable (those it has).
    platform, waves : PlatformParameters, WaveParameters or None
        Its parameter records when it is the builtin platform (in process or our
        ``SparPlatform`` FMU): then the incident wave is checked too; None for another
        platform (the motions only).
    """

    unit: str
    ports: dict[str, str]
    platform: Any | None
    waves: Any | None


def platform_check(scenario: SystemScenario, slaves: dict[str, Any]) -> PlatformCheck | None:
    """The first unit of ``scenario`` with a platform's heave, roll and pitch outputs (the
    names of :mod:`platform_unit.ports`), or None. For the builtin platform, in process or
    as our ``SparPlatform`` FMU (an SSP package's), its records: the system's ``platform``
    and ``waves`` sections with the unit's parameters (an FMU's parameters named like
    them, null values left out as the export does); parameters that do not make records
    leave the motions-only check."""
    for unit in scenario.units:
        slave = slaves[unit.name]
        ports = {k: v for k, v in VALIDITY_PORTS.items() if v in slave.variables}
        if not all(k in ports for k in ("heave_m", "roll_rad", "pitch_rad")):
            continue
        md = getattr(slave, "model_description", None)
        if unit.builtin != "platform" and (md is None or md.modelName != "SparPlatform"):
            return PlatformCheck(unit.name, ports, None, None)
        values = {
            k: v for k, v in unit.parameters.items() if k.split(".")[0] in ("platform", "waves")
        }
        problems: list[Problem] = []
        as_builtin = dataclasses.replace(unit, builtin="platform", fmu=None, parameters=values)
        try:
            sections = apply_overrides(scenario, as_builtin, "", problems)
        except (TypeError, ValueError) as exc:
            problems.append(Problem(unit.name, str(exc)))
        if problems:
            log.info("unit %s: the validity checks the motions only (%s)", unit.name, problems[0])
            return PlatformCheck(unit.name, ports, None, None)
        return PlatformCheck(unit.name, ports, sections["platform"], sections["waves"])
    return None


def system_validity(
    scenario: SystemScenario, check: PlatformCheck, series: np.ndarray
) -> dict[str, Any]:
    """The validity keys of a system run (rule (n) of docs/reliability.md) from the
    ``series`` of its platform unit, columns the time and ``check.ports`` in order, over
    the whole run (a system has no transient setting)."""
    from orchestrator.runs.platform import run_validity

    if series.shape[0] == 0:
        return {}
    cols = {name: series[:, 1 + j] for j, name in enumerate(check.ports)}
    return run_validity(
        series[:, 0],
        cols,
        platform=check.platform,
        waves=check.waves,
        duration_s=scenario.simulation.duration_s,
    )


def fmu_feedthrough(slave: Any) -> bool:
    """True if an output of an FMU depends directly on an input (FMI 2.0 ModelStructure).

    An output listed without ``dependencies`` depends on every variable; an FMU without
    inputs has no feedthrough.
    """
    md = slave.model_description
    inputs = {v.name for v in md.modelVariables if v.causality == "input"}
    if not inputs:
        return False
    for unknown in md.outputs:
        if unknown.dependencies is None:
            return True
        if any(d.name in inputs for d in unknown.dependencies):
            return True
    return False


def build(
    scenario: SystemScenario,
    *,
    source: str = "<scenario>",
    base_dir: Path | None = None,
) -> System:
    """Slaves, connections, parameters, feedthrough and recorded variables of a system.

    Raises
    ------
    ScenarioError
        With every problem of the units, connections, parameters and recorded variables,
        each at its YAML path (an FMU that cannot be loaded, a variable that does not
        exist, a unit mismatch ...).
    """
    from orchestrator.master.slaves import FMUSlave

    duration = scenario.simulation.duration_s
    slaves: dict[str, Any] = {}
    parameters: dict[str, dict[str, Any]] = {}
    feedthrough: dict[str, bool] = {}
    problems: list[Problem] = []
    try:
        for i, unit in enumerate(scenario.units):
            if unit.builtin is not None:
                try:
                    slaves[unit.name] = _builtin_slave(scenario, unit, duration)
                except ImportError as exc:  # an optional extra (mooring) not installed
                    problems.append(Problem(f"units[{i}].builtin", str(exc)))
                    continue
                except ValueError as exc:
                    if unit.builtin != "mooring":
                        raise
                    # the discretisation against the design (the internal step limit)
                    problems.append(Problem(f"units[{i}] (mooring)", str(exc)))
                    continue
                feedthrough[unit.name] = (
                    unit.builtin == "kite" if unit.feedthrough is None else unit.feedthrough
                )
                continue
            path = _resolve(unit.fmu or "", base_dir)
            if not path.is_file():
                problems.append(Problem(f"units[{i}].fmu", f"{path}: file not found"))
                continue
            try:
                slave = FMUSlave(path, unit.name)
            except SlaveError as exc:
                problems.append(Problem(f"units[{i}].fmu", str(exc)))
                continue
            slave.stop_time = scenario.simulation.start_s + duration
            slaves[unit.name] = slave
            parameters[unit.name] = dict(unit.parameters)
            feedthrough[unit.name] = (
                fmu_feedthrough(slave) if unit.feedthrough is None else unit.feedthrough
            )
            for key in unit.parameters:
                info = slave.variables.get(key)
                where = f"units[{i}].parameters.{key}"
                if info is None:
                    problems.append(Problem(where, f"unit {unit.name!r} has no variable {key!r}"))
                elif info.causality not in SETTABLE:
                    problems.append(
                        Problem(
                            where, f"{unit.name}.{key} cannot be set (causality {info.causality!r})"
                        )
                    )
        if problems:
            raise ScenarioError(source, problems)
        connections = [
            Connection(
                c.source[0],
                c.source[1],
                c.target[0],
                c.target[1],
                scale=1.0 if c.scale is None else c.scale,
                scale_declared=c.scale is not None,
                mode=c.mode,
            )
            for c in scenario.connections
        ]
        index = {f"connections[{c}]": j for j, c in enumerate(connections)}
        for pr in check_connections(slaves, connections):
            j = index.get(pr.path)
            path = pr.path if j is None else f"connections[{j}] ({pr.path[12:-1]})"
            problems.append(Problem(path, pr.message))
        record = _recorded(scenario, slaves, connections, problems)
        if problems:
            raise ScenarioError(source, problems)
    except BaseException:
        for slave in slaves.values():
            slave.terminate()
        raise
    return System(slaves, connections, parameters, feedthrough, record)


def _recorded(
    scenario: SystemScenario,
    slaves: dict[str, Any],
    connections: list[Connection],
    problems: list[Problem],
) -> dict[str, list[str]]:
    """Unit -> variables to record (default: every connected output), units in order."""
    record: dict[str, list[str]] = {u: [] for u in slaves}
    if scenario.output.record is None:
        for c in connections:
            if c.output not in record[c.source]:
                record[c.source].append(c.output)
    else:
        for j, ref in enumerate(scenario.output.record):
            unit, _, var = ref.partition(".")
            info = slaves[unit].variables.get(var)
            where = f"output.record[{j}]"
            if info is None:
                problems.append(Problem(where, f"unit {unit!r} has no variable {var!r}"))
            elif info.type != "Real":
                problems.append(Problem(where, f"only Real variables are recorded ({info.type})"))
            elif var in record[unit]:
                problems.append(Problem(where, f"{ref} is already recorded"))
            else:
                record[unit].append(var)
    return {u: v for u, v in record.items() if v}


def _start_kite(kite: Any, controller: Any, planner: Any) -> Any:
    from kite_unit.unit import KiteUnit

    return KiteUnit(kite, controller, planner)


def _start_winch(winch: Any) -> Any:
    from kite_unit.winch import WinchUnit

    return WinchUnit(winch)


#: How the set-up of a builtin unit is tried by the check (its sections in order).
_SETUP = {"kite": _start_kite, "winch": _start_winch}


def check_system_run(
    scenario: SystemScenario,
    *,
    source: str = "<scenario>",
    base_dir: Path | None = None,
    out_dir: Path | None = None,
) -> list[Problem]:
    """Every check a run makes (its size first, then the FMUs load, connections,
    parameters), without running; ``out_dir``: the output folder, whose file system must
    hold the time series."""
    problems = system_size_problems(scenario, out_dir=out_dir)
    for unit in scenario.units:  # the builtin kite and winch start with their sections
        if unit.builtin in ("kite", "winch"):
            sections = apply_overrides(scenario, unit, "", [])
            if all(v is not None for v in sections.values()):
                problems += setup_problems(
                    sections, _SETUP[unit.builtin], f"the builtin {unit.builtin}'s set-up"
                )
    if problems:  # a unit too large to build (a wave record) is not built
        return problems
    try:
        build(scenario, source=source, base_dir=base_dir).terminate()
    except ScenarioError as exc:
        return list(exc.problems)
    return []


def system_size_problems(scenario: SystemScenario, *, out_dir: Path | None = None) -> list[Problem]:
    """The size of a system run (:func:`orchestrator.runs.checks.size_problems`), from the
    scenario alone (before any unit is built): the recorded columns (``output.record``,
    else every connected output), the wave record of each builtin platform, the steps of
    each builtin unit and the communication steps of every unit."""
    sim, out, h = scenario.simulation, scenario.output, scenario.coupling.step_s
    duration = sim.duration_s
    if out.record is not None:
        columns = 1 + len(out.record)
    else:
        columns = 1 + len({c.from_ for c in scenario.connections})
    steps: list[tuple[str, float]] = [("exchange", len(scenario.units) * duration / h)]
    wave_units = []
    quiet: list[Problem] = []  # the sections' own problems are check_system's
    for unit in scenario.units:
        if unit.builtin is None:
            continue
        sections = apply_overrides(scenario, unit, "", quiet)
        section = sections.get(unit.builtin)
        if section is None:
            continue
        steps.append((unit.builtin, duration / section.internal_step_s))
        if unit.builtin == "platform" and sections.get("waves") is not None:
            wave_units.append(SimpleNamespace(platform=section, waves=sections["waves"]))
    held = min(columns, CYCLE_HELD_COLUMNS)  # CycleRecorder: a few columns of every row
    return size_problems(
        scenario,
        duration_s=duration,
        duration_key="simulation.duration_s",
        columns=columns,
        waves=bool(wave_units),
        held_columns=held,
        kite=False,
        interval_s=out.interval_s if out.interval_s is not None else h,
        wave_units=wave_units,
        steps=steps,
        out_dir=out_dir,
    )


def settings(scenario: SystemScenario) -> CouplingSettings:
    """The master's coupling settings of a system."""
    c = scenario.coupling
    return get_scheme(c.scheme).settings(c)  # (the loader refuses the reference)


class _Progress:
    """Observer that advances a progress bar (simulated seconds)."""

    def __init__(self, bar: Any, every: int, step_s: float):
        self.bar, self.every, self._per = bar, every, every * step_s
        self._done = 0.0

    def start(self, slaves: Any, n_steps: int) -> None:
        pass

    def observe(self, k: int, t: float, slaves: Any) -> None:
        if k:
            self.bar.update(round(self._done + self._per) - round(self._done))
            self._done += self._per


def _docs(system: System) -> tuple[dict[str, str], dict[str, str]]:
    """Description and unit of every recorded column."""
    docs = {"t_s": "time"}
    units = {"t_s": "s"}
    for unit, names in system.record.items():
        slave = system.slaves[unit]
        md = getattr(slave, "model_description", None)
        descriptions = {v.name: v.description for v in md.modelVariables} if md else {}
        for name in names:
            col = f"{unit}.{name}"
            docs[col] = descriptions.get(name) or f"{name} of unit {unit}"
            units[col] = slave.variables[name].unit or "-"
    return docs, units


def _prepare_builtin_fmus(scenario: SystemScenario, base_dir: Path | None) -> None:
    """Compile the units' kernels in this process if a unit is one of our FMUs.

    Our FMUs share the kernels compiled by the host (seconds to compile otherwise, on
    every instantiation; :func:`orchestrator.interop.fmu_build.prepare_host`).
    """
    try:
        from orchestrator.interop.fmu_build import prepare_host, read_build_info
    except ImportError:
        return
    for unit in scenario.units:
        path = None if unit.fmu is None else _resolve(unit.fmu, base_dir)
        if path is not None and path.is_file() and read_build_info(path) is not None:
            prepare_host()
            return


def simulate_system(
    scenario: SystemScenario,
    *,
    progress: bool = False,
    source: str = "<scenario>",
    base_dir: Path | None = None,
    open_sink: Callable[..., Callable[[np.ndarray], None]] | None = None,
) -> dict[str, Any]:
    """Run a system; return the records, column names, units, stats and timing.

    ``open_sink(columns, docs, units)``, called once the system is built, returns the
    callable that receives the records block by block (``output.block_rows``); the
    records returned are then empty.

    Raises
    ------
    ScenarioError
        A unit, connection, parameter or recorded variable is wrong.
    RunError
        A unit failed; ``partial`` holds the records up to the failure.
    """
    _prepare_builtin_fmus(scenario, base_dir)
    system = build(scenario, source=source, base_dir=base_dir)
    h = scenario.coupling.step_s
    duration = scenario.simulation.duration_s
    n_steps = round(duration / h)
    interval = scenario.output.interval_s
    every = 1 if interval is None else round(interval / h)
    # the platform's validity outputs are recorded too, also those the user does not
    # record (kept apart from the written columns)
    check = platform_check(scenario, system.slaves)
    variables = {u: list(v) for u, v in system.record.items()}
    if check is not None:
        names = variables.setdefault(check.unit, [])
        names.extend(v for v in check.ports.values() if v not in names)
    rec = Recorder(variables, every=every, block_rows=scenario.output.block_rows)
    all_columns = rec.columns()
    columns = ["t_s"] + [f"{u}.{n}" for u, names in system.record.items() for n in names]
    pick = [all_columns.index(c) for c in columns]
    picked = pick != list(range(len(all_columns)))
    checked = (
        []
        if check is None
        else [0, *(all_columns.index(f"{check.unit}.{v}") for v in check.ports.values())]
    )
    series: list[np.ndarray] = []
    docs, units = _docs(system)
    if open_sink is not None:
        # the first non-finite output ends the run; the blocks before it are kept
        user_sink = finite_sink(open_sink(columns, docs, units), columns, "the co-simulation")

        def sink(block: np.ndarray) -> None:
            if checked:
                series.append(block[:, checked])
            user_sink(block[:, pick] if picked else block)

        rec.sink = sink
    bar = progress_bar(scenario, duration, progress)  # type: ignore[arg-type]
    observers: list[Any] = [rec]
    if progress:
        observers.append(_Progress(bar, max(1, round(10.0 / h)), h))
    options: dict[str, Any] = {}
    if scenario.simulation.start_s:
        options["start_s"] = scenario.simulation.start_s
    try:
        ex = Execution(
            system.slaves,
            system.connections,
            settings(scenario),
            h,
            parameters=system.parameters,
            feedthrough=system.feedthrough,
            observers=observers,
            **options,
        )
    except ValueError as exc:
        system.terminate()
        raise ScenarioError(source, [Problem("coupling", str(exc))]) from None
    t_wall = time.perf_counter()
    error: Exception | None = None
    try:
        ex.run(
            n_steps,
            progress=lambda n: interrupt.check(ex.time_at(ex.stats.steps)),
            progress_every=max(1, round(10.0 / h)),
        )
    except (SlaveError, RunError) as exc:  # a unit, an interrupt, a non-finite output
        error = exc
    finally:
        bar.close()
        ex.terminate()
    data = rec.data()
    if checked:
        series.append(data[:, checked])
    result = {
        "data": data[:, pick] if picked else data,
        "columns": columns,
        "platform_check": check,
        "platform_series": np.concatenate(series) if series else np.zeros((0, 1)),
        "docs": docs,
        "units": units,
        "stats": ex.stats,
        "wall_time_s": time.perf_counter() - t_wall,
        # the stepping alone: the units' instantiation and initialisation are set-up
        "stepping_started_s": t_wall + ex.stats.init_time_s,
        "stepping_time_s": max(0.0, ex.stats.wall_time_s - ex.stats.init_time_s),
        "step_s": h,
        "n_steps": n_steps,
        "feedthrough": system.feedthrough,
        "connections": system.connections,
    }
    data = result["data"]
    bad = first_nonfinite(data)
    if bad is not None:
        row, _ = bad
        result["data"] = data[:row]
        error = RunError(
            nonfinite_message(data[row], result["columns"], "the co-simulation"),
            time_s=float(data[row, 0]),
        )
    if isinstance(error, RunInterrupted):
        raise RunInterrupted(error.signal, time_s=error.time_s, partial=result) from None
    if error is not None:
        t = error.time_s if error.time_s is not None else ex.time_at(ex.stats.steps)
        message = str(error)
        if isinstance(error, RunError):
            message = message.split(": ", 1)[1]
        raise RunError(message, time_s=t, partial=result) from None
    return result


def variable_statistics(data: np.ndarray, columns: list[str]) -> dict[str, dict[str, float]]:
    """Mean, std, min and max of every recorded column but time."""
    acc = ColumnStatistics()
    acc.add(data[:, 1:])
    return _statistics(acc, columns)


def _statistics(acc: ColumnStatistics, columns: list[str]) -> dict[str, dict[str, float]]:
    if acc.n == 0:
        return {}
    return {
        col: {
            "mean": float(acc.mean[j]),
            "std": float(acc.std[j]),
            "min": float(acc.min[j]),
            "max": float(acc.max[j]),
        }
        for j, col in enumerate(columns[1:])
    }


def run_system(
    scenario: SystemScenario,
    out_dir: Path,
    *,
    progress: bool = True,
    source: str = "<scenario>",
    base_dir: Path | None = None,
) -> dict[str, Any]:
    """Run a system; stream the time series to its file; return the summary (the
    statistics of every variable accumulated block by block)."""
    started = time.perf_counter()
    out = scenario.output
    opened: dict[str, Any] = {}
    acc = ColumnStatistics()
    span = [None, None]  # first and last time

    def open_sink(columns, docs, units):
        writer = TimeSeriesWriter(
            out_dir, columns, docs, fmt=out.timeseries, units=units, block_rows=out.block_rows
        )
        opened["writer"] = writer
        cycles = opened["cycles"] = CycleRecorder(columns)

        def sink(block: np.ndarray) -> None:
            writer.append(block)
            cycles.add(block)
            acc.add(block[:, 1:])
            if span[0] is None:
                span[0] = float(block[0, 0])
            span[1] = float(block[-1, 0])

        return sink

    try:
        res = simulate_system(
            scenario, progress=progress, source=source, base_dir=base_dir, open_sink=open_sink
        )
    except RunError as exc:
        if "writer" in opened:
            opened["writer"].close(failed=True)
        exc.partial = {"sim_time_s": exc.time_s}
        raise
    except BaseException:
        if "writer" in opened:
            opened["writer"].close(failed=True)
        raise
    opened["writer"].close()
    columns = res["columns"]
    stats = res["stats"]
    sim_time = span[1] - span[0] if span[0] is not None else 0.0
    check = res["platform_check"]
    validity = {} if check is None else system_validity(scenario, check, res["platform_series"])
    cycle: dict[str, Any] = {}
    series = opened["cycles"].series() if "cycles" in opened else None
    if series is not None:  # a run with a winch: the pumping-cycle metrics and plots
        cycle = cycle_metrics(*series)
        if cycle.get("n_cycles", 0) > 0:
            cycle["plots"] = cycle_plots(out_dir, *series)
        elif series[0][-1] - series[0][0] > FIXED_LENGTH_TRANSIENT_S:
            try:
                cycle.update(fixed_length_metrics(*series))
            except ValueError as exc:  # too short for a figure-eight after the transient
                log.warning("no fixed-length metrics: %s", exc)
    summary = {
        "status": "ok",
        "name": scenario.name,
        "kind": scenario.kind,
        **cycle,
        "sim_time_s": sim_time,
        **run_times(started, res["stepping_started_s"], res["stepping_time_s"], sim_time),
        "units": {
            u.name: {
                **({"fmu": u.fmu} if u.fmu is not None else {"builtin": u.builtin}),
                "feedthrough": res["feedthrough"][u.name],
            }
            for u in scenario.units
        },
        "connections": [
            f"{c}" + (f" (scale {c.scale:g})" if c.scale_declared else "") + f" [{c.mode}]"
            for c in res["connections"]
        ],
        "coupling": {
            **{k: v for k, v in dataclasses.asdict(scenario.coupling).items() if k != "backend"},
            "steps": stats.steps,
            "iterations": stats.iterations,
            "steps_without_convergence": stats.max_iterations_hit,
            "init_time_s": stats.init_time_s,
        },
        **validity,
        "variables": _statistics(acc, columns),
        "scenario": scenario.to_dict(),
    }
    summary["wall_time_s"] = time.perf_counter() - started
    return summary


__all__ = [
    "VALIDITY_PORTS",
    "PlatformCheck",
    "System",
    "build",
    "check_system_run",
    "fmu_feedthrough",
    "platform_check",
    "run_system",
    "simulate_system",
    "system_size_problems",
    "system_validity",
    "variable_statistics",
]
