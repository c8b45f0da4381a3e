"""Sub-command ``plot``: every figure of a saved run drawn again from its results."""

from __future__ import annotations

import argparse

from orchestrator.cli.core import add_command


def cmd_plot(args: argparse.Namespace) -> int:
    from orchestrator.runs.figures import replot

    paths = replot(args.run, args.out, force=args.force)
    where = paths[0].parent if paths else args.out or args.run
    print(f"wrote {', '.join(p.name for p in paths)} to {where}")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    p = add_command(
        sub,
        "plot",
        help="draw every figure of a saved run again (and its spectrum files)",
        description=(
            "Re-plot a completed run from its summary.json and time series: every figure "
            "the run writes, with the spectra saved as data beside them (Parquet). "
            "The run must have kept its time series (output.timeseries other than none). "
            "Every file of the run is checked first: a damaged one is one line naming it. "
            "Without --out the figures are redrawn in the run's folder, replacing only the "
            "run's own figures and spectrum files; --out follows the rules of run --out "
            "(a folder of its own, a non-empty one only with --force and only if it is an "
            "awe-cosim output folder, never the run's folder's parent)."
        ),
        examples=[
            "awe-cosim plot runs/onshore_L900",
            "awe-cosim plot runs/onshore_L900 --out runs/onshore_L900/figures",
        ],
    )
    p.add_argument("run", metavar="DIR", help="a run's output folder")
    p.add_argument("--out", default=None, help="folder for the figures (default: DIR)")
    p.add_argument(
        "--force", action="store_true", help="replace an earlier awe-cosim result in --out"
    )
    p.set_defaults(func=cmd_plot)
