"""Sub-command ``report``: a run's report page, one self-contained HTML file."""

from __future__ import annotations

import argparse

from orchestrator.cli.core import add_command


def cmd_report(args: argparse.Namespace) -> int:
    from orchestrator.analysis.report import write_report
    from orchestrator.cli.logs import result

    path = write_report(args.run, args.out, force=args.force)
    result(f"wrote {path}")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    p = add_command(
        sub,
        "report",
        help="write a run's report page (one self-contained HTML file)",
        description=(
            "Write the report of a run folder as one HTML page that needs nothing else "
            "(its figures embedded, no script, no link to any file or to the network): "
            "the run's validity in colour (valid, or invalid with every reason: the error "
            "of a failed run, its events, its validity warnings), its provenance (versions, "
            "environment, the scenario's hash, the command), every metric of summary.json "
            "with its unit and meaning, every figure the run wrote and the scenario as "
            "run. Any run folder: every kind, every status. An existing file is replaced "
            "only with --force, and only if it is an awe-cosim report."
        ),
        examples=[
            "awe-cosim report runs/onshore_L900            # runs/onshore_L900/report.html",
            "awe-cosim report runs/wave_a_L900 --out reports/wave_a.html",
            "awe-cosim report runs/onshore_L900 --force    # write it again",
        ],
    )
    p.add_argument("run", metavar="RUN_FOLDER", help="a run's output folder")
    p.add_argument(
        "--out", default=None, metavar="FILE", help="the page (default: RUN_FOLDER/report.html)"
    )
    p.add_argument("--force", action="store_true", help="replace an earlier report at --out")
    p.set_defaults(func=cmd_report)
