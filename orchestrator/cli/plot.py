"""Sub-command ``plot``: every figure of a saved run drawn again from its results."""

from __future__ import annotations

import argparse

from orchestrator.cli.core import add_command


def cmd_plot(args: argparse.Namespace) -> int:
    from orchestrator.runs.figures import replot

    paths = replot(args.run, args.out)
    print(f"wrote {', '.join(p.name for p in paths)} to {paths[0].parent}")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    p = add_command(
        sub,
        "plot",
        help="draw every figure of a saved run again (and its spectrum files)",
        description=(
            "Re-plot a completed run from its summary.json and time series: every figure "
            "the run writes, with the spectra saved as data beside them (Parquet). "
            "The run must have kept its time series (output.timeseries other than none)."
        ),
        examples=[
            "awe-cosim plot runs/onshore_L900",
            "awe-cosim plot runs/onshore_L900 --out runs/onshore_L900/figures",
        ],
    )
    p.add_argument("run", metavar="DIR", help="a run's output folder")
    p.add_argument("--out", default=None, help="folder for the figures (default: DIR)")
    p.set_defaults(func=cmd_plot)
