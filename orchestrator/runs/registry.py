"""Runners: check a scenario, apply it and write its results.

A registry maps a scenario ``kind`` to a runner function
``runner(scenario, out_dir, *, progress) -> summary dict`` and to a check function
``check(scenario, *, source, base_dir) -> list[Problem]``. The check makes every test of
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
    scenario: Scenario, *, source: str = "<scenario>", base_dir: Path | None = None
) -> None:
    """Make every check a run of ``scenario`` makes on its values, without running it.

    ``source`` (the scenario file) names the problems; ``base_dir`` is where relative FMU
    paths start.

    Raises
    ------
    ScenarioError
        With every problem found, each with its YAML path.
    """
    if scenario.kind not in CHECKS:
        return
    problems = _load(CHECKS, scenario.kind, "check")(scenario, source=source, base_dir=base_dir)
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
) -> dict[str, Any]:
    """Check and run ``scenario``; write ``summary.json``; return the summary.

    The runner writes the time series and plots to ``out_dir``. A run that stops early
    (:class:`~orchestrator.errors.RunError`) keeps its partial time series and returns
    (and writes) a summary with ``status: failed``, the ``error`` and the ``sim_time_s``
    reached; a run stopped by SIGINT or SIGTERM (:mod:`orchestrator.runs.interrupt`)
    likewise, with ``status: interrupted`` and the ``signal``. ``checked``: the caller
    already called :func:`check_scenario`. ``extra`` entries are added to the summary
    (e.g. a sweep's case key).

    Raises
    ------
    ScenarioError
        If the scenario fails its checks (nothing is written then).
    UserError
        If ``out_dir`` is not an existing, writable directory (``orchestrator.api.
        run_scenario`` creates it; :func:`orchestrator.runs.outdir.output_dir` too).
    """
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
    from orchestrator.runs.interrupt import interruptible

    with interruptible():
        try:
            summary = runner(scenario, out_dir, **kwargs)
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
        summary.update(extra or {})
        write_summary(out_dir, summary)
    return summary
