"""FMU sub-command: ``build-fmus`` (build or refresh ``AWEKite.fmu`` and ``SparPlatform.fmu``)."""

from __future__ import annotations

import argparse
import logging

from orchestrator.errors import UserError

log = logging.getLogger(__name__)


def cmd_build_native(args: argparse.Namespace) -> int:
    """``build-fmus --native``: build the native FMUs (no Python at run time)."""
    from orchestrator.interop.fmu_build import FmuBuildError
    from orchestrator.interop.native_build import build_native_fmus, read_fixed_parameters

    scenario = None
    if args.scenario:
        from orchestrator.scenario.model import load_scenario

        scenario = load_scenario(args.scenario)
    try:
        paths = build_native_fmus(args.out, names=args.names or None, scenario=scenario)
    except FmuBuildError as exc:
        raise UserError(str(exc)) from None
    for name, path in paths.items():
        fixed = read_fixed_parameters(path)
        note = f", {len(fixed)} build-fixed parameters" if fixed else ""
        print(f"{name}: {path} (native{note})")
    return 0


def cmd_build_fmus(args: argparse.Namespace) -> int:
    """Build the FMUs that are missing or stale (all of them with ``--force``)."""
    if args.out is not None and args.out.strip() == "":  # an unset shell variable
        raise UserError("--out: empty path (expected the folder of the FMUs)")
    if args.native:
        return cmd_build_native(args)
    if args.scenario:
        raise UserError(
            "--scenario: only with --native (the pythonfmu FMUs take every parameter at run time)"
        )
    from orchestrator.interop.fmu_build import (
        FMU_SPECS,
        FmuBuildError,
        default_out_dir,
        ensure_fmus,
        fmu_status,
        read_build_info,
    )

    out = args.out or default_out_dir()
    before = {name: fmu_status(spec, f"{out}/{name}.fmu") for name, spec in FMU_SPECS.items()}
    try:
        paths = ensure_fmus(out, names=args.names or None, force=args.force, prepare=False)
    except FmuBuildError as exc:
        raise UserError(str(exc)) from None
    for name, path in paths.items():
        info = read_build_info(path) or {}
        action = "rebuilt" if args.force or before.get(name) != "fresh" else "up to date"
        print(f"{name}: {path} ({action}, source hash {str(info.get('source_hash', '?'))[:12]})")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``build-fmus`` sub-command."""
    from orchestrator.cli.core import add_command

    p = add_command(
        sub,
        "build-fmus",
        help="build fmus/AWEKite.fmu and fmus/SparPlatform.fmu when their sources changed",
        description="Build the kite and platform FMUs (FMI 2.0 co-simulation, pythonfmu); "
        "an FMU whose sources have not changed is kept (content hash).",
        examples=(
            "awe-cosim build-fmus",
            "awe-cosim build-fmus --out build/fmus --force AWEKite",
        ),
    )
    p.add_argument("--out", help="output folder (default: fmus/ or $AWE_COSIM_FMU_DIR)")
    p.add_argument("--force", action="store_true", help="rebuild even if up to date")
    p.add_argument(
        "--native",
        action="store_true",
        help="build the native FMUs (no Python at run time; the kite compiled from its "
        "numba kernels for this machine, needs a C compiler) into fmus/native/build/ "
        "(or --out); always rebuilt",
    )
    p.add_argument(
        "--scenario",
        help="with --native: scenario whose platform parameters the native SparPlatform "
        "is built for (its build-fixed parameters; default: the defaults)",
    )
    p.add_argument(
        "names",
        nargs="*",
        metavar="NAME",
        help="FMUs to build (AWEKite, SparPlatform; default: every available one)",
    )
    p.set_defaults(func=cmd_build_fmus)
