"""Kite-unit sub-commands: ``kite-table`` (onshore length table) and ``calibrate-kite``."""

from __future__ import annotations

import argparse
import csv
import time

from orchestrator.analysis.results import atomic_path, write_json, write_text
from orchestrator.cli.core import add_command, add_overrides
from orchestrator.cli.logs import result
from orchestrator.errors import UserError
from orchestrator.scenario.model import Scenario, load_scenario, scenario_from_data

DEFAULT_LENGTHS = "600,700,800,900,1000,1100,1200,1300"


def _base(args: argparse.Namespace) -> Scenario:
    if args.scenario:
        return load_scenario(args.scenario, args.overrides)
    from orchestrator.scenario.model import parse_override
    from orchestrator.scenario.schema import set_dotted

    data: dict = {"name": "onshore"}
    for text in args.overrides:
        set_dotted(data, *parse_override(text))
    return scenario_from_data(data, "--set")


def _lengths(text: str) -> list[float]:
    try:
        values = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise UserError(f"--lengths {text!r}: expected comma-separated numbers in m") from None
    if not values or any(v <= 0 for v in values):
        raise UserError(f"--lengths {text!r}: expected positive tether lengths in m")
    return values


def cmd_kite_table(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from orchestrator.cli.studies import interrupted_record, raise_if_interrupted
    from orchestrator.runs import interrupt
    from orchestrator.runs.outdir import hold_output_dir
    from orchestrator.studies.calibration import TABLE_COLUMNS, length_table, markdown_table

    with interrupt.interruptible():  # a stop at any moment: the table of what is done
        base = _base(args)
        lengths = _lengths(args.lengths)
        previous = None if args.force else interrupted_record(args.out, "kite-table", "table.json")
        done = {}
        if previous is not None and previous.get("base_scenario") == _plain(base.to_dict()):
            for row in previous.get("rows") or []:
                if isinstance(row, dict) and row.get("status", "ok") == "ok":
                    done[float(row["tether_length_m"])] = row
        out = hold_output_dir(
            args.out, kind="kite-table", force=args.force, resume=previous is not None
        )
        t0 = time.perf_counter()
        with tqdm(total=len(lengths), desc="lengths", disable=args.no_progress, leave=False) as bar:
            rows = length_table(base, lengths, progress=lambda _L: bar.update(1), done=done)
        ok = [r for r in rows if r.get("status", "ok") == "ok"]
        columns = list(TABLE_COLUMNS)
        if len(ok) < len(rows):
            columns += ["status", "error"]
            rows = [{c: r.get(c, "") for c in columns} for r in rows]
        with (
            atomic_path(out / "table.csv") as tmp,
            open(tmp, "w", newline="", encoding="utf-8") as fh,
        ):
            w = csv.DictWriter(fh, fieldnames=columns, extrasaction="ignore")
            w.writeheader()
            w.writerows(rows)
        if base.planner.name == "baseline" and ok:
            from orchestrator.analysis.plots import plot_onshore_table
            from orchestrator.studies.calibration import (
                FREQUENCY_TARGETS,
                ONSHORE_FORCE_TABLE,
                TOLERANCES,
            )

            plot_onshore_table(
                out / "table_vs_paper.png",
                ok,
                ONSHORE_FORCE_TABLE,
                FREQUENCY_TARGETS,
                TOLERANCES,
                title="Onshore tether force and frequency, baseline planner: model vs paper",
            )
        md = markdown_table(rows, columns)
        write_text(out / "table.md", md)
        signum = interrupt.requested()
        write_json(
            out / "table.json",
            {
                "rows": rows,
                "wall_time_s": time.perf_counter() - t0,
                "base_scenario": base.to_dict(),
                "interrupted": signum is not None,
                **({"signal": interrupt.signal_name(signum)} if signum is not None else {}),
            },
        )
        if not args.quiet:
            print(md, end="")
        result(f"results in {out}")
        raise_if_interrupted(out, rows)
    return 0


def _plain(data: dict) -> dict:
    """``data`` as it reads back from JSON (tuples as lists)."""
    import json

    return json.loads(json.dumps(data, default=str))


def cmd_calibrate(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from orchestrator.cli.studies import interrupted_record, raise_if_interrupted
    from orchestrator.runs import interrupt
    from orchestrator.runs.outdir import hold_output_dir
    from orchestrator.studies.calibration import (
        FREQUENCY_TARGETS,
        ONSHORE_FORCE_TABLE,
        PLANNER_LENGTHS,
        PRIOR,
        TOLERANCES,
        calibrate,
        tolerance,
    )

    if args.max_evaluations < 1:
        raise UserError(f"--max-evaluations {args.max_evaluations}: expected at least 1")
    if args.workers < 1:
        raise UserError(f"--workers {args.workers}: expected at least 1")
    with interrupt.interruptible():  # a stop at any moment: the best values so far
        base = _base(args)
        start = PRIOR if args.start == "prior" else None
        previous = (
            None if args.force else interrupted_record(args.out, "calibration", "calibration.json")
        )
        done = 0
        if (
            previous is not None
            and previous.get("base_scenario") == _plain(base.to_dict())
            and isinstance(previous.get("values"), dict)
        ):  # resumed: from the best values found, with the evaluations left
            start, done = previous["values"], int(previous.get("evaluations", 0))
        out = hold_output_dir(
            args.out, kind="calibration", force=args.force, resume=previous is not None
        )
        t0 = time.perf_counter()
        budget = max(1, args.max_evaluations - done)
        with tqdm(total=budget, desc="calibration", disable=args.no_progress, leave=False) as bar:

            def progress(n: int, cost: float) -> None:
                bar.update(n - bar.n)
                bar.set_postfix(cost=f"{cost:.3g}")

            result = calibrate(
                base,
                start=start,
                max_evaluations=budget,
                workers=args.workers,
                progress=progress,
            )
        result["evaluations"] += done
        result["base_scenario"] = base.to_dict()
        if "values" not in result:
            if result.get("interrupted"):
                write_json(out / "calibration.json", result)
                raise_if_interrupted(out)
            raise UserError(f"calibration failed: every evaluation failed ({result.get('error')})")
        result["wall_time_s"] = time.perf_counter() - t0
        result["targets"] = {
            "onshore_force_table_kN": {f"{L:.0f}": v for L, v in ONSHORE_FORCE_TABLE.items()},
            "f_traj_hz": {f"{L:.0f}": f for L, f in FREQUENCY_TARGETS},
            "planner_lengths_m": list(PLANNER_LENGTHS),
            "tolerances": TOLERANCES,
        }
        write_json(out / "calibration.json", result)
        for key, value in result["values"].items():
            print(f"{key:32s} = {value:.5g}")
        worst = sorted(result["deviations"].items(), key=lambda kv: -abs(kv[1]) / tolerance(kv[0]))
        print("largest deviations (relative, tolerance):")
        for key, value in worst[:6]:
            print(f"  {key:28s} {value:+.2%}  (+-{tolerance(key):.0%})")
        if result["misses"]:
            print(f"outside tolerance: {', '.join(result['misses'])}")
        else:
            print("every target within its tolerance")
        print(
            f"{result['evaluations']} evaluations, {result['wall_time_s']:.0f} s; results in {out}"
        )
        raise_if_interrupted(out)
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    for name, func, helptext, description, examples in (
        (
            "kite-table",
            cmd_kite_table,
            "onshore table f_traj, F_mean, Peaks_mean, Delta_F over tether lengths",
            "Run the kite onshore at each tether length and write table.csv, table.md and "
            "table.json (columns named as in summary.json, docs/results.md) and, for the "
            "baseline planner, table_vs_paper.png.",
            (
                "awe-cosim kite-table --out runs/table",
                "awe-cosim kite-table --out runs/ft --lengths 600,900,1200 "
                "--set planner.name=frequency_targeting",
                "awe-cosim kite-table --scenario scenarios/onshore_L900.yaml --out runs/t",
            ),
        ),
        (
            "calibrate-kite",
            cmd_calibrate,
            "calibrate the kite's unpublished parameters to the paper's onshore table",
            "Search the kite's unpublished parameters (least squares) so that the onshore "
            "table matches the paper's force table and frequencies; write the result, the "
            "deviations and the table to --out.",
            (
                "awe-cosim calibrate-kite --out runs/calibration",
                "awe-cosim calibrate-kite --out runs/cal --start prior --max-evaluations 30",
            ),
        ),
    ):
        p = add_command(sub, name, help=helptext, description=description, examples=examples)
        p.add_argument("--scenario", help="base onshore scenario (default: built-in defaults)")
        add_overrides(p, "override a scenario field (repeatable)")
        p.add_argument("--out", required=True, help="output directory")
        p.add_argument("--force", action="store_true", help="overwrite a non-empty --out")
        p.add_argument("--no-progress", action="store_true", help="no progress bar")
        if name == "kite-table":
            p.add_argument(
                "--lengths",
                default=DEFAULT_LENGTHS,
                help=f"tether lengths in m (default {DEFAULT_LENGTHS})",
            )
        else:
            p.add_argument(
                "--max-evaluations",
                type=int,
                default=60,
                help="evaluations of the search (10 onshore runs each; default 60)",
            )
            p.add_argument("--workers", type=int, default=2, help="worker processes (default 2)")
            p.add_argument(
                "--start",
                choices=("current", "prior"),
                default="current",
                help="start of the search: the scenario's values (the calibrated defaults "
                "unless overridden) or the physically reasoned prior (default current)",
            )
        p.set_defaults(func=func)
