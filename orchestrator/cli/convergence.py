"""The ``convergence`` sub-command: the coupling study of :mod:`orchestrator.studies.convergence`.

A thin front: it parses and checks the options (bad input is a
:class:`~orchestrator.errors.UserError`: exit code 2, one line), runs the study, writes
``convergence.json`` and ``convergence.png`` and prints a short table.
"""

from __future__ import annotations

import argparse
import logging
import math
import os

from orchestrator.cli.core import add_command, add_overrides
from orchestrator.errors import UserError

log = logging.getLogger(__name__)


def cmd_convergence(args: argparse.Namespace) -> int:
    from orchestrator.analysis.results import write_json, write_text
    from orchestrator.cli.studies import interrupted_record, raise_if_interrupted
    from orchestrator.runs import interrupt
    from orchestrator.runs.outdir import hold_output_dir
    from orchestrator.scenario.model import load_scenario
    from orchestrator.studies import convergence as cv

    scenario = load_scenario(args.scenario, args.overrides)
    if scenario.kind != "coupled":
        raise UserError(f"{args.scenario}: kind is {scenario.kind!r}, the study needs 'coupled'")
    dt = cv.internal_step(scenario)
    steps = cv.parse_steps(args.steps, dt) if args.steps else cv.DEFAULT_STEPS
    cv.parse_steps(",".join(f"{h!r}" for h in steps), dt)  # the defaults must fit too
    schemes = cv.parse_schemes(args.schemes) if args.schemes else tuple(cv.variants())
    if args.duration is not None and args.duration <= 0:
        raise UserError(f"--duration: {args.duration:g} s must be positive")
    if args.stability_max <= 0:
        raise UserError(f"--stability-max: {args.stability_max:g} s must be positive")
    if args.workers < 1:
        raise UserError(f"--workers: {args.workers} must be at least 1")
    if args.backend == "fmu":
        try:
            import orchestrator.interop.fmu_build  # noqa: F401
        except ImportError:
            raise UserError(
                "--backend fmu: the FMU layer (orchestrator.interop.fmu_build) is not installed; "
                "use --backend inprocess (the same physics)"
            ) from None
    duration = args.duration if args.duration is not None else 300.0
    settings = cv.StudySettings(
        steps=steps,
        schemes=schemes,
        duration_s=duration,
        skip_s=min(20.0, 0.1 * duration),
        backend=args.backend,
        stability=args.stability,
        stability_max_s=args.stability_max,
        workers=args.workers,
    )
    # an interrupted study in --out is run again by the same command, without --force
    previous = None if args.force else interrupted_record(args.out, "convergence", JSON)
    out = hold_output_dir(args.out, kind="convergence", force=args.force or previous is not None)
    with interrupt.interruptible():  # a stop at any moment: the report of what is done
        result = cv.run_study(scenario, settings, progress=lambda msg: print(msg, flush=True))
        result["command"] = _command_line(args)
        if "runs" in result:  # interrupted during the runs: their statuses only
            write_json(out / JSON, _finite(result))
            write_text(out / "convergence.md", _interrupted_markdown(result))
            print(f"wrote {JSON} and convergence.md (interrupted study) to {out}")
            raise_if_interrupted(out, [_as_case(r) for r in result["runs"]])
        write_json(out / JSON, _finite(result))
        cv.plot_convergence(out / "convergence.png", result)
        write_text(
            out / "convergence.md",
            f"Produced by `{result['command']}`.\n\n" + cv.report_markdown(_finite(result)),
        )
        _print_table(result)
        print(f"wrote convergence.json, convergence.png and convergence.md to {out}")
        print(f"wall time {result['wall_time_s']:.1f} s")
        raise_if_interrupted(out)
    return 0


JSON = "convergence.json"


def _as_case(run: dict) -> dict:
    """A run of an interrupted study as a case for the exit message."""
    return {
        "status": "interrupted" if run["status"] in ("interrupted", "not run") else "ok",
        "error": "not run" if run["status"] == "not run" else run.get("error"),
    }


def _interrupted_markdown(result: dict) -> str:
    """``convergence.md`` of an interrupted study: every run and its status."""
    lines = [
        f"Produced by `{result['command']}`, interrupted by {result['signal']}: the runs "
        "below, no orders (run the same command again for the whole study).",
        "",
        "| scheme | H [s] | status | rms F error [N] | wall time [s] |",
        "|---|---|---|---|---|",
    ]
    for r in result["runs"]:
        err = (r.get("rms_error") or {}).get("tether_force_N")
        wall = r.get("wall_time_s")
        lines.append(
            f"| {r['scheme']} | {r['step_s']:g} | {r['status']} | "
            f"{'' if err is None else f'{err:.3g}'} | {'' if wall is None else f'{wall:.1f}'} |"
        )
    return "\n".join(lines) + "\n"


def _command_line(args: argparse.Namespace) -> str:
    parts = ["awe-cosim", "convergence", str(args.scenario), "--out", str(args.out)]
    for opt in ("steps", "schemes", "duration"):
        if getattr(args, opt) is not None:
            parts += [f"--{opt}", str(getattr(args, opt))]
    parts += ["--backend", args.backend, "--workers", str(args.workers)]
    parts += [f"--set {o}" for o in args.overrides]
    if args.stability:
        parts += ["--stability", "--stability-max", f"{args.stability_max:g}"]
    return " ".join(parts)


def _finite(obj: object) -> object:
    """JSON has no inf/nan: non-finite floats become null."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_finite(v) for v in obj]
    return obj


def _print_table(result: dict) -> None:
    print("scheme                  order(F)  order(sway)  order(exit)  rms F at H_min [N]")
    for key, e in result["schemes"].items():
        o = [e["observed_order"][q]["order"] for q in ("tether_force_N", "sway_m", "exit_point_m")]
        txt = ["  n/a  " if x is None else f"{x:7.2f}" for x in o]
        err = e["errors"]["tether_force_N"]["rms"][-1]
        print(f"{key:22s}  {txt[0]}   {txt[1]}      {txt[2]}     {err:.3g}")
    for key, s in result.get("stability", {}).items():
        print(f"stability {key:22s} H_max = {s['limit_s']} s")


def register(sub: argparse._SubParsersAction) -> None:
    from orchestrator.master.schemes import study_variants

    p = add_command(
        sub,
        "convergence",
        help="coupling study: error vs communication step per scheme, orders, stability",
        description=(
            "Run SCENARIO at each communication step and scheme, compare with the monolithic "
            "reference, write convergence.json and convergence.png to --out."
        ),
        examples=(
            "awe-cosim convergence scenarios/wave_a_L900.yaml --out study --stability",
            "awe-cosim convergence scenarios/wave_a_L900.yaml --out quick "
            "--steps 0.08,0.04 --schemes jacobi_zoh --duration 60 --workers 1",
        ),
    )
    p.add_argument("scenario", help="coupled scenario YAML file")
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument(
        "--steps",
        help="communication steps [s], comma-separated multiples of the internal step "
        "(default 0.16,0.08,0.04,0.02,0.01)",
    )
    p.add_argument(
        "--schemes",
        help=f"comma-separated: {', '.join(study_variants())} (default: all)",
    )
    p.add_argument("--duration", type=float, help="simulated time of each run [s] (default 300)")
    p.add_argument(
        "--backend",
        choices=("inprocess", "fmu"),
        default="inprocess",
        help="inprocess (default): the units without FMI; fmu: the same study through the FMUs",
    )
    p.add_argument(
        "--stability", action="store_true", help="also find the stability limit of each scheme"
    )
    p.add_argument(
        "--stability-max",
        type=float,
        default=40.96,
        metavar="S",
        help="largest communication step tried by --stability [s] (default 40.96)",
    )
    p.add_argument(
        "--workers",
        type=int,
        default=min(2, os.cpu_count() or 1),
        help="worker processes for the independent runs (default: min(2, CPUs))",
    )
    # the option's earlier name, still accepted (not listed)
    p.add_argument("--jobs", dest="workers", type=int, help=argparse.SUPPRESS)
    add_overrides(p, "override a scenario field (repeatable)")
    p.add_argument("--force", action="store_true", help="overwrite a non-empty output directory")
    p.set_defaults(func=cmd_convergence)
