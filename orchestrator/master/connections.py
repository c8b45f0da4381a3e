"""Connections between slaves, their checks, and the coupling schemes (the "algorithm").

A :class:`Connection` feeds one Real output of a source unit to one Real input of a
target unit, times a unit ``scale``. The inputs a unit holds over a communication step
[t, t + H] are computed from the source's known output samples by a polynomial of the
chosen ``order`` (0, 1 or 2) through the latest order + 1 samples: extrapolation from
t, t - H, t - 2H when the source has not stepped yet, interpolation through t + H, t, t - H
when it has (Gauss-Seidel, iterations). Because FMUs hold inputs constant over a step, the
value fed is the **step mean** of that polynomial (``mode: mean``); an input that the unit
itself propagates over the step (the kite integrates its exit-point position with the
exit-point velocity it is given) takes the polynomial's value at the **step start**
(``mode: start``).

The scheme (``CouplingSettings.scheme``) is a name of the registry
:data:`orchestrator.master.schemes.SCHEMES`, one module per scheme (``jacobi``,
``gauss_seidel``, ``iterative``, ...): each builds its exchange plan and declares its
options and needs.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from orchestrator.errors import Problem

log = logging.getLogger(__name__)

# Units the port-map check understands: (dimension, factor to SI).
UNITS: dict[str, tuple[str, float]] = {
    "m": ("length", 1.0),
    "mm": ("length", 1e-3),
    "cm": ("length", 1e-2),
    "km": ("length", 1e3),
    "m/s": ("velocity", 1.0),
    "mm/s": ("velocity", 1e-3),
    "km/h": ("velocity", 1 / 3.6),
    "N": ("force", 1.0),
    "kN": ("force", 1e3),
    "MN": ("force", 1e6),
    "rad": ("angle", 1.0),
    "deg": ("angle", math.pi / 180.0),
    "rad/s": ("angular velocity", 1.0),
    "deg/s": ("angular velocity", math.pi / 180.0),
    "N.m": ("moment", 1.0),
    "N*m": ("moment", 1.0),
    "kN.m": ("moment", 1e3),
    "s": ("time", 1.0),
    "kg": ("mass", 1.0),
    "t": ("mass", 1e3),
    "W": ("power", 1.0),
    "kW": ("power", 1e3),
    "Hz": ("frequency", 1.0),
    "1": ("dimensionless", 1.0),
}


@dataclass(frozen=True)
class Connection:
    """``target.input = scale * source.output`` held over each communication step."""

    source: str
    output: str
    target: str
    input: str
    scale: float = 1.0
    scale_declared: bool = False
    mode: Literal["mean", "start"] = "mean"

    def __str__(self) -> str:
        return f"{self.source}.{self.output} -> {self.target}.{self.input}"


def expected_scale(from_unit: str | None, to_unit: str | None) -> float | None:
    """Factor converting a value in ``from_unit`` to ``to_unit``; None if unknown."""
    if not from_unit or not to_unit:
        return None
    a, b = UNITS.get(from_unit), UNITS.get(to_unit)
    if a is None or b is None:
        return 1.0 if from_unit == to_unit else None
    if a[0] != b[0]:
        raise ValueError(f"incompatible units {from_unit!r} ({a[0]}) and {to_unit!r} ({b[0]})")
    return a[1] / b[1]


def check_connections(slaves: Mapping, connections: Sequence[Connection]) -> list[Problem]:
    """Check every connection before the run: variables exist, output -> input, Real,
    units equal or converted by a declared scale that matches the units."""
    problems: list[Problem] = []
    fed: dict[tuple[str, str], Connection] = {}
    for c in connections:
        where = f"connections[{c}]"
        src, dst = slaves.get(c.source), slaves.get(c.target)
        if src is None or dst is None:
            missing = c.source if src is None else c.target
            problems.append(Problem(where, f"no unit named {missing!r}"))
            continue
        vo, vi = src.variables.get(c.output), dst.variables.get(c.input)
        if vo is None:
            problems.append(Problem(where, f"unit {c.source!r} has no variable {c.output!r}"))
        if vi is None:
            problems.append(Problem(where, f"unit {c.target!r} has no variable {c.input!r}"))
        if vo is None or vi is None:
            continue
        if vo.causality != "output":
            problems.append(
                Problem(
                    where, f"{c.source}.{c.output} is not an output (causality {vo.causality!r})"
                )
            )
        if vi.causality != "input":
            problems.append(
                Problem(where, f"{c.target}.{c.input} is not an input (causality {vi.causality!r})")
            )
        if vo.type != "Real" or vi.type != "Real":
            problems.append(
                Problem(where, f"only Real variables can be connected ({vo.type} -> {vi.type})")
            )
        try:
            factor = expected_scale(vo.unit, vi.unit)
        except ValueError as exc:
            problems.append(Problem(where, str(exc)))
            factor = None
        if vo.unit and vi.unit and vo.unit != vi.unit:
            if not c.scale_declared:
                problems.append(
                    Problem(
                        where,
                        f"unit mismatch: {c.source}.{c.output} is in "
                        f"{vo.unit!r}, {c.target}.{c.input} in {vi.unit!r}; "
                        "declare a scale",
                    )
                )
            elif factor is not None and not math.isclose(c.scale, factor, rel_tol=1e-9):
                problems.append(
                    Problem(
                        where,
                        f"wrong unit scale {c.scale:g} for "
                        f"{vo.unit!r} -> {vi.unit!r} (expected {factor:g})",
                    )
                )
        elif (
            c.scale_declared
            and factor is not None
            and not math.isclose(c.scale, factor, rel_tol=1e-9)
        ):
            problems.append(
                Problem(
                    where,
                    f"wrong unit scale {c.scale:g} for "
                    f"{vo.unit or 'no unit'!r} -> {vi.unit or 'no unit'!r} "
                    f"(expected {factor:g})",
                )
            )
        key = (c.target, c.input)
        if key in fed:
            problems.append(Problem(where, f"{c.target}.{c.input} is already fed by {fed[key]}"))
        fed[key] = c
    return problems


def approximation_weights(positions: Sequence[float], mode: str) -> np.ndarray:
    """Weights w with value = sum_j w_j y_j for samples at ``positions`` (in units of H,
    0 = step start). ``mode`` ``mean``: the mean over [0, 1] of the interpolating
    polynomial; ``start``: its value at 0."""
    s = np.asarray(positions, dtype=float)
    n = len(s)
    vander = np.vander(s, n, increasing=True)  # row j: 1, s_j, s_j^2 ...
    if mode == "mean":
        functional = np.array([1.0 / (k + 1) for k in range(n)])
    elif mode == "start":
        functional = np.zeros(n)
        functional[0] = 1.0
    else:
        raise ValueError(f"unknown input mode {mode!r}")
    # value = functional . coeffs, coeffs = V^-1 y  ->  w = V^-T functional
    return np.linalg.solve(vander.T, functional)


@dataclass(frozen=True)
class CouplingSettings:
    """The coupling scheme and its options (see the module docstring).

    ``scheme`` is a name of :data:`orchestrator.master.schemes.SCHEMES` (checked when an
    :class:`~orchestrator.master.execution.Execution` is built); ``max_iterations``,
    ``tolerance`` and ``relaxation`` are the iterative scheme's options.
    """

    scheme: str = "gauss_seidel"
    order: int = 0  # input approximation order 0, 1 or 2
    sequence: tuple[str, ...] = ()  # Gauss-Seidel order (unit names), default: as given
    max_iterations: int = 10
    tolerance: float = 1e-8
    relaxation: float = 1.0
