"""Core sub-commands: ``run``, ``validate`` and ``params``."""

from __future__ import annotations

import argparse
import json
import logging
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from orchestrator.errors import Interrupted, RunFailed, UserError
from orchestrator.scenario.model import Scenario, load_scenario

log = logging.getLogger(__name__)


def prepare_out_dir(
    out: str | Path, *, force: bool, kind: str = "run", inputs: Sequence[str | Path] = ()
) -> Path:
    """Create or reuse the output directory ``out``, locked until the command ends.

    Call it after every input check: ``force`` empties a directory of this project's
    (:func:`orchestrator.runs.outdir.output_dir` has the rules); ``inputs``: the folders
    the command reads, which ``out`` may neither be nor hold.
    """
    from orchestrator.runs.outdir import hold_output_dir

    return hold_output_dir(out, kind=kind, force=force, inputs=inputs)


def add_global_options(parser: argparse.ArgumentParser, *, sub: bool = False) -> None:
    """The options every command takes, before or after its name (``awe-cosim --quiet
    run ...`` or ``awe-cosim run ... --quiet``): ``-v``, ``--quiet``, ``--log-file``.
    ``sub``: the options of a sub-command, which leave the main parser's value alone
    when not given."""
    default: dict[str, object] = {"default": argparse.SUPPRESS} if sub else {}
    group = parser.add_argument_group("global options")
    group.add_argument(
        "-v",
        "--verbose",
        action="count",
        help="more log output (-vv for debug)",
        **({"default": 0} if not sub else default),
    )
    group.add_argument(
        "-q",
        "--quiet",
        action="store_true",
        help="only warnings, errors and the final one-line result (no progress bar; run, "
        "sweep, reproduce, kite-table: no summary table)",
        **default,
    )
    group.add_argument(
        "--log-file",
        metavar="PATH",
        help="also write every log message at INFO and above, with its time, to PATH (appended)",
        **({"default": None} if not sub else default),
    )


def add_command(
    sub: argparse._SubParsersAction,
    name: str,
    *,
    help: str,
    description: str,
    examples: Sequence[str],
    notes: str = "",
) -> argparse.ArgumentParser:
    """A sub-command's parser with its one-line ``help`` (the command list), its
    ``description`` and an ``examples:`` section (and ``notes``) in its ``--help``, and
    the global options (:func:`add_global_options`); every command
    is made with it (a test checks each ``--help``)."""
    epilog = "examples:\n" + "\n".join(f"  {e}" for e in examples)
    if notes:
        epilog += "\n\n" + notes.strip()
    parser = sub.add_parser(
        name,
        help=help,
        description=description,
        epilog=epilog + "\n",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    add_global_options(parser, sub=True)
    return parser


def add_overrides(
    p: argparse.ArgumentParser,
    help: str = "override a scenario field (repeatable; the value is parsed as YAML)",
) -> None:
    """The ``--set KEY=VALUE`` option (repeatable), collected in ``args.overrides``."""
    p.add_argument(
        "--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE", help=help
    )


def _load(path: str, overrides: list[str], *, strict: bool = False) -> Any:
    """A scenario file, or an SSP package (``.ssp``) read as a ``kind: system`` scenario.

    ``strict``: a key the scenario's kind ignores is an error (else a warning)."""
    if str(path).lower().endswith(".ssp"):
        from orchestrator.interop.ssp import load_ssp

        return load_ssp(path, overrides)
    return load_scenario(path, overrides, strict=strict)


def _add_scenario_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", help="scenario YAML file, or an SSP package (.ssp)")
    add_overrides(
        p,
        "override a scenario field, e.g. --set kite.tether_length_m=1100 "
        "(repeatable; the value is parsed as YAML)",
    )
    p.add_argument(
        "--strict",
        action="store_true",
        help="a key the scenario's kind ignores (e.g. waves.* onshore) is an error, not a warning",
    )


def cmd_run(args: argparse.Namespace) -> int:
    import dataclasses

    from orchestrator.analysis.provenance import provenance, run_name
    from orchestrator.runs.registry import check_scenario, run_scenario

    scenario = _load(args.scenario, args.overrides, strict=args.strict)
    name = run_name(scenario.name, args.overrides, args.name)
    prov = provenance(
        scenario_name=scenario.name,
        overrides=args.overrides,
        source=str(args.scenario),
        argv=getattr(args, "argv", None),
    )
    scenario = dataclasses.replace(scenario, name=name)
    source, base_dir = str(args.scenario), Path(args.scenario).parent
    # every check before the output directory is touched (--force would empty it)
    check_scenario(scenario, source=source, base_dir=base_dir, out_dir=Path(args.out))
    out = prepare_out_dir(args.out, force=args.force, kind="run")
    summary = run_scenario(
        scenario,
        out,
        progress=not args.no_progress,
        source=source,
        base_dir=base_dir,
        checked=True,
        provenance=prov,
    )
    for w in summary.get("validity_warnings") or []:
        # once: a warning the runner logged already is not shown again (OnceFilter)
        log.warning("%s: %s", summary.get("name"), w)
    report = None
    if args.report:
        from orchestrator.analysis.report import write_report

        report = write_report(out)  # (for a failed or interrupted run too)
    kept = f"partial results kept in {out}" + (f", report {report}" if report else "")
    if summary["status"] == "interrupted":
        import signal

        raise Interrupted(
            f"{args.scenario}: {summary['error']} ({kept})",
            signum=signal.Signals[summary.get("signal", "SIGINT")].value,
        )
    if summary["status"] == "failed":
        raise RunFailed(f"{args.scenario}: {summary['error']} ({kept})")
    if not args.quiet:
        _print_summary(summary)
    from orchestrator.cli.logs import result

    text = f"{summary.get('name')}: {summary['status']}, results in {out}"
    result(text + (f", report {report}" if report else ""))
    return 0


def _print_summary(summary: dict[str, Any]) -> None:
    """The summary table of a run on stdout (its warnings are logged, not repeated)."""
    print(f"  {'name':<{24}}  {summary.get('name')}")
    print(f"  {'status':<{24}}  {summary.get('status')}")
    keys = [k for k, v in summary.items() if isinstance(v, int | float) and not isinstance(v, bool)]
    width = max((len(k) for k in keys), default=0)
    for k in keys:
        v = summary[k]
        print(f"  {k:<{width}}  {v:.6g}" if isinstance(v, float) else f"  {k:<{width}}  {v}")
    if "validity_warnings" in summary:
        n = len(summary["validity_warnings"])
        print(f"  validity warnings: {n} (on stderr)" if n else "  validity warnings: none")
    events = summary.get("events") or []
    if events:
        print(f"  events ({len(events)}{'+' if summary.get('events_dropped') else ''}):")
        for e in events[:10]:
            unit = e.get("unit", "")
            print(f"    - t = {e['time_s']:.2f} s: {e['kind']}, {e['value']:.6g} {unit}".rstrip())


def cmd_validate(args: argparse.Namespace) -> int:
    from orchestrator.runs.registry import check_scenario
    from orchestrator.scenario.model import scenario_warnings

    scenario: Scenario = _load(args.scenario, args.overrides, strict=args.strict)
    out_dir = Path(args.out) if args.out is not None else None
    check_scenario(
        scenario, source=str(args.scenario), base_dir=Path(args.scenario).parent, out_dir=out_dir
    )
    extra = ""
    if scenario.kind == "coupled":
        from orchestrator.runs.coupled import connections

        extra = f", {len(connections(scenario, str(args.scenario)))} connections checked"
    warnings = scenario_warnings(scenario)
    if warnings:
        extra += f", {len(warnings)} warning{'s' if len(warnings) > 1 else ''} on stderr"
    for w in warnings:
        # once: the loader logged it already (the console's OnceFilter drops the repeat)
        # unless an earlier load in this process did
        log.warning("%s: %s", args.scenario, w)
    from orchestrator.cli.logs import result

    result(f"{args.scenario}: ok ({scenario.kind} scenario {scenario.name!r}{extra})")
    return 0


#: Width of the text of ``awe-cosim params`` [characters].
PARAMS_WIDTH = 88


def cmd_params(args: argparse.Namespace) -> int:
    import textwrap

    from orchestrator.scenario.schema import describe

    rows = describe(Scenario)
    if args.prefix:
        prefix = args.prefix.rstrip(".")
        rows = [r for r in rows if r["path"] == prefix or r["path"].startswith(prefix + ".")]
        if not rows:
            from orchestrator.scenario.schema import unknown_key

            sections = sorted({r["path"].split(".")[0] for r in describe(Scenario)})
            raise UserError(f"params {args.prefix}: {unknown_key(prefix, sections)}")
    if args.markdown:
        print("# Scenario parameters\n")
        print("Generated by `awe-cosim params --markdown > docs/parameters.md` from the parameter")
        print("metadata (the single source); a test keeps this file in sync. Names and units of")
        print("the results: [results.md](results.md).\n")
        print("| key | unit | default | allowed values | meaning |")
        print("|---|---|---|---|---|")
        for r in rows:
            default = json.dumps(r["default"])
            print(f"| `{r['path']}` | {r['unit']} | `{default}` | {r['allowed']} | {r['doc']} |")
        return 0
    wrap = textwrap.TextWrapper(width=PARAMS_WIDTH, initial_indent="    ", subsequent_indent="    ")
    for r in rows:
        unit = "" if r["unit"] in ("-", "") else f" [{r['unit']}]"
        print(f"{r['path']}{unit} = {json.dumps(r['default'])}")
        print(wrap.fill(f"allowed: {r['allowed']}"))
        if r["doc"]:
            print(wrap.fill(r["doc"]))
    return 0


_RUN_NOTES = """\
The run's name (summary.json, progress bar, plot titles) is the scenario's name followed
by its overrides (scenario+key=value+...; shortened with a hash when long) unless --name
is given. Exit codes: 0 done, 2 bad input, 3 the run failed (its partial results, plots
and summary.json are kept), 130 interrupted (143 for SIGTERM).
"""


def register(sub: argparse._SubParsersAction) -> None:
    p = add_command(
        sub,
        "run",
        help="run a scenario and write results to --out",
        description="Run a scenario (YAML) or an SSP package and write its time series, "
        "columns.json, plots and summary.json (with provenance and events) to --out.",
        examples=(
            "awe-cosim run scenarios/onshore_L900.yaml --out runs/onshore_L900",
            "awe-cosim run scenarios/wave_b_L900.yaml --out runs/b1100 "
            "--set kite.tether_length_m=1100 --set planner.name=frequency_targeting",
            "awe-cosim run scenarios/wave_a_L900.yaml --out runs/a "
            "--set coupling.backend=inprocess --name wave_a_inprocess",
            "awe-cosim run system.ssp --out runs/ssp --set coupling.step_s=0.02",
            "awe-cosim run scenarios/onshore_L900.yaml --out runs/q --report --quiet",
        ),
        notes=_RUN_NOTES,
    )
    _add_scenario_args(p)
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--name", help="the run's name (default: the scenario's name and its overrides)")
    p.add_argument("--force", action="store_true", help="overwrite a non-empty output directory")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument(
        "--report",
        action="store_true",
        help="also write the run's report page, report.html (as `awe-cosim report`)",
    )
    p.set_defaults(func=cmd_run)

    p = add_command(
        sub,
        "validate",
        help="check a scenario without running it",
        description="Check a scenario or SSP package with every check `run` makes, "
        "without running it: prints ok (on stdout) and the warnings (keys the scenario's "
        "kind ignores; on stderr, each once), exit code 0, or one line per problem with "
        "its YAML path, exit code 2.",
        examples=(
            "awe-cosim validate scenarios/wave_a_L900.yaml",
            "awe-cosim validate scenarios/onshore_L900.yaml --set kite.tether_length_m=1200",
            "awe-cosim validate scenarios/onshore_L900.yaml "
            "--set waves.significant_height_m=2 --strict",
        ),
    )
    _add_scenario_args(p)
    p.add_argument(
        "--out",
        help="the output folder the run would write into: its file system must have room "
        "for the time series (as `run` checks)",
    )
    p.set_defaults(func=cmd_validate)

    p = add_command(
        sub,
        "params",
        help="print the scenario parameters (unit, default, allowed values, meaning)",
        description="Print every scenario parameter, or those under PREFIX: its key, "
        "unit, default, allowed values and meaning.",
        examples=(
            "awe-cosim params                  # every parameter",
            "awe-cosim params kite             # the kite section",
            "awe-cosim params waves.seed       # one parameter",
            "awe-cosim params --markdown > docs/parameters.md",
        ),
    )
    p.add_argument(
        "prefix", nargs="?", default="", help="a section or key, e.g. kite or waves.seed"
    )
    p.add_argument("--markdown", action="store_true", help="a Markdown table (docs/parameters.md)")
    p.set_defaults(func=cmd_params)
