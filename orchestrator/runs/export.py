"""A coupled scenario exported as an SSP 1.0 package for other tools.

The runs layer builds the system a coupled scenario describes (its FMUs, parameter values
and connections, :func:`orchestrator.runs.coupled.build_system` with the FMU backend) and
hands it to the SSP writer of :mod:`orchestrator.interop.ssp`, which knows no scenario
kind. See ``docs/interoperability.md``.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

from orchestrator.errors import Problem, ScenarioError
from orchestrator.interop.ssp import SspComponent, SspNameError, check_name, write_ssp
from orchestrator.master.schemes import get_scheme, scheme_options
from orchestrator.runs.coupled import build_system, communication_step, estimate_duration


def export_scenario(
    scenario: Any,
    out: str | Path,
    *,
    source: str = "<scenario>",
    base_dir: Path | None = None,
    flavour: str = "python",
) -> Path:
    """Export a coupled scenario as an SSP 1.0 package.

    The components are the scenario's FMUs (the builtin ones built on demand, or the
    third-party FMU of ``units.platform.fmu``) with the parameter values the master
    would set; the connections are the master's, with the port map's unit scales.
    ``flavour``: ``"python"`` (the pythonfmu FMUs) or ``"native"`` (the C FMUs, built
    for the scenario's platform, :mod:`orchestrator.interop.native_build`).

    Raises
    ------
    ScenarioError
        If the scenario is not coupled, or a connection or port map is wrong.
    """
    if scenario.kind != "coupled":
        raise ScenarioError(source, [Problem("kind", "only coupled scenarios can be exported")])
    try:
        check_name("name", scenario.name)
    except SspNameError as exc:  # before any FMU is built or loaded
        raise ScenarioError(source, [Problem(exc.field, exc.detail)]) from None
    coupling = scenario.coupling
    scheme = get_scheme(coupling.scheme).exported_as or coupling.scheme
    fmu_scenario = dataclasses.replace(
        scenario, coupling=dataclasses.replace(coupling, backend="fmu", scheme=scheme)
    )
    duration = scenario.simulation.duration_s or estimate_duration(scenario)
    if flavour not in ("python", "native"):
        raise ValueError(f"flavour {flavour!r}: expected 'python' or 'native'")
    if flavour == "native":
        import tempfile

        from orchestrator.interop.native_build import build_native_fmus

        with tempfile.TemporaryDirectory(prefix="awe_native_export_") as tmp:
            paths = build_native_fmus(tmp, scenario=scenario)
            return _export(fmu_scenario, out, duration, source, base_dir, scheme, paths)
    return _export(fmu_scenario, out, duration, source, base_dir, scheme, None)


def _export(
    fmu_scenario: Any,
    out: str | Path,
    duration: float,
    source: str,
    base_dir: Path | None,
    scheme: str,
    fmu_paths: Any,
) -> Path:
    coupling = fmu_scenario.coupling
    system = build_system(
        fmu_scenario, duration, source=source, base_dir=base_dir, fmu_paths=fmu_paths
    )
    try:
        components = [
            SspComponent(name, Path(slave.path), system["parameters"].get(name, {}))
            for name, slave in system["slaves"].items()
        ]
        return write_ssp(
            out,
            fmu_scenario.name,
            components,
            system["connections"],
            stop_s=duration,
            step_s=communication_step(fmu_scenario),
            scheme=scheme,
            coupling={
                "extrapolation_order": coupling.extrapolation_order,
                "sequence": list(coupling.sequence),
                **{o.name: getattr(coupling, o.name) for o in scheme_options()},
            },
        )
    except SspNameError as exc:
        raise ScenarioError(source, [Problem(exc.field, exc.detail)]) from None
    finally:
        for slave in system["slaves"].values():
            slave.terminate()


__all__ = ["export_scenario"]
