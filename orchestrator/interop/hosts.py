"""Run an exported SSP system in other co-simulation tools, and our master beside them.

Three runs of the same system at the same communication step H, each returning the
recorded variables at the communication points t_k = k H, k = 1 .. n (time first):

* :func:`run_libcosim`: libcosim (Open Simulation Platform, PyPI ``libcosimpy``), the SSP
  package loaded with its fixed-step algorithm (all units step in parallel on the values
  transferred after the previous step: Jacobi with zero-order hold);
* :func:`run_fmpy_ssp`: ``fmpy.ssp.simulation.simulate_ssp`` (Jacobi with zero-order hold;
  every connected input is 0.0 over the first step; rows are labelled with the start
  time of the step whose end values they hold, relabelled here);
* :func:`run_master`: our :class:`~orchestrator.master.execution.Execution` on the same slaves,
  connections and parameters (``jacobi``, order 0), with the options that align it to
  the other tools' conventions: no feedthrough refresh at communication points (the
  tools pass a feedthrough unit's outputs as computed with the inputs of the step just
  done) and, for fmpy, zero inputs over the first step.

See ``docs/interoperability.md`` for the conventions and the measured agreement.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from orchestrator.master.connections import CouplingSettings
from orchestrator.master.execution import Execution, Recorder
from orchestrator.master.schemes import jacobi

log = logging.getLogger(__name__)


def _columns(variables: Mapping[str, Sequence[str]]) -> list[tuple[str, str]]:
    return [(unit, name) for unit, names in variables.items() for name in names]


def run_libcosim(
    ssp: str | Path, step_s: float, n_steps: int, variables: Mapping[str, Sequence[str]]
) -> np.ndarray:
    """Run ``ssp`` in libcosim with the fixed-step algorithm at H = ``step_s``.

    Parameters
    ----------
    ssp : str or Path
        The SSP package (``.ssp``) or a directory / ``.ssd`` file libcosim accepts.
    step_s : float
        Communication step H [s] (rounded to integer nanoseconds, as libcosim's time).
    n_steps : int
        Steps to run.
    variables : mapping
        Unit (component) name -> Real variable names to record.

    Returns
    -------
    ndarray, shape (n_steps, 1 + n_variables)
        Time t_k = k H and the variables after step k, k = 1 .. n_steps.
    """
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    log_output_level(CosimLogLevel.WARNING)  # its default is debug output on stderr
    step_ns = round(step_s * 1e9)
    execution = CosimExecution.from_ssp_file(str(ssp), step_size=step_ns)
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    index: dict[str, int] = {}
    refs: dict[str, list[int]] = {}
    for unit, names in variables.items():
        i = execution.slave_index_from_instance_name(unit)
        if i is None:
            raise ValueError(f"libcosim: no component named {unit!r} in {ssp}")
        by_name = {v.name.decode(): v.reference for v in execution.slave_variables(i)}
        missing = [n for n in names if n not in by_name]
        if missing:
            raise ValueError(f"libcosim: component {unit!r} has no variables {missing}")
        index[unit] = i
        refs[unit] = [by_name[n] for n in names]
    n_cols = 1 + sum(len(v) for v in variables.values())
    out = np.empty((n_steps, n_cols))
    for k in range(n_steps):
        if not execution.step(1):
            raise RuntimeError(f"libcosim: step {k + 1} failed")
        out[k, 0] = (k + 1) * step_ns / 1e9
        j = 1
        for unit, r in refs.items():
            values = observer.last_real_values(index[unit], r)
            out[k, j : j + len(values)] = values
            j += len(values)
    return out


def run_fmpy_ssp(
    ssp: str | Path,
    step_s: float,
    n_steps: int,
    variables: Mapping[str, Sequence[str]],
    *,
    parameter_set: Any = None,
) -> np.ndarray:
    """Run ``ssp`` with ``fmpy.ssp.simulation.simulate_ssp`` at H = ``step_s``.

    ``parameter_set`` defaults to the components' parameter values of the package
    (:func:`orchestrator.interop.ssp.fmpy_parameter_set`: fmpy does not apply the SSD's
    parameter bindings itself). Returns the same layout as :func:`run_libcosim`.
    """
    from fmpy.ssp.simulation import simulate_ssp

    from orchestrator.interop.ssp import fmpy_parameter_set

    if parameter_set is None:
        parameter_set = fmpy_parameter_set(ssp)
    # fmpy accumulates time (time += H) and stops when time >= stop: ask for half a
    # step more than needed, keep the first n rows
    res = simulate_ssp(
        str(ssp),
        stop_time=(n_steps + 0.5) * step_s,
        step_size=step_s,
        parameter_set=parameter_set,
    )
    if len(res) < n_steps:
        raise RuntimeError(f"fmpy simulate_ssp returned {len(res)} rows, expected {n_steps}")
    out = np.empty((n_steps, 1 + sum(len(v) for v in variables.values())))
    # fmpy labels the values after the step [t, t + H] with t
    out[:, 0] = np.arange(1, n_steps + 1) * step_s
    for j, (unit, name) in enumerate(_columns(variables), start=1):
        out[:, j] = res[f"{unit}.{name}"][:n_steps]
    return out


def run_master(
    system: Mapping[str, Any],
    step_s: float,
    n_steps: int,
    variables: Mapping[str, Sequence[str]],
    *,
    initial_inputs: str = "outputs",
    feedthrough: Mapping[str, bool] | None = None,
) -> np.ndarray:
    """Our ``jacobi`` zero-order-hold run of ``system`` (from ``build_system``).

    ``feedthrough`` defaults to none (no refresh at communication points), the other
    tools' convention; ``initial_inputs="zero"`` is fmpy's first step. Returns the same
    layout as :func:`run_libcosim`.
    """
    rec = Recorder(dict(variables), every=1)
    ex = Execution(
        system["slaves"],
        list(system["connections"]),
        CouplingSettings(scheme=jacobi.NAME, order=0),
        step_s,
        parameters=system["parameters"],
        feedthrough=dict(feedthrough or {}),
        observers=[rec],
        initial_inputs=initial_inputs,
    )
    try:
        ex.run(n_steps)
    finally:
        ex.terminate()
    return rec.data()[1:]


def relative_difference(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Per column: max |a - b| / max(max |b|, 1e-300) over the rows (time excluded)."""
    if a.shape != b.shape:
        raise ValueError(f"shapes differ: {a.shape} and {b.shape}")
    if not np.allclose(a[:, 0], b[:, 0], rtol=0, atol=1e-9):
        raise ValueError("the two runs are not sampled at the same times")
    scale = np.maximum(np.abs(b[:, 1:]).max(axis=0), 1e-300)
    return np.abs(a[:, 1:] - b[:, 1:]).max(axis=0) / scale


__all__ = ["relative_difference", "run_fmpy_ssp", "run_libcosim", "run_master"]
