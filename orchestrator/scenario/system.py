"""General systems (``kind: system``): any number of units and the connections between them.

A system scenario lists its units (an FMI 2.0 co-simulation FMU, or a builtin unit of this
project run in process), the connections ``unit.variable -> unit.variable`` with an
optional unit scale and the input mode (step mean or step start, see
:mod:`orchestrator.master.connections`), the coupling settings (the
:class:`~orchestrator.scenario.model.CouplingConfig` record of coupled scenarios), the run
length and what to record. The same description comes from an SSP package
(:func:`orchestrator.interop.ssp.load_ssp`), so one runner (:mod:`orchestrator.runs.system`)
serves both.

As for every scenario, the YAML data is validated into immutable records with the schema
engine (:mod:`orchestrator.scenario.schema`); every problem is reported at once with its
YAML path (``units[1].fmu``, ``connections[0].from`` ...). The builtin kinds and their
sections are those of the registered units (:mod:`orchestrator.units.registry`; the
records of :func:`system_scenario_type`): the builtin units take their parameters from
the same sections a coupled scenario uses (``kite``, ``controller``, ``planner`` for
``builtin: kite``; ``platform``, ``waves`` for ``builtin: platform``; ``winch`` for
``builtin: winch``), a plug-in unit from its own, and a
unit entry may override single values with the builtin FMUs' parameter names
(``parameters: {kite.tether_length_m: 1100, planner.target_plus[0]: 0.6}``).
"""

from __future__ import annotations

import dataclasses
import functools
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

from kite_unit.parameters import param
from orchestrator.errors import Problem, ScenarioError, UnitPluginError
from orchestrator.master.schemes import get_scheme, system_schemes
from orchestrator.scenario.model import LIMITS, CouplingConfig
from orchestrator.scenario.schema import parse_record, to_plain, unknown_key
from orchestrator.units.registry import UnitRegistry, unit_registry
from orchestrator.units.spec import UnitContext

_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_-]*$")
_PARAMETER = re.compile(r"^([A-Za-z_]\w*)\.([A-Za-z_]\w*)(?:\[(\d+)\])?$")

# YAML keys that are Python keywords: the record field carries a trailing underscore
_KEYWORD_KEYS = {"from": "from_"}

Value = bool | int | float | str


@dataclass(frozen=True)
class SystemUnit:
    """One unit of a system: an FMU or a builtin unit."""

    name: str = field(
        metadata={"unit": "-", "doc": "unit name, used in connections as name.variable"}
    )
    fmu: str | None = param(
        None, "-", "path to an FMI 2.0 co-simulation FMU (relative to the scenario file)"
    )
    builtin: str | None = param(
        None,
        "-",
        "a registered unit run in process, with its parameter sections "
        "(orchestrator.units.registry; the kinds are listed by system_scenario_type)",
    )
    parameters: dict[str, Value] = field(
        default_factory=dict,
        metadata={
            "unit": "-",
            "doc": "FMU parameter values; for a builtin unit, overrides of its sections "
            "named like the builtin FMUs' parameters (kite.tether_length_m)",
        },
    )
    feedthrough: bool | None = param(
        None,
        "-",
        "outputs depend directly on inputs (re-read after the inputs change); "
        "null = from the FMU's model structure (builtin: the kite is, the platform is not)",
    )

    def __post_init__(self) -> None:
        if not _NAME.match(self.name):
            raise ValueError(
                f"name {self.name!r}: expected letters, digits, '_' or '-' (no dots), "
                "starting with a letter"
            )
        if (self.fmu is None) == (self.builtin is None):
            raise ValueError(f"unit {self.name!r}: give exactly one of fmu: or builtin:")


@dataclass(frozen=True)
class SystemConnection:
    """``to = scale x from``, held over each communication step."""

    from_: str = field(metadata={"unit": "-", "doc": "source output, unit.variable"})
    to: str = field(metadata={"unit": "-", "doc": "target input, unit.variable"})
    scale: float | None = param(
        None,
        "-",
        "value in the target's unit = scale x value in the source's unit; required when "
        "the units differ, checked against the declared units",
    )
    mode: Literal["mean", "start"] = param(
        "mean",
        "-",
        "mean: the step mean of the input approximation; start: its value at the step "
        "start (an input the unit integrates itself, like the kite's exit point)",
    )

    def __post_init__(self) -> None:
        for key, ref in (("from", self.from_), ("to", self.to)):
            unit, dot, var = ref.partition(".")
            if not (dot and unit and var):
                raise ValueError(f"{key}: got {ref!r}, expected unit.variable")

    @property
    def source(self) -> tuple[str, str]:
        """(unit, variable) of the output."""
        unit, _, var = self.from_.partition(".")
        return unit, var

    @property
    def target(self) -> tuple[str, str]:
        """(unit, variable) of the input."""
        unit, _, var = self.to.partition(".")
        return unit, var


@dataclass(frozen=True)
class SystemSimulation:
    """Run length of a system."""

    duration_s: float = field(
        metadata={"unit": "s", "doc": "simulated time", "min": 0, "exclusive_min": True}
    )
    start_s: float = param(0.0, "s", "start time t0 (builtin platform units start at 0)")
    max_memory_mb: float | None = field(default=None, metadata=LIMITS["max_memory_mb"])
    max_output_mb: float | None = field(default=None, metadata=LIMITS["max_output_mb"])
    max_wall_time_h: float | None = field(default=None, metadata=LIMITS["max_wall_time_h"])


@dataclass(frozen=True)
class SystemOutput:
    """What a system run records and writes."""

    interval_s: float | None = param(
        None,
        "s",
        "sampling interval, a multiple of coupling.step_s; null = every communication step",
        min=0,
        exclusive_min=True,
    )
    record: tuple[str, ...] | None = param(
        None, "-", "variables to record as unit.variable; null = every connected output"
    )
    timeseries: Literal["parquet", "csv", "npz", "none"] = param(
        "parquet",
        "-",
        "time-series file: timeseries.parquet (streamed), timeseries.csv (streamed), "
        "timeseries.npz (float32) or none",
    )
    block_rows: int = param(
        65536, "-", "samples per block written to the time-series file during the run", min=1
    )


@dataclass(frozen=True)
class SystemScenario:
    """A system of units and connections (see the module docstring); the scenarios the
    loader builds are of :func:`system_scenario_type`, with the units' sections."""

    units: tuple[SystemUnit, ...] = field(
        metadata={"unit": "-", "doc": "the units: name with fmu: or builtin:"}
    )
    simulation: SystemSimulation = field(metadata={"unit": "-", "doc": "run length"})
    name: str = param("system", "-", "system name (used in reports)")
    kind: Literal["system"] = param("system", "-", "system = units and connections as listed")
    description: str = param("", "-", "free text")
    connections: tuple[SystemConnection, ...] = param((), "-", "from/to/scale/mode")
    coupling: CouplingConfig = field(default_factory=CouplingConfig)
    output: SystemOutput = field(default_factory=SystemOutput)
    # the parameter sections of the registered units are the fields of
    # system_scenario_type(), the class the loader builds

    @property
    def unit_names(self) -> list[str]:
        return [u.name for u in self.units]

    def sections(self, unit: SystemUnit) -> dict[str, Any]:
        """The parameter sections of a builtin unit with the unit's overrides applied."""
        if unit.builtin is None:
            raise ValueError(f"unit {unit.name!r} is not a builtin unit")
        problems: list[Problem] = []
        out = apply_overrides(self, unit, "", problems)
        if problems:
            raise ValueError("; ".join(map(str, problems)))
        return out

    def to_dict(self) -> dict[str, Any]:
        """The fully resolved scenario as plain data (YAML keys, every default filled in)."""
        data = to_plain(self)
        data["connections"] = [
            {("from" if k == "from_" else k): v for k, v in c.items()} for c in data["connections"]
        ]
        return data


#: Names of the classes :func:`system_scenario_type` derives (module attributes on access,
#: so that their records pickle).
_DERIVED = {"SystemScenarioOfUnits": 0, "SystemUnitOfUnits": 1}


def system_scenario_type(registry: UnitRegistry | None = None) -> type[SystemScenario]:
    """The system scenario record of the registered units (default: the installed ones):
    :class:`SystemScenario` with one field per unit section (defaults: the section
    records' defaults) and units whose ``builtin`` is one of the registered kinds.

    Raises
    ------
    UnitPluginError
        A unit's section has the name of a field of every system scenario.
    """
    return _derived(unit_registry() if registry is None else registry)[0]


@functools.lru_cache(maxsize=8)
def _derived(registry: UnitRegistry) -> tuple[type, type]:
    names = tuple(registry)
    kinds = "; ".join(f"{n}: {registry[n].description}" for n in names)
    unit_type = dataclasses.make_dataclass(
        "SystemUnitOfUnits",
        [
            (
                "builtin",
                Literal[names] | None,  # type: ignore[valid-type]
                param(None, "-", f"a builtin unit run in process, with its sections ({kinds})"),
            )
        ],
        bases=(SystemUnit,),
        frozen=True,
        namespace={"__module__": __name__, "__doc__": SystemUnit.__doc__},
    )
    own = {f.name for f in dataclasses.fields(SystemScenario)}
    fields: list[Any] = [
        (
            "units",
            tuple[unit_type, ...],  # type: ignore[valid-type]
            field(metadata={"unit": "-", "doc": "the units: name with fmu: or builtin:"}),
        )
    ]
    for key, record in registry.sections.items():
        if key in own:
            owner = next(n for n in names if key in registry[n].sections)
            where = registry.where.get(owner, f"unit {owner!r}")
            raise UnitPluginError(
                f"{where}: section {key!r} is a field of every system scenario; "
                "expected another section name"
            )
        fields.append((key, record, field(default_factory=record)))
    scenario_type = dataclasses.make_dataclass(
        "SystemScenarioOfUnits",
        fields,
        bases=(SystemScenario,),
        frozen=True,
        namespace={"__module__": __name__, "__doc__": SystemScenario.__doc__},
    )
    return scenario_type, unit_type


def __getattr__(name: str) -> Any:
    if name in _DERIVED:
        return _derived(unit_registry())[_DERIVED[name]]
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def unit_context(
    scenario: SystemScenario, unit: SystemUnit, sections: Mapping[str, Any]
) -> UnitContext:
    """The context of a builtin ``unit``'s hooks."""
    kinds = tuple(u.builtin for u in scenario.units)

    def others(kind: str) -> Mapping[str, Any] | None:
        matching = [u for u in scenario.units if u.builtin == kind]
        if len(matching) != 1:
            return None
        quiet: list[Problem] = []  # the sections' own problems are reported elsewhere
        out = apply_overrides(scenario, matching[0], "", quiet)
        return None if quiet or any(v is None for v in out.values()) else out

    return UnitContext(
        unit.name,
        sections,
        scenario,
        kinds,
        duration_s=scenario.simulation.duration_s,
        others=others,
    )


def apply_overrides(
    scenario: SystemScenario, unit: SystemUnit, path: str, problems: list[Problem]
) -> dict[str, Any]:
    """Sections of a builtin ``unit`` with its ``parameters`` applied; problems at ``path``."""
    assert unit.builtin is not None
    allowed = unit_registry().spec(unit.builtin).sections
    plain = {s: to_plain(getattr(scenario, s)) for s in allowed}
    touched: set[str] = set()
    for key, value in unit.parameters.items():
        where = f"{path}.{key}" if path else key
        m = _PARAMETER.match(key)
        if m is None or m.group(1) not in allowed:
            problems.append(
                Problem(
                    where,
                    f"a builtin {unit.builtin} takes section.field[index] of "
                    f"{', '.join(allowed)} (the builtin FMU's parameter names)",
                )
            )
            continue
        section, name, index = m.group(1), m.group(2), m.group(3)
        record = plain[section]
        if name not in record:
            problems.append(Problem(where, unknown_key(name, record, f"of {section}")))
            continue
        if index is None:
            record[name] = value
        else:
            items = record[name]
            i = int(index)
            if not isinstance(items, list) or i >= len(items):
                n = len(items) if isinstance(items, list) else 0
                problems.append(Problem(where, f"{section}.{name} has {n} items, no index {i}"))
                continue
            items[i] = value
        touched.add(section)
    out = {}
    for section, cls in allowed.items():
        if section in touched:
            prefix = f"{path}.{section}" if path else section
            out[section] = parse_record(cls, plain[section], prefix, problems)
        else:
            out[section] = getattr(scenario, section)
    return out


def _rename_keys(data: Any) -> Any:
    """YAML ``connections`` entries with their keyword keys renamed for the records."""
    if not isinstance(data, Mapping) or not isinstance(data.get("connections"), list):
        return data
    data = dict(data)
    data["connections"] = [
        {_KEYWORD_KEYS.get(k, k): v for k, v in c.items()} if isinstance(c, Mapping) else c
        for c in data["connections"]
    ]
    return data


def _restore_names(problem: Problem) -> Problem:
    path, message = problem.path, problem.message
    for yaml_key, field_name in _KEYWORD_KEYS.items():
        path = re.sub(rf"\.{field_name}\b", f".{yaml_key}", path)
        message = re.sub(rf"\b{field_name}\b", yaml_key, message)
    return Problem(path, message)


def _multiple(value: float, step: float) -> bool:
    ratio = value / step
    return round(ratio) >= 1 and abs(ratio - round(ratio)) <= 1e-9 * max(1.0, ratio)


def check_system(scenario: SystemScenario, data: Mapping[str, Any]) -> list[Problem]:
    """Cross-record rules of a system, each problem at its YAML path."""
    problems: list[Problem] = []
    names = scenario.unit_names
    if not names:
        problems.append(Problem("units", "a system needs at least one unit"))
    seen: dict[str, int] = {}
    for i, unit in enumerate(scenario.units):
        if unit.name in seen:
            problems.append(
                Problem(f"units[{i}].name", f"{unit.name!r} is already units[{seen[unit.name]}]")
            )
        seen.setdefault(unit.name, i)
    c = scenario.coupling
    raw_coupling = data.get("coupling") if isinstance(data.get("coupling"), Mapping) else {}
    if get_scheme(c.scheme).reference:
        allowed = ", ".join(repr(n) for n in system_schemes())
        problems.append(
            Problem(
                "coupling.scheme",
                f"got {c.scheme!r}, expected one of {allowed} "
                f"({c.scheme} is the coupled kite-platform reference only)",
            )
        )
    if "backend" in raw_coupling:
        problems.append(
            Problem("coupling.backend", "not used by kind: system (each unit has fmu: or builtin:)")
        )
    if sorted(c.sequence) != sorted(names):
        problems.append(
            Problem(
                "coupling.sequence",
                f"got {list(c.sequence)}, expected every unit once ({', '.join(names)})",
            )
        )
    for j, conn in enumerate(scenario.connections):
        for key, (unit, _) in (("from", conn.source), ("to", conn.target)):
            if unit not in seen:
                problems.append(
                    Problem(
                        f"connections[{j}].{key}",
                        f"no unit named {unit!r} (units: {', '.join(names)})",
                    )
                )
    if scenario.output.record is not None:
        for j, ref in enumerate(scenario.output.record):
            unit, dot, var = ref.partition(".")
            if not (dot and var):
                problems.append(
                    Problem(f"output.record[{j}]", f"got {ref!r}, expected unit.variable")
                )
            elif unit not in seen:
                problems.append(Problem(f"output.record[{j}]", f"no unit named {unit!r}"))
    h = c.step_s
    if scenario.output.interval_s is not None and not _multiple(scenario.output.interval_s, h):
        problems.append(
            Problem(
                "output.interval_s",
                f"{scenario.output.interval_s} s must be an integer multiple of "
                f"coupling.step_s = {h} s",
            )
        )
    registry = unit_registry()
    for i, unit in enumerate(scenario.units):
        where = f"units[{i}]"
        if unit.builtin is None:
            continue
        spec = registry.spec(unit.builtin)
        sections = apply_overrides(scenario, unit, f"{where}.parameters", problems)
        if any(s is None for s in sections.values()):
            continue
        if spec.check is not None:
            problems += spec.check(unit_context(scenario, unit, sections), where)
        if spec.starts_at_zero and scenario.simulation.start_s != 0.0:
            problems.append(
                Problem("simulation.start_s", f"the builtin {spec.name} {unit.name!r} starts at 0")
            )
        dt = spec.step_s(sections)
        if dt is not None and not _multiple(h, dt):
            problems.append(
                Problem(
                    "coupling.step_s",
                    f"{h} s must be an integer multiple of {spec.internal_step} = {dt} s "
                    f"(unit {unit.name!r})",
                )
            )
    return problems


def system_from_data(data: Mapping[str, Any], source: str = "<scenario>") -> SystemScenario:
    """Validate plain data (YAML, or an SSP package read into the same form).

    Raises
    ------
    ScenarioError
        With every problem found, each at its YAML path.
    """
    data = _rename_keys(data)
    coupling = data.get("coupling")
    units = data.get("units")
    if isinstance(units, list) and (coupling is None or isinstance(coupling, Mapping)):
        if "sequence" not in (coupling or {}):
            # the default Gauss-Seidel order: the units as listed
            names = [u.get("name") for u in units if isinstance(u, Mapping)]
            if all(isinstance(n, str) for n in names):
                data = {**data, "coupling": {**(coupling or {}), "sequence": names}}
    problems: list[Problem] = []
    scenario = parse_record(system_scenario_type(), data, "", problems)
    if not problems:
        problems = check_system(scenario, data)
    if not problems:
        scenario = with_mooring_lines(scenario, problems)
    if problems:
        raise ScenarioError(source, [_restore_names(p) for p in problems])
    return scenario


def with_mooring_lines(scenario: SystemScenario, problems: list[Problem]) -> SystemScenario:
    """The system with ``platform.mooring: moordyn`` made explicit: a builtin ``mooring``
    unit (the MoorDyn lines) after its builtin platform, connected to it (pose and
    velocity at the step start to the lines, their force and moment back as the
    platform's ``mooring_load.<dof>``), its force and fairlead tensions recorded.

    A system that already has a builtin mooring unit, or ``mooring: linear``, is returned
    as it is; problems (no single builtin platform, a unit name taken) go to ``problems``.
    """
    if scenario.platform.mooring != "moordyn":
        return scenario
    from orchestrator.units.mooring_spec import SPEC as MOORING
    from orchestrator.units.platform import SPEC as PLATFORM

    if any(u.builtin == MOORING.name for u in scenario.units):
        return scenario  # the lines are there already (a resolved scenario)
    platforms = [u.name for u in scenario.units if u.builtin == PLATFORM.name]
    if len(platforms) != 1:
        problems.append(
            Problem(
                "platform.mooring",
                f"moordyn needs exactly one builtin platform unit, got {len(platforms)}",
            )
        )
        return scenario
    from platform_unit.moordyn_mooring import (
        FORCE_OUTPUTS,
        INPUTS,
        LINE_HEADINGS_DEG,
        tension_outputs,
    )
    from platform_unit.ports import MOORING_LOAD_INPUTS

    platform, lines = platforms[0], MOORING.name
    if lines in scenario.unit_names:
        problems.append(
            Problem("platform.mooring", f"moordyn adds a unit {lines!r}; the name is taken")
        )
        return scenario
    # (the wiring of orchestrator.units.mooring.mooring_connections)
    conns = tuple(
        SystemConnection(f"{platform}.{p.name}", f"{lines}.{p.name}", mode="start") for p in INPUTS
    ) + tuple(
        SystemConnection(f"{lines}.{p.name}", f"{platform}.{q.name}")
        for p, q in zip(FORCE_OUTPUTS, MOORING_LOAD_INPUTS, strict=True)
    )
    seq = list(scenario.coupling.sequence)
    seq.insert(seq.index(platform) + 1, lines)
    record = scenario.output.record
    if record is not None:
        added = [f"{lines}.mooring.force.{a}" for a in "xyz"]
        added += [f"{lines}.{p.name}" for p in tension_outputs(len(LINE_HEADINGS_DEG))]
        record = (*record, *(r for r in added if r not in record))
    return dataclasses.replace(
        scenario,
        # (a unit of the record type of the others: the registry's derived SystemUnit)
        units=(*scenario.units, type(scenario.units[0])(lines, builtin=MOORING.name)),
        connections=(*scenario.connections, *conns),
        coupling=dataclasses.replace(scenario.coupling, sequence=tuple(seq)),
        output=dataclasses.replace(scenario.output, record=record),
    )


__all__ = [
    "SystemConnection",
    "SystemOutput",
    "SystemScenario",
    "SystemSimulation",
    "SystemUnit",
    "apply_overrides",
    "check_system",
    "system_from_data",
    "system_scenario_type",
    "unit_context",
    "with_mooring_lines",
]
