"""The mooring as a dynamic unit: the spar's four chains in MoorDyn v2 (the ``mooring`` extra).

The linear mooring of the platform model (docs/model.md, mooring) is the stiffness K_m
that MoorPy linearises about the still-water equilibrium, with an identified inertia M_m
and damping B_m. This unit replaces it by the lumped-mass line model of MoorDyn v2
(Hall and Goupee 2015, Ocean Eng. 104: 590-603; the ``moordyn`` package, the library
OpenFAST and WEC-Sim use): each line is ``segments`` segments of equal unstretched length
with axial stiffness and damping, weight and buoyancy, Morison drag and added mass in
still water and a seabed spring-damper, integrated at the internal step ``dt_s``.

The lines are those of the shipped design (:func:`MooringDesign.from_database`: the
MoorPy design of :mod:`platform_unit.build_db`, four studless chains at 45, 135, 225 and
315 deg from anchors at ``anchor_radius_m`` on the seabed to fairleads on the hull
``fairlead_depth_m`` below the water line). The platform is one MoorDyn *coupled body*
whose reference point is the c.o.g.: the unit's input is the 6-DOF pose and velocity of
the platform (``platform.<dof>``, ``platform.<dof>_rate``: displacements from the
still-water equilibrium about the c.o.g., angles in rad, the platform's output ports of
the same names), its outputs the lines' force and moment on the platform about the
c.o.g. (inertial axes) as their change from the still-water equilibrium, and the
fairlead tension of each line.

The input file is written to a private temporary directory that :meth:`MoorDynMooring.close`
removes. MoorDyn prints to the process's standard output at every step whatever its
verbosity; every library call runs with file descriptor 1 redirected (the start-up
messages to ``moordyn.log`` in the private directory, read back for error messages; the
per-step ``t = ...`` to the null device), and the caller's standard output is restored
after each call.

Physics only: no FMI, no orchestrator.
"""

from __future__ import annotations

import contextlib
import functools
import math
import os
import shutil
import sys
import tempfile
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np

from platform_unit.parameters import _check_bounds, param
from platform_unit.ports import MOTION_OUTPUTS, Port

#: Headings of the four lines (anchor direction from the hull axis) [deg].
LINE_HEADINGS_DEG: tuple[float, ...] = (45.0, 135.0, 225.0, 315.0)
#: Studless chain: volume-equivalent diameter per nominal diameter (MoorPy's chain
#: material; the hydrodynamic diameter of MoorDyn).
CHAIN_VOLUME_DIAMETER_RATIO = 1.8
#: Studless chain: axial drag coefficient on the nominal diameter, and the normal and
#: axial added-mass coefficients (MoorPy's chain material).
CHAIN_AXIAL_DRAG_NOMINAL = 1.15
CHAIN_ADDED_MASS = 1.0
CHAIN_AXIAL_ADDED_MASS = 0.5

_MISSING = (
    "the MoorDyn mooring needs the 'mooring' extra (pip install -e '.[mooring]'): "
    "no module named 'moordyn'"
)


def _moordyn() -> Any:
    """The ``moordyn`` module, imported on first use; ImportError in one line if missing."""
    try:
        import moordyn
    except ImportError:
        raise ImportError(_MISSING) from None
    return moordyn


def require_moordyn() -> Any:
    """The ``moordyn`` module (the ``mooring`` extra).

    Raises
    ------
    ImportError
        It is not installed; the message says which extra to install (one line).
    """
    return _moordyn()


@dataclass(frozen=True)
class MoorDynSettings:
    """Discretisation and solver options of the MoorDyn lines."""

    segments: int = param(
        8,
        "-",
        "segments per line (lumped-mass discretisation; 8 are within 0.4 % of the "
        "converged static force, 0.7 % of the surge stiffness, docs/platform.md)",
        min=2,
        max=200,
    )
    dt_s: float = param(
        0.0025,
        "s",
        "MoorDyn internal step (2nd-order Runge-Kutta); at most half the axial "
        "wave-crossing time of a segment (4.6 ms at 8 segments)",
        min=0,
        exclusive_min=True,
        max=0.05,
    )
    structural_damping_ratio: float = param(
        1.0,
        "-",
        "axial damping of the line segments as a fraction of critical (MoorDyn BA = "
        "-ratio); damps the numerical axial modes, not the platform",
        min=0,
        exclusive_min=True,
        max=2.0,
    )
    seabed_stiffness_pa_m: float = param(
        3.0e6, "Pa/m", "seabed contact stiffness per unit area (MoorDyn kBot)", min=0
    )
    seabed_damping_pa_s_m: float = param(
        3.0e5, "Pa s/m", "seabed contact damping per unit area (MoorDyn cBot)", min=0
    )
    ic_dynamic: bool = param(
        False,
        "-",
        "initial condition by dynamic relaxation (MoorDyn ICgenDynamic 1) instead of "
        "the stationary solver",
    )
    ic_threshold: float = param(
        1e-3,
        "-",
        "relative convergence of the fairlead tensions that ends the initial-condition "
        "solve (MoorDyn ICthresh)",
        min=0,
        exclusive_min=True,
    )
    ic_max_time_s: float = param(
        120.0,
        "s",
        "longest dynamic relaxation of the initial-condition solve (MoorDyn ICTmax)",
        min=0,
        exclusive_min=True,
    )

    def __post_init__(self) -> None:
        _check_bounds(self)


def segment_crossing_time(design: MooringDesign, segments: int) -> float:
    """Time an axial wave takes through one segment, (L / n) / sqrt(EA / m) [s].

    The highest axial mode of the lumped masses has the angular frequency 2 / crossing
    time, so MoorDyn's explicit integration needs a step below about half of it
    (measured: 8 segments at 5 ms, crossing time 9.3 ms, end in NaN once heave and pitch
    move the fairleads; 16 segments at 5 ms at once).
    """
    return (
        design.line_length_m
        / segments
        / math.sqrt(design.axial_stiffness_n / design.mass_per_length_kg_m)
    )


def check_settings(design: MooringDesign, settings: MoorDynSettings) -> None:
    """Check that the settings fit the design: the internal step at most half the axial
    wave-crossing time of a segment (:func:`segment_crossing_time`).

    Raises
    ------
    ValueError
        The step is above that limit (the message gives the limit).
    """
    limit = 0.5 * segment_crossing_time(design, settings.segments)
    if settings.dt_s > limit * (1 + 1e-9):
        raise ValueError(
            f"dt_s = {settings.dt_s:g} s: expected at most half the axial "
            f"wave-crossing time of a segment, {limit:.3g} s "
            f"(segments = {settings.segments})"
        )


@dataclass(frozen=True)
class MooringDesign:
    """The line design: geometry, line type and the environment (SI units).

    Positions are in the free-surface frame (z = 0 at the still water level, up); the
    fairleads are given relative to the c.o.g., the body's reference point.
    """

    water_depth_m: float
    anchor_radius_m: float
    fairlead_radius_m: float
    fairlead_depth_m: float
    cog_z_m: float
    line_length_m: float
    nominal_diameter_m: float
    mass_per_length_kg_m: float
    axial_stiffness_n: float
    transverse_drag_nominal: float
    headings_deg: tuple[float, ...] = LINE_HEADINGS_DEG
    rho_kg_m3: float = 1025.0
    g_m_s2: float = 9.81

    @classmethod
    def from_database(cls, db: Any) -> MooringDesign:
        """The design stored in a database's settings (``platform_unit.build_db``).

        Raises
        ------
        ValueError
            The database has no line design (an older or foreign database).
        """
        s = db.settings
        design = s.get("design", {})
        missing = [k for k in ("line_length_m", "line_mass_kg_m", "line_ea_n") if k not in design]
        if missing:
            raise ValueError(f"the database has no mooring line design (missing {missing})")
        cog = (s["height_m"] - s["draft_m"]) - s["cog_below_deck_m"]
        return cls(
            water_depth_m=float(s["water_depth_m"]),
            anchor_radius_m=float(s["anchor_radius_m"]),
            fairlead_radius_m=float(s["fairlead_radius_m"]),
            fairlead_depth_m=float(s["fairlead_depth_m"]),
            cog_z_m=float(cog),
            line_length_m=float(design["line_length_m"]),
            nominal_diameter_m=float(s["chain_diameter_mm"]) * 1e-3,
            mass_per_length_kg_m=float(design["line_mass_kg_m"]),
            axial_stiffness_n=float(design["line_ea_n"]),
            transverse_drag_nominal=float(s["chain_drag_coefficient"]),
            rho_kg_m3=float(s["rho_kg_m3"]),
            g_m_s2=float(s["g_m_s2"]),
        )

    @property
    def volume_diameter_m(self) -> float:
        """Volume-equivalent (hydrodynamic) diameter of the chain [m]."""
        return CHAIN_VOLUME_DIAMETER_RATIO * self.nominal_diameter_m

    @property
    def n_lines(self) -> int:
        return len(self.headings_deg)

    def anchors(self) -> np.ndarray:
        """Anchor positions (n_lines, 3) [m], on the seabed."""
        a = np.radians(self.headings_deg)
        r = self.anchor_radius_m
        return np.column_stack([r * np.cos(a), r * np.sin(a), np.full(a.size, -self.water_depth_m)])

    def fairleads(self) -> np.ndarray:
        """Fairlead positions relative to the c.o.g. (n_lines, 3) [m]."""
        a = np.radians(self.headings_deg)
        r = self.fairlead_radius_m
        dz = -self.fairlead_depth_m - self.cog_z_m
        return np.column_stack([r * np.cos(a), r * np.sin(a), np.full(a.size, dz)])

    def input_file(self, settings: MoorDynSettings) -> str:
        """The MoorDyn v2 input file of this design (text).

        Drag coefficients are given on the volume-equivalent diameter MoorDyn uses, so
        the force per length equals the nominal-diameter coefficient on the nominal one.
        """
        ratio = CHAIN_VOLUME_DIAMETER_RATIO
        cd = self.transverse_drag_nominal / ratio
        cd_ax = CHAIN_AXIAL_DRAG_NOMINAL / ratio
        out = [
            "MoorDyn v2 input: the spar's catenary chains (written by platform_unit)",
            "---------------------- LINE TYPES ----------------------",
            "TypeName Diam Mass/m EA BA/-zeta EI Cd Ca CdAx CaAx",
            "(name) (m) (kg/m) (N) (N-s/-) (N-m^2) (-) (-) (-) (-)",
            f"chain {self.volume_diameter_m:.9g} {self.mass_per_length_kg_m:.9g} "
            f"{self.axial_stiffness_n:.9g} {-settings.structural_damping_ratio:.9g} 0 "
            f"{cd:.9g} {CHAIN_ADDED_MASS:.9g} {cd_ax:.9g} {CHAIN_AXIAL_ADDED_MASS:.9g}",
            "---------------------- BODIES ----------------------",
            "ID Attachment X0 Y0 Z0 r0 p0 y0 Mass CG* I* Volume CdA* Ca*",
            "(#) (-) (m) (m) (m) (deg) (deg) (deg) (kg) (m) (kg-m^2) (m^3) (m^2) (-)",
            f"1 coupled 0 0 {self.cog_z_m:.9g} 0 0 0 0 0 0 0 0 0",
            "---------------------- POINTS ----------------------",
            "ID Attachment X Y Z Mass Volume CdA Ca",
            "(#) (-) (m) (m) (m) (kg) (m^3) (m^2) (-)",
        ]
        for i, (a, f) in enumerate(zip(self.anchors(), self.fairleads(), strict=True)):
            out.append(f"{2 * i + 1} Fixed {a[0]:.9g} {a[1]:.9g} {a[2]:.9g} 0 0 0 0")
            out.append(f"{2 * i + 2} Body1 {f[0]:.9g} {f[1]:.9g} {f[2]:.9g} 0 0 0 0")
        out += [
            "---------------------- LINES ----------------------",
            "ID LineType AttachA AttachB UnstrLen NumSegs LineOutputs",
            "(#) (name) (#) (#) (m) (-) (-)",
        ]
        for i in range(self.n_lines):
            out.append(
                f"{i + 1} chain {2 * i + 1} {2 * i + 2} {self.line_length_m:.12g} "
                f"{settings.segments} -"
            )
        out += [
            "---------------------- OPTIONS ----------------------",
            f"{settings.dt_s:.9g} dtM",
            f"{self.water_depth_m:.9g} WtrDpth",
            f"{self.rho_kg_m3:.9g} WtrDnsty",
            f"{self.g_m_s2:.9g} g",
            f"{settings.seabed_stiffness_pa_m:.9g} kBot",
            f"{settings.seabed_damping_pa_s_m:.9g} cBot",
            f"{int(settings.ic_dynamic)} ICgenDynamic",
            f"{settings.ic_threshold:.9g} ICthresh",
            f"{settings.ic_max_time_s:.9g} ICTmax",
            "0 writeLog",
            "---------------------- OUTPUTS ----------------------",
            # MoorDyn 2.7 scans past the last section for a line of dashes: without
            # one it reads beyond its list of lines (a crash that depends on the heap)
            "---------------------- END ----------------------",
        ]
        return "\n".join(out) + "\n"


# ---------------------------------------------------------------------- ports
#: Inputs: the platform's pose and velocity (the platform's output ports of the same name).
INPUTS: tuple[Port, ...] = MOTION_OUTPUTS
#: Force and moment of the lines on the platform about the c.o.g., from the equilibrium.
FORCE_OUTPUTS: tuple[Port, ...] = (
    Port(
        "mooring.force.x",
        "N",
        "mooring force on the platform x (MoorDyn, from equilibrium)",
        "mooring_force_x_N",
    ),
    Port("mooring.force.y", "N", "mooring force y", "mooring_force_y_N"),
    Port("mooring.force.z", "N", "mooring force z", "mooring_force_z_N"),
    Port(
        "mooring.moment.x",
        "N m",
        "mooring moment about the c.o.g. x (MoorDyn, from equilibrium)",
        "mooring_moment_x_N_m",
    ),
    Port("mooring.moment.y", "N m", "mooring moment y", "mooring_moment_y_N_m"),
    Port("mooring.moment.z", "N m", "mooring moment z", "mooring_moment_z_N_m"),
)


def tension_outputs(n_lines: int) -> tuple[Port, ...]:
    """The fairlead tension ports ``mooring.tension.<i>`` [N], i = 1..n_lines."""
    return tuple(
        Port(f"mooring.tension.{i}", "N", f"fairlead tension of line {i}", f"mooring_tension_{i}_N")
        for i in range(1, n_lines + 1)
    )


@functools.cache
def _libc() -> Any:
    """The C library of this process (for ``fflush``), loaded once."""
    import ctypes

    return ctypes.CDLL(None)


@contextlib.contextmanager
def _stdout_to(path: str) -> Iterator[None]:
    """Redirect file descriptor 1 to ``path`` (appending) around a library call.

    Python's and C's buffers are flushed before and after, so nothing written before
    the call lands in the file and nothing the library wrote reaches the caller's stdout.
    """
    sys.stdout.flush()
    libc = _libc()
    libc.fflush(None)
    saved = os.dup(1)
    target = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o600)
    try:
        os.dup2(target, 1)
        yield
    finally:
        libc.fflush(None)
        os.dup2(saved, 1)
        os.close(saved)
        os.close(target)


class MoorDynMooring:
    """The lines of a design in MoorDyn, stepped with the platform's motion.

    Call order: construct (writes the input file and creates the system), :meth:`start`
    (the initial-condition solve at the given pose), any number of :meth:`step`, then
    :meth:`close` (also a context manager).

    Parameters
    ----------
    design : MooringDesign
        The lines and the environment.
    settings : MoorDynSettings, optional
        Discretisation and solver options.
    """

    def __init__(self, design: MooringDesign, settings: MoorDynSettings | None = None):
        self.design = design
        self.settings = settings or MoorDynSettings()
        check_settings(design, self.settings)
        self.inputs = INPUTS
        self.outputs = (*FORCE_OUTPUTS, *tension_outputs(design.n_lines))
        #: ``(name, causality, unit)`` of every port.
        self.variables = tuple((p.name, "input", p.unit) for p in self.inputs) + tuple(
            (p.name, "output", p.unit) for p in self.outputs
        )
        self._md = _moordyn()
        self._dir = tempfile.mkdtemp(prefix="awe-moordyn-")
        self._log = os.path.join(self._dir, "moordyn.log")
        self._null = os.devnull
        self.path = os.path.join(self._dir, "lines.dat")
        with open(self.path, "w", encoding="utf-8") as f:
            f.write(design.input_file(self.settings))
        self._system: Any = None
        self._lines: list[Any] = []
        with _stdout_to(self._log):
            self._system = self._md.Create(self.path)
        if self._system is None:
            self.close()
            raise RuntimeError(f"MoorDyn could not read its input file: {self._last_log_line()}")
        self.time_s = 0.0
        #: Total force and moment of the lines on the body about the c.o.g. [N, N m].
        self.total_force = np.zeros(6)
        #: Total at the still-water equilibrium (nu = 0) [N, N m].
        self.equilibrium_force = np.zeros(6)
        #: Fairlead tension of each line [N].
        self.tensions = np.zeros(design.n_lines)
        self._started = False

    # ------------------------------------------------------------------ helpers
    def _last_log_line(self) -> str:
        try:
            with open(self._log, encoding="utf-8", errors="replace") as f:
                lines = [ln.strip() for ln in f if ln.strip()]
        except OSError:
            return "no log"
        return lines[-1] if lines else "no log"

    def body_state(self, pose: np.ndarray, velocity: np.ndarray) -> tuple[list, list]:
        """MoorDyn's coupled-body state from a pose and velocity about the equilibrium."""
        x = [float(v) for v in pose]
        x[2] += self.design.cog_z_m
        return x, [float(v) for v in velocity]

    def _read_tensions(self) -> None:
        for i, line in enumerate(self._lines):
            self.tensions[i] = self._md.GetLineFairTen(line)

    # ------------------------------------------------------------------ stepping
    def start(
        self, pose: np.ndarray | None = None, velocity: np.ndarray | None = None
    ) -> np.ndarray:
        """Solve the lines' initial condition at a pose; returns the force (6,) from equilibrium.

        The equilibrium force (at nu = 0) is solved by a second MoorDyn system first, so
        that the output is the change of the lines' force from the still-water state
        (the platform model's equilibrium already holds the lines' static load).

        Raises
        ------
        RuntimeError
            MoorDyn's initial-condition solve failed (the reason from its log).
        """
        if self._started:
            raise RuntimeError("the mooring unit was already started")
        pose = np.zeros(6) if pose is None else np.asarray(pose, dtype=float)
        velocity = np.zeros(6) if velocity is None else np.asarray(velocity, dtype=float)
        self.equilibrium_force = static_force(self.design, np.zeros(6), self.settings)
        x, v = self.body_state(pose, velocity)
        with _stdout_to(self._log):
            err = self._md.Init(self._system, x, v)
        if err != 0:
            raise RuntimeError(f"MoorDyn's initial-condition solve failed: {self._last_log_line()}")
        self._lines = [self._md.GetLine(self._system, i + 1) for i in range(self.design.n_lines)]
        self._started = True
        # forces of the initial state: one internal step with the body held
        self.total_force = self._step(x, [0.0] * 6, 0.0, self.settings.dt_s)
        self.time_s = 0.0
        return self.force

    def _step(self, x: list, v: list, t: float, h: float) -> np.ndarray:
        with _stdout_to(self._null):
            f = self._md.Step(self._system, x, v, t, h)
        out = np.asarray(f, dtype=float)
        if not np.all(np.isfinite(out)):
            raise RuntimeError(f"MoorDyn returned a non-finite force at t = {t:.6g} s")
        self._read_tensions()
        return out

    def step(self, t: float, h: float, pose: np.ndarray, velocity: np.ndarray) -> np.ndarray:
        """Advance the lines over [t, t + h]; returns the force (6,) from equilibrium.

        ``pose`` and ``velocity`` are the platform's state at t (MoorDyn moves the
        fairleads with them linearly over the step).
        """
        if not self._started:
            raise RuntimeError("start the mooring unit before stepping it")
        x, v = self.body_state(pose, velocity)
        self.total_force = self._step(x, v, t, h)
        self.time_s = t + h
        return self.force

    def get_state(self) -> tuple[bytes, float, np.ndarray, np.ndarray]:
        """A copy of the whole state: MoorDyn's serialised system and the last outputs."""
        if not self._started:
            raise RuntimeError("start the mooring unit before saving its state")
        with _stdout_to(self._null):
            data = self._md.Serialize(self._system)
        return bytes(data), self.time_s, self.total_force.copy(), self.tensions.copy()

    def set_state(self, state: tuple[bytes, float, np.ndarray, np.ndarray]) -> None:
        """Restore a state of :meth:`get_state` (of this unit)."""
        data, self.time_s, force, tensions = state
        with _stdout_to(self._null):
            self._md.Deserialize(self._system, data)
        self.total_force[:] = force
        self.tensions[:] = tensions

    @property
    def force(self) -> np.ndarray:
        """Force and moment (6,) on the platform about the c.o.g., from equilibrium [N, N m]."""
        return self.total_force - self.equilibrium_force

    def output_values(self) -> np.ndarray:
        """The output ports' values, in :attr:`outputs` order."""
        return np.concatenate([self.force, self.tensions])

    def close(self) -> None:
        """Close the MoorDyn system and remove the private directory (idempotent)."""
        if self._system is not None:
            with _stdout_to(self._null):
                self._md.Close(self._system)
            self._system = None
        shutil.rmtree(self._dir, ignore_errors=True)

    def __enter__(self) -> MoorDynMooring:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __del__(self) -> None:
        with contextlib.suppress(Exception):
            self.close()


def static_force(
    design: MooringDesign, pose: np.ndarray, settings: MoorDynSettings | None = None
) -> np.ndarray:
    """The lines' static force and moment (6,) on the body about the c.o.g. at a pose.

    MoorDyn's initial-condition solve (dynamic relaxation) with the body held at
    ``pose`` (displacements from the still-water equilibrium), in a system of its own.
    """
    unit = MoorDynMooring(design, settings)  # a system of its own, not started
    try:
        x, v = unit.body_state(np.asarray(pose, dtype=float), np.zeros(6))
        with _stdout_to(unit._log):
            err = unit._md.Init(unit._system, x, v)
        if err != 0:
            raise RuntimeError(f"MoorDyn's initial-condition solve failed: {unit._last_log_line()}")
        unit._lines = [unit._md.GetLine(unit._system, i + 1) for i in range(design.n_lines)]
        return unit._step(x, [0.0] * 6, 0.0, unit.settings.dt_s)
    finally:
        unit.close()


def rotation_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """R = R_z(yaw) R_y(pitch) R_x(roll) (body to inertial) [-]."""
    cr, sr, cp, sp, cy, sy = (f(a) for a in (roll, pitch, yaw) for f in (math.cos, math.sin))
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


def static_offset(
    line_force: Callable[[np.ndarray], np.ndarray],
    hydrostatic_stiffness: np.ndarray,
    stiffness_guess: np.ndarray,
    force_n: np.ndarray,
    exit_point_m: np.ndarray,
    *,
    start: np.ndarray | None = None,
    tol_m: float = 1e-4,
    max_iter: int = 40,
) -> np.ndarray:
    """Static pose (6,) of the platform under a steady force at the exit point.

    Solves line_force(q) + F_ext(q) - K_h q = 0 for the pose q (displacements from the
    still-water equilibrium about the c.o.g. [m, rad]): ``line_force`` the lines' force and
    moment (6,) from their equilibrium, K_h the linear hydrostatic stiffness (6, 6), and
    F_ext the force ``force_n`` (3,) [N] at the exit point ``exit_point_m`` (3,) [m, platform
    frame from the c.o.g.], which turns with the platform (its moment R(q) P x F). Broyden's
    method from ``start`` (default: the still-water pose) and the Jacobian guess
    -(K_h + ``stiffness_guess``, the lines' tangent stiffness there), with a backtracking
    line search; the lines' force is the only costly term.

    Raises
    ------
    RuntimeError
        No convergence in ``max_iter`` iterations.
    """
    f_ext = np.asarray(force_n, dtype=float)
    p_ok = np.asarray(exit_point_m, dtype=float)
    kh = np.asarray(hydrostatic_stiffness, dtype=float)

    def residual(q: np.ndarray) -> np.ndarray:
        lever = rotation_matrix(*q[3:]) @ p_ok
        return line_force(q) + np.concatenate([f_ext, np.cross(lever, f_ext)]) - kh @ q

    jac = -(kh + np.asarray(stiffness_guess, dtype=float))
    # a DOF without stiffness in the guess (yaw without a moment) stays at zero
    active = np.flatnonzero(np.abs(np.diag(jac)) > 0)
    jac = jac[np.ix_(active, active)]
    # scale of the residual in displacements (forces and moments made comparable)
    scale = np.linalg.inv(jac)
    q = np.zeros(6) if start is None else np.array(start, dtype=float)
    r = residual(q)[active]
    for _ in range(max_iter):
        dq = -np.linalg.solve(jac, r)
        # backtracking: the lines harden strongly, a full step can overshoot far
        lam = 1.0
        while True:
            trial = q.copy()
            trial[active] += lam * dq
            r_try = residual(trial)[active]
            if np.linalg.norm(scale @ r_try) < np.linalg.norm(scale @ r) or lam < 1.0 / 32:
                break
            lam *= 0.5
        step = lam * dq
        jac += np.outer(r_try - r - jac @ step, step) / (step @ step)
        q, r = trial, r_try
        if np.max(np.abs(step)) < tol_m:
            return q
    raise RuntimeError(f"no static equilibrium within {max_iter} iterations (last step {step})")


def surge_free_decay(
    design: MooringDesign,
    mass_kg: float,
    x0_m: float,
    duration_s: float,
    *,
    step_s: float = 0.05,
    settings: MoorDynSettings | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Surge free decay of a rigid mass on the MoorDyn lines, the other DOF held.

    Velocity Verlet at ``step_s``: the half-step velocity moves the fairleads over each
    step exactly from x_k to x_{k+1} (MoorDyn moves them linearly from the state given at
    the step's start), and the force at the step's end closes the velocity update.

    Returns
    -------
    t : ndarray (n,)
        Time [s].
    x : ndarray (n,)
        Surge [m].
    tensions : ndarray (n, n_lines)
        Fairlead tensions [N].
    """
    x, v = float(x0_m), 0.0
    n = round(duration_s / step_s)
    xs, tensions = np.empty(n + 1), np.empty((n + 1, design.n_lines))
    with MoorDynMooring(design, settings) as unit:
        f = unit.start(np.array([x, 0, 0, 0, 0, 0]))[0]
        xs[0], tensions[0] = x, unit.tensions
        pose, vel = np.zeros(6), np.zeros(6)
        for k in range(n):
            v_half = v + 0.5 * step_s * f / mass_kg
            pose[0], vel[0] = x, v_half
            f = unit.step(k * step_s, step_s, pose, vel)[0]
            x += step_s * v_half
            v = v_half + 0.5 * step_s * f / mass_kg
            xs[k + 1], tensions[k + 1] = x, unit.tensions
    return np.arange(n + 1) * step_s, xs, tensions


def upward_crossings(t: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Times [s] where x rises through zero (linear interpolation)."""
    i = np.flatnonzero((x[:-1] < 0) & (x[1:] >= 0))
    return t[i] - x[i] * (t[i + 1] - t[i]) / (x[i + 1] - x[i])


def surge_period(stiffness_n_m: float, mass_kg: float) -> float:
    """Undamped period 2 pi sqrt(m / k) of a one-DOF oscillator [s]."""
    return 2.0 * math.pi * math.sqrt(mass_kg / stiffness_n_m)


__all__ = [
    "FORCE_OUTPUTS",
    "INPUTS",
    "LINE_HEADINGS_DEG",
    "MoorDynMooring",
    "MoorDynSettings",
    "MooringDesign",
    "check_settings",
    "require_moordyn",
    "rotation_matrix",
    "segment_crossing_time",
    "static_force",
    "static_offset",
    "surge_free_decay",
    "surge_period",
    "tension_outputs",
    "upward_crossings",
]
