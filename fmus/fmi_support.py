"""Helpers shared by the FMU slave scripts: parameter flattening, unit-carrying variables,
a flat value table and the choice between the installed and the bundled physics package.

This file is *not* imported under its own name inside an FMU. The build
(:mod:`orchestrator.interop.fmu_build`) copies it into every FMU as ``<prefix>_fmi_support.py``
(``awe_kite_fmi_support``, ``spar_platform_fmi_support``), because pythonfmu FMUs loaded in
one process share ``sys.modules``: two helper modules with one name would silently collide
(docs/model.md, FMU pitfalls). It must not import the orchestrator (FMUs carry no orchestrator).

Parameters
----------
Every field of the physics units' parameter dataclasses becomes one FMI parameter named by
its scenario key (``kite.tether_length_m``); a tuple field becomes one variable per element
(``planner.target_plus[0]``); ``X | None`` fields use a sentinel for null (a negative
number for non-negative reals, the empty string for strings), stated in the description.
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import importlib.util
import json
import logging
import math
import struct
import sys
import types
from collections.abc import Callable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any, Literal, Union, get_args, get_origin, get_type_hints

from pythonfmu import (
    Boolean,
    Fmi2Causality,
    Fmi2Initial,
    Fmi2Slave,
    Fmi2Variability,
    Integer,
    Real,
    String,
)
from pythonfmu.enums import Fmi2Status

#: Name of the manifest of a bundled package inside an FMU's resources.
MANIFEST_NAME = "manifest.json"

#: Kinds of value-table slots.
K_OTHER, K_INPUT, K_OUTPUT, K_PARAM = 0, 1, 2, 3

#: Sentinel of a null optional non-negative real parameter.
NULL_REAL = -1.0


# ---------------------------------------------------------------------- package choice
def file_digest(path: Path) -> str:
    """SHA-256 hex digest of a file's bytes."""
    return hashlib.sha256(path.read_bytes()).hexdigest()


def installed_package_matches(package: str, files: Mapping[str, str]) -> bool:
    """Whether the importable ``package`` has exactly the files (and digests) of a manifest.

    Every manifest file must exist with the same digest, and the installed package must
    have no Python file the manifest lacks.
    """
    try:
        spec = importlib.util.find_spec(package)
    except (ImportError, ValueError):
        return False
    if spec is None or not spec.submodule_search_locations:
        return False
    root = Path(next(iter(spec.submodule_search_locations)))
    for rel, digest in files.items():
        path = root / rel
        if not path.is_file() or file_digest(path) != digest:
            return False
    installed_py = {
        p.relative_to(root).as_posix() for p in root.rglob("*.py") if "__pycache__" not in p.parts
    }
    return installed_py <= set(files)


def choose_package(
    bundle_dir: Path, package: str, *, force_bundled: bool = False
) -> tuple[str, str]:
    """Name under which to import ``package``: the installed one or the FMU's bundled copy.

    The installed package is preferred when it is importable and identical to the
    bundled copy (same files, same digests): its numba cache then lives next to its
    sources and survives between runs. Otherwise the bundled copy is imported under its
    unique alias (the build renamed it), so it can never collide with a different
    ``package`` already imported in the process.

    Parameters
    ----------
    bundle_dir : Path
        Directory holding the manifest and the aliased copy of the package.
    package : str
        The package's real name (``kite_unit``).
    force_bundled : bool
        Use the bundled copy even when the installed package matches (tests).

    Returns
    -------
    (module name, origin) : tuple of str
        ``origin`` is ``"installed"`` or ``"bundled"``.
    """
    manifest_path = bundle_dir / MANIFEST_NAME
    if not manifest_path.is_file():  # a slave script run outside an FMU (development)
        return package, "installed"
    manifest = json.loads(manifest_path.read_text(encoding="utf-8"))
    if not force_bundled and installed_package_matches(package, manifest["files"]):
        return package, "installed"
    path = str(bundle_dir)
    if path not in sys.path:
        sys.path.append(path)
    return manifest["alias"], "bundled"


def guard_numba_cache(module: types.ModuleType) -> bool:
    """Keep numba's on-disk cache out of FMU calls; return whether the kernels were warm.

    Loading or writing numba's cache (``cache=True``) while pythonfmu's binary is calling
    into Python corrupts the heap of the host process (measured here: a crash at exit or
    at a later garbage collection, also with a one-function test FMU; compiling without
    the cache does not crash). So when the module's kernels have not been compiled yet
    by the host, caching is switched off for them and they compile in memory (a few
    seconds per instantiation). A Python host avoids that cost by compiling them itself
    before it loads the FMU (``orchestrator.interop.fmu_build.prepare_host``); the FMU then
    shares the host's compiled kernels, because it imports the same installed package.
    """
    try:
        from numba.core.caching import NullCache
        from numba.core.dispatcher import Dispatcher
    except ImportError:  # no numba: nothing to guard
        return True
    dispatchers = [v for v in vars(module).values() if isinstance(v, Dispatcher)]
    entry_points = [d for d in dispatchers if d.targetoptions.get("inline") != "always"]
    warm = bool(entry_points) and all(d.signatures for d in entry_points)
    if not warm:
        for d in dispatchers:
            if not d.signatures:
                d._cache = NullCache()
    return warm


# ---------------------------------------------------------------------- requirements
def _importable(module: str) -> bool:
    try:
        return importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):
        return False


def missing_requirements(requirements: Mapping[str, str]) -> list[str]:
    """The requirements (``{"scipy": "scipy>=1.10"}``: import name -> what to install)
    whose module the running Python cannot import."""
    return [req for module, req in requirements.items() if not _importable(module)]


def missing_message(label: str, missing: Sequence[str]) -> str:
    """The error an FMU reports when packages it needs are not installed."""
    names = ", ".join(r.split(">")[0].split("=")[0] for r in missing)
    quoted = " ".join(f"'{r}'" for r in missing)
    return (
        f"{label}: cannot start: the Python running this FMU ({sys.prefix}) lacks {names}; "
        f"install with: python -m pip install {quoted}"
    )


class SlaveLogHandler(logging.Handler):
    """Routes a physics package's log records to the FMI logger of the slave in a call.

    The packages log with :mod:`logging` (e.g. a step that is not a multiple of the
    internal step). Inside an FMU call those records become FMI log messages of the
    slave set in :attr:`slave` (status warning or error), instead of lines on the host's
    stderr; outside one they go where Python's last-resort handler would send them.
    """

    def __init__(self) -> None:
        super().__init__(logging.WARNING)
        #: The slave whose call is running, or None.
        self.slave: Any = None

    def emit(self, record: logging.LogRecord) -> None:
        slave = self.slave
        if slave is None:
            if not logging.getLogger().handlers and logging.lastResort is not None:
                logging.lastResort.handle(record)
            return
        status = Fmi2Status.warning if record.levelno < logging.ERROR else Fmi2Status.error
        slave.log(f"{slave.LABEL}: {record.getMessage()}", status)


def route_package_logs(package: str) -> SlaveLogHandler:
    """The :class:`SlaveLogHandler` of the logger ``package`` (attached on first use)."""
    logger = logging.getLogger(package)
    for handler in logger.handlers:
        if isinstance(handler, SlaveLogHandler):
            return handler
    handler = SlaveLogHandler()
    logger.addHandler(handler)
    return handler


# ---------------------------------------------------------------------- parameters
@dataclasses.dataclass(frozen=True)
class ParamSlot:
    """One scalar FMI parameter standing for one field (or tuple element) of a record."""

    name: str
    group: str
    field: str
    index: int | None
    kind: Literal["real", "integer", "boolean", "string"]
    optional: bool
    start: Any
    unit: str
    doc: str
    meta: Mapping[str, Any]
    choices: tuple[str, ...] = ()


def _scalar_kind(tp: Any) -> tuple[str, tuple[str, ...]]:
    if get_origin(tp) is Literal:
        choices = get_args(tp)
        if all(isinstance(c, str) for c in choices):
            return "string", tuple(choices)
        raise TypeError(f"unsupported Literal {tp!r}")
    if tp is bool:
        return "boolean", ()
    if tp is int:
        return "integer", ()
    if tp is float:
        return "real", ()
    if tp is str:
        return "string", ()
    raise TypeError(f"unsupported parameter type {tp!r}")


def _null_start(kind: str, name: str, meta: Mapping[str, Any]) -> Any:
    if kind == "string":
        return ""
    if kind == "real":
        lo = meta.get("min")
        if lo is None or lo < 0:
            raise TypeError(f"{name}: a null real needs a non-negative range for its sentinel")
        return NULL_REAL
    raise TypeError(f"{name}: null is not supported for {kind} parameters")


def parameter_slots(
    groups: Sequence[tuple[str, type]],
    tuple_lengths: Mapping[str, int] | None = None,
    extra_meta: Mapping[str, Mapping[str, Any]] | None = None,
) -> list[ParamSlot]:
    """Flatten the fields of parameter records into scalar FMI parameters.

    Parameters
    ----------
    groups : sequence of (prefix, dataclass type)
        E.g. ``[("kite", KiteParameters), ...]``; the prefix is the scenario key.
    tuple_lengths : mapping, optional
        Length of variable-length tuple fields whose default is null, by dotted name.
    extra_meta : mapping, optional
        Metadata added to a field's, by dotted name (e.g. ``{"min": 0}`` for a field
        whose record checks the sign itself, so that a negative null sentinel is safe).
    """
    tuple_lengths = dict(tuple_lengths or {})
    slots: list[ParamSlot] = []
    for prefix, cls in groups:
        hints = get_type_hints(cls)
        for f in dataclasses.fields(cls):
            if not f.init:
                continue
            name = f"{prefix}.{f.name}"
            tp = hints[f.name]
            default = f.default if f.default is not dataclasses.MISSING else f.default_factory()
            optional = False
            if get_origin(tp) in (Union, types.UnionType):
                args = [a for a in get_args(tp) if a is not type(None)]
                if len(args) != 1 or len(args) == len(get_args(tp)):
                    raise TypeError(f"{name}: unsupported union {tp!r}")
                tp, optional = args[0], True
            meta = {**f.metadata, **(extra_meta or {}).get(name, {})}
            unit = str(meta.get("unit", "-"))
            doc = str(meta.get("doc", ""))
            if get_origin(tp) is tuple:
                args = get_args(tp)
                if len(args) == 2 and args[1] is Ellipsis:
                    n = len(default) if default is not None else tuple_lengths.get(name)
                    if n is None:
                        raise TypeError(f"{name}: variable-length tuple needs tuple_lengths")
                    item_types = [args[0]] * n
                else:
                    item_types = list(args)
                for i, item_tp in enumerate(item_types):
                    kind, choices = _scalar_kind(item_tp)
                    start = _null_start(kind, name, meta) if default is None else default[i]
                    slots.append(
                        ParamSlot(
                            f"{name}[{i}]",
                            prefix,
                            f.name,
                            i,
                            kind,
                            optional,
                            start,
                            unit,
                            doc,
                            meta,
                            choices,
                        )
                    )
                continue
            kind, choices = _scalar_kind(tp)
            start = _null_start(kind, name, meta) if default is None else default
            slots.append(
                ParamSlot(
                    name, prefix, f.name, None, kind, optional, start, unit, doc, meta, choices
                )
            )
    return slots


def slot_description(slot: ParamSlot) -> str:
    """The FMI description of a parameter: its doc, the null rule, its unit if not SI-named."""
    text = slot.doc
    if slot.optional:
        text += " (null: empty string)" if slot.kind == "string" else " (null: negative value)"
    if slot.choices:
        text += " [" + " | ".join(slot.choices) + "]"
    return text


def _check_value(slot: ParamSlot, value: Any) -> None:
    meta = slot.meta
    if slot.kind == "string":
        if slot.choices and value not in slot.choices:
            raise ValueError(f"{slot.name} = {value!r}: expected one of " + ", ".join(slot.choices))
        return
    if slot.kind == "boolean":
        return
    unit = "" if slot.unit == "-" else f" {slot.unit}"
    if not math.isfinite(value):
        raise ValueError(f"{slot.name} = {value!r}: expected a finite number")
    lo, hi = meta.get("min"), meta.get("max")
    if lo is not None:
        if meta.get("exclusive_min", False) and not value > lo:
            raise ValueError(f"{slot.name} = {value!r}: expected a value > {lo}{unit}")
        if value < lo:
            raise ValueError(f"{slot.name} = {value!r}: expected a value >= {lo}{unit}")
    if hi is not None and value > hi:
        raise ValueError(f"{slot.name} = {value!r}: expected a value <= {hi}{unit}")


def _is_null(slot: ParamSlot, value: Any) -> bool:
    if not slot.optional:
        return False
    return value == "" if slot.kind == "string" else value < 0


def build_records(
    groups: Sequence[tuple[str, type]], slots: Sequence[ParamSlot], values: Sequence[Any]
) -> dict[str, Any]:
    """Build the parameter records from the current FMI parameter values.

    Raises
    ------
    ValueError
        Naming the FMI variable, when a value is out of range, not one of the choices, or
        a record's own checks fail.
    """
    kwargs: dict[str, dict[str, Any]] = {prefix: {} for prefix, _ in groups}
    tuples: dict[tuple[str, str], list[Any]] = {}
    for slot, value in zip(slots, values, strict=True):
        if slot.kind == "real":
            value = float(value)
        elif slot.kind == "integer":
            value = int(value)
        elif slot.kind == "boolean":
            value = bool(value)
        null = _is_null(slot, value)
        if not null:
            _check_value(slot, value)
        if slot.index is None:
            kwargs[slot.group][slot.field] = None if null else value
        else:
            tuples.setdefault((slot.group, slot.field), []).append(None if null else value)
    for (group, field), items in tuples.items():
        n_null = sum(v is None for v in items)
        if n_null == len(items):
            kwargs[group][field] = None
        elif n_null:
            raise ValueError(f"{group}.{field}: either all elements are null or none")
        else:
            kwargs[group][field] = tuple(items)
    records = {}
    for prefix, cls in groups:
        try:
            records[prefix] = cls(**kwargs[prefix])
        except ValueError as exc:
            raise ValueError(f"{prefix}: {exc}") from None
    return records


# ---------------------------------------------------------------------- variables
class UnitReal(Real):
    """A pythonfmu ``Real`` that writes its ``unit`` attribute (pythonfmu has none)."""

    def __init__(self, name: str, unit: str | None = None, **kwargs: Any):
        super().__init__(name, **kwargs)
        self.unit = unit if unit and unit != "-" else None

    def to_xml(self):
        node = super().to_xml()
        if self.unit:
            node.find("Real").set("unit", self.unit)
        return node


class ValueTable:
    """All variables of a slave in one flat list indexed by value reference.

    Real values live in :attr:`real` (one Python float per value reference; ``None`` for
    non-real slots) so that the slave's ``get_real``/``set_real`` are a list lookup per
    value; :attr:`kind` tells inputs, outputs and parameters apart. Non-real parameters
    live in :attr:`other`.
    """

    def __init__(self, slave: Any):
        self.slave = slave
        self.real: list[float | None] = []
        self.kind: list[int] = []
        self.other: dict[int, Any] = {}
        self.by_name: dict[str, int] = {}
        self.param_slots: list[ParamSlot] = []
        self.param_vrs: list[int] = []

    def _next_vr(self, name: str) -> int:
        if name in self.by_name:
            raise ValueError(f"duplicate FMI variable name {name!r}")
        vr = len(self.slave.vars)
        if vr != len(self.real):
            raise RuntimeError("variables registered outside the value table")
        self.by_name[name] = vr
        return vr

    def add_real(
        self, name: str, kind: int, start: float, unit: str | None, description: str
    ) -> int:
        """Register a Real input (continuous), output (continuous) or parameter (fixed)."""
        vr = self._next_vr(name)
        self.real.append(float(start))
        self.kind.append(kind)
        real = self.real
        if kind == K_INPUT:
            causality, variability, initial = Fmi2Causality.input, Fmi2Variability.continuous, None
        elif kind == K_OUTPUT:
            causality, variability = Fmi2Causality.output, Fmi2Variability.continuous
            initial = Fmi2Initial.calculated
        else:
            causality, variability, initial = (
                Fmi2Causality.parameter,
                Fmi2Variability.fixed,
                Fmi2Initial.exact,
            )
        var = UnitReal(
            name,
            unit=unit,
            causality=causality,
            variability=variability,
            initial=initial,
            description=description or None,
            getter=lambda: real[vr],
            setter=lambda v: self.slave.set_real([vr], [v]),
        )
        self.slave.register_variable(var, nested=False)
        return vr

    def add_parameter(self, slot: ParamSlot, can_set: Callable[[], bool]) -> int:
        """Register one flattened parameter (any type) with its start value."""
        if slot.kind == "real":
            vr = self.add_real(slot.name, K_PARAM, slot.start, slot.unit, slot_description(slot))
            self.param_slots.append(slot)
            self.param_vrs.append(vr)
            return vr
        vr = self._next_vr(slot.name)
        self.real.append(None)
        self.kind.append(K_PARAM)
        self.other[vr] = slot.start
        cls = {"integer": Integer, "boolean": Boolean, "string": String}[slot.kind]

        def setter(value: Any, vr: int = vr) -> None:
            if not can_set():  # it logs the error; raising would hit pythonfmu's bug
                return
            self.other[vr] = value
            self.slave._parameter_changed()

        var = cls(
            slot.name,
            causality=Fmi2Causality.parameter,
            variability=Fmi2Variability.fixed,
            initial=Fmi2Initial.exact,
            description=slot_description(slot) or None,
            getter=lambda vr=vr: self.other[vr],
            setter=setter,
        )
        self.slave.register_variable(var, nested=False)
        self.param_slots.append(slot)
        self.param_vrs.append(vr)
        return vr

    def parameter_values(self) -> list[Any]:
        """Current values of the parameters, in the order of :attr:`param_slots`."""
        return [
            self.real[vr] if self.real[vr] is not None else self.other[vr] for vr in self.param_vrs
        ]


class UnitSlave(Fmi2Slave):
    """What both builtin slaves share: the value table, reporting errors without raising,
    Real get/set, fixed parameters and the common part of the FMU state.

    No method may raise: pythonfmu 0.7's exception path releases the slave's Python
    objects twice (once when handling the error, once in ``fmi2FreeInstance``), which
    corrupts the host's heap. Errors are logged with status error instead; after one,
    every ``do_step`` returns False (``fmi2Discard``) and the outputs are NaN.

    A subclass sets :attr:`LABEL` (the prefix of its messages), registers its inputs
    first (value references ``0 .. N_INPUTS - 1``) and then its outputs (``OUTPUTS_START``
    to ``OUTPUTS_END``), and implements :meth:`_refresh`, :meth:`_advance`,
    :meth:`_unit_state` and :meth:`_restore_unit`.
    (pythonfmu takes the class with the longest hierarchy below ``Fmi2Slave`` in the
    slave script: the subclass, not this base.)
    """

    LABEL = "slave"
    N_INPUTS = 0
    OUTPUTS_START = 0
    OUTPUTS_END = 0

    def __init__(self, **kwargs: Any):
        super().__init__(**kwargs)
        self._table = ValueTable(self)
        self._real = self._table.real
        self._kind = self._table.kind
        self._input_vrs = list(range(self.N_INPUTS))
        self._initialized = False
        self._params_changed = True
        self._failed: str | None = None
        self._last_step = math.nan  # the step size of the previous do_step [s]
        self._log_handler: SlaveLogHandler | None = None

    @contextlib.contextmanager
    def _logs_to_fmi(self) -> Iterator[None]:
        """Route the physics package's log records to this slave's FMI logger meanwhile
        (``_log_handler``, set by the subclass); used where the package may warn: when
        the unit is built and at the first step of each new step size, never per step."""
        handler = self._log_handler
        if handler is None:
            yield
            return
        previous, handler.slave = handler.slave, self
        try:
            yield
        finally:
            handler.slave = previous

    # ------------------------------------------------------------------ errors
    def _fail(self, message: str) -> None:
        if self._failed is None:
            self._failed = message
            self.log(f"{self.LABEL}: {message}", Fmi2Status.error)
        o0, o1 = self.OUTPUTS_START, self.OUTPUTS_END
        self._real[o0:o1] = [math.nan] * (o1 - o0)

    def _can_set_parameters(self) -> bool:
        if self._initialized:
            self.log(f"{self.LABEL}: parameters are fixed after initialization", Fmi2Status.error)
            return False
        return True

    # ------------------------------------------------------------------ life cycle
    def _refresh(self) -> None:
        """Build the unit if needed and compute the outputs for the current inputs."""
        raise NotImplementedError

    def _advance(self, current_time: float, step_size: float) -> None:
        """Advance the unit from ``current_time`` by ``step_size`` [s] and update the
        outputs (may raise)."""
        raise NotImplementedError

    def exit_initialization_mode(self) -> None:
        self._params_changed = True
        with self._logs_to_fmi():
            self._refresh()
        self._initialized = True

    def do_step(self, current_time: float, step_size: float) -> bool:
        if self._failed is not None:
            return False
        try:
            if step_size == self._last_step:
                self._advance(current_time, step_size)
            else:  # a new step size: the unit may warn about it (once)
                self._last_step = step_size
                with self._logs_to_fmi():
                    self._advance(current_time, step_size)
        except Exception as exc:  # crash, overload with 'stop', bad step: report the time
            self._fail(f"step from t = {current_time:.9g} s failed: {exc}")
            return False
        return True

    # ------------------------------------------------------------------ values
    def _parameter_changed(self) -> None:
        """A parameter was set (before initialization)."""
        self._params_changed = True

    def _inputs_set(self) -> None:
        """Inputs were set (a direct-feedthrough unit marks its outputs stale)."""

    def _values(self, vrs: list[int]) -> list[float]:
        """The Real values of ``vrs`` (NaN and an error for other variables)."""
        r = self._real
        out = [r[vr] for vr in vrs]
        if None in out:
            self.log(f"{self.LABEL}: get_real of a non-Real variable", Fmi2Status.error)
            out = [math.nan if v is None else v for v in out]
        return out

    def set_real(self, vrs: list[int], values: list[float]) -> None:
        if vrs == self._input_vrs:  # the master's exchange: all inputs at once
            self._real[0 : self.N_INPUTS] = values
            self._inputs_set()
            return
        kind, r = self._kind, self._real
        for vr, value in zip(vrs, values, strict=False):
            k = kind[vr]
            if k == K_INPUT:
                r[vr] = value
            elif k == K_PARAM and not self._initialized and r[vr] is not None:
                r[vr] = value
                self._parameter_changed()
            else:
                self.log(
                    f"{self.LABEL}: {self.vars[vr].name} cannot be set now; ignored",
                    Fmi2Status.error,
                )
        self._inputs_set()

    # ------------------------------------------------------------------ state
    def _unit_state(self) -> dict[str, Any]:
        """The subclass's part of the FMU state (a deep copy)."""
        raise NotImplementedError

    def _restore_unit(self, state: dict[str, Any]) -> None:
        """Restore the subclass's part (the common values are restored already)."""
        raise NotImplementedError

    def _get_fmu_state(self) -> dict[str, Any]:
        unit = self._unit_state()
        return {
            "real": list(self._real),
            "other": {str(vr): v for vr, v in self._table.other.items()},
            "initialized": self._initialized,
            "params_changed": self._params_changed,
            "failed": self._failed,
            **unit,
        }

    def _set_fmu_state(self, state: dict[str, Any]) -> None:
        try:
            if isinstance(state, dict) and "invalid" in state:
                raise ValueError(state["invalid"])
            if not isinstance(state, dict) or len(state.get("real", ())) != len(self._real):
                raise ValueError("the state is not one of this FMU's (wrong number of values)")
            self._failed = state.get("failed")
            self._real[:] = state["real"]
            self._table.other.clear()
            self._table.other.update({int(vr): v for vr, v in state["other"].items()})
            self._restore_unit(state)
            self._initialized = state["initialized"]
            self._params_changed = state["params_changed"]
        except Exception as exc:  # never raise into pythonfmu (see the class docstring)
            self._fail(f"cannot restore the FMU state: {exc}")

    @staticmethod
    def _fmu_state_to_bytes(state: dict[str, Any]) -> bytes:
        return state_to_bytes(state)

    @staticmethod
    def _fmu_state_from_bytes(state: bytes) -> dict[str, Any]:
        try:  # data only, never code (see state_from_bytes); never raise into pythonfmu
            return state_from_bytes(state)
        except ValueError as exc:
            return {"invalid": str(exc)}


# ---------------------------------------------------------------------- FMU states
#: First bytes of a serialized FMU state, and the version of its layout.
STATE_MAGIC = b"AWEFMUST"
STATE_VERSION = 1
#: Largest serialized state accepted [bytes] (a state is a few hundred kilobytes).
MAX_STATE_BYTES = 256 * 2**20
#: Array types a state may hold (numpy dtype strings).
_STATE_DTYPES = ("<f8", "<f4", "<i8", "<i4", "<u4", "<c16", "|b1", "|u1")
_HEADER = "<8sIQQ"  # struct format: magic, version, JSON length, array bytes


def state_to_bytes(state: Any) -> bytes:
    """Serialize an FMU state as plain data: a JSON tree and raw array bytes.

    The tree may hold dicts with string keys, lists, tuples, None, bools, numbers,
    strings and numpy arrays of the types of ``_STATE_DTYPES``. Layout: a header (magic,
    :data:`STATE_VERSION`, the JSON length, the array bytes), the JSON text, the arrays.
    """
    import numpy as np

    arrays: list[bytes] = []

    def enc(o: Any) -> Any:
        if isinstance(o, np.ndarray):
            a = np.ascontiguousarray(o)
            if a.dtype.str not in _STATE_DTYPES:
                a = a.astype(a.dtype.newbyteorder("<"))
            if a.dtype.str not in _STATE_DTYPES:
                raise TypeError(f"FMU state: array of type {a.dtype} not supported")
            arrays.append(a.tobytes())
            return {"$a": [a.dtype.str, list(a.shape), len(arrays[-1])]}
        if isinstance(o, np.generic):
            return enc(o.item())
        if isinstance(o, dict):
            if not all(isinstance(k, str) for k in o):
                raise TypeError("FMU state: dict keys must be strings")
            return {"$d": {k: enc(v) for k, v in o.items()}}
        if isinstance(o, tuple):
            return {"$t": [enc(v) for v in o]}
        if isinstance(o, list):
            return [enc(v) for v in o]
        if o is None or isinstance(o, bool | int | str):
            return o
        if isinstance(o, float):
            return o if math.isfinite(o) else {"$f": repr(o)}
        raise TypeError(f"FMU state: {type(o).__name__} not supported")

    text = json.dumps(enc(state), allow_nan=False, separators=(",", ":")).encode("utf-8")
    blob = b"".join(arrays)
    return struct.pack(_HEADER, STATE_MAGIC, STATE_VERSION, len(text), len(blob)) + text + blob


def state_from_bytes(data: bytes) -> Any:
    """The state of :func:`state_to_bytes`; ValueError for anything else.

    Only data is read (JSON and raw arrays of the allowed types); the magic, the version
    and every size (header, arrays, total) are checked before use.
    """
    import numpy as np

    data = bytes(data)
    header = struct.calcsize(_HEADER)
    if len(data) < header or len(data) > MAX_STATE_BYTES:
        raise ValueError(f"FMU state of {len(data)} bytes: not a state of this FMU")
    magic, version, n_text, n_blob = struct.unpack_from(_HEADER, data)
    if magic != STATE_MAGIC:
        raise ValueError("not a serialized state of this FMU (wrong magic)")
    if version != STATE_VERSION:
        raise ValueError(f"FMU state version {version}, expected {STATE_VERSION}")
    if header + n_text + n_blob != len(data):
        raise ValueError(
            f"FMU state size {len(data)} bytes does not match its header "
            f"({header + n_text + n_blob} bytes)"
        )
    try:
        tree = json.loads(data[header : header + n_text].decode("utf-8"))
    except (UnicodeDecodeError, ValueError) as exc:
        raise ValueError(f"FMU state: unreadable ({exc})") from None
    blob = memoryview(data)[header + n_text :]
    pos = 0

    def dec(o: Any, depth: int = 0) -> Any:
        nonlocal pos
        if depth > 64:
            raise ValueError("FMU state: nested too deeply")
        if isinstance(o, list):
            return [dec(v, depth + 1) for v in o]
        if not isinstance(o, dict):
            return o
        if len(o) != 1:
            raise ValueError("FMU state: malformed node")
        ((tag, v),) = o.items()
        if tag == "$d" and isinstance(v, dict):
            return {k: dec(x, depth + 1) for k, x in v.items()}
        if tag == "$t" and isinstance(v, list):
            return tuple(dec(x, depth + 1) for x in v)
        if tag == "$f" and v in ("nan", "inf", "-inf"):
            return float(v)
        if tag == "$a" and isinstance(v, list) and len(v) == 3:
            dtype, shape, n = v
            if dtype not in _STATE_DTYPES or not all(isinstance(d, int) and d >= 0 for d in shape):
                raise ValueError(f"FMU state: array of type {dtype!r} not allowed")
            dt = np.dtype(dtype)
            if not isinstance(n, int) or n != dt.itemsize * math.prod(shape) or pos + n > len(blob):
                raise ValueError("FMU state: array size does not match its data")
            a = np.frombuffer(blob[pos : pos + n], dtype=dt).reshape(shape).copy()
            pos += n
            return a
        raise ValueError(f"FMU state: unknown node {tag!r}")

    state = dec(tree)
    if pos != len(blob):
        raise ValueError("FMU state: trailing array bytes")
    return state


__all__ = [
    "K_INPUT",
    "K_OTHER",
    "K_OUTPUT",
    "K_PARAM",
    "MANIFEST_NAME",
    "ParamSlot",
    "SlaveLogHandler",
    "UnitReal",
    "UnitSlave",
    "ValueTable",
    "build_records",
    "choose_package",
    "file_digest",
    "guard_numba_cache",
    "installed_package_matches",
    "missing_message",
    "missing_requirements",
    "parameter_slots",
    "route_package_logs",
    "state_from_bytes",
    "state_to_bytes",
]
