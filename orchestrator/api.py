"""The Python interface for notebooks and scripts: one import.

::

    import orchestrator.api as awe

    run = awe.run_scenario(
        "scenarios/onshore_L600.yaml",
        "runs/onshore_short",
        overrides={"simulation.figure_eights": 3},
    )
    run.summary["tether_force_mean_kN"]       # the summary (summary.json)
    run.data                                  # the time series, a pandas DataFrame
    run.units["tether_force_N"]               # "N"
    awe.spectra("runs/onshore_short")         # the saved spectra (DataFrames, units)
    awe.compare(["runs/a", "runs/b"])         # summary differences, a DataFrame

Every function takes and returns plain Python, NumPy or pandas objects; errors a user can
cause (a bad scenario, an output folder that cannot be used) are
:class:`~orchestrator.errors.UserError` with a one-line message per problem. Nothing is
computed when this module is imported.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from orchestrator.analysis.results import RunResults
from orchestrator.analysis.results import load_run as _load_run
from orchestrator.errors import NoTimeSeries, RunFolderError, UserError

ScenarioSource = str | Path | Mapping[str, Any]


def load_scenario(
    source: ScenarioSource | Any,
    overrides: Mapping[str, Any] | Sequence[str] | None = None,
) -> Any:
    """A validated scenario (:class:`orchestrator.scenario.model.Scenario`).

    Parameters
    ----------
    source : path, mapping or Scenario
        A scenario YAML file, the same content as a dict (relative paths in it start at
        the working directory), or a scenario already loaded (returned as it is when no
        overrides are given).
    overrides : mapping or sequence of str, optional
        Dotted keys and values (``{"kite.tether_length_m": 1100}``) or ``--set`` texts
        (``["kite.tether_length_m=1100"]``), applied before validation.

    Raises
    ------
    UserError
        A missing file, invalid YAML, an unknown key or an invalid value (every problem
        with its YAML path).
    """
    import json

    from orchestrator.scenario.model import (
        Scenario,
        parse_override,
        read_yaml,
        resolve_paths,
        scenario_from_data,
    )
    from orchestrator.scenario.schema import set_dotted

    pairs: list[tuple[str, Any]] = []
    if isinstance(overrides, Mapping):
        pairs = [(str(k), v) for k, v in overrides.items()]
    elif overrides is not None:
        if isinstance(overrides, str):
            raise UserError(
                f"overrides: expected a mapping or a list of KEY=VALUE, got {overrides!r}"
            )
        pairs = [parse_override(text) for text in overrides]
    if isinstance(source, Scenario) or (hasattr(source, "to_dict") and hasattr(source, "kind")):
        if not pairs:
            return source
        data, name, base = source.to_dict(), "<scenario>", Path(".")
    elif isinstance(source, Mapping):
        data, name, base = json.loads(json.dumps(source, default=str)), "<dict>", Path(".")
    elif isinstance(source, str | Path):
        data, name, base = read_yaml(source), str(source), Path(source).parent
    else:
        raise UserError(
            f"scenario: expected a file path, a mapping or a Scenario, got {type(source).__name__}"
        )
    for key, value in pairs:
        set_dotted(data, key, value)
    resolve_paths(data, base)
    return scenario_from_data(data, name)


def run_scenario(
    scenario: ScenarioSource | Any,
    out: str | Path,
    *,
    overrides: Mapping[str, Any] | Sequence[str] | None = None,
    force: bool = False,
    progress: bool = False,
) -> RunResults:
    """Run a scenario, write its results into ``out`` and load them.

    Parameters
    ----------
    scenario : path, mapping or Scenario
        See :func:`load_scenario`.
    out : path
        The output folder: created if missing (with its parents), used if empty, replaced
        with ``force`` if it holds an earlier result of this project; anything else is
        refused before the run starts.
    overrides : mapping or sequence of str, optional
        See :func:`load_scenario`.
    force : bool
        Replace an earlier result in ``out``.
    progress : bool
        Show a progress bar.

    Returns
    -------
    RunResults
        ``data`` (the time series as a pandas DataFrame, empty with
        ``output.timeseries: none``), ``units``, ``columns`` and ``summary``. A run that
        failed or was interrupted returns too: ``summary["status"]`` says so and
        ``summary["error"]`` why (its partial time series is loaded).

    Raises
    ------
    UserError
        An invalid scenario (nothing is written then) or an output folder that cannot be
        used (a file, not writable, not empty and not this project's, locked by another
        process, or holding a result without ``force``).
    """
    from orchestrator.runs.outdir import output_dir
    from orchestrator.runs.registry import check_scenario
    from orchestrator.runs.registry import run_scenario as _run

    source = str(scenario) if isinstance(scenario, str | Path) else "<scenario>"
    base_dir = Path(scenario).parent if isinstance(scenario, str | Path) else Path(".")
    sc = load_scenario(scenario, overrides)
    check_scenario(sc, source=source, base_dir=base_dir, out_dir=Path(out))
    held = output_dir(out, kind="run", force=force)
    try:
        path = held.__enter__()
    except UserError as exc:  # worded for this function's arguments
        text = str(exc).replace("--force", "force=True").replace("--out", "out")
        raise UserError(text) from None
    try:
        summary = _run(sc, path, progress=progress, source=source, base_dir=base_dir, checked=True)
    finally:
        held.__exit__(None, None, None)
    try:
        return load_run(path)
    except UserError:
        import pandas as pd

        return RunResults(pd.DataFrame(), {}, summary, path)


def load_run(out: str | Path, columns: Sequence[str] | None = None) -> RunResults:
    """A saved run (:func:`orchestrator.analysis.results.load_run`): the time series as
    a pandas DataFrame (``columns``: only these and the time), its units and summary.

    Raises
    ------
    RunFolderError
        A file of the run is damaged (``summary.json``, ``columns.json``, the time
        series): one line naming the file and what is wrong; :class:`NoTimeSeries` (a
        RunFolderError) if the folder holds no time series.
    UserError
        If ``out`` is not a directory or ``columns`` names a column the run lacks.
    """
    path = Path(out)
    if not path.is_dir():
        raise UserError(f"{path}: not a directory (expected a run's output folder)")
    return _load_run(path, columns)


def _summary(run: str | Path | RunResults | Mapping[str, Any]) -> dict[str, Any]:
    from orchestrator.analysis.results import SUMMARY_FILE, read_summary

    if isinstance(run, RunResults):
        if run.summary is None:
            raise UserError(f"{run.path}: the run has no summary")
        return run.summary
    if isinstance(run, Mapping):
        return dict(run)
    path = Path(run)
    if not (path / SUMMARY_FILE).is_file():
        raise UserError(f"{path}: no {SUMMARY_FILE} (expected a run's output folder)")
    return read_summary(path)  # (a damaged one: RunFolderError)


def _label(run: Any, i: int) -> str:
    if isinstance(run, str | Path):
        return Path(run).name or str(run)
    if isinstance(run, RunResults):
        return Path(run.path).parent.name
    return f"run {i}"


def compare(
    runs: Sequence[str | Path | RunResults | Mapping[str, Any]],
    *,
    keys: Sequence[str] | None = None,
    labels: Sequence[str] | None = None,
) -> Any:
    """The summaries of ``runs`` side by side with their differences (a DataFrame).

    ``runs``: run folders, :class:`RunResults` or summaries; the first is the reference.
    Rows: every numeric summary entry (nested ones as dotted keys) and the scenario
    entries that differ; columns: ``unit``, each run (labelled by its folder's name, or
    ``labels``), then ``B - ref`` and ``(B - ref)/abs(ref)`` per other run
    (:func:`orchestrator.analysis.compare.compare_summaries`). ``keys``: only these rows.
    """
    from orchestrator.analysis.compare import compare_summaries

    if len(runs) < 2:
        raise UserError("compare: expected at least two runs")
    names = list(labels) if labels is not None else [_label(r, i) for i, r in enumerate(runs)]
    if len(set(names)) != len(names):
        names = [f"{n} ({i})" for i, n in enumerate(names)]
    try:
        return compare_summaries([_summary(r) for r in runs], names, keys=keys)
    except KeyError as exc:
        raise UserError(f"compare: {exc.args[0]}") from None


def spectra(out: str | Path | RunResults) -> dict[str, Any]:
    """The spectra a run saved beside its figures (``out``: its folder, or the run
    :func:`run_scenario` or :func:`load_run` returned): figure name
    (``tether_force_spectrum`` ...) -> DataFrame of ``frequency_Hz`` and ``psd_<column>``
    (``attrs["units"]``, and
    ``attrs["spectrum"]`` with the Welch settings, the record used, the marked
    frequencies).

    Raises
    ------
    RunFolderError
        A spectrum file is damaged (one line naming it and what is wrong).
    """
    from orchestrator.analysis.metrics import read_spectrum_file
    from orchestrator.runs.figures import SPECTRUM_FILES

    path = out.folder if isinstance(out, RunResults) else Path(out)
    if not path.is_dir():
        raise UserError(f"{path}: not a directory (expected a run's output folder)")
    return {
        stem: read_spectrum_file(path / f"{stem}.parquet")
        for stem in SPECTRUM_FILES
        if (path / f"{stem}.parquet").is_file()
    }


def plot(out: str | Path, to: str | Path | None = None, *, force: bool = False) -> list[Path]:
    """Write every figure of a saved run again (into ``to``, default the run's folder);
    return their paths (:func:`orchestrator.runs.figures.replot`: in place only the
    run's own figures are replaced; another ``to`` follows the rules of ``run_scenario``'s
    ``out``, a non-empty one only with ``force``)."""
    from orchestrator.runs.figures import replot

    return replot(out, to, force=force)


__all__ = [
    "NoTimeSeries",
    "RunFolderError",
    "RunResults",
    "UserError",
    "compare",
    "load_run",
    "load_scenario",
    "plot",
    "run_scenario",
    "spectra",
]
