"""Sub-commands ``sweep`` (cached, parallel parameter sweeps) and ``reproduce`` (the study)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from orchestrator.analysis.results import completed, write_text
from orchestrator.cli.core import add_command, add_overrides
from orchestrator.cli.logs import result
from orchestrator.errors import EXIT_RUN_FAILED, UserError

MARKER = "sweep.json"


def _out_dir(path: str, *, force: bool, kind: str) -> Path:
    """A sweep or study directory: resumable (its own cache), never someone else's files,
    locked until the command ends (:func:`orchestrator.runs.outdir.output_dir`)."""
    from orchestrator.runs.outdir import hold_output_dir

    return hold_output_dir(path, kind=kind, force=force, resume=True)


def _progress(total: int, disable: bool):
    from tqdm import tqdm

    bar = tqdm(total=total, desc="cases", unit="case", disable=disable, dynamic_ncols=True)

    def done(case, summary, cached):
        bar.update(1)
        if not completed(summary):
            status = "interrupted" if summary.get("status") == "interrupted" else "failed"
            bar.write(f"case {status} ({case.label}): {summary.get('error')}")

    return bar, done


def _workers(n: int | None) -> int:
    import os

    if n is None:
        return max(1, min(2, os.cpu_count() or 1))
    if n < 1:
        raise UserError(f"--workers {n}: expected a positive number of processes")
    return n


def cmd_sweep(args: argparse.Namespace) -> int:
    from orchestrator.runs import interrupt
    from orchestrator.studies.sweep import check_scheduler, load_sweep, run_cases, write_tables

    with interrupt.interruptible():  # a stop at any moment: the tables of what is done
        if args.scheduler is not None:
            check_scheduler(args.scheduler)
        workers = _workers(args.workers)
        spec, cases = load_sweep(args.sweep, args.overrides)
        out = _out_dir(args.out, force=args.force, kind="sweep")
        write_text(
            out / MARKER, json.dumps({"kind": "sweep", "spec": spec}, indent=2, default=str) + "\n"
        )
        bar, done = _progress(len(cases), args.no_progress)
        base_dir = (Path(args.sweep).parent / spec["base"]).parent
        try:
            summaries = run_cases(
                cases,
                out,
                workers=workers,
                scheduler=args.scheduler,
                source=str(args.sweep),
                base_dir=base_dir,
                on_done=done,
            )
        finally:
            bar.close()
        columns = (
            [c.strip() for c in args.columns.split(",") if c.strip()] if args.columns else None
        )
        write_tables(out, cases, summaries, columns)
        n_bad = sum(not completed(s) for s in summaries)
        if not args.quiet:
            print((out / "table.md").read_text(), end="")
        result(f"{len(cases) - n_bad} of {len(cases)} cases ok; results in {out}")
        raise_if_interrupted(out, summaries)
    return EXIT_RUN_FAILED if n_bad else 0


def raise_if_interrupted(out: Path, summaries: list | None = None) -> None:
    """Exit like the signal that stopped the command (128 + its number), if one did;
    the message counts the cases interrupted and not started (``summaries``: dicts
    with ``status`` and ``error``, "not run..." for a case not started)."""
    from orchestrator.errors import Interrupted
    from orchestrator.runs import interrupt

    signum = interrupt.requested()
    if signum is None:
        return
    counts = ""
    if summaries is not None:
        stopped = [s for s in summaries if s.get("status") == "interrupted"]
        not_run = sum(str(s.get("error", "")).startswith("not run") for s in stopped)
        counts = f" (cases: {len(stopped) - not_run} stopped, {not_run} not started)"
    raise Interrupted(
        f"{out}: interrupted by {interrupt.signal_name(signum)}{counts}; what was done is "
        "kept, run the same command again to resume",
        signum=signum,
    )


def interrupted_record(out: str | Path, kind: str, name: str) -> dict | None:
    """The record ``name`` (JSON) of an interrupted result of ``kind`` in ``out`` (its
    marker says ``kind`` and the record ``"interrupted": true``), or None: such a
    directory is resumed by the same command without ``--force``."""
    from orchestrator.runs.outdir import read_marker

    path = Path(out)
    if path.is_symlink() or not path.is_dir() or (read_marker(path) or {}).get("kind") != kind:
        return None
    try:
        record = json.loads((path / name).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return record if isinstance(record, dict) and record.get("interrupted") is True else None


def cmd_reproduce(args: argparse.Namespace) -> int:
    from orchestrator.runs import interrupt
    from orchestrator.studies.reproduce import reproduce, study_cases
    from orchestrator.studies.sweep import check_scheduler

    with interrupt.interruptible():  # a stop at any moment: the report of what is done
        if args.scheduler is not None:
            check_scheduler(args.scheduler)
        workers = _workers(args.workers)
        out = _out_dir(args.out, force=args.force, kind="reproduce")
        write_text(out / MARKER, json.dumps({"kind": "reproduce", "quick": args.quick}) + "\n")
        drag = not args.no_viscous_drag
        n = len(study_cases(quick=args.quick, backend=args.backend, viscous_drag=drag))
        bar, done = _progress(n, args.no_progress)
        try:
            r = reproduce(
                out,
                quick=args.quick,
                workers=workers,
                scheduler=args.scheduler,
                backend=args.backend,
                progress=done,
                viscous_drag=drag,
            )
        finally:
            bar.close()
        if not args.quiet:
            print((out / "report.md").read_text(), end="")
        result(f"results in {out} ({r['wall_time_s']:.0f} s)")
        raise_if_interrupted(out, r["summaries"])
    return EXIT_RUN_FAILED if r["failed"] else 0


def register(sub: argparse._SubParsersAction) -> None:
    p = add_command(
        sub,
        "sweep",
        help="run a cached, parallel parameter sweep",
        description="Run a base scenario over a grid or list of overrides in parallel, each "
        "case cached under the hash of its resolved scenario (an interrupted sweep "
        "resumes); write table.csv and table.md. Exit code 3 when a case failed, 130 or 143 "
        "when interrupted by SIGINT or SIGTERM (the tables of the cases done are written; the "
        "same command resumes).",
        examples=(
            "awe-cosim sweep sweep.yaml --out runs/sweep",
            "awe-cosim sweep sweep.yaml --out runs/sweep --workers 2 "
            "--set simulation.figure_eights=20",
        ),
    )
    p.add_argument("sweep", help="sweep YAML file (base scenario + grid/cases)")
    p.add_argument("--out", required=True, help="sweep directory (resumed if it exists)")
    p.add_argument("--workers", type=int, default=None, help="local processes (default 2)")
    p.add_argument(
        "--scheduler",
        default=None,
        help="Dask distributed scheduler address (needs the 'cluster' extra)",
    )
    add_overrides(p, "override applied to every case (repeatable)")
    p.add_argument(
        "--columns",
        default=None,
        metavar="K1,K2",
        help="summary keys of the table and of metrics.png, comma separated (nested ones "
        "dotted, e.g. spectra.bands_hz.wave; default: the main metrics)",
    )
    p.add_argument("--force", action="store_true", help="replace the directory")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_sweep)

    p = add_command(
        sub,
        "reproduce",
        help="run the paper's study and write tables, figures and report.md",
        description="Run the paper's study (onshore, wave A and wave B over the tether "
        "lengths, both planners) and write its tables, figures and report.md to --out "
        "(resumed if it exists). Exit code 3 when a case failed, 130 or 143 when interrupted "
        "(the report of what was done is written; the same command resumes).",
        examples=(
            "awe-cosim reproduce --out study",
            "awe-cosim reproduce --out quick --quick --workers 2",
            "awe-cosim reproduce --out linear --no-viscous-drag",
        ),
    )
    p.add_argument("--out", required=True, help="study directory (resumed if it exists)")
    p.add_argument(
        "--quick",
        action="store_true",
        help="reduced lengths (600, 700, 900, 1100 m) and 15 figure-eights",
    )
    p.add_argument("--workers", type=int, default=None, help="local processes (default 2)")
    p.add_argument("--scheduler", default=None, help="Dask distributed scheduler address")
    p.add_argument(
        "--backend",
        choices=("inprocess", "fmu"),
        default="inprocess",
        help="coupled cases in process (default) or through the FMUs",
    )
    p.add_argument(
        "--no-viscous-drag",
        action="store_true",
        help="the platform without viscous drag (the linear potential-flow model)",
    )
    p.add_argument("--force", action="store_true", help="replace the directory")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_reproduce)
