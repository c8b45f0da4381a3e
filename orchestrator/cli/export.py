"""``awe-cosim export``: a coupled scenario as an SSP 1.0 package for other tools."""

from __future__ import annotations

import argparse
import logging
from pathlib import Path

from orchestrator.cli.core import add_command, add_overrides
from orchestrator.errors import UserError
from orchestrator.scenario.model import load_scenario

log = logging.getLogger(__name__)


def cmd_export(args: argparse.Namespace) -> int:
    from orchestrator.runs.export import export_scenario

    scenario = load_scenario(args.scenario, args.overrides)
    out = Path(args.out)
    if out.suffix != ".ssp":
        raise UserError(f"--out {out}: expected a file name ending in .ssp")
    if out.exists() and not args.force:
        raise UserError(f"{out}: exists (use --force to overwrite)")
    path = export_scenario(
        scenario,
        out,
        source=str(args.scenario),
        base_dir=Path(args.scenario).parent,
        flavour=args.flavour,
    )
    print(f"wrote {path}")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    p = add_command(
        sub,
        "export",
        help="export a coupled scenario as an SSP 1.0 package (SystemStructure.ssd + FMUs)",
        description="Write a coupled scenario as an SSP 1.0 package: the two FMUs, their "
        "connections and the scenario's parameter values, to run in libcosim, fmpy or "
        "`awe-cosim run PACKAGE.ssp`.",
        examples=(
            "awe-cosim export scenarios/wave_a_L900.yaml --out wave_a.ssp",
            "awe-cosim export scenarios/wave_a_L900.yaml --out l1100.ssp "
            "--set kite.tether_length_m=1100",
        ),
    )
    p.add_argument("scenario", help="coupled scenario YAML file")
    p.add_argument("--out", required=True, help="the .ssp file to write")
    p.add_argument("--force", action="store_true", help="overwrite an existing file")
    p.add_argument(
        "--flavour",
        choices=("python", "native"),
        default="python",
        help="the FMUs to package: python (pythonfmu, every parameter settable) or native "
        "(C, no Python needed; the platform built for this scenario)",
    )
    add_overrides(p)
    p.set_defaults(func=cmd_export)
