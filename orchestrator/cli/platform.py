"""Platform sub-commands: ``platform build-db``, ``platform fit-report`` and ``frf``.

Thin fronts over :mod:`platform_unit`: they translate database and input problems into
:class:`~orchestrator.errors.UserError` (exit code 2, one line) and write the results.
"""

from __future__ import annotations

import argparse
import logging
from pathlib import Path
from typing import Any

import numpy as np

from orchestrator.errors import UserError

log = logging.getLogger(__name__)


def _load_db(path: str | None) -> Any:
    from platform_unit.database import DatabaseError, load_database

    try:
        return load_database(path)
    except DatabaseError as exc:
        raise UserError(str(exc)) from None


def _model(db_path: str | None, *, order: int = 4, method: str = "fit") -> Any:
    from platform_unit.cummins import CumminsModel
    from platform_unit.parameters import PlatformParameters, WaveParameters

    db = _load_db(db_path)
    params = PlatformParameters(database=db_path, radiation_order=order, radiation_method=method)
    return CumminsModel(params, WaveParameters(enabled=False), db=db)


def cmd_build_db(args: argparse.Namespace) -> int:
    out = Path(args.out)
    if out.exists() and not args.force:
        raise UserError(f"{out}: exists (use --force to overwrite)")
    if out.exists() and out.is_dir():
        raise UserError(f"{out}: is a directory")
    try:
        from platform_unit.build_db import COARSE, BuildSettings, build_database
    except ImportError as exc:  # pragma: no cover - only without numpy/scipy
        raise UserError(str(exc)) from None
    overrides: dict[str, Any] = dict(COARSE) if args.coarse else {}
    if args.panel_size is not None:
        overrides["panel_size_m"] = args.panel_size
    if args.n_omega is not None:
        overrides["n_omega"] = args.n_omega
    try:
        settings = BuildSettings(**overrides)
        db, report = build_database(settings, progress=not args.no_progress)
    except ImportError as exc:
        raise UserError(str(exc)) from None
    db.save(out)
    print(f"wrote {out}")
    for key in (
        "mass_kg",
        "ballast_kg",
        "shell_kg",
        "disp_volume_m3",
        "freeboard_m",
        "lid_z_m",
        "lid_irregular_frequency_rad_s",
        "line_length_m",
        "vertical_line_load_n",
        "mooring_mass_surge_kg",
        "mooring_damping_surge_n_s_m",
        "hull_panels",
        "lid_panels",
    ):
        print(f"  {key:<28} {report[key]:.6g}")
    return 0


def fit_report_markdown(report: dict[str, Any]) -> str:
    """The radiation fit-quality report as a Markdown table (used in docs/platform.md)."""
    lines = [
        f"Radiation realisation: method `{report['method']}`, order {report['order']} per "
        f"entry, {report['states']} states in total.",
        "",
        "| entry | DOFs | R^2 A(omega) | R^2 B(omega) | stable | poles [rad/s] |",
        "|---|---|---|---|---|---|",
    ]
    for r in report["entries"]:
        poles = ", ".join(f"{p.real:.3g}{p.imag:+.3g}j" for p in r["poles"] if p.imag >= 0)
        lines.append(
            f"| {r['entry']} | {r['dofs']} | {r['r2_added_mass']:.4f} | "
            f"{r['r2_damping']:.4f} | {'yes' if r['stable'] else 'NO'} | {poles} |"
        )
    p = report["passivity"]
    lines += [
        "",
        f"Passivity (min eigenvalue of Re K(i omega) over 1e-3..1e3 rad/s, relative "
        f"to max B): {p['min_eigenvalue_rel']:.3g} at {p['at_omega_rad_s']:.3g} rad/s "
        f"-> {'passive' if p['passive'] else 'NOT passive'}",
    ]
    return "\n".join(lines)


def cmd_fit_report(args: argparse.Namespace) -> int:
    model = _model(args.db, order=args.order, method=args.method)
    rep = model.radiation.report()
    print(fit_report_markdown(rep))
    if args.method == "fit":
        era = _model(args.db, order=args.order, method="era").radiation.report()
        print()
        print("Cross-check, time-domain Hankel-SVD (ERA) realisation of the same order:")
        print()
        print(fit_report_markdown(era))
    return 0


def _bode_plot(
    path: Path, f: np.ndarray, bem: np.ndarray, ss: np.ndarray, title: str, unit: str
) -> None:
    from orchestrator.analysis.plots import new_figure, save_figure

    fig = new_figure(figsize=(7, 6))
    ax1, ax2 = fig.subplots(2, 1, sharex=True)
    ax1.loglog(f, np.abs(bem), label="BEM (frequency-dependent A, B)")
    ax1.loglog(f, np.abs(ss), "--", label="state space (A_inf + fitted radiation)")
    ax1.set_ylabel(f"|H| [{unit}]")
    ax1.grid(True, which="both", alpha=0.3)
    ax1.legend()
    ax1.set_title(title)
    ax2.semilogx(f, np.degrees(np.unwrap(np.angle(bem))), label="BEM")
    ax2.semilogx(f, np.degrees(np.unwrap(np.angle(ss))), "--", label="state space")
    ax2.set_ylabel("phase [deg]")
    ax2.set_xlabel("frequency [Hz]")
    ax2.grid(True, which="both", alpha=0.3)
    save_figure(fig, path, dpi=110)


def cmd_frf(args: argparse.Namespace) -> int:
    from orchestrator.analysis.results import write_json
    from orchestrator.cli.core import prepare_out_dir
    from platform_unit.frf import frequency_report

    model = _model(args.db)
    out = prepare_out_dir(args.out, force=args.force, kind="frf")
    rep = frequency_report(model)
    bode = rep.pop("bode")
    rep["database"] = str(model.db.source)
    write_json(out / "frf.json", rep)
    f = bode["frequency_hz"]
    titles = (
        ("x_P/F_x", "bode_surge.png"),
        ("y_P/F_y", "bode_sway.png"),
        ("z_P/F_z", "bode_heave.png"),
    )
    for c, (title, name) in enumerate(titles):
        _bode_plot(
            out / name,
            f,
            bode["bem"][:, c],
            bode["state_space"][:, c],
            f"{title}, tether force at the exit point",
            "m/N",
        )
    cols, names = [f], ["frequency_hz"]
    for kind, unit, fn in (("mag", "m_per_N", np.abs), ("phase", "rad", np.angle)):
        for src in ("bem", "state_space"):
            for c, pair in enumerate(("xP_Fx", "yP_Fy", "zP_Fz")):
                cols.append(fn(bode[src][:, c]))
                names.append(f"{kind}_{src}_{pair}_{unit}")
    np.savetxt(
        out / "bode.csv", np.column_stack(cols), delimiter=",", header=",".join(names), comments=""
    )
    for name in ("surge", "sway", "heave", "roll", "pitch"):
        print(f"  {name + '_hz':<10} {rep[name + '_hz']:.5g}")
    for k, v in rep["max_relative_difference"].items():
        print(f"  max |H_ss|/|H_bem| - 1, {k}: {v:.3g}")
    print(f"results in {out}")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    from orchestrator.cli.core import add_command

    p = add_command(
        sub,
        "platform",
        help="platform unit tools (hydrodynamic database, fits)",
        description="Tools of the platform unit: rebuild the hydrodynamic database "
        "(build-db), report the quality of the radiation fit (fit-report).",
        examples=(
            "awe-cosim platform fit-report",
            "awe-cosim platform build-db --out spar.nc --coarse",
        ),
    )
    psub = p.add_subparsers(dest="platform_command", metavar="PLATFORM_COMMAND")
    psub.required = True

    b = add_command(
        psub,
        "build-db",
        help="compute the hydrodynamic database (needs the 'design' extra: capytaine, moorpy)",
        description="Compute the spar's hydrodynamic database with Capytaine (BEM) and "
        "MoorPy (mooring) and write it as a NetCDF-3 file (the 'design' extra).",
        examples=(
            "awe-cosim platform build-db --out spar.nc",
            "awe-cosim platform build-db --out coarse.nc --coarse   # minutes, for tests",
        ),
    )
    b.add_argument("--out", required=True, help="output NetCDF-3 file")
    b.add_argument("--force", action="store_true", help="overwrite an existing file")
    b.add_argument(
        "--coarse", action="store_true", help="quick coarse mesh and few frequencies (for tests)"
    )
    b.add_argument("--panel-size", type=float, default=None, help="panel size [m]")
    b.add_argument("--n-omega", type=int, default=None, help="number of BEM frequencies")
    b.add_argument("--no-progress", action="store_true", help="no progress bar")
    b.set_defaults(func=cmd_build_db)

    r = add_command(
        psub,
        "fit-report",
        help="radiation fit quality (R^2, poles, passivity)",
        description="Fit the radiation memory of the database as state-space models and "
        "print their quality per entry: R^2 on added mass and damping, stability, "
        "passivity.",
        examples=(
            "awe-cosim platform fit-report",
            "awe-cosim platform fit-report --db spar.nc --order 6 --method era",
        ),
    )
    r.add_argument("--db", default=None, help="database file (default: the committed one)")
    r.add_argument("--order", type=int, default=4, help="states per entry")
    r.add_argument("--method", choices=("fit", "era"), default="fit")
    r.set_defaults(func=cmd_fit_report)

    f = add_command(
        sub,
        "frf",
        help="platform frequency response: frf.json and Bode plots",
        description="The linear frequency response of the moored platform (exit-point "
        "motion per tether force) from the BEM data and from the state-space model: "
        "frf.json (resonances, differences), bode.csv and Bode plots in --out.",
        examples=("awe-cosim frf --out runs/frf", "awe-cosim frf --db spar.nc --out runs/frf2"),
    )
    f.add_argument("--db", default=None, help="database file (default: the committed one)")
    f.add_argument("--out", required=True, help="output directory")
    f.add_argument("--force", action="store_true", help="overwrite a non-empty directory")
    f.set_defaults(func=cmd_frf)
