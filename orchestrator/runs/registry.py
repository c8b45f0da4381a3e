"""Runners: check a scenario, apply it and write its results.

A registry maps a scenario ``kind`` to a runner function
``runner(scenario, out_dir, *, progress) -> summary dict`` and to a check function
``check(scenario, *, source, base_dir, out_dir) -> list[Problem]``. The check makes every test of
the scenario's values the run would make (step multiples, durations, files, port maps,
FMU interfaces); ``awe-cosim validate`` and :func:`run_scenario` both call it through
:func:`check_scenario` before anything runs. The runner writes its time series and plots
into ``out_dir``; :func:`run_scenario` writes ``summary.json``
(:func:`orchestrator.analysis.results.write_summary`), for a completed and for a failed run.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from orchestrator.analysis.results import failed_summary, write_summary
from orchestrator.errors import Problem, RunError, RunInterrupted, ScenarioError, UserError
from orchestrator.scenario.model import Scenario

Runner = Callable[..., dict[str, Any]]
Check = Callable[..., list[Problem]]

#: The runner of each scenario kind, as "module:function" (imported when first used).
RUNNERS: dict[str, str] = {
    "onshore": "orchestrator.runs.onshore:run_onshore",
    "platform": "orchestrator.runs.platform:run_platform",
    "coupled": "orchestrator.runs.coupled:run_coupled",
    "system": "orchestrator.runs.system:run_system",
}

#: The check of each scenario kind, as "module:function" (a kind without one: no checks
#: beyond the scenario loader's).
CHECKS: dict[str, str] = {
    "onshore": "orchestrator.runs.onshore:check_onshore",
    "platform": "orchestrator.runs.platform:check_platform",
    "coupled": "orchestrator.runs.coupled:check_coupled",
    "system": "orchestrator.runs.system:check_system_run",
}


def progress_bar(scenario: Scenario, duration_s: float, enabled: bool) -> Any:
    """The progress bar of a run, in simulated seconds (a no-op bar when not enabled)."""
    from tqdm import tqdm

    return tqdm(
        total=round(duration_s),
        unit="s",
        desc=scenario.name,
        disable=not enabled,
        leave=False,
        dynamic_ncols=True,
    )


def _load(table: Mapping[str, str], kind: str, what: str) -> Callable[..., Any]:
    import importlib

    try:
        module, func = table[kind].split(":")
    except KeyError:
        raise KeyError(f"no {what} for scenario kind {kind!r}") from None
    return getattr(importlib.import_module(module), func)


def get_runner(kind: str) -> Runner:
    """The runner function of scenarios of ``kind``."""
    return _load(RUNNERS, kind, "runner")


def check_scenario(
    scenario: Scenario,
    *,
    source: str = "<scenario>",
    base_dir: Path | None = None,
    out_dir: Path | None = None,
) -> None:
    """Make every check a run of ``scenario`` makes on its values, without running it.

    ``source`` (the scenario file) names the problems; ``base_dir`` is where relative FMU
    paths start; ``out_dir`` (the output folder, when known) must be on a file system
    with room for the run's time series.

    Raises
    ------
    ScenarioError
        With every problem found, each with its YAML path.
    """
    if scenario.kind not in CHECKS:
        return
    check = _load(CHECKS, scenario.kind, "check")
    problems = check(scenario, source=source, base_dir=base_dir, out_dir=out_dir)
    if problems:
        raise ScenarioError(source, problems)


def run_scenario(
    scenario: Scenario,
    out_dir: Path,
    *,
    progress: bool = True,
    source: str = "<scenario>",
    base_dir: Path | None = None,
    checked: bool = False,
    extra: Mapping[str, Any] | None = None,
    provenance: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """Check and run ``scenario``; write ``summary.json``; return the summary.

    The runner writes the time series and plots to ``out_dir``. A run that stops early
    (:class:`~orchestrator.errors.RunError`) keeps its partial time series, gets the plots
    of what it computed (:func:`partial_plots`) and returns (and writes) a summary with
    ``status: failed``, the ``error`` and the ``sim_time_s`` reached; a run stopped by
    SIGINT or SIGTERM (:mod:`orchestrator.runs.interrupt`) likewise, with ``status:
    interrupted`` and the ``signal``. Every summary lists the run's ``events``
    (:mod:`orchestrator.runs.events`; a completed run with events has ``status:
    ok_with_events``) and its ``provenance`` (given, or made now without overrides:
    :func:`orchestrator.analysis.provenance.provenance`; with the ``scenario_hash`` of
    the resolved scenario), whose one-line form is the
    footer of every figure. ``checked``: the caller already called
    :func:`check_scenario`. ``extra`` entries are added to the summary (e.g. a sweep's
    case key).

    Raises
    ------
    ScenarioError
        If the scenario fails its checks (nothing is written then).
    UserError
        If ``out_dir`` is not an existing, writable directory (``orchestrator.api.
        run_scenario`` creates it; :func:`orchestrator.runs.outdir.output_dir` too).
    """
    from orchestrator.analysis import provenance as prov_mod
    from orchestrator.runs import events as events_mod

    if not checked:
        check_scenario(scenario, source=source, base_dir=base_dir)
    out_dir = Path(out_dir)
    if not out_dir.is_dir():
        what = "is not a directory" if out_dir.exists() else "does not exist"
        raise UserError(
            f"{out_dir}: the output folder {what} (expected an existing directory; "
            "orchestrator.api.run_scenario creates it)"
        )
    import os

    if not os.access(out_dir, os.W_OK | os.X_OK):
        raise UserError(f"{out_dir}: the output folder is not writable")
    runner = get_runner(scenario.kind)
    kwargs: dict[str, Any] = {"progress": progress}
    if scenario.kind in ("coupled", "system"):
        kwargs.update(source=source, base_dir=base_dir)
    if provenance is None:
        provenance = prov_mod.provenance(scenario_name=scenario.name, source=source)
    footer = prov_mod.provenance_text({"name": scenario.name, "provenance": provenance})
    from orchestrator.runs.interrupt import interruptible

    with (
        interruptible(),
        prov_mod.figure_footer(footer),
        events_mod.collecting() as recorders,
    ):
        try:
            try:
                summary = runner(scenario, out_dir, **kwargs)
            except ArithmeticError as exc:  # a unit's value overflowed or divided by zero
                raise RunError(
                    f"a unit's arithmetic failed ({type(exc).__name__}: {exc}); a parameter "
                    "is probably too small or too large"
                ) from exc
        except RunError as exc:
            summary = failed_summary(
                exc,
                sim_time_s=exc.time_s,
                name=scenario.name,
                kind=scenario.kind,
                scenario=scenario.to_dict(),
            )
            if isinstance(exc, RunInterrupted):
                summary["status"] = "interrupted"
                summary["signal"] = exc.signal
            else:
                partial_plots(scenario, out_dir)
        events = events_mod.summary_events(recorders)
        if events["events"] and summary["status"] == "ok":
            summary["status"] = "ok_with_events"
        resolved = summary.pop("scenario", None)
        summary.update(events)
        summary["provenance"] = dict(provenance)
        summary.update(extra or {})
        if resolved is not None:
            summary["provenance"]["scenario_hash"] = prov_mod.scenario_hash(resolved)
            summary["scenario"] = resolved
        write_summary(out_dir, summary)
    return summary


def partial_plots(scenario: Scenario, out_dir: Path) -> list[Path]:
    """Plots of a failed run up to its failure, from the time series it wrote: the
    tether force (``tether_force.png``) and the kite path (``kite_path.png``) of a run
    with the kite, the platform's surge, sway and heave (``platform_motions.png``) of a
    run with the platform. A problem here is logged, never raised (the failure is the
    result). Returns the files written."""
    import logging

    import numpy as np

    log = logging.getLogger(__name__)
    if not getattr(getattr(scenario, "output", None), "plots", False):
        return []
    written: list[Path] = []
    try:
        from orchestrator.analysis import plots
        from orchestrator.analysis.results import load_run

        data = load_run(out_dir).data
        if len(data) < 2:
            return []
        t = data["t_s"].to_numpy()
        title = f"{scenario.name} (failed at t = {t[-1]:.1f} s)"
        forces = {
            label: data[c].to_numpy() / 1e3
            for label, c in (("|F|", "tether_force_N"), ("F_y", "tether_force_y_N"))
            if c in data
        }
        if forces:
            plots.plot_time_series(
                out_dir / "tether_force.png", t, forces, "tether force [kN]", title=title
            )
            written.append(out_dir / "tether_force.png")
        if "phi_rad" in data and "theta_rad" in data:
            pl = scenario.planner
            plots.plot_kite_path(
                out_dir / "kite_path.png",
                [(scenario.name, data["phi_rad"].to_numpy(), data["theta_rad"].to_numpy())],
                [("target points", np.array([pl.target_minus, pl.target_plus]))],
                title=title,
            )
            written.append(out_dir / "kite_path.png")
        motions = {c: data[c].to_numpy() for c in ("surge_m", "sway_m", "heave_m") if c in data}
        if motions:
            plots.plot_time_series(
                out_dir / "platform_motions.png", t, motions, "displacement [m]", title=title
            )
            written.append(out_dir / "platform_motions.png")
    except Exception as exc:
        log.warning("%s: no plots of the failed run (%s)", out_dir, exc)
    return written
