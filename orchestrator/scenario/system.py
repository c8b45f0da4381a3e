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
YAML path (``units[1].fmu``, ``connections[0].from`` ...). Builtin units take their
parameters from the same sections a coupled scenario uses (``kite``, ``controller``,
``planner`` for ``builtin: kite``; ``platform``, ``waves`` for ``builtin: platform``;
``winch`` for ``builtin: winch``), and a
unit entry may override single values with the builtin FMUs' parameter names
(``parameters: {kite.tether_length_m: 1100, planner.target_plus[0]: 0.6}``).
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

from kite_unit.parameters import (
    ControllerParameters,
    KiteParameters,
    PlannerParameters,
    WinchParameters,
    param,
)
from orchestrator.errors import Problem, ScenarioError
from orchestrator.master.schemes import get_scheme, system_schemes
from orchestrator.scenario.model import LIMITS, CouplingConfig
from orchestrator.scenario.schema import parse_record, to_plain, unknown_key
from platform_unit.moordyn_mooring import MoorDynSettings
from platform_unit.parameters import PlatformParameters, WaveParameters

#: Scenario sections behind each builtin unit's parameters (as the builtin FMUs').
BUILTIN_SECTIONS: dict[str, dict[str, type]] = {
    "kite": {
        "kite": KiteParameters,
        "controller": ControllerParameters,
        "planner": PlannerParameters,
    },
    "platform": {"platform": PlatformParameters, "waves": WaveParameters},
    "winch": {"winch": WinchParameters},
    "mooring": {"mooring": MoorDynSettings},  # the lines of the platform's database
}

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
    builtin: Literal["kite", "platform", "winch", "mooring"] | None = param(
        None,
        "-",
        "a builtin unit run in process, with the parameter sections of a coupled scenario; "
        "mooring: the MoorDyn lines of the platform's database (the mooring extra), whose "
        "system's builtin platforms leave K_m, B_m, M_m out and take mooring_load.<dof>",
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
    """A system of units and connections (see the module docstring)."""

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
    kite: KiteParameters = field(default_factory=KiteParameters)
    controller: ControllerParameters = field(default_factory=ControllerParameters)
    planner: PlannerParameters = field(default_factory=PlannerParameters)
    platform: PlatformParameters = field(default_factory=PlatformParameters)
    waves: WaveParameters = field(default_factory=WaveParameters)
    winch: WinchParameters = field(default_factory=WinchParameters)
    mooring: MoorDynSettings = field(default_factory=MoorDynSettings)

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


def apply_overrides(
    scenario: SystemScenario, unit: SystemUnit, path: str, problems: list[Problem]
) -> dict[str, Any]:
    """Sections of a builtin ``unit`` with its ``parameters`` applied; problems at ``path``."""
    assert unit.builtin is not None
    allowed = BUILTIN_SECTIONS[unit.builtin]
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
    _check_winch_length(scenario, problems)
    for i, unit in enumerate(scenario.units):
        where = f"units[{i}]"
        if unit.builtin is None:
            continue
        sections = apply_overrides(scenario, unit, f"{where}.parameters", problems)
        if any(s is None for s in sections.values()) or unit.builtin == "mooring":
            continue
        if unit.builtin == "kite":
            dt = sections["kite"].internal_step_s
            if not _multiple(sections["controller"].sample_time_s, dt):
                problems.append(
                    Problem(
                        where,
                        f"controller.sample_time_s = {sections['controller'].sample_time_s} s "
                        f"must be an integer multiple of kite.internal_step_s = {dt} s",
                    )
                )
            steps = {"kite.internal_step_s": dt}
        elif unit.builtin == "winch":
            steps = {"winch.internal_step_s": sections["winch"].internal_step_s}
        else:
            steps = {"platform.internal_step_s": sections["platform"].internal_step_s}
            if scenario.simulation.start_s != 0.0:
                problems.append(
                    Problem("simulation.start_s", f"the builtin platform {unit.name!r} starts at 0")
                )
        for key, dt in steps.items():
            if not _multiple(h, dt):
                problems.append(
                    Problem(
                        "coupling.step_s",
                        f"{h} s must be an integer multiple of {key} = {dt} s (unit {unit.name!r})",
                    )
                )
    return problems


def _check_winch_length(scenario: SystemScenario, problems: list[Problem]) -> None:
    """A builtin winch and a builtin kite start with the same tether length."""
    kites = [u for u in scenario.units if u.builtin == "kite"]
    winches = [u for u in scenario.units if u.builtin == "winch"]
    if len(kites) != 1 or len(winches) != 1:
        return
    quiet: list[Problem] = []  # the sections' own problems are reported below
    kite = apply_overrides(scenario, kites[0], "", quiet).get("kite")
    winch = apply_overrides(scenario, winches[0], "", quiet).get("winch")
    if kite is None or winch is None or quiet:
        return
    if abs(winch.start_length_m() - kite.tether_length_m) > 1e-9:
        problems.append(
            Problem(
                "winch",
                f"the winch starts at {winch.start_length_m():g} m (initial_length_m, or "
                f"min_length_m when null) but kite.tether_length_m is "
                f"{kite.tether_length_m:g} m; expected them equal",
            )
        )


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
    scenario = parse_record(SystemScenario, data, "", problems)
    if not problems:
        problems = check_system(scenario, data)
    if problems:
        raise ScenarioError(source, [_restore_names(p) for p in problems])
    return scenario


__all__ = [
    "BUILTIN_SECTIONS",
    "SystemConnection",
    "SystemOutput",
    "SystemScenario",
    "SystemSimulation",
    "SystemUnit",
    "apply_overrides",
    "check_system",
    "system_from_data",
]
