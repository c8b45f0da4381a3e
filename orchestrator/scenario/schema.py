"""Typed records from YAML mappings: the scenario loader's validation engine.

Any frozen dataclass whose fields carry the metadata convention below can be parsed from
a plain mapping (what ``yaml.safe_load`` returns). Every problem is collected with its
dotted YAML path, the bad value and what was expected, so a user sees all mistakes at once.

Field metadata convention (shared by :mod:`kite_unit` and :mod:`platform_unit`, which
declare it without importing this module)::

    field(default=..., metadata={"unit": "m", "doc": "...",
                                 "min": 0.0, "max": None, "exclusive_min": True})

A ``str`` field may carry ``"choices"``: the container of the allowed values (read when a
value is checked, so a registry such as the coupling schemes' may be passed itself).

Supported field types: ``bool``, ``int``, ``float`` (ints accepted), ``str``,
``typing.Literal``, ``tuple[float, ...]`` and fixed-length tuples, nested dataclasses,
and ``X | None``.
"""

from __future__ import annotations

import dataclasses
import reprlib
import types
from collections.abc import Callable, Iterable, Mapping
from typing import Any, Literal, TypeVar, Union, get_args, get_origin, get_type_hints

from orchestrator.errors import Problem

T = TypeVar("T")

_MISSING = object()


#: Longest rendering of a bad value in a message [characters].
MAX_VALUE_CHARS = 120


def show(value: Any) -> str:
    """A bounded ``repr`` of a value for messages: a deep or huge value (for example a YAML
    alias chain that expands to billions of items) is abbreviated, never expanded."""
    r = reprlib.Repr()
    r.maxlevel, r.maxdict, r.maxlist, r.maxtuple = 2, 4, 4, 4
    r.maxstring, r.maxother, r.maxlong = 60, 60, 40
    text = r.repr(value)
    return text if len(text) <= MAX_VALUE_CHARS else text[: MAX_VALUE_CHARS - 3] + "..."


def _yaml_hint(value: Any) -> str:
    """A hint for a number that YAML read as text: YAML 1.1 (PyYAML) reads ``1.8e5`` and
    ``2e5`` as strings; a float literal needs a dot and a signed exponent (``1.8e+5``)."""
    if not isinstance(value, str):
        return ""
    try:
        number = float(value)
    except ValueError:
        return ""
    if number != number or number in (float("inf"), float("-inf")):
        return ""
    return f" (YAML read {value!r} as text; write {_yaml_float(number)})"


def _yaml_float(x: float) -> str:
    """``x`` as a float literal YAML 1.1 reads as a number (``1.8e+05`` -> ``1.8e+5``)."""
    text = repr(x)
    if "e" in text:
        mant, exp = text.split("e")
        if "." not in mant:
            mant += ".0"
        sign = "-" if exp.startswith("-") else "+"
        text = f"{mant}e{sign}{int(exp.lstrip('+-'))}"
    return text


def _join(path: str, key: str | int) -> str:
    if isinstance(key, int):
        return f"{path}[{key}]"
    return f"{path}.{key}" if path else key


def _type_name(tp: Any) -> str:
    if dataclasses.is_dataclass(tp):
        return "a mapping"
    origin = get_origin(tp)
    if origin is dict:
        return f"a mapping of {_type_name(get_args(tp)[1])}"
    if origin is Literal:
        return _one_of(get_args(tp))
    if origin is tuple:
        args = get_args(tp)
        if len(args) == 2 and args[1] is Ellipsis:
            return f"a list of {_type_name(args[0])}"
        return f"a list of {len(args)} numbers"
    if origin in (Union, types.UnionType):
        return " or ".join(_type_name(a) for a in get_args(tp))
    if tp is type(None):
        return "null"
    if tp is float:
        return "a number"
    if tp is int:
        return "an integer"
    if tp is bool:
        return "true or false"
    if tp is str:
        return "a string"
    return getattr(tp, "__name__", str(tp))


def _one_of(choices: Iterable[Any]) -> str:
    return "one of " + ", ".join(repr(a) for a in choices)


def unknown_key(key: Any, known: Iterable[str], what: str = "") -> str:
    """The message for an unknown ``key``: the closest known keys first ("did you mean"),
    then every known key. ``what`` names the known keys (e.g. ``"of kite"``)."""
    import difflib

    known = sorted(known)
    close = difflib.get_close_matches(str(key), known, n=3, cutoff=0.6)
    hint = ""
    if close:
        hint = "did you mean " + " or ".join(repr(c) for c in close) + "? "
    of = f" {what}" if what else ""
    return f"unknown key ({hint}known keys{of}: {', '.join(known)})"


def _check_range(value: float, meta: Mapping[str, Any], path: str, problems: list[Problem]):
    lo, hi = meta.get("min"), meta.get("max")
    unit = meta.get("unit", "")
    unit = f" {unit}" if unit and unit != "-" else ""
    if lo is not None:
        if meta.get("exclusive_min", False) and not value > lo:
            problems.append(Problem(path, f"got {show(value)}, expected a value > {lo}{unit}"))
            return
        if value < lo:
            problems.append(Problem(path, f"got {show(value)}, expected a value >= {lo}{unit}"))
            return
    if hi is not None and value > hi:
        problems.append(Problem(path, f"got {show(value)}, expected a value <= {hi}{unit}"))


def _parse_value(tp: Any, value: Any, path: str, meta: Mapping[str, Any], problems: list[Problem]):
    """Convert ``value`` to type ``tp``; append problems and return _MISSING on failure."""
    origin = get_origin(tp)
    if origin in (Union, types.UnionType):
        args = get_args(tp)
        if value is None and type(None) in args:
            return None
        non_none = [a for a in args if a is not type(None)]
        if len(non_none) == 1:
            return _parse_value(non_none[0], value, path, meta, problems)
        for a in non_none:
            trial: list[Problem] = []
            out = _parse_value(a, value, path, meta, trial)
            if not trial:
                return out
        problems.append(Problem(path, f"got {show(value)}, expected {_type_name(tp)}"))
        return _MISSING
    if dataclasses.is_dataclass(tp):
        if not isinstance(value, Mapping):
            problems.append(Problem(path, f"got {show(value)}, expected a mapping"))
            return _MISSING
        return parse_record(tp, value, path, problems)
    if origin is Literal:
        choices = get_args(tp)
        if value not in choices or isinstance(value, bool) != isinstance(choices[0], bool):
            problems.append(Problem(path, f"got {show(value)}, expected {_type_name(tp)}"))
            return _MISSING
        return value
    if origin is dict:
        _, value_type = get_args(tp)
        if not isinstance(value, Mapping):
            problems.append(Problem(path, f"got {show(value)}, expected a mapping"))
            return _MISSING
        n_before = len(problems)
        out = {}
        for k, v in value.items():
            if not isinstance(k, str):
                problems.append(Problem(path, f"key {show(k)} is not a string"))
                continue
            out[k] = _parse_value(value_type, v, _join(path, k), {}, problems)
        return out if len(problems) == n_before else _MISSING
    if origin is tuple:
        args = get_args(tp)
        if not isinstance(value, list | tuple):
            problems.append(Problem(path, f"got {show(value)}, expected {_type_name(tp)}"))
            return _MISSING
        if len(args) == 2 and args[1] is Ellipsis:
            item_types = [args[0]] * len(value)
        else:
            if len(value) != len(args):
                problems.append(
                    Problem(path, f"got {len(value)} items, expected {len(args)} items")
                )
                return _MISSING
            item_types = list(args)
        n_before = len(problems)
        items = [
            _parse_value(t, v, _join(path, i), meta, problems)
            for i, (t, v) in enumerate(zip(item_types, value, strict=True))
        ]
        return tuple(items) if len(problems) == n_before else _MISSING
    if tp is bool:
        if not isinstance(value, bool):
            problems.append(Problem(path, f"got {show(value)}, expected true or false"))
            return _MISSING
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            problems.append(Problem(path, f"got {show(value)}, expected an integer"))
            return _MISSING
        if not -(2**63) <= value < 2**63:  # beyond every array and FMI integer
            problems.append(Problem(path, f"got {show(value)}, expected an integer below 2^63"))
            return _MISSING
        _check_range(value, meta, path, problems)
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            hint = _yaml_hint(value)
            problems.append(Problem(path, f"got {show(value)}, expected a number{hint}"))
            return _MISSING
        try:
            value = float(value)
        except OverflowError:  # an integer of more than 308 digits
            problems.append(Problem(path, f"got {show(value)}, expected a finite number"))
            return _MISSING
        if value != value or value in (float("inf"), float("-inf")):
            problems.append(Problem(path, f"got {show(value)}, expected a finite number"))
            return _MISSING
        _check_range(value, meta, path, problems)
        return value
    if tp is str:
        if not isinstance(value, str):
            problems.append(Problem(path, f"got {show(value)}, expected a string"))
            return _MISSING
        choices = meta.get("choices")
        if choices is not None and value not in choices:
            problems.append(Problem(path, f"got {show(value)}, expected {_one_of(choices)}"))
            return _MISSING
        return value
    if tp is Any:
        return value
    raise TypeError(f"schema: unsupported field type {tp!r} at {path}")


def parse_record(cls: type[T], data: Mapping[str, Any], path: str, problems: list[Problem]) -> T:
    """Build the dataclass ``cls`` from ``data``, appending every problem to ``problems``.

    Unknown keys, wrong types and out-of-range values are problems with their dotted
    path. Missing keys take the field default (a field without default is required).
    Returns the instance, or ``None`` when problems were found inside it. The
    dataclass's own ``__post_init__`` checks (cross-field rules) run last; a
    ``ValueError`` from it becomes a problem at ``path``.
    """
    hints = get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    n_before = len(problems)
    for key in data:
        if key not in fields:
            name = key if isinstance(key, str) and key.isprintable() else show(key)
            problems.append(Problem(_join(path, name), unknown_key(key, fields)))
    kwargs: dict[str, Any] = {}
    for name, f in fields.items():
        if name in data:
            out = _parse_value(hints[name], data[name], _join(path, name), f.metadata, problems)
            if out is not _MISSING:
                kwargs[name] = out
        elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            problems.append(Problem(_join(path, name), "missing required key"))
    if len(problems) != n_before:
        return None  # type: ignore[return-value]
    try:
        return cls(**kwargs)
    except ValueError as exc:
        problems.append(Problem(path, str(exc)))
        return None  # type: ignore[return-value]
    except ArithmeticError as exc:  # a derived quantity overflows or divides by zero
        defaults = {f.name: f.default for f in fields.values()}
        problems.append(
            arithmetic_problem(
                lambda v: cls(**v[path]),
                {path: kwargs},
                {path: defaults},
                exc,
                f"the {path} section" if path else "the scenario",
            )
        )
        return None  # type: ignore[return-value]


def arithmetic_problem(
    build: Callable[[dict[str, dict[str, Any]]], Any],
    values: Mapping[str, Mapping[str, Any]],
    defaults: Mapping[str, Mapping[str, Any]],
    exc: ArithmeticError,
    what: str,
) -> Problem:
    """The problem of values with which ``build`` overflows or divides by zero (``exc``).

    ``values``: section path -> field -> value, what ``build`` is called with;
    ``defaults`` alike. The value blamed is the first number whose default in its place
    lets ``build`` pass the arithmetic: its YAML path names the problem; ``what`` says
    what failed ("the kite unit's set-up"). Without such a value the sections are named.
    """
    for section, record in values.items():
        for name, value in record.items():
            default = defaults.get(section, {}).get(name, dataclasses.MISSING)
            if isinstance(value, bool) or not isinstance(value, int | float):
                continue
            if default is dataclasses.MISSING or default == value:
                continue
            trial = {s: dict(v) for s, v in values.items()}
            trial[section][name] = default
            try:
                build(trial)
            except ArithmeticError:
                continue
            except Exception:  # another problem: this value is the culprit
                pass
            return Problem(
                _join(section, name),
                f"got {show(value)}, too small or too large: {what} overflows or divides by "
                f"zero with it ({type(exc).__name__}: {exc}); expected a value of physical size",
            )
    return Problem(
        ", ".join(k for k in values if k) or "",
        f"{what} overflows or divides by zero with these values ({type(exc).__name__}: {exc})",
    )


def to_plain(obj: Any) -> Any:
    """A dataclass record as plain YAML/JSON data (tuples become lists)."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: to_plain(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, tuple | list):
        return [to_plain(v) for v in obj]
    if isinstance(obj, dict):
        return {k: to_plain(v) for k, v in obj.items()}
    return obj


def describe(cls: type, prefix: str = "") -> list[dict[str, Any]]:
    """Flat list of ``{path, type, unit, default, doc}`` rows for documentation."""
    rows: list[dict[str, Any]] = []
    hints = get_type_hints(cls)
    for f in dataclasses.fields(cls):
        tp = hints[f.name]
        path = _join(prefix, f.name)
        if dataclasses.is_dataclass(tp):
            rows.extend(describe(tp, path))
            continue
        if f.default is not dataclasses.MISSING:
            default = f.default
        elif f.default_factory is not dataclasses.MISSING:
            default = f.default_factory()
        else:
            default = "(required)"
        if dataclasses.is_dataclass(default):
            rows.extend(describe(type(default), path))
            continue
        rows.append(
            {
                "path": path,
                "type": _type_name(tp),
                "allowed": allowed_values(tp, f.metadata),
                "unit": f.metadata.get("unit", "-"),
                "default": to_plain(default),
                "doc": f.metadata.get("doc", ""),
            }
        )
    return rows


def allowed_values(tp: Any, meta: Mapping[str, Any]) -> str:
    """What a field accepts, in words: its type and range (``a number > 0``, ``one of
    'warn', 'stop'``, ``null or a number >= 0``)."""
    lo, hi = meta.get("min"), meta.get("max")
    bounds = []
    if lo is not None:
        bounds.append(f"{'>' if meta.get('exclusive_min', False) else '>='} {lo:g}")
    if hi is not None:
        bounds.append(f"<= {hi:g}")
    rng = " and ".join(bounds)

    def name(t: Any) -> str:
        if t is str and meta.get("choices") is not None:
            return _one_of(meta["choices"])
        text = _type_name(t)
        if not rng:
            return text
        if t in (int, float):
            return f"{text} {rng}"
        if get_origin(t) is tuple and all(a in (int, float, Ellipsis) for a in get_args(t)):
            return f"{text}, each {rng}"
        return text

    if get_origin(tp) in (Union, types.UnionType):
        return " or ".join(name(a) for a in get_args(tp))
    return name(tp)


def set_dotted(data: dict[str, Any], dotted: str, value: Any) -> None:
    """Set ``data['a']['b'] = value`` for ``dotted == 'a.b'``, creating mappings as needed."""
    keys = dotted.split(".")
    node = data
    for k in keys[:-1]:
        nxt = node.get(k)
        if not isinstance(nxt, dict):
            nxt = {}
            node[k] = nxt
        node = nxt
    node[keys[-1]] = value


__all__ = [
    "allowed_values",
    "arithmetic_problem",
    "describe",
    "parse_record",
    "set_dotted",
    "show",
    "to_plain",
    "unknown_key",
]
