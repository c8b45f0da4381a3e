"""Typed, documented parameters of the platform unit (docs/model.md, platform unit).

Immutable records: :class:`PlatformParameters` (database, exit point, mooring overrides,
radiation realisation, internal step), :class:`WaveParameters` (JONSWAP sea state,
docs/model.md, waves) and :class:`TetherLoadParameters` (the prescribed tether force of a
platform-only run). Every field carries a unit, a default and a short doc in its metadata
(the project's convention, see :mod:`orchestrator.scenario.schema`); the records check their values
when built, so they can also be used directly from Python.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Literal


def param(default: Any, unit: str, doc: str, **bounds: Any) -> Any:
    """A dataclass field with the project's metadata convention (unit, doc, bounds)."""
    return field(default=default, metadata={"unit": unit, "doc": doc, **bounds})


#: Limit of the steepness H / lambda of a wave before it breaks (Miche, deep water: 1/7);
#: a sea state whose significant height is steeper than this cannot exist.
BREAKING_STEEPNESS = 1.0 / 7.0
#: Standard gravity [m/s^2] (the deep-water dispersion relation of the steepness check).
GRAVITY_M_S2 = 9.80665


def _check_bounds(obj: Any) -> None:
    """Apply the ``min``/``max``/``exclusive_min`` metadata of every numeric field."""
    import dataclasses

    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        if isinstance(value, bool) or not isinstance(value, int | float):
            continue
        if not math.isfinite(value):
            raise ValueError(f"{f.name} = {value!r}: expected a finite number")
        lo, hi = f.metadata.get("min"), f.metadata.get("max")
        unit = f.metadata.get("unit", "")
        if lo is not None:
            if f.metadata.get("exclusive_min", False) and not value > lo:
                raise ValueError(f"{f.name} = {value!r}: expected a value > {lo} {unit}")
            if value < lo:
                raise ValueError(f"{f.name} = {value!r}: expected a value >= {lo} {unit}")
        if hi is not None and value > hi:
            raise ValueError(f"{f.name} = {value!r}: expected a value <= {hi} {unit}")


@dataclass(frozen=True)
class PlatformParameters:
    """The moored spar: hydrodynamic database, exit point and the Cummins integrator."""

    database: str | None = param(
        None,
        "-",
        "hydrodynamic database file (NetCDF-3); null = the committed default "
        "platform_unit/data/spar_default.nc",
    )
    exit_point_m: tuple[float, float, float] = param(
        (0.0, 0.0, 7.8475),
        "m",
        "tether exit point P_OK in the platform frame, from the c.o.g. (paper)",
    )
    exit_point_follows_rotation: bool = param(
        True,
        "-",
        "true: P_WK = x + R(r) P_OK (linearised) and the tether lever rotates with the "
        "platform; false: the paper's fixed P_OK",
    )
    internal_step_s: float = param(
        0.05,
        "s",
        "internal step of the exact (matrix-exponential) discretisation; a caller "
        "step must be an integer multiple",
        min=0,
        exclusive_min=True,
        max=1.0,
    )
    mooring_damping: tuple[float, ...] | None = param(
        None,
        "N s/m, N m s/rad",
        "override of the diagonal of the mooring damping B_m "
        "(6 values, surge..yaw); null = the database's",
    )
    mooring_mass: tuple[float, ...] | None = param(
        None,
        "kg, kg m^2",
        "override of the diagonal of the mooring inertia M_m "
        "(6 values, surge..yaw); null = the database's",
    )
    mooring: Literal["linear", "moordyn"] = param(
        "linear",
        "-",
        "linear: the database's K_m, B_m, M_m in the platform model; moordyn: the four "
        "chains in MoorDyn v2 (the mooring extra) as a unit of their own, stepped with "
        "the platform (kind: coupled and system runs; docs/platform.md)",
    )
    radiation_method: Literal["fit", "era"] = param(
        "fit",
        "-",
        "radiation memory realisation: frequency-domain rational fit (docs/model.md) "
        "or the time-domain Hankel-SVD (ERA) cross-check",
    )
    radiation_order: int = param(
        4, "-", "order (number of states) of each radiation kernel entry", min=2, max=10
    )
    viscous_drag: bool = param(
        True,
        "-",
        "quadratic (Morison) drag on the hull (surge, sway, roll, pitch by strip "
        "integration) and on the keel (heave, roll, pitch); false = the linear "
        "potential-flow model alone",
    )
    hull_drag_coefficient: float = param(
        1.0,
        "-",
        "drag coefficient C_D of the hull in cross flow (circular cylinder, about 1)",
        min=0,
    )
    keel_drag_coefficient: float = param(
        1.2,
        "-",
        "drag coefficient of the flat keel in axial flow (circular disc normal to the "
        "flow, about 1.2)",
        min=0,
    )
    drag_strips: int = param(
        18, "-", "strips of the drag integration along the draft", min=1, max=200
    )
    drag_wave_kinematics: bool = param(
        True,
        "-",
        "true: drag on the velocity relative to the undisturbed wave particle velocity; "
        "false: on the platform velocity alone",
    )
    mooring_set: Literal["identified", "physical"] = param(
        "identified",
        "-",
        "mooring inertia and damping of surge/sway: identified (tuned to the paper's "
        "frequency response) or physical (line mass and a line-drag estimate); "
        "mooring_damping/mooring_mass override either",
    )

    def __post_init__(self) -> None:
        _check_bounds(self)
        for name in ("mooring_damping", "mooring_mass"):
            value = getattr(self, name)
            if value is None:
                continue
            if len(value) != 6:
                raise ValueError(f"{name}: got {len(value)} values, expected 6 (surge..yaw)")
            if any((not math.isfinite(v)) or v < 0 for v in value):
                raise ValueError(f"{name}: expected 6 finite values >= 0, got {list(value)}")


@dataclass(frozen=True)
class WaveParameters:
    """JONSWAP sea state and its random-amplitude realisation (docs/model.md, waves)."""

    enabled: bool = param(True, "-", "false = still water (no elevation, no excitation)")
    significant_height_m: float = param(
        0.5,
        "m",
        "significant wave height Hs (wave A: 0.5, wave B: 2.0)",
        min=0,
        exclusive_min=True,
    )
    peak_period_s: float = param(
        3.7, "s", "peak period Tp (wave A: 3.7, wave B: 7.5)", min=0, exclusive_min=True
    )
    gamma: float = param(3.1, "-", "JONSWAP peak-shape parameter (paper: 3.1)", min=1.0)
    heading: float = param(
        0.0,
        "deg or rad (heading_unit)",
        "propagation direction of the waves, from +x towards +y (0 = along +x)",
    )
    heading_unit: Literal["deg", "rad"] = param("deg", "-", "unit of `heading`")
    seed: int = param(
        1,
        "-",
        "seed of the random amplitudes (every run is reproducible; at most 2^31 - 1, the "
        "range of an FMI Integer)",
        min=0,
        max=2**31 - 1,
    )
    record_length_s: float | None = param(
        None,
        "s",
        "length T of the wave record (Delta_omega = 2 pi / T); null = 7200 s, whatever "
        "the run's duration: the seed and the sea state fix the sea, a shorter run sees "
        "its start. The record repeats after T (a run longer than its record is warned "
        "about in its summary).",
        min=0,
        exclusive_min=True,
    )
    max_frequency_rad_s: float = param(
        5.0,
        "rad/s",
        "highest wave component (at most the database's highest frequency); "
        "the spectrum is normalised over the represented band",
        min=0,
        exclusive_min=True,
    )

    def __post_init__(self) -> None:
        _check_bounds(self)
        steepness = self.significant_height_m / self.peak_wavelength_m
        if self.enabled and steepness > BREAKING_STEEPNESS:
            raise ValueError(
                f"significant_height_m = {self.significant_height_m!r} m at peak_period_s = "
                f"{self.peak_period_s!r} s is a steepness Hs / lambda_p = {steepness:.3g}, "
                f"beyond the breaking limit {BREAKING_STEEPNESS:.3g} of waves (deep-water "
                f"wavelength lambda_p = g Tp^2 / (2 pi) = {self.peak_wavelength_m:.3g} m)"
            )

    @property
    def peak_wavelength_m(self) -> float:
        """Deep-water wavelength of the peak period, g Tp^2 / (2 pi) [m]."""
        return GRAVITY_M_S2 * self.peak_period_s**2 / (2.0 * math.pi)

    @property
    def heading_rad(self) -> float:
        """The heading in radians."""
        return math.radians(self.heading) if self.heading_unit == "deg" else float(self.heading)

    @property
    def peak_frequency_rad_s(self) -> float:
        """omega_p = 2 pi / Tp [rad/s]."""
        return 2.0 * math.pi / self.peak_period_s


@dataclass(frozen=True)
class TetherLoadParameters:
    """Prescribed tether force on the platform for platform-only runs (no kite unit).

    F(t) = F_0 + F_a sin(2 pi f t), inertial frame, applied at the exit point.
    """

    force_n: tuple[float, float, float] = param(
        (0.0, 0.0, 0.0), "N", "constant tether force F_0 on the platform at the exit point"
    )
    amplitude_n: tuple[float, float, float] = param(
        (0.0, 0.0, 0.0), "N", "amplitude F_a of an optional sinusoidal part"
    )
    frequency_hz: float = param(0.0, "Hz", "frequency f of the sinusoidal part", min=0)

    def __post_init__(self) -> None:
        _check_bounds(self)


__all__ = ["PlatformParameters", "TetherLoadParameters", "WaveParameters", "param"]
