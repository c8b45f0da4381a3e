"""Sweeps: a base scenario plus a grid or list of overrides, run in parallel, cached.

A sweep file (YAML)::

    name: lengths
    base: onshore_L900.yaml          # scenario file, relative to the sweep file
    set: {simulation.figure_eights: 50}   # overrides applied to every case (optional)
    grid:                            # cartesian product of the listed values (optional)
      kite.tether_length_m: [600, 900, 1200]
      planner.name: [baseline, frequency_targeting]
    cases:                           # and/or an explicit list of override sets (optional)
      - {kite.tether_length_m: 1300, planner.name: baseline}
    keep_timeseries: false           # write each case's time series (npz) too
    max_cases: 10000                 # refuse a larger sweep (optional, default MAX_CASES)
    max_simulated_s: 1.0e8           # refuse more simulated time in all (optional)

Every case is validated before anything runs. A case's results live in
``DIR/cases/<hash>/`` where the hash is that of its fully resolved scenario (every
default filled in) and of the package version, so an interrupted sweep resumes with only
the missing cases and a changed case is recomputed. A failing case is recorded with its
error and does not stop the others. Cases run in local processes (``--workers``) or on a
Dask distributed cluster (``--scheduler ADDRESS``, the ``cluster`` extra).
"""

from __future__ import annotations

import csv
import hashlib
import itertools
import json
import logging
import math
import time
import traceback
from collections.abc import Callable, Iterable, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from orchestrator import __version__
from orchestrator.analysis.results import atomic_path, completed, write_text
from orchestrator.errors import Interrupted, Problem, ScenarioError, UserError
from orchestrator.scenario.model import (
    Scenario,
    parse_override,
    read_yaml,
    resolve_paths,
    scenario_from_data,
    without_ignored,
)
from orchestrator.scenario.schema import set_dotted

log = logging.getLogger(__name__)

SWEEP_KEYS = {
    "name",
    "base",
    "set",
    "grid",
    "cases",
    "keep_timeseries",
    "description",
    "max_cases",
    "max_simulated_s",
}
#: Most cases a sweep may have (sweep file key ``max_cases`` raises or lowers it): the
#: number is computed from the grid's axes before the grid is expanded; every case is
#: resolved and checked (about 20 ms and 25 kB each) and gets a row of the tables.
MAX_CASES = 10_000
#: Most simulated time of all the cases of a sweep together [s] (sweep file key
#: ``max_simulated_s``): 10^8 s is about three years of simulated time, weeks of compute.
MAX_SIMULATED_S = 1.0e8


@dataclass(frozen=True)
class Case:
    """One resolved case of a sweep."""

    overrides: dict[str, Any]
    scenario: Scenario
    key: str = field(default="")

    @property
    def label(self) -> str:
        return ", ".join(f"{k}={v}" for k, v in self.overrides.items()) or "base"


def case_key(scenario: Scenario) -> str:
    """Hash of the fully resolved scenario and the package version (cache key); the
    sections the scenario's kind ignores are hashed at their defaults, so cases that
    differ only there (waves in an onshore sweep) share one key and run once."""
    data = without_ignored(scenario.to_dict(), scenario.kind)
    text = json.dumps({"version": __version__, "scenario": data}, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _apply(data: dict[str, Any], overrides: Mapping[str, Any]) -> dict[str, Any]:
    out = json.loads(json.dumps(data))  # deep copy of plain data
    for k, v in overrides.items():
        set_dotted(out, k, v)
    return out


def expand_cases(
    base_data: dict[str, Any],
    grid: Mapping[str, Sequence[Any]] | None,
    cases: Sequence[Mapping[str, Any]] | None,
    common: Mapping[str, Any],
    source: str,
    *,
    timeseries: str = "none",
    base_dir: Path | None = None,
) -> list[Case]:
    """Resolve and check every case; raise ScenarioError listing every invalid case.

    Each case passes the checks its run makes
    (:func:`orchestrator.runs.registry.check_scenario`; ``base_dir`` is where relative
    FMU paths start).
    """
    from orchestrator.runs.registry import check_scenario

    sets: list[dict[str, Any]] = []
    if grid:
        keys = list(grid)
        for values in itertools.product(*(grid[k] for k in keys)):
            sets.append(dict(zip(keys, values, strict=True)))
    for c in cases or []:
        sets.append(dict(c))
    if not sets:
        sets.append({})
    from orchestrator.runs import interrupt

    out: list[Case] = []
    problems: list[Problem] = []
    for i, ov in enumerate(sets):
        signum = interrupt.requested()
        if signum is not None:  # (checking many cases takes a while)
            raise Interrupted(
                f"{source}: interrupted by {interrupt.signal_name(signum)} while checking "
                f"the cases ({i} of {len(sets)}); nothing was run",
                signum=signum,
            )
        data = _apply(base_data, {**common, **ov})
        data.setdefault("output", {})
        data["output"].setdefault("plots", False)
        data["output"].setdefault("timeseries", timeseries)
        try:
            sc = scenario_from_data(data, source)
            check_scenario(sc, source=source, base_dir=base_dir)
        except ScenarioError as exc:
            problems += [
                Problem(f"case {i} ({ov})" + (f": {p.path}" if p.path else ""), p.message)
                for p in exc.problems
            ]
            continue
        out.append(Case(ov, sc, case_key(sc)))
    if problems:
        raise ScenarioError(source, problems)
    return out


def count_cases(grid: Mapping[str, Sequence[Any]] | None, cases: Sequence[Any] | None) -> int:
    """The number of cases of a sweep, from the lengths of the grid's axes (the grid is
    not expanded) and the listed cases; 1 (the base) for neither."""
    n = (math.prod(len(v) for v in grid.values()) if grid else 0) + len(cases or ())
    return n or 1


def _limit(spec: Mapping[str, Any], key: str, default: float) -> tuple[float, Problem | None]:
    value = spec.get(key, default)
    if isinstance(value, bool) or not isinstance(value, int | float) or not value > 0:
        return default, Problem(key, f"expected a positive number, got {value!r}")
    return float(value), None


def case_simulated_s(scenario: Scenario) -> float:
    """The simulated time of a case [s]: ``simulation.duration_s``, or for a run that
    lasts a number of figure-eights the transient plus a generous figure-eight each
    (:data:`orchestrator.runs.checks.HEAD_S_PER_FIGURE_EIGHT`), at most
    ``simulation.max_duration_s``."""
    from orchestrator.runs.checks import HEAD_S_PER_FIGURE_EIGHT

    sim = scenario.simulation
    if sim.duration_s is not None:
        return float(sim.duration_s)
    length = sim.transient_s + HEAD_S_PER_FIGURE_EIGHT * (sim.figure_eights + 1)
    return float(min(length, sim.max_duration_s))


def size_problems(
    spec: Mapping[str, Any], cases: Sequence[Case] | None = None, *, n_cases: int | None = None
) -> list[Problem]:
    """A sweep must stay within ``max_cases`` cases (:data:`MAX_CASES`) and, once its
    cases are known, ``max_simulated_s`` of simulated time in all
    (:data:`MAX_SIMULATED_S`, each case's by :func:`case_simulated_s`)."""
    problems: list[Problem] = []
    max_cases, bad = _limit(spec, "max_cases", MAX_CASES)
    problems += [bad] if bad else []
    max_sim, bad = _limit(spec, "max_simulated_s", MAX_SIMULATED_S)
    problems += [bad] if bad else []
    if problems:
        return problems
    n = len(cases) if n_cases is None else n_cases
    if n > max_cases:
        grid = spec.get("grid") or {}
        axes = " x ".join(str(len(v)) for v in grid.values())
        listed = len(spec.get("cases") or ())
        how = f"a grid of {axes}" + (f" and {listed} listed cases" if listed else "")
        problems.append(
            Problem(
                "grid" if grid else "cases",
                f"{n:,} cases ({how if grid else f'{listed} listed cases'}) are more than "
                f"max_cases = {max_cases:,.0f} (default {MAX_CASES:,}); split the sweep, "
                "use fewer values or raise max_cases",
            )
        )
    elif cases:
        total = sum(case_simulated_s(c.scenario) for c in cases)
        if total > max_sim:
            problems.append(
                Problem(
                    "max_simulated_s",
                    f"the {n:,} cases would simulate about {total:,.0f} s in all, more than "
                    f"max_simulated_s = {max_sim:,.0f} s (default {MAX_SIMULATED_S:,.0f}); "
                    "shorten the runs (simulation.duration_s), use fewer cases or raise "
                    "max_simulated_s",
                )
            )
    return problems


def load_sweep(
    path: str | Path, overrides: Sequence[str] = ()
) -> tuple[dict[str, Any], list[Case]]:
    """Read and validate a sweep file; ``overrides`` (--set) apply to every case."""
    p = Path(path)
    spec = read_yaml(p)
    problems = [
        Problem(k, f"unknown key (known keys: {', '.join(sorted(SWEEP_KEYS))})")
        for k in spec
        if k not in SWEEP_KEYS
    ]
    if "base" not in spec or not isinstance(spec.get("base"), str):
        problems.append(Problem("base", "expected the path of the base scenario file"))
    grid = spec.get("grid") or {}
    if not isinstance(grid, dict) or any(not isinstance(v, list) or not v for v in grid.values()):
        problems.append(Problem("grid", "expected a mapping of dotted keys to non-empty lists"))
    cases = spec.get("cases") or []
    if not isinstance(cases, list) or any(not isinstance(c, dict) for c in cases):
        problems.append(Problem("cases", "expected a list of mappings of dotted keys"))
    common = spec.get("set") or {}
    if not isinstance(common, dict):
        problems.append(Problem("set", "expected a mapping of dotted keys to values"))
    if not problems:  # counted from the axes, before anything is expanded
        problems += size_problems(spec, n_cases=count_cases(grid, cases))
    if problems:
        raise ScenarioError(str(p), problems)
    for text in overrides:
        k, v = parse_override(text)
        common[k] = v
    base_file = p.parent / spec["base"]
    base = read_yaml(base_file)
    resolve_paths(base, base_file.parent)
    ts = "npz" if spec.get("keep_timeseries") else "none"
    expanded = expand_cases(
        base, grid, cases, common, str(p), timeseries=ts, base_dir=base_file.parent
    )
    problems = size_problems(spec, expanded)
    if problems:
        raise ScenarioError(str(p), problems)
    return spec, expanded


#: Seconds a sweep worker whose parent died keeps running its case before it exits
#: (enough to write the case's partial results).
ORPHAN_GRACE_S = 20.0
_running = {"case": False}


def run_case(payload: dict[str, Any]) -> dict[str, Any]:
    """Run one case in this process; its ``summary.json`` is written into its directory.

    Returns the summary (``status`` ``ok``, ``failed`` with ``error``, or ``interrupted``).
    Never raises for a failing run, so one case cannot stop a sweep.
    """
    from orchestrator.analysis.results import failed_summary, write_summary
    from orchestrator.runs import interrupt
    from orchestrator.runs.registry import run_scenario

    case_dir = Path(payload["dir"])
    scenario = scenario_from_data(payload["scenario"], payload.get("source", "<sweep>"))
    extra = {"overrides": payload["overrides"], "case_key": payload["key"]}
    if interrupt.requested() is not None:  # a worker told to stop runs no further case
        summary = failed_summary(
            "not run: the sweep was interrupted", sim_time_s=None, scenario=scenario.to_dict()
        )
        summary.update(status="interrupted", **extra)
        return summary
    _make_case_dir(case_dir)
    (case_dir / "summary.json").unlink(missing_ok=True)  # never a stale summary
    _running["case"] = True
    (case_dir / STARTED_MARKER).touch()  # (see _run_pool)
    from orchestrator.analysis.provenance import provenance

    overrides = [f"{k}={json.dumps(v)}" for k, v in payload["overrides"].items()]
    source = payload.get("source", "<sweep>")
    try:
        return run_scenario(
            scenario,
            case_dir,
            progress=False,
            source=source,
            base_dir=Path(payload.get("base_dir", ".")),
            extra=extra,
            provenance=provenance(scenario_name=scenario.name, overrides=overrides, source=source),
        )
    except Exception as exc:  # recorded per case by design (a run's own failure is not here)
        summary = failed_summary(
            f"{type(exc).__name__}: {exc}",
            sim_time_s=None,
            name=scenario.name,
            kind=scenario.kind,
            traceback=traceback.format_exc(limit=5),
            scenario=scenario.to_dict(),
        )
        summary.update(extra)
        write_summary(case_dir, summary)
        return summary
    finally:
        _running["case"] = False
        (case_dir / STARTED_MARKER).unlink(missing_ok=True)


def _worker_init(parent_pid: int) -> None:
    """Set up a sweep worker: it dies with the sweep.

    SIGINT and SIGTERM (the parent forwards a stop as SIGTERM; Ctrl-C in a terminal
    reaches the workers too) request a stop, however many arrive
    (:func:`orchestrator.runs.interrupt.requesting_process`): the running case ends with
    its partial results and its ``summary.json`` and the worker runs no further case. A
    thread watches the parent and, if it disappears (even by ``kill -9``), stops the
    running case the same way and exits.
    """
    import threading

    from orchestrator.runs import interrupt

    interrupt.requesting_process()  # Ctrl-C reaches the worker and its forwarded stop
    threading.Thread(target=_watch_parent, args=(parent_pid,), daemon=True).start()


def _watch_parent(parent_pid: int) -> None:
    import os
    import signal
    import time

    from orchestrator.runs import interrupt

    while os.getppid() == parent_pid:
        time.sleep(0.5)
    if _running["case"]:
        interrupt.request(signal.SIGTERM)
        t_end = time.monotonic() + ORPHAN_GRACE_S
        while _running["case"] and time.monotonic() < t_end:
            time.sleep(0.2)
    os._exit(1)


def _json_plain(data: Any) -> Any:
    return json.loads(json.dumps(data, default=str))


def cache_problem(summary: Mapping[str, Any], case: Case) -> str | None:
    """Why a cached ``summary.json`` cannot stand for ``case`` (None: it can).

    It must be a completed run (``status: ok``) of exactly this case: its case key and
    its fully resolved scenario equal the case's, and it has the run's measured times.
    """
    if not completed(summary):
        return f"status {summary.get('status')!r}"
    if summary.get("case_key") != case.key:
        return f"case key {summary.get('case_key')!r}, expected {case.key!r}"
    if summary.get("scenario") != _json_plain(case.scenario.to_dict()):
        return "its scenario is not this case's"
    for key in ("sim_time_s", "wall_time_s"):
        value = summary.get(key)
        if isinstance(value, bool) or not isinstance(value, int | float):
            return f"no {key}"
    return None


#: The kind in the marker file of a case folder (:data:`orchestrator.runs.outdir.MARKER`).
CASE_KIND = "sweep-case"


def _make_case_dir(case_dir: Path) -> None:
    """Create a case folder with its marker (it is then recognised as this project's)."""
    from orchestrator.runs.outdir import MARKER, read_marker

    case_dir.mkdir(parents=True, exist_ok=True)
    if read_marker(case_dir) is None:
        write_text(
            case_dir / MARKER,
            json.dumps({"kind": CASE_KIND, "version": __version__}) + "\n",
        )


def case_dir_problem(case_dir: Path) -> str | None:
    """Why ``case_dir`` cannot hold its case's results (None: it can, or is absent).

    A case folder is this project's when it carries the marker file (written when the
    case first runs), holds a ``summary.json`` file (made before the marker was) or is
    empty; anything else in its place (a file, a link, a folder of other files) is
    never written into nor deleted.
    """
    from orchestrator.runs.outdir import LOCK, MARKER

    if case_dir.is_symlink():
        return f"{case_dir}: is a symbolic link, not a case folder of this sweep"
    if not case_dir.exists():
        return None
    if not case_dir.is_dir():
        return f"{case_dir}: is a file, not a case folder of this sweep"
    try:
        names = {p.name for p in case_dir.iterdir()} - {LOCK}
    except OSError as exc:
        return f"{case_dir}: cannot read the case folder ({exc.strerror})"
    summary = case_dir / "summary.json"
    if summary.is_symlink() or (summary.exists() and not summary.is_file()):
        return f"{summary}: is not a file"
    if names and MARKER not in names and "summary.json" not in names:
        return f"{case_dir}: is not a case folder of this sweep (no {MARKER} marker file)"
    return None


def _cached(case_dir: Path, case: Case | None = None) -> dict[str, Any] | None:
    f = case_dir / "summary.json"
    if not f.is_file():
        return None
    try:
        summary = json.loads(f.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        log.warning("%s: unreadable cached summary; the case is run again", f)
        return None
    if not isinstance(summary, dict):
        log.warning("%s: not a summary; the case is run again", f)
        return None
    if case is None:
        return summary if completed(summary) else None
    why = cache_problem(summary, case)
    if why is not None:
        if completed(summary):
            log.warning("%s: not this case's result (%s); the case is run again", f, why)
        return None
    return summary


def _not_run(case: Case) -> dict[str, Any]:
    return {
        "status": "interrupted",
        "error": "not run: the sweep was interrupted",
        "sim_time_s": None,
        "overrides": case.overrides,
        "case_key": case.key,
    }


def run_cases(
    cases: Sequence[Case],
    out_dir: Path,
    *,
    workers: int = 1,
    scheduler: str | None = None,
    source: str = "<sweep>",
    base_dir: Path | None = None,
    on_done: Callable[[Case, dict[str, Any], bool], None] | None = None,
) -> list[dict[str, Any]]:
    """Run (or take from the cache) every case; return the summaries in case order.

    A cached summary is used only if it is this case's completed result
    (:func:`cache_problem`). SIGINT or SIGTERM stops the sweep: running cases end with
    their partial results and status ``interrupted``, cases not started are reported
    ``interrupted`` too (``not run``); the next run of the sweep resumes them.
    """
    from orchestrator.runs import interrupt

    results: dict[int, dict[str, Any]] = {}
    todo: list[tuple[int, dict[str, Any]]] = []
    first: dict[str, int] = {}  # case key -> the case that runs it
    same: dict[int, list[int]] = {}  # that case -> the later cases with its key
    folder = out_dir / "cases"
    if folder.is_symlink() or (folder.exists() and not folder.is_dir()):
        raise UserError(f"{folder}: is not a directory (expected the sweep's case folders)")
    problems = [why for c in cases if (why := case_dir_problem(folder / c.key)) is not None]
    if problems:
        raise UserError(
            "\n".join(
                f"{why}; move it away to run the case (it is neither used nor deleted)"
                for why in dict.fromkeys(problems)
            )
        )
    for i, c in enumerate(cases):
        if c.key in first:  # the same run (differs only in keys its kind ignores)
            same.setdefault(first[c.key], []).append(i)
            continue
        first[c.key] = i
        d = folder / c.key
        cached = _cached(d, c)
        if cached is not None:
            results[i] = cached
            if on_done:
                on_done(c, cached, True)
            continue
        todo.append(
            (
                i,
                {
                    "dir": str(d),
                    "scenario": c.scenario.to_dict(),
                    "key": c.key,
                    "overrides": c.overrides,
                    "source": source,
                    "base_dir": str(base_dir or Path(".")),
                },
            )
        )

    def done(i: int, summary: dict[str, Any]) -> None:
        results[i] = summary
        if on_done:
            on_done(cases[i], summary, False)

    with interrupt.interruptible():
        if scheduler:
            for i, s in _run_dask(todo, scheduler):
                done(i, s)
        elif workers <= 1 or len(todo) <= 1:
            for i, payload in todo:
                if interrupt.requested() is not None:
                    break
                done(i, run_case(payload))
        else:
            _run_pool(todo, workers, cases, done)
    for i, c in enumerate(cases):
        if i not in results and i not in itertools.chain(*same.values()):
            results[i] = _not_run(c)
    for i, later in same.items():
        for j in later:
            results[j] = {**results[i], "overrides": cases[j].overrides}
            if on_done:
                on_done(cases[j], results[j], True)
    return [results[i] for i in range(len(cases))]


#: Marker a case's process writes into the case directory while the case runs: after a
#: worker process died, the cases that had started are the suspects (run again, each in
#: a process of its own); the others had not started and are simply run again.
STARTED_MARKER = ".started"


def _run_pool(
    todo: Sequence[tuple[int, dict[str, Any]]],
    workers: int,
    cases: Sequence[Case],
    done: Callable[[int, dict[str, Any]], None],
) -> None:
    """The cases of ``todo`` in a pool of spawned processes that die with this one.

    A worker process that dies (a unit aborts the process, the system kills it) breaks
    the pool and every unfinished case with it; those cases are run again: the ones that
    had started (:data:`STARTED_MARKER`) each in a pool of its own, so that the case that
    kills its process is the only one marked ``failed`` (its process died), the ones not
    started together in a new pool.
    """
    from orchestrator.runs import interrupt

    queue = list(todo)
    while queue and interrupt.requested() is None:
        for _, payload in queue:
            (Path(payload["dir"]) / STARTED_MARKER).unlink(missing_ok=True)
        broken = _pool_pass(queue, workers, cases, done, isolated=False)
        suspects = [c for c in broken if (Path(c[1]["dir"]) / STARTED_MARKER).exists()]
        queue = [c for c in broken if c not in suspects]
        for case in suspects:
            if interrupt.requested() is not None:
                break
            _pool_pass([case], 1, cases, done, isolated=True)
        if suspects == [] and queue:  # nothing had started: no progress can be proven
            for case in queue:
                if interrupt.requested() is not None:
                    break
                _pool_pass([case], 1, cases, done, isolated=True)
            queue = []


def _pool_pass(
    todo: Sequence[tuple[int, dict[str, Any]]],
    workers: int,
    cases: Sequence[Case],
    done: Callable[[int, dict[str, Any]], None],
    *,
    isolated: bool,
) -> list[tuple[int, dict[str, Any]]]:
    """Run ``todo`` in one pool; return the cases lost to a broken pool (a worker died),
    unless ``isolated`` (a pool for one case): then such a case is reported ``failed``."""
    import multiprocessing as mp
    import os
    import signal
    from concurrent.futures import FIRST_COMPLETED, wait
    from concurrent.futures.process import BrokenProcessPool

    from orchestrator.analysis.results import write_summary
    from orchestrator.runs import interrupt

    ex = ProcessPoolExecutor(
        max_workers=workers,
        mp_context=mp.get_context("spawn"),
        initializer=_worker_init,
        initargs=(os.getpid(),),
    )
    stopping = False
    lost: list[tuple[int, dict[str, Any]]] = []
    payloads = dict(todo)
    workers_seen: dict[int, Any] = {}  # pid -> process (kept: the pool forgets a dead one)
    try:
        futures = {ex.submit(run_case, payload): i for i, payload in todo}
        pending = set(futures)
        while pending:
            workers_seen.update(getattr(ex, "_processes", None) or {})
            finished, pending = wait(pending, timeout=0.5, return_when=FIRST_COMPLETED)
            for fut in finished:
                i = futures[fut]
                if fut.cancelled():
                    continue
                try:
                    done(i, fut.result())
                    continue
                except BrokenProcessPool as exc:
                    if not (isolated or stopping):
                        lost.append((i, payloads[i]))
                        continue
                    error = f"its worker process died ({_exit_codes(workers_seen) or exc})"
                except Exception as exc:  # a result that cannot be returned
                    error = f"worker failed: {type(exc).__name__}: {exc}"
                summary = {
                    "status": "interrupted" if stopping else "failed",
                    "error": error,
                    "sim_time_s": None,
                    "overrides": cases[i].overrides,
                    "case_key": cases[i].key,
                }
                case_dir = Path(payloads[i]["dir"])
                case_dir.mkdir(parents=True, exist_ok=True)
                write_summary(case_dir, summary)
                (case_dir / STARTED_MARKER).unlink(missing_ok=True)
                done(i, summary)
            if interrupt.requested() is not None and not stopping:
                stopping = True
                for fut in pending:
                    fut.cancel()
                # the running cases stop at their next check and write their results
                for proc in list(getattr(ex, "_processes", {}).values()):
                    if proc.is_alive():
                        os.kill(proc.pid, signal.SIGTERM)
                pending = {f for f in pending if not f.cancelled()}
    finally:
        ex.shutdown(wait=True, cancel_futures=True)
    return lost


def _exit_codes(processes: Mapping[int, Any]) -> str:
    """How the dead ones of a pool's worker processes ended ("killed by SIGABRT")."""
    import signal

    out = []
    for proc in list(processes.values()):
        code = proc.exitcode
        if code is None or code == 0:
            continue
        if code < 0:
            try:
                out.append(f"killed by {signal.Signals(-code).name}")
            except ValueError:
                out.append(f"killed by signal {-code}")
        else:
            out.append(f"exit code {code}")
    return ", ".join(out)


#: Seconds to wait for a Dask scheduler to answer before the sweep gives up.
SCHEDULER_TIMEOUT_S = 5.0
_SCHEDULER_SCHEMES = ("tcp", "tls", "ws", "wss")


def check_scheduler(address: str) -> str:
    """``address`` as the address of a Dask scheduler (``tcp://HOST:PORT``; nothing is
    contacted).

    Raises
    ------
    UserError
        The ``cluster`` extra is missing, or ``address`` is not ``SCHEME://HOST:PORT``
        (or ``HOST:PORT``) with a known scheme and a port from 1 to 65535.
    """
    try:
        from distributed.comm.addressing import parse_address, parse_host_port
    except ImportError:
        raise UserError(
            "--scheduler needs the 'cluster' extra: pip install -e '.[cluster]'"
        ) from None
    text = str(address).strip()
    expected = "expected a scheduler address such as tcp://127.0.0.1:8786"
    try:
        scheme, location = parse_address(text, strict=False)
        if scheme not in _SCHEDULER_SCHEMES:
            raise ValueError(f"unknown scheme {scheme!r}")
        host, port = parse_host_port(location)
        if not host or any(c.isspace() for c in host) or not 0 < int(port) < 65536:
            raise ValueError("not a host name and a port from 1 to 65535")
    except (ValueError, TypeError) as exc:
        raise UserError(f"--scheduler {text!r}: {exc} ({expected})") from None
    return text


def _run_dask(todo: Iterable[tuple[int, dict[str, Any]]], address: str):
    address = check_scheduler(address)
    from distributed import Client
    from distributed import as_completed as dask_completed

    try:
        client = Client(address, timeout=f"{SCHEDULER_TIMEOUT_S:g}s")
    except (OSError, ValueError, TypeError) as exc:  # (TimeoutError is an OSError)
        raise UserError(
            f"--scheduler {address}: no Dask scheduler answered within "
            f"{SCHEDULER_TIMEOUT_S:g} s ({exc})"
        ) from None
    from orchestrator.runs import interrupt

    try:
        items = list(todo)
        futures = client.map(run_case, [p for _, p in items], pure=False)
        index = {f.key: i for f, (i, _) in zip(futures, items, strict=True)}
        completed = dask_completed(futures)
        pending = set(futures)
        while pending:
            # between completions, look for a stop every half second
            for fut in completed.next_batch(block=False):
                pending.discard(fut)
                yield index[fut.key], fut.result()
            if interrupt.requested() is not None:
                # the cases not started are dropped (reported "not run"); a case already
                # running on a worker cannot be stopped by Dask: it ends there and its
                # summary is in the cache for the next run of the sweep
                client.cancel(list(pending))
                return
            if pending and not completed.has_ready():
                time.sleep(0.5)
    finally:
        client.close()


#: Summary metrics that go into a sweep's table (when present).
TABLE_METRICS = (
    "status",
    "f_traj_hz",
    "tether_force_mean_kN",
    "tether_force_peaks_mean_kN",
    "tether_force_delta_kN",
    "tether_force_peaks_std_kN",
    "tether_force_y_peak_kN",
    "sway_peak_m",
    "eta_m_per_kN",
    "surge_std_m",
    "heave_std_m",
    "n_figure_eights",
    "sim_time_s",
    "setup_time_s",
    "stepping_time_s",
    "wall_time_s",
    "realtime_factor",
    "error",
)


#: The sweep's index of cases (case folder -> overrides), beside ``cases/``.
INDEX_CSV, INDEX_JSON = "index.csv", "index.json"
#: The figure of every table metric against the swept values.
METRICS_FIGURE = "metrics.png"


def summary_value(summary: Mapping[str, Any], key: str) -> Any:
    """A summary entry by key; a nested one by its dotted key
    (``spectra.welch.nperseg``); ``""`` when absent."""
    if key in summary:
        return summary[key]
    node: Any = summary
    for part in key.split("."):
        if not isinstance(node, Mapping) or part not in node:
            return ""
        node = node[part]
    return "" if isinstance(node, Mapping) else node


def table_columns(
    summaries: Sequence[Mapping[str, Any]], columns: Sequence[str] | None = None
) -> list[str]:
    """The metric columns of a sweep's table: ``columns`` (summary keys, dotted for nested
    ones) or the :data:`TABLE_METRICS` present in any summary.

    Raises
    ------
    UserError
        If a requested column is in no summary (the message lists those available).
    """
    if columns is None:
        return [m for m in TABLE_METRICS if any(m in s for s in summaries)]
    missing = [c for c in columns if all(summary_value(s, c) == "" for s in summaries)]
    if missing:
        from orchestrator.analysis.compare import flatten

        known: list[str] = []
        for s in summaries:
            flat = flatten({k: v for k, v in s.items() if k != "scenario"})
            known += [k for k in flat if k not in known]
        raise UserError(
            f"--columns: {', '.join(missing)}: in no case's summary (available: {', '.join(known)})"
        )
    return list(columns)


def write_index(out_dir: Path, cases: Sequence[Case]) -> None:
    """``index.csv`` and ``index.json``: for every case its folder (``cases/<key>``, the
    hash of its resolved scenario), a readable label and its overrides."""
    keys: list[str] = []
    for c in cases:
        keys += [k for k in c.overrides if k not in keys]
    rows = [
        {
            "case": c.key,
            "folder": f"cases/{c.key}",
            "label": c.label,
            **{k: c.overrides.get(k, "") for k in keys},
        }
        for c in cases
    ]
    with (
        atomic_path(out_dir / INDEX_CSV) as tmp,
        open(tmp, "w", newline="", encoding="utf-8") as fh,
    ):
        w = csv.DictWriter(fh, fieldnames=["case", "folder", "label", *keys])
        w.writeheader()
        w.writerows(rows)
    index = {c.key: {"label": c.label, "overrides": c.overrides} for c in cases}
    write_text(out_dir / INDEX_JSON, json.dumps(index, indent=2, default=str) + "\n")


def write_tables(
    out_dir: Path,
    cases: Sequence[Case],
    summaries: Sequence[dict[str, Any]],
    columns: Sequence[str] | None = None,
) -> list[dict[str, Any]]:
    """``table.csv`` and ``table.md``: one row per case, its overrides and metrics
    (``columns``: these summary keys, see :func:`table_columns`); also the index
    (:func:`write_index`) and ``metrics.png`` (:func:`plot_metrics`)."""
    keys: list[str] = []
    for c in cases:
        keys += [k for k in c.overrides if k not in keys]
    write_index(out_dir, cases)
    problem = None
    try:
        metrics = table_columns(summaries, columns)
    except UserError as exc:  # the default table is written, then the error raised
        metrics, problem = table_columns(summaries), exc
    rows = []
    for c, s in zip(cases, summaries, strict=True):
        row = {"case": c.key, **{k: c.overrides.get(k, "") for k in keys}}
        row.update({m: summary_value(s, m) for m in metrics})
        rows.append(row)
    cols = ["case", *keys, *metrics]
    with (
        atomic_path(out_dir / "table.csv") as tmp,
        open(tmp, "w", newline="", encoding="utf-8") as fh,
    ):
        w = csv.DictWriter(fh, fieldnames=cols)
        w.writeheader()
        w.writerows(rows)

    def fmt(v: Any) -> str:
        if isinstance(v, float):
            return f"{v:.4g}"
        return str(v).replace("|", "/").splitlines()[0] if v != "" else ""

    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    lines += ["| " + " | ".join(fmt(r[c]) for c in cols) + " |" for r in rows]
    write_text(out_dir / "table.md", "\n".join(lines) + "\n")
    plot_metrics(out_dir / METRICS_FIGURE, rows, keys, metrics)
    if problem is not None:
        raise problem
    return rows


def plot_metrics(
    path: Path, rows: Sequence[Mapping[str, Any]], swept: Sequence[str], metrics: Sequence[str]
) -> None:
    """Each numeric metric against the first swept key, one line per combination of the
    other swept keys (:func:`orchestrator.analysis.plots.plot_sweep`); nothing without a
    swept key or a numeric metric."""
    from orchestrator.analysis.compare import unit_of_key
    from orchestrator.analysis.plots import plot_sweep

    def number(v: Any) -> bool:
        return isinstance(v, int | float) and not isinstance(v, bool)

    numeric = [m for m in metrics if any(number(r.get(m)) for r in rows)]
    if not swept or not numeric:
        return
    plot_sweep(path, rows, list(swept), numeric, {m: unit_of_key(m) for m in numeric})
