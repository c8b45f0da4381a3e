"""Core sub-commands: ``run``, ``validate`` and ``params``."""

from __future__ import annotations

import argparse
import json
import logging
import shutil
from pathlib import Path
from typing import Any

from orchestrator.errors import RunError, UserError
from orchestrator.scenario import Scenario, load_scenario

log = logging.getLogger(__name__)


def prepare_out_dir(out: str | Path, *, force: bool) -> Path:
    """Create ``out``; refuse to touch a non-empty directory unless ``force``."""
    path = Path(out)
    if path.exists() and not path.is_dir():
        raise UserError(f"{path}: exists and is not a directory")
    if path.is_dir() and any(path.iterdir()):
        if not force:
            raise UserError(f"{path}: output directory is not empty (use --force to overwrite)")
        shutil.rmtree(path)
    path.mkdir(parents=True, exist_ok=True)
    return path


def write_json(path: Path, data: dict[str, Any]) -> None:
    """Write ``data`` as indented JSON (numpy scalars converted)."""

    def default(o: Any) -> Any:
        if hasattr(o, "item"):
            return o.item()
        if hasattr(o, "tolist"):
            return o.tolist()
        raise TypeError(f"not JSON serialisable: {type(o).__name__}")

    path.write_text(json.dumps(data, indent=2, default=default) + "\n", encoding="utf-8")


def _add_scenario_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", help="scenario YAML file")
    p.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a scenario field, e.g. --set kite.tether_length_m=1100 "
        "(repeatable; the value is parsed as YAML)",
    )


def cmd_run(args: argparse.Namespace) -> int:
    from orchestrator.runners import run_scenario

    scenario = load_scenario(args.scenario, args.overrides)
    out = prepare_out_dir(args.out, force=args.force)
    try:
        summary = run_scenario(scenario, out, progress=not args.no_progress)
    except RunError as exc:
        partial = exc.partial if isinstance(exc.partial, dict) else {}
        write_json(
            out / "summary.json",
            {"status": "failed", "error": str(exc), **partial, "scenario": scenario.to_dict()},
        )
        raise UserError(f"{args.scenario}: {exc} (partial results kept in {out})") from None
    write_json(out / "summary.json", summary)
    _print_summary(summary, out)
    return 0


def _print_summary(summary: dict[str, Any], out: Path) -> None:
    keys = [k for k, v in summary.items() if isinstance(v, int | float) and not isinstance(v, bool)]
    width = max((len(k) for k in keys), default=0)
    for k in keys:
        v = summary[k]
        print(f"  {k:<{width}}  {v:.6g}" if isinstance(v, float) else f"  {k:<{width}}  {v}")
    print(f"results in {out}")


def cmd_validate(args: argparse.Namespace) -> int:
    scenario: Scenario = load_scenario(args.scenario, args.overrides)
    print(f"{args.scenario}: ok ({scenario.kind} scenario {scenario.name!r})")
    return 0


def cmd_params(args: argparse.Namespace) -> int:
    from orchestrator.schema import describe

    rows = describe(Scenario)
    print("| key | unit | default | meaning |")
    print("|---|---|---|---|")
    for r in rows:
        default = json.dumps(r["default"])
        print(f"| `{r['path']}` | {r['unit']} | `{default}` | {r['doc']} |")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("run", help="run a scenario and write results to --out")
    _add_scenario_args(p)
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--force", action="store_true", help="overwrite a non-empty output directory")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_run)

    p = sub.add_parser("validate", help="check a scenario without running it")
    _add_scenario_args(p)
    p.set_defaults(func=cmd_validate)

    p = sub.add_parser("params", help="print every scenario parameter (unit, default, meaning)")
    p.set_defaults(func=cmd_params)
