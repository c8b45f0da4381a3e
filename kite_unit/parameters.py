"""Typed, documented parameters of the kite unit (docs/model.md, kite unit).

Three immutable records: :class:`KiteParameters` (kite, tether, air, wind and the
integrator), :class:`ControllerParameters` (the hierarchical flight controller,
docs/model.md, flight controller) and :class:`PlannerParameters` (docs/model.md, path planners).
Every field has a unit and a default in its metadata; values from the paper are marked
"paper", the others are this project's calibrated or chosen values (see
``docs/kite_unit.md`` for the reasoning). The records check their values when
built.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Literal


def param(default: Any, unit: str, doc: str, **bounds: Any) -> Any:
    """A dataclass field with the project's metadata convention (unit, doc, bounds)."""
    return field(default=default, metadata={"unit": unit, "doc": doc, **bounds})


@dataclass(frozen=True)
class KiteParameters:
    """Kite, tether, atmosphere and integrator (docs/model.md, kite unit)."""

    area_m2: float = param(360.0, "m^2", "kite effective area A (paper)", min=0, exclusive_min=True)
    mass_kg: float = param(90.0, "kg", "kite mass m_K (paper)", min=0, exclusive_min=True)
    tether_length_m: float = param(
        900.0,
        "m",
        "nominal (unstretched) tether length L, constant in a run (paper: 600-1300); "
        "the unit stops at 1 m",
        min=1.0,
        exclusive_min=True,
    )
    tether_diameter_m: float = param(
        0.035, "m", "tether diameter d_t (paper)", min=0, exclusive_min=True
    )
    tether_density_kg_m3: float = param(
        980.0, "kg/m^3", "tether density rho_t (paper)", min=0, exclusive_min=True
    )
    tether_breaking_load_n: float = param(
        490e3, "N", "tether breaking load F_break (paper)", min=0, exclusive_min=True
    )
    tether_breaking_strain: float = param(
        0.03,
        "-",
        "tether elongation at the breaking load eps_break (paper)",
        min=0,
        exclusive_min=True,
        max=1.0,
    )
    overload_action: Literal["warn", "stop"] = param(
        "warn", "-", "what to do when the tether force exceeds the breaking load"
    )
    wind_speed_m_s: float = param(8.5, "m/s", "uniform relative wind along +x (paper)", min=0)
    air_density_kg_m3: float = param(
        1.2, "kg/m^3", "air density (cited kite model's value)", min=0, exclusive_min=True
    )
    lift_coefficient: float = param(
        0.6466,
        "-",
        "kite lift coefficient C_L (calibrated; the turn-rate law divides by it)",
        min=0,
        exclusive_min=True,
    )
    drag_coefficient: float = param(
        0.08645,
        "-",
        "kite drag coefficient C_D without the tether (calibrated; glide ratio 7.5)",
        min=0,
        exclusive_min=True,
    )
    tether_drag_coefficient: float = param(
        1.2,
        "-",
        "tether (cylinder) drag coefficient C_D,t, lumped on the kite (calibrated, at the "
        "top of the cylinder range 1.0-1.2)",
        min=0,
    )
    steering_span_m: float = param(
        40.0,
        "m",
        "wing span d_s of the roll-angle steering law psi = arcsin(delta/d_s)",
        min=0,
        exclusive_min=True,
    )
    turn_law: Literal["turn_rate", "roll_angle"] = param(
        "turn_rate",
        "-",
        "steering law: 'turn_rate' turns the course at g_k |W_e| delta whatever the moving "
        "mass (soft-kite turn-rate law); 'roll_angle' sets the roll angle "
        "psi = arcsin(delta/d_s), a fixed side force, so turns widen with the tether mass",
    )
    turn_rate_gain_rad_m2: float = param(
        0.00581,
        "rad/m^2",
        "turn_law 'turn_rate': g_k, course rate per apparent wind speed and metre of "
        "steering; the tightest turn has the radius 1/(g_k delta_max) (calibrated)",
        min=0,
        exclusive_min=True,
    )
    apparent_wind_includes_stretch: bool = param(
        True,
        "-",
        "the apparent wind of the wing includes the tether stretch rate (the kite's radial "
        "velocity relative to the exit point); false removes it from the aerodynamics only "
        "(a rigid-tether reading, for comparison)",
    )
    depowered_lift_coefficient: float = param(
        0.15,
        "-",
        "lift coefficient C_L of the fully depowered kite (control.depower = 1, reel-in; "
        "chosen, see docs/model.md, winch)",
        min=0,
    )
    depowered_drag_coefficient: float = param(
        0.06,
        "-",
        "kite drag coefficient C_D (without the tether) of the fully depowered kite (chosen)",
        min=0,
        exclusive_min=True,
    )
    gravity_m_s2: float = param(9.81, "m/s^2", "gravitational acceleration", min=0)
    internal_step_s: float = param(
        0.01,
        "s",
        "fixed internal step of the RK4 integrator, independent of the caller's step",
        min=0,
        exclusive_min=True,
        max=0.1,
    )
    initial_elevation_rad: float = param(
        0.75, "rad", "initial elevation of the kite (seen from the exit point)", min=0.05, max=1.5
    )
    initial_azimuth_rad: float = param(0.0, "rad", "initial azimuth of the kite", min=-1.5, max=1.5)
    initial_course_rad: float = param(
        1.9,
        "rad",
        "initial velocity angle gamma (pi/2 = towards +phi)",
        min=-math.pi,
        max=math.pi,
    )
    initial_speed_m_s: float | None = param(
        None,
        "m/s",
        "initial kite speed; null = the ideal crosswind speed W cos(theta) C_L/C_D,eq",
        min=0,
    )

    @property
    def tether_stiffness_n_m(self) -> float:
        """k(L) = F_break / (eps_break L) [N/m] (docs/model.md, mass, tether and gravity)."""
        return self.tether_breaking_load_n / (self.tether_breaking_strain * self.tether_length_m)

    @property
    def total_mass_kg(self) -> float:
        """m = m_K + rho_t pi d_t^2 L / 8: the kite plus half the tether [kg] (docs/model.md)."""
        return (
            self.mass_kg
            + self.tether_density_kg_m3
            * math.pi
            * self.tether_diameter_m**2
            * self.tether_length_m
            / 8.0
        )

    @property
    def equivalent_drag_coefficient(self) -> float:
        """C_D,eq = C_D + C_D,t d_t L / (4 A): kite drag plus lumped tether drag [-]."""
        return self.drag_coefficient + self.tether_drag_coefficient * self.tether_diameter_m * (
            self.tether_length_m / (4.0 * self.area_m2)
        )


@dataclass(frozen=True)
class ControllerParameters:
    """Hierarchical flight controller (docs/model.md): target switching and course tracking."""

    sample_time_s: float = param(
        0.05,
        "s",
        "controller sample time T_s (a multiple of the kite's internal step)",
        min=0,
        exclusive_min=True,
    )
    gain_m_per_rad: float = param(
        1.492, "m/rad", "proportional course gain K_gamma (calibrated)", min=0, exclusive_min=True
    )
    turn_direction: Literal["up_loop", "shortest"] = param(
        "up_loop",
        "-",
        "turn after a target switch: 'up_loop' always turns through gamma = 0 "
        "(up); 'shortest' uses the wrapped error alone (the paper's literal law, which turns "
        "down when the kite passes the switching azimuth above the target)",
    )
    steering_limit_m: float = param(
        2.37,
        "m",
        "steering saturation delta_max (chosen; with the turn-rate law only g_k delta_max matters)",
        min=0,
        exclusive_min=True,
    )


def _degrees_hint(value: float, low_deg: float) -> str:
    """A hint for an angle in radians out of its range that would be in it in degrees."""
    if low_deg < value < 90.0:
        return (
            f"; it looks like degrees: the targets are (theta, phi) in radians, "
            f"{value:g} deg = {math.radians(value):.4g} rad"
        )
    return ""


@dataclass(frozen=True)
class PlannerParameters:
    """Path planners (docs/model.md, path planners): ``baseline`` and ``frequency_targeting``."""

    name: Literal["baseline", "frequency_targeting"] = param(
        "baseline", "-", "path planner: fixed targets or the paper's frequency targeting"
    )
    target_minus: tuple[float, float] = param(
        (0.6, -0.4), "rad", "baseline target P- as (theta, phi) in radians (paper)"
    )
    target_plus: tuple[float, float] = param(
        (0.6, 0.4), "rad", "baseline target P+ as (theta, phi) in radians (paper)"
    )
    target_frequency_hz: float = param(
        0.0305,
        "Hz",
        "frequency_targeting: desired figure-eight frequency f* (paper)",
        min=0,
        exclusive_min=True,
    )
    turning_radius_m: float = param(
        120.0,
        "m",
        "frequency_targeting: kite turning radius R (paper: about three wing spans)",
        min=0,
        exclusive_min=True,
    )
    span_min_rad: float = param(
        0.1, "rad", "frequency_targeting: lower clamp of Delta_phi*", min=0, exclusive_min=True
    )
    span_max_rad: float = param(
        0.8,
        "rad",
        "frequency_targeting: upper clamp of Delta_phi*",
        min=0,
        exclusive_min=True,
        max=3.0,
    )
    frequency_feedback_gain: float = param(
        0.25,
        "-",
        "frequency_targeting: per-figure-eight correction of the span from the "
        "measured frequency (fraction of the path-length error removed per cycle; 0 = the "
        "paper's feed-forward law alone)",
        min=0,
        max=1.0,
    )
    retraction_elevation_rad: float = param(
        1.1,
        "rad",
        "depowered (control.depower = 1, reel-in): elevation of both targets; in between "
        "the targets move linearly with the depower (chosen: a high, slow retraction path)",
        min=0.05,
        max=1.5,
    )
    retraction_span_factor: float = param(
        0.3,
        "-",
        "depowered: the targets' azimuths scaled by this factor (narrow figure-eights)",
        min=0,
        max=1.0,
    )
    initial_mean_speed_m_s: float | None = param(
        None,
        "m/s",
        "frequency_targeting: mean kite speed before the first figure-eight is "
        "complete; null = the ideal crosswind speed at theta-",
        min=0,
        exclusive_min=True,
    )

    def __post_init__(self) -> None:
        for key in ("target_minus", "target_plus"):
            theta, phi = getattr(self, key)
            # the kite flies in the quarter sphere downwind of the exit point
            if not 0.0 < theta < math.pi / 2:
                raise ValueError(
                    f"{key}[0] = {theta!r} rad: the elevation theta must lie in (0, pi/2) "
                    f"(above the horizon, below the zenith){_degrees_hint(theta, 0.0)}"
                )
            if not -math.pi / 2 < phi < math.pi / 2:
                raise ValueError(
                    f"{key}[1] = {phi!r} rad: the azimuth phi must lie in (-pi/2, pi/2) "
                    f"(downwind of the exit point){_degrees_hint(phi, -90.0)}"
                )
        if not self.target_minus[1] < self.target_plus[1]:
            raise ValueError(
                f"target_minus azimuth {self.target_minus[1]} must be below target_plus "
                f"azimuth {self.target_plus[1]} (Algorithm 1 assumes phi- < phi+)"
            )
        if self.span_min_rad > self.span_max_rad:
            raise ValueError("span_min_rad must not exceed span_max_rad")


@dataclass(frozen=True)
class WinchParameters:
    """Winch (drum and generator) and its pumping-cycle controller (docs/model.md, winch)."""

    drum_radius_m: float = param(
        0.8,
        "m",
        "drum radius r (chosen for a 500 kW-class drum, see docs)",
        min=0,
        exclusive_min=True,
    )
    inertia_kg_m2: float = param(
        3000.0,
        "kg m^2",
        "drum and generator inertia J referred to the drum shaft (scaled, see docs)",
        min=0,
        exclusive_min=True,
    )
    friction_n_s_m: float = param(
        1000.0,
        "N s/m",
        "viscous loss b of drum, bearings and gearbox at the drum surface",
        min=0,
    )
    max_torque_n_m: float = param(
        4.0e5,
        "N m",
        "rated generator torque at the drum tau_max (limits |F_g| to tau_max / r)",
        min=0,
        exclusive_min=True,
    )
    speed_bandwidth_rad_s: float = param(
        10.0, "rad/s", "speed-loop bandwidth K_v", min=0, exclusive_min=True
    )
    pumping: bool = param(
        True, "-", "run the pumping cycle; false holds the length (reference speed 0)"
    )
    reel_out_control: Literal["speed", "force"] = param(
        "force",
        "-",
        "reel-out: 'force' holds the generator force at reel_out_force_n and lets the reel "
        "speed follow the kite (operation above rated wind); 'speed' tracks "
        "reel_out_speed_m_s",
    )
    reel_out_speed_m_s: float = param(
        6.5,
        "m/s",
        "reel-out speed v_out: the 'speed' reference, and with 'force' the start speed and "
        "the target of the in-out transition (absolute wind 15 m/s minus 8.5 m/s)",
        min=0,
    )
    reel_out_force_n: float = param(
        1.8e5, "N", "reel-out generator force F_set of 'force' control (rated force)", min=0
    )
    force_rate_n_s: float = param(
        3.0e4,
        "N/s",
        "force control: the rate r_F at which the generator force goes to reel_out_force_n "
        "at the start of the reel-out",
        min=0,
        exclusive_min=True,
    )
    reel_in_speed_m_s: float = param(
        10.0,
        "m/s",
        "reel-in speed v_in (positive; the drum reels in at -v_in)",
        min=0,
        exclusive_min=True,
    )
    min_length_m: float = param(
        600.0,
        "m",
        "tether length L_min at which reel-in ends (paper's shortest length; the kite "
        "unit stops at 1 m)",
        min=1.0,
        exclusive_min=True,
    )
    max_length_m: float = param(
        1300.0,
        "m",
        "tether length L_max at which reel-out ends (paper's longest length)",
        min=0,
        exclusive_min=True,
    )
    transition_time_s: float = param(
        8.0,
        "s",
        "duration T_tr of each transition (half depower, half speed ramp)",
        min=0,
        exclusive_min=True,
    )
    initial_length_m: float | None = param(
        None,
        "m",
        "tether length at the start; null = the kite's kite.tether_length_m is expected "
        "to be L_min (set it equal)",
        min=0,
        exclusive_min=True,
    )
    compensation_gain: float = param(
        0.0,
        "-",
        "wave compensation g_c: the reference gets -g_c times the exit point's velocity "
        "along the tether (0 = off, 1 = full)",
        min=0,
        max=2.0,
    )
    compensation_corner_hz: float = param(
        0.05,
        "Hz",
        "wave compensation: corner frequency f_c of the first-order high-pass on the exit "
        "point's velocity along the tether (0 = the whole velocity, slow drift included)",
        min=0,
    )
    length_hold_gain_1_s: float = param(
        0.02,
        "1/s",
        "pumping false: gain K_L of the slow loop that holds the start length",
        min=0,
    )
    internal_step_s: float = param(
        0.01,
        "s",
        "fixed internal step of the winch integrator",
        min=0,
        exclusive_min=True,
        max=0.1,
    )

    def __post_init__(self) -> None:
        if self.pumping and self.max_length_m <= self.min_length_m:
            raise ValueError(
                f"max_length_m = {self.max_length_m} m must exceed min_length_m = "
                f"{self.min_length_m} m"
            )

    @property
    def effective_mass_kg(self) -> float:
        """m_w = J / r^2 [kg]: the drum and generator inertia at the drum surface."""
        return self.inertia_kg_m2 / self.drum_radius_m**2

    @property
    def max_generator_force_n(self) -> float:
        """tau_max / r [N]: the largest generator force at the drum surface."""
        return self.max_torque_n_m / self.drum_radius_m

    def start_length_m(self) -> float:
        """The tether length at the start [m]."""
        return self.min_length_m if self.initial_length_m is None else self.initial_length_m
