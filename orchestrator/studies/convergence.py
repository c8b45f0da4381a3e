"""Coupling study: coupling error, observed order, stability limit and energy residual.

For each communication step H and each coupling scheme (:func:`variants`: Jacobi and
Gauss-Seidel with a zero-order hold, linear or quadratic input approximation, and the
iterative scheme) the scenario is run and compared with the ``monolithic`` reference
(both units exchanged at every internal step). All runs use the same internal steps of
the units, so the difference is the coupling error alone. The observed order is the
least-squares slope of log(error) over log(H) in the asymptotic range
(:func:`observed_order`). The stability limit of a non-iterative scheme is the largest H,
a multiple of the internal step, with a bounded solution (:func:`stability_limit`). Every
run also carries the power-bond energy residual (:mod:`orchestrator.master.powerbond`).

Error norms (:func:`coupling_errors`), over the recorded samples with t >= ``skip_s``:
``rms`` = root mean square, ``max`` = maximum magnitude, of the tether-force magnitude
difference [N], the sway difference [m] and the Euclidean distance of the exit-point
positions [m].
"""

from __future__ import annotations

import dataclasses
import logging
import math
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from orchestrator.errors import RunError, UserError
from orchestrator.master.schemes import SCHEMES, get_scheme, reference_scheme, study_variants
from orchestrator.runs import interrupt
from orchestrator.scenario.model import Scenario

log = logging.getLogger(__name__)


def variants() -> dict[str, tuple[str, int]]:
    """The scheme keys of the study -> (master scheme, input approximation order), from
    the schemes' registry (:func:`orchestrator.master.schemes.study_variants`)."""
    return study_variants()


DEFAULT_STEPS = (0.16, 0.08, 0.04, 0.02, 0.01)
#: Quantities compared with the reference: name -> recorded columns (norm of the vector).
QUANTITIES: dict[str, tuple[str, ...]] = {
    "tether_force_N": ("tether_force_N",),
    "sway_m": ("sway_m",),
    "exit_point_m": ("exit_point_x_m", "exit_point_y_m", "exit_point_z_m"),
}
#: Local slopes within this of the fit's slope belong to the asymptotic range.
ORDER_TOLERANCE = 0.3
#: Errors below this fraction of the quantity's reference RMS are round-off, not fitted.
ERROR_FLOOR = 1e-10


@dataclass(frozen=True)
class StudySettings:
    """What the study runs.

    Parameters
    ----------
    steps : sequence of float
        Communication steps H [s], each an integer multiple of the internal steps.
    schemes : sequence of str
        Keys of :func:`variants`.
    duration_s : float
        Simulated time of every run [s].
    skip_s : float
        Start of the error window [s] (the first samples are left out).
    backend : {"inprocess", "fmu"}
        The units in process or through their FMUs (the same physics).
    stability : bool
        Also search the stability limit of the non-iterative schemes.
    stability_max_s : float
        Largest H tried by the stability search [s].
    workers : int
        Worker processes for independent runs (1: in this process).
    """

    steps: tuple[float, ...] = DEFAULT_STEPS
    schemes: tuple[str, ...] = dataclasses.field(default_factory=lambda: tuple(variants()))
    duration_s: float = 300.0
    skip_s: float = 20.0
    backend: str = "inprocess"
    stability: bool = False
    stability_max_s: float = 40.96
    workers: int = 1


def internal_step(scenario: Scenario) -> float:
    """The step every communication step must be a multiple of [s] (the coarser unit's)."""
    steps = [scenario.kite.internal_step_s]
    if scenario.units.platform.fmu == "builtin":
        steps.append(scenario.platform.internal_step_s)
    dt_ns = [round(s * 1e9) for s in steps]
    return math.lcm(*dt_ns) / 1e9


def _multiple(h: float, dt: float) -> int | None:
    n = h / dt
    return round(n) if abs(n - round(n)) <= 1e-9 * max(1.0, n) and round(n) >= 1 else None


def parse_steps(text: str, dt: float) -> tuple[float, ...]:
    """Parse ``--steps`` (comma-separated seconds), each a positive multiple of ``dt``.

    Raises
    ------
    UserError
        One line naming the bad value.
    """
    out = []
    for item in text.split(","):
        item = item.strip()
        try:
            h = float(item)
        except ValueError:
            raise UserError(f"--steps: {item!r} is not a number") from None
        if not math.isfinite(h) or h <= 0:
            raise UserError(f"--steps: {item!r} must be positive")
        if _multiple(h, dt) is None:
            raise UserError(
                f"--steps: {h:g} s is not an integer multiple of the internal step {dt:g} s"
            )
        out.append(h)
    if not out:
        raise UserError("--steps: give at least one step")
    if len(set(out)) != len(out):
        raise UserError("--steps: a step is repeated")
    return tuple(sorted(out, reverse=True))


def parse_schemes(text: str) -> tuple[str, ...]:
    """Parse ``--schemes`` (comma-separated keys of :func:`variants`)."""
    names = tuple(s.strip() for s in text.split(",") if s.strip())
    known = variants()
    bad = [n for n in names if n not in known]
    if bad or not names:
        raise UserError(f"--schemes: unknown {bad or text!r} (known: {', '.join(known)})")
    return names


def study_scenario(
    scenario: Scenario,
    *,
    scheme: str,
    order: int,
    step_s: float,
    duration_s: float,
    interval_s: float,
    backend: str,
) -> Scenario:
    """The scenario of one run of the study (no plots, the given coupling and length)."""
    coupling = dataclasses.replace(
        scenario.coupling,
        scheme=scheme,
        step_s=step_s,
        extrapolation_order=order,
        backend=backend,
    )
    return dataclasses.replace(
        scenario,
        simulation=dataclasses.replace(scenario.simulation, duration_s=duration_s),
        output=dataclasses.replace(scenario.output, interval_s=interval_s, plots=False),
        coupling=coupling,
    )


def run_case(scenario: Scenario) -> dict[str, Any]:
    """Run one coupled scenario; never raises on a unit failure (``ok`` False).

    Returns
    -------
    dict
        ``ok``, ``status`` (``ok``, ``failed``, ``interrupted`` by SIGINT or SIGTERM, or
        ``not run``: a stop was requested before it; then only ``ok`` and ``error``),
        ``error`` (message or None), ``failed_at_s``, ``columns``, ``data`` (recorded
        samples, shape (n, len(columns))), ``power_bond``, ``wall_time_s``,
        ``iterations``, ``steps_without_convergence``.
    """
    from orchestrator.errors import RunInterrupted
    from orchestrator.runs.coupled import simulate_coupled

    if interrupt.requested() is not None:  # the study was stopped before this run
        return {"ok": False, "status": "not run", "error": "not run: the study was interrupted"}
    t0 = time.perf_counter()
    status = "ok"
    try:
        res = simulate_coupled(scenario)
        ok, error, failed_at = True, None, None
    except RunError as exc:
        res = exc.partial
        ok, error, failed_at = False, str(exc), exc.time_s
        status = "interrupted" if isinstance(exc, RunInterrupted) else "failed"
    return {
        "ok": ok,
        "status": status,
        "error": error,
        "failed_at_s": failed_at,
        "columns": res["columns"],
        "data": res["data"],
        "power_bond": res.get("power_bond", {}),
        "wall_time_s": time.perf_counter() - t0,
        "iterations": res["stats"].iterations,
        "steps_without_convergence": res["stats"].max_iterations_hit,
    }


def _quantity(run: dict[str, Any], name: str) -> np.ndarray:
    cols = run["columns"]
    return np.column_stack([run["data"][:, cols.index(c)] for c in QUANTITIES[name]])


def coupling_errors(
    run: dict[str, Any], reference: dict[str, Any], skip_s: float
) -> dict[str, dict[str, float]]:
    """RMS and max of the difference to the reference on the common samples, t >= skip_s.

    A run that stopped early or with non-finite values gets ``inf`` errors.
    """
    t, t_ref = run["data"][:, 0], reference["data"][:, 0]
    n = min(len(t), len(t_ref))
    if not run["ok"] or n == 0 or not np.allclose(t[:n], t_ref[:n], rtol=0, atol=1e-9):
        return {q: {"rms": math.inf, "max": math.inf} for q in QUANTITIES}
    sel = t[:n] >= skip_s
    out = {}
    for q in QUANTITIES:
        d = np.linalg.norm(_quantity(run, q)[:n][sel] - _quantity(reference, q)[:n][sel], axis=1)
        if not np.all(np.isfinite(d)):
            out[q] = {"rms": math.inf, "max": math.inf}
        else:
            out[q] = {"rms": float(np.sqrt(np.mean(d**2))), "max": float(d.max())}
    return out


def observed_order(
    steps: Sequence[float],
    errors: Sequence[float],
    *,
    floor: float = 0.0,
    min_step_s: float = 0.0,
) -> dict[str, Any]:
    """Least-squares slope of log(error) over log(H) in the asymptotic range.

    The range starts with the (up to) three smallest steps H >= ``min_step_s`` with a
    finite error above ``floor`` and grows towards larger H while the local slope between
    the next step and the range's largest keeps within :data:`ORDER_TOLERANCE` of the
    slope fitted so far. ``min_step_s`` leaves out steps so close to the reference's own
    exchange step that the error there is the difference of two schemes at nearly the
    same step rather than a sample of the convergence (the study uses twice the
    reference's step).

    Returns
    -------
    dict
        ``order`` (None with fewer than two usable steps) and ``range_s`` (the steps fitted).
    """
    pts = sorted(
        (h, e)
        for h, e in zip(steps, errors, strict=True)
        if math.isfinite(e) and e > floor and h >= min_step_s * (1 - 1e-9)
    )
    if len(pts) < 2:
        return {"order": None, "range_s": [h for h, _ in pts]}
    logs = [(math.log(h), math.log(e)) for h, e in pts]

    def fit(m: int) -> float:
        x, y = zip(*logs[:m], strict=True)
        return float(np.polyfit(x, y, 1)[0])

    m = min(3, len(logs))
    p = fit(m)
    while m < len(logs):
        (x0, y0), (x1, y1) = logs[m - 1], logs[m]
        if abs((y1 - y0) / (x1 - x0) - p) > ORDER_TOLERANCE:
            break
        m += 1
        p = fit(m)
    return {"order": p, "range_s": [h for h, _ in pts[:m]]}


def bounded(run: dict[str, Any], force_bound_n: float) -> bool:
    """A run is bounded if it finished, all records are finite and the tether force
    stayed below ``force_bound_n``."""
    if not run["ok"] or not len(run["data"]) or not np.all(np.isfinite(run["data"])):
        return False
    f = run["data"][:, run["columns"].index("tether_force_N")]
    return bool(np.max(np.abs(f)) < force_bound_n)


def stability_limit(
    scenario: Scenario,
    key: str,
    *,
    start_s: float,
    dt: float,
    duration_s: float,
    backend: str,
    max_s: float,
    rel_tol: float = 0.02,
) -> dict[str, Any]:
    """Largest bounded H of scheme ``key``: doubling from ``start_s``, then bisection.

    H is always an integer multiple of ``dt``; the bound on the tether force is the
    tether's breaking load. The bisection stops when the bracket is narrower than
    ``rel_tol`` times the limit (or one ``dt``): near the limit, boundedness over a
    finite run is decided by a few steps, and a finer answer would be noise. The search
    assumes a single limit: an H above the limit that happens to be bounded again is
    not looked for.

    Returns
    -------
    dict
        ``limit_s`` (largest bounded H found), ``first_unbounded_s`` (None if every
        tried H up to ``max_s`` was bounded), ``tried`` (H -> bounded), ``criterion``.
    """
    scheme, order = variants()[key]
    bound = scenario.kite.tether_breaking_load_n
    tried: dict[int, bool] = {}

    def ok(n: int) -> bool:
        if n not in tried:
            h = n * dt
            s = study_scenario(
                scenario,
                scheme=scheme,
                order=order,
                step_s=h,
                duration_s=math.ceil(duration_s / h) * h,
                interval_s=h,
                backend=backend,
            )
            tried[n] = bounded(run_case(s), bound)
            log.info("stability %s H = %g s: %s", key, h, "bounded" if tried[n] else "unbounded")
        return tried[n]

    n_max = max(1, math.floor(max_s / dt + 1e-9))
    lo, hi = 0, None
    n = max(1, round(start_s / dt))
    while n <= n_max:
        if ok(n):
            lo, n = n, 2 * n
        else:
            hi = n
            break
    if hi is None and lo < n_max and ok(n_max):
        lo = n_max
    elif hi is None and lo < n_max:
        hi = n_max
    if hi is not None:
        while hi - lo > max(1, math.floor(rel_tol * lo)):
            mid = (lo + hi) // 2
            if ok(mid):
                lo = mid
            else:
                hi = mid
    return {
        "limit_s": lo * dt if lo else None,
        "first_unbounded_s": hi * dt if hi is not None else None,
        "searched_up_to_s": n_max * dt,
        "relative_resolution": rel_tol,
        "tried": {f"{k * dt:.6g}": v for k, v in sorted(tried.items())},
        "criterion": (
            f"run of {duration_s:g} s finishes, all outputs finite, tether force below "
            f"the breaking load {bound / 1e3:g} kN"
        ),
    }


def _map(func: Callable, items: list, workers: int) -> list:
    """``func`` over ``items`` in ``workers`` processes; a stop (SIGINT, SIGTERM) reaches
    the workers (:func:`orchestrator.runs.interrupt.forwarding`)."""
    if workers <= 1 or len(items) <= 1:
        return [func(i) for i in items]
    with (
        ProcessPoolExecutor(max_workers=workers, initializer=interrupt.requesting_process) as pool,
        interrupt.forwarding(pool),
    ):
        return list(pool.map(func, items))


def _interrupted_result(
    scenario: Scenario, jobs: list[tuple[str, float]], runs: list[dict[str, Any]], wall0: float
) -> dict[str, Any]:
    """What an interrupted study has: every run's scheme, step and status (``ok``,
    ``failed``, ``interrupted``, ``not run``), its wall time and, when the reference
    completed, the RMS coupling errors of the completed runs."""
    ref = runs[0]
    rows = []
    for (key, h), run in zip(jobs, runs, strict=True):
        row: dict[str, Any] = {
            "scheme": key,
            "step_s": h,
            "status": run.get("status", "ok" if run["ok"] else "failed"),
            "error": run.get("error"),
            "wall_time_s": run.get("wall_time_s"),
        }
        if key != reference_scheme().name and run["ok"] and ref["ok"]:
            row["rms_error"] = {q: e["rms"] for q, e in coupling_errors(run, ref, 0.0).items()}
        rows.append(row)
    return {
        "scenario": scenario.name,
        "interrupted": True,
        "signal": interrupt.signal_name(interrupt.requested() or 2),
        "runs": rows,
        "wall_time_s": time.perf_counter() - wall0,
    }


def run_study(
    scenario: Scenario,
    settings: StudySettings,
    *,
    progress: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """Run the coupling study; return the content of ``convergence.json``.

    SIGINT or SIGTERM (to the process or its group) stops it: the runs under way end
    as interrupted, the others are not started, and the result is what the study has
    (``interrupted`` true, ``signal``, every run's ``status``: :func:`_interrupted_result`;
    during the stability search, the limits found so far).

    Raises
    ------
    UserError
        A step is not a multiple of the internal step, or an unknown scheme.
    """
    with interrupt.interruptible():
        return _run_study(scenario, settings, progress=progress)


def _run_study(
    scenario: Scenario,
    settings: StudySettings,
    *,
    progress: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    dt = internal_step(scenario)
    for h in settings.steps:
        if _multiple(h, dt) is None or h <= 0:
            raise UserError(f"step {h:g} s is not a positive integer multiple of {dt:g} s")
    known = variants()
    unknown = [k for k in settings.schemes if k not in known]
    if unknown:
        raise UserError(f"unknown schemes {unknown} (known: {', '.join(known)})")
    if settings.skip_s >= settings.duration_s:
        raise UserError(
            f"--duration {settings.duration_s:g} s must exceed the skipped start "
            f"{settings.skip_s:g} s"
        )
    if settings.backend == "fmu":
        # build (or find) the FMUs once, before worker processes would race to build them
        from orchestrator.interop.fmu_build import ensure_fmus

        ensure_fmus()
    # common record interval: the least common multiple of the steps
    interval_s = math.lcm(*(round(h / dt) for h in settings.steps)) * dt
    duration = math.ceil(settings.duration_s / interval_s) * interval_s
    wall0 = time.perf_counter()

    def case(scheme: str, order: int, h: float) -> Scenario:
        return study_scenario(
            scenario,
            scheme=scheme,
            order=order,
            step_s=h,
            duration_s=duration,
            interval_s=interval_s,
            backend=settings.backend,
        )

    # monolithic: both units in process, exchanged at every internal step (H ignored)
    reference = reference_scheme().name
    ref_s = case(reference, 1, settings.steps[-1])
    jobs = [ref_s] + [case(*known[k], h) for k in settings.schemes for h in settings.steps]
    if progress:
        progress(f"{len(jobs)} runs of {duration:g} s ({settings.workers} process(es))")
    runs = _map(run_case, jobs, settings.workers)
    if any(r.get("status") in ("interrupted", "not run") for r in runs):
        labels = [(reference, settings.steps[-1])]
        labels += [(k, h) for k in settings.schemes for h in settings.steps]
        return _interrupted_result(scenario, labels, runs, wall0)
    ref = runs[0]
    if not ref["ok"]:
        raise RunError(f"the monolithic reference failed: {ref['error']}", time_s=0.0)
    t_ref = ref["data"][:, 0]
    # the reference exchanges at the kite's internal step; steps closer than 2x are not fitted
    min_fit = 2.0 * scenario.kite.internal_step_s
    scale = {
        q: float(np.sqrt(np.mean(np.sum(_quantity(ref, q)[t_ref >= settings.skip_s] ** 2, 1))))
        for q in QUANTITIES
    }
    result: dict[str, Any] = {
        "scenario": scenario.name,
        "backend": settings.backend,
        "duration_s": duration,
        "error_window_start_s": settings.skip_s,
        "record_interval_s": interval_s,
        "internal_step_s": dt,
        "gauss_seidel_sequence": list(scenario.coupling.sequence),
        "steps_s": list(settings.steps),
        "norm": (
            "rms and max over the common records with t >= error_window_start_s of the "
            "difference to the monolithic reference: tether-force magnitude [N], sway [m], "
            "Euclidean distance of the exit-point positions [m]"
        ),
        "order_fit": (
            "least-squares slope of log(rms error) over log(H) in the asymptotic range: "
            "the three smallest steps H >= 2x the reference's exchange step (the kite's "
            "internal step), extended to larger H while each next local slope is within "
            f"{ORDER_TOLERANCE} of the fitted slope"
        ),
        "reference": {
            "scheme": reference,
            "wall_time_s": ref["wall_time_s"],
            "rms_N_or_m": scale,
            "power_bond": ref["power_bond"],
        },
        "schemes": {},
    }
    i = 1
    for key in settings.schemes:
        scheme, order = known[key]
        iterates = get_scheme(scheme).iterates
        entry: dict[str, Any] = {
            "scheme": scheme,
            "extrapolation_order": order,
            "steps_s": list(settings.steps),
            "errors": {q: {"rms": [], "max": []} for q in QUANTITIES},
            "energy_residual_J": [],
            "energy_residual_abs_J": [],
            "ok": [],
            "wall_time_s": [],
        }
        if iterates:
            entry["iterations_per_step"] = []
            entry["steps_without_convergence"] = []
        for h in settings.steps:
            run = runs[i]
            i += 1
            err = coupling_errors(run, ref, settings.skip_s)
            for q in QUANTITIES:
                entry["errors"][q]["rms"].append(err[q]["rms"])
                entry["errors"][q]["max"].append(err[q]["max"])
            bond = run["power_bond"]
            entry["energy_residual_J"].append(bond.get("energy_residual_J", math.nan))
            entry["energy_residual_abs_J"].append(bond.get("energy_residual_abs_J", math.nan))
            entry["ok"].append(run["ok"])
            entry["wall_time_s"].append(run["wall_time_s"])
            if iterates:
                entry["iterations_per_step"].append(run["iterations"] / round(duration / h))
                entry["steps_without_convergence"].append(run["steps_without_convergence"])
            if not run["ok"]:
                log.warning("%s at H = %g s: %s", key, h, run["error"])
        entry["observed_order"] = {
            q: observed_order(
                settings.steps,
                entry["errors"][q]["rms"],
                floor=ERROR_FLOOR * scale[q],
                min_step_s=min_fit,
            )
            for q in QUANTITIES
        }
        entry["energy_residual_order"] = observed_order(
            settings.steps, entry["energy_residual_abs_J"], min_step_s=min_fit
        )
        result["schemes"][key] = entry
        if progress:
            o = entry["observed_order"]["tether_force_N"]["order"]
            progress(f"{key}: observed order {o:.2f}" if o is not None else f"{key}: no order")
    if interrupt.requested() is not None:  # after the runs: the study without stability
        result["interrupted"] = True
        result["signal"] = interrupt.signal_name(interrupt.requested())
    elif settings.stability:
        result["stability"] = {}
        for key in settings.schemes:
            if get_scheme(known[key][0]).iterates:  # (strong coupling: no limit sought)
                continue
            limit = stability_limit(
                scenario,
                key,
                start_s=max(settings.steps),
                dt=dt,
                duration_s=settings.duration_s,
                backend=settings.backend,
                max_s=settings.stability_max_s,
            )
            if interrupt.requested() is not None:  # a stopped run is not an unbounded one
                result["interrupted"] = True
                result["signal"] = interrupt.signal_name(interrupt.requested())
                result["stability_not_searched"] = [
                    k
                    for k in settings.schemes
                    if not get_scheme(known[k][0]).iterates and k not in result["stability"]
                ]
                break
            result["stability"][key] = limit
            if progress:
                lim = result["stability"][key]
                progress(f"{key}: stable up to H = {lim['limit_s']} s")
    result["wall_time_s"] = time.perf_counter() - wall0
    return result


def plot_convergence(path: Path, result: dict[str, Any]) -> None:
    """Log-log plot of the RMS coupling errors over H, one panel per quantity."""
    from orchestrator.analysis.plots import new_figure, save_figure

    labels = {
        "tether_force_N": "tether force [N]",
        "sway_m": "sway [m]",
        "exit_point_m": "exit-point position [m]",
    }
    fig = new_figure(figsize=(5 * len(QUANTITIES), 4.2))
    axes = fig.subplots(1, len(QUANTITIES))
    for ax, q in zip(np.atleast_1d(axes), QUANTITIES, strict=True):
        for key, entry in result["schemes"].items():
            h = np.array(entry["steps_s"])
            e = np.array(entry["errors"][q]["rms"], dtype=float)
            good = np.isfinite(e) & (e > 0)
            o = entry["observed_order"][q]["order"]
            scheme, order = entry["scheme"], entry["extrapolation_order"]
            known = SCHEMES.get(scheme)  # (a saved result may name a scheme no longer known)
            style = {"color": f"C{order}", **(known.plot_style if known else {})}
            label = f"{key} (p = {o:.2f})" if o is not None else key
            ax.loglog(h[good], e[good], label=label, **style)
        ax.set_xlabel("communication step H [s]")
        ax.set_ylabel(f"RMS error, {labels[q]}")
        ax.grid(True, which="both", alpha=0.3)
    np.atleast_1d(axes)[0].legend(fontsize=7, title="order p of this panel", title_fontsize=7)
    fig.suptitle(
        f"Coupling error vs monolithic reference, {result['scenario']} "
        f"({result['duration_s']:g} s, {result['backend']})"
    )
    save_figure(fig, path, dpi=120)


def _fmt(x: Any, spec: str = ".3g") -> str:
    return "-" if x is None or (isinstance(x, float) and not math.isfinite(x)) else format(x, spec)


def report_markdown(result: dict[str, Any]) -> str:
    """Markdown tables of a study: orders, errors, energy residuals, stability limits."""
    steps = result["steps_s"]
    lines = [
        f"Scenario `{result['scenario']}`, backend `{result['backend']}`, "
        f"{result['duration_s']:g} s per run, errors over t >= "
        f"{result['error_window_start_s']:g} s on records every "
        f"{result['record_interval_s']:g} s, Gauss-Seidel order "
        f"{' -> '.join(result['gauss_seidel_sequence'])}; wall time "
        f"{result['wall_time_s']:.0f} s.",
        "",
        "Observed order (RMS error; fitted steps in brackets):",
        "",
        "| scheme | tether force | sway | exit point | energy residual (accumulated magnitude) |",
        "|---|---|---|---|---|",
    ]
    for key, e in result["schemes"].items():
        cells = []
        for o in [e["observed_order"][q] for q in QUANTITIES] + [e["energy_residual_order"]]:
            rng = o["range_s"]
            span = f" [{min(rng):g}-{max(rng):g} s]" if rng else ""
            cells.append(_fmt(o["order"], ".2f") + span)
        lines.append(f"| `{key}` | " + " | ".join(cells) + " |")
    head = " | ".join(f"H = {h:g} s" for h in steps)
    sep = "|---" * (len(steps) + 1) + "|"
    for title, field, unit in (
        ("RMS tether-force error [N]", ("tether_force_N", "rms"), ""),
        ("Max tether-force error [N]", ("tether_force_N", "max"), ""),
        ("RMS sway error [m]", ("sway_m", "rms"), ""),
        ("RMS exit-point position error [m]", ("exit_point_m", "rms"), ""),
    ):
        lines += ["", title + ":", "", f"| scheme | {head} |", sep]
        for key, e in result["schemes"].items():
            vals = e["errors"][field[0]][field[1]]
            lines.append(f"| `{key}` | " + " | ".join(_fmt(v) for v in vals) + f"{unit} |")
    ref = result["reference"]["power_bond"]
    lines += [
        "",
        "Energy residual E_kite - E_platform [J] (accumulated |per-step residual| in brackets); "
        f"interface work over the run {ref['interface_work_abs_J']:.4g} J, monolithic "
        f"reference residual {ref['energy_residual_J']:.3g} J "
        f"({ref['energy_residual_abs_J']:.3g} J):",
        "",
        f"| scheme | {head} |",
        sep,
    ]
    for key, e in result["schemes"].items():
        cells = [
            f"{_fmt(r)} ({_fmt(a)})"
            for r, a in zip(e["energy_residual_J"], e["energy_residual_abs_J"], strict=True)
        ]
        lines.append(f"| `{key}` | " + " | ".join(cells) + " |")
    lines += [
        "",
        "Wall time per run [s]:",
        "",
        f"| scheme | {head} |",
        sep,
    ]
    for key, e in result["schemes"].items():
        lines.append(f"| `{key}` | " + " | ".join(f"{w:.1f}" for w in e["wall_time_s"]) + " |")
    lines.append(f"| monolithic reference | {result['reference']['wall_time_s']:.1f} |")
    if result.get("stability"):  # (none when a stop came before the first limit)
        first = next(iter(result["stability"].values()))
        lines += [
            "",
            f"Stability limit (bounded: {first['criterion']}; searched up to "
            f"{first['searched_up_to_s']:g} s):",
            "",
            "| scheme | largest bounded H [s] | first unbounded H [s] |",
            "|---|---|---|",
        ]
        for key, st in result["stability"].items():
            lines.append(
                f"| `{key}` | {_fmt(st['limit_s'], 'g')} | {_fmt(st['first_unbounded_s'], 'g')} |"
            )
    return "\n".join(lines) + "\n"


__all__ = [
    "DEFAULT_STEPS",
    "StudySettings",
    "coupling_errors",
    "observed_order",
    "parse_schemes",
    "parse_steps",
    "plot_convergence",
    "report_markdown",
    "run_case",
    "run_study",
    "stability_limit",
    "variants",
]
