"""Scenario files: YAML data -> validated, immutable :class:`Scenario` records.

A scenario is data first (YAML), then parsed into typed records (this module), then
applied by a runner (:mod:`orchestrator.runs.registry`). The loader reports every problem at
once, each with its dotted YAML path, the bad value and what was expected
(:class:`orchestrator.errors.ScenarioError`). ``--set a.b=value`` overrides are applied
to the YAML data before validation, so they are checked exactly like the file.
"""

from __future__ import annotations

import json
import logging
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import yaml

from kite_unit.parameters import ControllerParameters, KiteParameters, PlannerParameters, param
from orchestrator.errors import Problem, ScenarioError, UserError
from orchestrator.master.schemes import DEFAULT as DEFAULT_SCHEME
from orchestrator.master.schemes import SCHEMES, get_scheme, iterative, option_field
from orchestrator.scenario.schema import parse_record, set_dotted, to_plain
from orchestrator.scenario.schema import show as schema_show
from platform_unit.parameters import PlatformParameters, TetherLoadParameters, WaveParameters

log = logging.getLogger(__name__)


#: The size limits of a run (``simulation.*`` of every kind, system scenarios too),
#: checked before it starts (:func:`orchestrator.runs.checks.size_problems`).
LIMITS: dict[str, dict[str, Any]] = {
    "max_memory_mb": {
        "unit": "MB",
        "doc": "largest memory a run may need (recorded rows, wave record), estimated "
        "before it starts; a larger run is refused. null = a quarter of this machine's memory",
        "min": 0,
        "exclusive_min": True,
    },
    "max_output_mb": {
        "unit": "MB",
        "doc": "largest time-series file a run may write (rows x columns x bytes per value "
        "of output.timeseries), estimated before it starts; a larger run, or one larger "
        "than the free space of the output folder's file system, is refused. null = "
        "10000 MB (about thirty times a 24-hour coupled run)",
        "min": 0,
        "exclusive_min": True,
    },
    "max_wall_time_h": {
        "unit": "h",
        "doc": "longest a run may be expected to step (its steps at a conservative rate "
        "per kind of step), estimated before it starts; a longer run is refused. "
        "null = 24 h",
        "min": 0,
        "exclusive_min": True,
    },
}


@dataclass(frozen=True)
class SimulationSettings:
    """Run length, transient and the metrics window (docs/model.md, metrics)."""

    duration_s: float | None = param(
        None,
        "s",
        "simulated time; null = long enough for `figure_eights` complete figure-eights "
        "after the transient: an onshore run stops once they are complete (at most "
        "max_duration_s), a coupled run lasts the time a quick onshore run of the same "
        "kite predicts (transient + (figure_eights + 1.5) / f_traj, plus 3 %); a "
        "platform run needs a number",
        min=0,
        exclusive_min=True,
    )
    transient_s: float = param(400.0, "s", "initial transient excluded from the metrics", min=0)
    figure_eights: int = param(
        100, "-", "figure-eights evaluated after the transient (paper: 100)", min=1
    )
    max_duration_s: float = param(
        20000.0,
        "s",
        "with duration_s null: the longest an onshore run goes on, and the length the "
        "memory estimate of a coupled run assumes",
        min=0,
        exclusive_min=True,
    )
    exit_point_m: tuple[float, float, float] = param(
        (0.0, 0.0, 7.8475), "m", "fixed tether exit point for onshore runs, P_OK (paper)"
    )
    max_memory_mb: float | None = field(default=None, metadata=LIMITS["max_memory_mb"])
    max_output_mb: float | None = field(default=None, metadata=LIMITS["max_output_mb"])
    max_wall_time_h: float | None = field(default=None, metadata=LIMITS["max_wall_time_h"])


@dataclass(frozen=True)
class OutputSettings:
    """What a run writes."""

    interval_s: float = param(
        0.1, "s", "sampling interval of the recorded time series", min=0, exclusive_min=True
    )
    plots: bool = param(True, "-", "write PNG plots")
    timeseries: Literal["parquet", "csv", "npz", "none"] = param(
        "parquet",
        "-",
        "time-series file: timeseries.parquet (a Parquet dataset of float64 parts, "
        "streamed), timeseries.csv (streamed), timeseries.npz (compressed, float32, "
        "written at the end) or none (a failing run still writes what it computed, as npz)",
    )
    block_rows: int = param(
        65536,
        "-",
        "samples per block (Parquet part file) of the time series written while the run "
        "goes on (a killed run keeps its complete blocks); coupled runs hand the rows on "
        "in row groups of at most 8192 samples, the memory they hold",
        min=1,
    )


@dataclass(frozen=True)
class PortMap:
    """Where one port of the builtin interface lives on a unit's FMU."""

    variable: str = param("", "-", "the FMU variable that carries this port")
    scale: float | None = param(
        None,
        "-",
        "value in the receiving unit's unit = scale x value in the sending unit's "
        "unit (e.g. 0.001 for an FMU output in mm feeding the kite's m); required when the "
        "units differ, checked against the declared units",
    )


@dataclass(frozen=True)
class UnitSpec:
    """Which implementation of a unit a coupled scenario uses."""

    fmu: str = param(
        "builtin",
        "-",
        "'builtin' (this project's FMU, built on demand) or a path to an "
        "FMI 2.0 co-simulation FMU (relative to the scenario file)",
    )
    ports: dict[str, PortMap] = field(
        default_factory=dict,
        metadata={
            "unit": "-",
            "doc": "port map for a non-builtin FMU: builtin port name "
            "(e.g. tether_force.x) -> {variable, scale}",
        },
    )
    parameters: dict[str, bool | int | float | str] = field(
        default_factory=dict,
        metadata={"unit": "-", "doc": "extra FMI parameter values for a non-builtin FMU"},
    )


@dataclass(frozen=True)
class UnitsSettings:
    """The two units of a coupled scenario."""

    kite: UnitSpec = field(default_factory=UnitSpec)
    platform: UnitSpec = field(default_factory=UnitSpec)


@dataclass(frozen=True)
class CouplingConfig:
    """Master algorithm of a coupled scenario (orchestrator.master.connections)."""

    scheme: str = param(
        DEFAULT_SCHEME,
        "-",
        "coupling scheme (orchestrator/master/schemes/); monolithic = both units in "
        "process, exchanged at every internal step (the reference)",
        choices=SCHEMES,
    )
    step_s: float = param(0.05, "s", "communication step H", min=0, exclusive_min=True)
    extrapolation_order: int = param(
        0,
        "-",
        "order of the input approximation (0 = zero-order hold, 1 linear, 2 "
        "quadratic); the step mean of the polynomial is fed",
        min=0,
        max=2,
    )
    sequence: tuple[str, ...] = param(
        ("platform", "kite"),
        "-",
        "gauss_seidel order of the units (platform first: the admittance before the impedance)",
    )
    # the options of the schemes, as each scheme declares them
    max_iterations: int = option_field(iterative.NAME, "max_iterations")
    tolerance: float = option_field(iterative.NAME, "tolerance")
    relaxation: float = option_field(iterative.NAME, "relaxation")
    backend: Literal["fmu", "inprocess"] = param(
        "fmu", "-", "fmu: step the FMUs through fmpy; inprocess: the same units without FMI"
    )


@dataclass(frozen=True)
class Scenario:
    """One run: which units, their parameters, how long, what to write."""

    name: str = param("scenario", "-", "scenario name (used in reports)")
    kind: Literal["onshore", "platform", "coupled"] = param(
        "onshore",
        "-",
        "onshore = the kite unit with the exit point fixed at exit_point_m; "
        "platform = the platform unit alone in waves under a prescribed tether force; "
        "coupled = kite and platform co-simulated",
    )
    description: str = param("", "-", "free text")
    simulation: SimulationSettings = field(default_factory=SimulationSettings)
    kite: KiteParameters = field(default_factory=KiteParameters)
    controller: ControllerParameters = field(default_factory=ControllerParameters)
    planner: PlannerParameters = field(default_factory=PlannerParameters)
    output: OutputSettings = field(default_factory=OutputSettings)
    platform: PlatformParameters = field(default_factory=PlatformParameters)
    waves: WaveParameters = field(default_factory=WaveParameters)
    tether_load: TetherLoadParameters = field(default_factory=TetherLoadParameters)
    units: UnitsSettings = field(default_factory=UnitsSettings)
    coupling: CouplingConfig = field(default_factory=CouplingConfig)

    def __post_init__(self) -> None:
        ratio = self.controller.sample_time_s / self.kite.internal_step_s
        if abs(ratio - round(ratio)) > 1e-9 * max(1.0, ratio) or round(ratio) < 1:
            raise ValueError(
                f"controller.sample_time_s = {self.controller.sample_time_s} s must be an "
                f"integer multiple of kite.internal_step_s = {self.kite.internal_step_s} s"
            )
        ratio = self.output.interval_s / self.kite.internal_step_s
        if abs(ratio - round(ratio)) > 1e-9 * max(1.0, ratio) or round(ratio) < 1:
            raise ValueError(
                f"output.interval_s = {self.output.interval_s} s must be an integer multiple "
                f"of kite.internal_step_s = {self.kite.internal_step_s} s"
            )

        if self.kind == "coupled":
            self._check_coupled()

    def _check_coupled(self) -> None:
        c = self.coupling
        steps = {"kite.internal_step_s": self.kite.internal_step_s}
        if self.units.platform.fmu == "builtin":
            steps["platform.internal_step_s"] = self.platform.internal_step_s
        internal = get_scheme(c.scheme).internal_step
        h = self.kite.internal_step_s if internal else c.step_s
        for key, dt in steps.items():
            ratio = h / dt
            if abs(ratio - round(ratio)) > 1e-9 * max(1.0, ratio) or round(ratio) < 1:
                what = "the kite's internal step" if internal else f"coupling.step_s = {c.step_s} s"
                raise ValueError(f"{what} must be an integer multiple of {key} = {dt} s")
        ratio = self.output.interval_s / h
        if abs(ratio - round(ratio)) > 1e-9 * max(1.0, ratio) or round(ratio) < 1:
            raise ValueError(
                f"output.interval_s = {self.output.interval_s} s must be an "
                f"integer multiple of the communication step {h} s"
            )
        if sorted(c.sequence) != ["kite", "platform"]:
            raise ValueError(
                f"coupling.sequence must name 'kite' and 'platform' once each, "
                f"got {list(c.sequence)}"
            )

    def to_dict(self) -> dict[str, Any]:
        """The fully resolved scenario as plain data (every default filled in)."""
        return to_plain(self)


def parse_override(text: str) -> tuple[str, Any]:
    """Parse one ``--set dotted.key=value`` (the value is YAML: numbers, lists, null...)."""
    if "=" not in text:
        raise UserError(f"--set {text!r}: expected dotted.key=value")
    key, _, raw = text.partition("=")
    key = key.strip()
    if not key or any(not part for part in key.split(".")):
        raise UserError(f"--set {text!r}: expected dotted.key=value")
    try:
        value = yaml.load(raw, Loader=_strict_loader())
    except (yaml.YAMLError, RecursionError) as exc:
        first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise UserError(f"--set {key}: cannot parse value {schema_show(raw)} ({first})") from None
    except ValueError:  # an integer of more digits than Python converts (4300)
        raise UserError(f"--set {key}: value {schema_show(raw)} has too many digits") from None
    if raw.strip() == "":
        raise UserError(f"--set {key}: empty value")
    if isinstance(value, float) and not math.isfinite(value):
        raise UserError(f"--set {key}: value {schema_show(raw)} is not finite")
    return key, value


class _StrictLoader(yaml.SafeLoader):
    """yaml's safe loader that refuses a key given twice in one mapping (the plain loader
    keeps the last one silently: a second ``simulation:`` section would drop the first)."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict:
        seen: dict[Any, Any] = {}
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            try:
                duplicate = key in seen
            except TypeError:  # an unhashable key: reported by the base class
                break
            if duplicate:
                raise yaml.constructor.ConstructorError(
                    "while constructing a mapping",
                    node.start_mark,
                    f"duplicate key {schema_show(key)} (first at line "
                    f"{seen[key].start_mark.line + 1})",
                    key_node.start_mark,
                )
            seen[key] = key_node
        return super().construct_mapping(node, deep=deep)


def _strict_loader() -> type[yaml.SafeLoader]:
    """:class:`_StrictLoader` with its mapping constructor registered (on first use)."""
    tag = yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG
    if _StrictLoader.yaml_constructors.get(tag) is not _StrictLoader.construct_mapping:
        _StrictLoader.add_constructor(tag, _StrictLoader.construct_mapping)
    return _StrictLoader


#: Largest scenario file read [bytes] (scenario files are a few kilobytes).
MAX_YAML_BYTES = 4 * 2**20


def load_yaml_text(text: str, source: str) -> Any:
    """Parse YAML ``text`` strictly (safe types, no duplicate keys, bounded nesting);
    a problem is a one-line UserError naming ``source``, the line and column."""
    try:
        return yaml.load(text, Loader=_strict_loader())
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" (line {mark.line + 1}, column {mark.column + 1})" if mark else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise UserError(f"{source}: invalid YAML{where}: {problem}") from None
    except RecursionError:
        raise UserError(f"{source}: invalid YAML: nested too deeply") from None
    except ValueError:  # an integer of more digits than Python converts (4300)
        raise UserError(f"{source}: invalid YAML: a number with too many digits") from None


def read_yaml(path: str | Path) -> dict[str, Any]:
    """Read a YAML mapping, turning missing files and syntax errors into UserError."""
    p = Path(path)
    if not p.is_file():
        raise UserError(f"{p}: scenario file not found")
    try:
        size = p.stat().st_size
        if size > MAX_YAML_BYTES:
            raise UserError(f"{p}: {size} bytes, expected a scenario file of at most 4 MiB")
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise UserError(f"{p}: cannot read the file ({exc})") from None
    data = load_yaml_text(text, str(p))
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise UserError(f"{p}: expected a mapping at the top level, got {type(data).__name__}")
    return data


#: Scenario keys (a section or ``section.key``) that a run of each kind does not use,
#: with the reason shown in the warning.
IGNORED_BY_KIND: dict[str, dict[str, str]] = {
    "onshore": {
        "platform": "an onshore run has no platform",
        "waves": "an onshore run has no waves",
        "tether_load": "only platform runs apply a prescribed tether load",
        "units": "only coupled runs choose their units' FMUs",
        "coupling": "only coupled runs have a coupling scheme",
    },
    "platform": {
        "kite": "a platform run has no kite (the tether load is tether_load)",
        "controller": "a platform run has no kite controller",
        "planner": "a platform run has no path planner",
        "units": "only coupled runs choose their units' FMUs",
        "coupling": "only coupled runs have a coupling scheme",
        "simulation.figure_eights": "a platform run has no figure-eights",
        "simulation.exit_point_m": "the exit point is on the platform",
        "simulation.max_duration_s": "a platform run needs simulation.duration_s",
    },
    "coupled": {
        "tether_load": "the tether load of a coupled run comes from the kite",
        "simulation.exit_point_m": "the exit point of a coupled run is on the platform",
    },
}


def ignored_keys(data: Mapping[str, Any], kind: str) -> list[Problem]:
    """The keys of scenario ``data`` that a run of ``kind`` ignores (:data:`IGNORED_BY_KIND`),
    one problem per leaf key whose value differs from its default (a fully resolved
    scenario, which holds every key at its default, has none)."""
    defaults = _defaults()
    problems: list[Problem] = []
    for dotted, why in IGNORED_BY_KIND.get(kind, {}).items():
        node: Any = data
        default: Any = defaults
        for k in dotted.split("."):
            node = node.get(k, _UNSET) if isinstance(node, Mapping) else _UNSET
            default = default.get(k, _UNSET) if isinstance(default, Mapping) else _UNSET
        for path, value, dflt in _leaves(dotted, node, default):
            if value is not _UNSET and to_plain(value) != dflt:
                problems.append(Problem(path, f"ignored by a kind: {kind} run ({why})"))
    return problems


_UNSET = object()


def _leaves(path: str, value: Any, default: Any) -> list[tuple[str, Any, Any]]:
    if isinstance(value, Mapping) and isinstance(default, Mapping):
        out: list[tuple[str, Any, Any]] = []
        for k, v in value.items():
            out += _leaves(f"{path}.{k}", v, default.get(k, _UNSET))
        return out
    return [(path, value, default)]


def without_ignored(data: Mapping[str, Any], kind: str) -> dict[str, Any]:
    """Plain scenario ``data`` with every section a run of ``kind`` ignores
    (:data:`IGNORED_BY_KIND`) put back to its default: two scenarios that differ only there
    run the same (a sweep's cache key)."""
    out = json.loads(json.dumps(to_plain(data), default=str))
    defaults = _defaults()
    for dotted in IGNORED_BY_KIND.get(kind, {}):
        parts = dotted.split(".")
        node, default = out, defaults
        for k in parts[:-1]:
            node = node.get(k) if isinstance(node, dict) else None
            default = default.get(k) if isinstance(default, Mapping) else None
        if isinstance(node, dict) and parts[-1] in node:
            dflt = default.get(parts[-1]) if isinstance(default, Mapping) else None
            node[parts[-1]] = json.loads(json.dumps(dflt, default=str))
    return out


def _defaults() -> dict[str, Any]:
    """The default scenario as plain data (made on first use)."""
    if not _DEFAULTS:
        _DEFAULTS.append(Scenario().to_dict())
    return _DEFAULTS[0]


_DEFAULTS: list[dict[str, Any]] = []
_WARNED: set[str] = set()  # the warnings already logged by this process


def scenario_warnings(scenario: Any) -> tuple[Problem, ...]:
    """The warnings found when ``scenario`` was loaded (keys its kind ignores)."""
    return getattr(scenario, "_load_warnings", ())


def scenario_from_data(
    data: dict[str, Any], source: str = "<scenario>", *, strict: bool = False
) -> Scenario:
    """Validate plain data into a :class:`Scenario`; raise ScenarioError with all problems.

    ``kind: system`` data becomes a :class:`orchestrator.scenario.system.SystemScenario`.
    A key the scenario's kind ignores (:func:`ignored_keys`) is a warning, logged once per
    process and kept (:func:`scenario_warnings`); with ``strict`` it is a problem.
    """
    if data.get("kind") == "system":
        from orchestrator.scenario.system import system_from_data

        return system_from_data(data, source)  # type: ignore[return-value]
    problems: list[Problem] = []
    scenario = parse_record(Scenario, data, "", problems)
    if problems:
        raise ScenarioError(source, problems)
    ignored = ignored_keys(data, scenario.kind)
    if ignored and strict:
        raise ScenarioError(source, ignored)
    for p in ignored:
        text = f"{source}: {p}"
        if text not in _WARNED:
            _WARNED.add(text)
            log.warning("%s", text)
    object.__setattr__(scenario, "_load_warnings", tuple(ignored))
    return scenario


def load_scenario(
    path: str | Path, overrides: list[str] | tuple[str, ...] = (), *, strict: bool = False
) -> Scenario:
    """Load a scenario file and apply ``--set`` overrides, then validate everything
    (``strict``: a key the scenario's kind ignores is an error, see
    :func:`scenario_from_data`)."""
    data = read_yaml(path)
    for text in overrides:
        key, value = parse_override(text)
        set_dotted(data, key, value)
    resolve_paths(data, Path(path).parent)
    return scenario_from_data(data, str(path), strict=strict)


def resolve_paths(data: dict[str, Any], base_dir: Path) -> None:
    """Make a relative ``platform.database`` relative to ``base_dir`` (the scenario file's
    folder), as the FMU paths of ``units`` are, instead of the working directory."""
    platform = data.get("platform")
    if isinstance(platform, dict):
        db = platform.get("database")
        if isinstance(db, str) and db and not Path(db).is_absolute():
            platform["database"] = str(base_dir / db)
