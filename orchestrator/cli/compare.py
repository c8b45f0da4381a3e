"""Sub-command ``compare``: the summaries of saved runs side by side, overlaid figures."""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any

from orchestrator.cli.core import add_command
from orchestrator.errors import UserError


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return "" if math.isnan(v) else f"{v:.6g}"
    return "" if v is None else str(v).replace("|", "/")


def markdown(frame: Any) -> str:
    """A comparison table (:func:`orchestrator.api.compare`) as a Markdown table."""
    cols = ["key", *frame.columns]
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for key, row in frame.iterrows():
        lines.append("| " + " | ".join([str(key), *(_fmt(v) for v in row)]) + " |")
    return "\n".join(lines) + "\n"


def cmd_compare(args: argparse.Namespace) -> int:
    from orchestrator.api import compare
    from orchestrator.cli.core import prepare_out_dir

    dirs = [Path(d) for d in args.runs]
    for d in dirs:
        if not d.is_dir():
            raise UserError(f"{d}: not a directory (expected a run's output folder)")
    keys = [k.strip() for k in args.keys.split(",") if k.strip()] if args.keys else None
    frame = compare(dirs, keys=keys)
    if args.changed:
        diff_cols = [c for c in frame.columns if " - " in c and not c.startswith("(")]
        numeric = frame[diff_cols].apply(lambda s: s.map(_changed))
        scenario_rows = frame.index.str.startswith("scenario.")
        frame = frame[numeric.any(axis=1).to_numpy() | scenario_rows]
    text = markdown(frame)
    if args.out is None:
        print(text, end="")
        return 0
    from orchestrator.runs.figures import compare_figures, read_compared
    from orchestrator.runs.outdir import check_not_an_input, check_out_path

    check_not_an_input(check_out_path(args.out), dirs)
    compared = read_compared(dirs)  # every file read before the output folder is touched
    print(text, end="")
    out = prepare_out_dir(args.out, force=args.force, kind="compare", inputs=dirs)
    from orchestrator.analysis.results import atomic_path, write_text

    with atomic_path(out / "compare.csv") as tmp:
        frame.to_csv(tmp)
    write_text(out / "compare.md", text)
    figs = compare_figures(dirs, list(frame.columns[1 : 1 + len(dirs)]), out, compared)
    names = ", ".join(p.name for p in figs) or "no figures (no spectra or series in common)"
    print(f"wrote compare.csv, compare.md and {names} to {out}")
    return 0


def _changed(v: Any) -> bool:
    return isinstance(v, float) and not math.isnan(v) and v != 0.0


def register(sub: argparse._SubParsersAction) -> None:
    p = add_command(
        sub,
        "compare",
        help="compare saved runs: summary differences, overlaid spectra and time series",
        description=(
            "Print the summaries of saved runs side by side: every numeric entry (nested "
            "ones as dotted keys), its unit, each run's value, and for every run after the "
            "first its difference from the first (absolute and relative); the scenario "
            "entries that differ are listed too. With --out, also write compare.csv, "
            "compare.md and overlaid figures (the saved spectra, the time series from the "
            "start of each steady window)."
        ),
        examples=[
            "awe-cosim compare runs/L900 runs/L1100",
            "awe-cosim compare runs/L900 runs/L1100 --changed --out runs/cmp",
            "awe-cosim compare runs/a runs/b --keys tether_force_mean_kN,f_traj_hz",
        ],
    )
    p.add_argument("runs", nargs="+", metavar="DIR", help="run output folders (first: reference)")
    p.add_argument("--out", default=None, help="folder for compare.csv, compare.md, figures")
    p.add_argument(
        "--keys",
        default=None,
        metavar="K1,K2",
        help="only these summary keys (comma separated, e.g. tether_force_mean_kN,f_traj_hz)",
    )
    p.add_argument(
        "--changed", action="store_true", help="only the entries that differ between the runs"
    )
    p.add_argument("--force", action="store_true", help="replace an earlier comparison in --out")
    p.set_defaults(func=cmd_compare)
