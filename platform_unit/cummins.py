"""Cummins model of the moored spar with a stepping interface (docs/model.md, Cummins equation).

(M + A_inf + M_m) nu'' + C_r x_r + B_m nu' + (K_h + K_m) nu = F_exc(t) + F_t(t),
x_r' = A_r x_r + B_r nu',   F_t = [F; r_K x F].

The state s = [nu, nu', x_r] obeys the LTI system s' = A s + B u with u the generalised
force. It is discretised exactly on the internal step dt with the matrix exponential:
first-order hold on the wave excitation (known on the whole record in advance) and zero-
order hold on the tether force (an FMU holds its inputs over a step),

    s_{k+1} = Phi s_k + G_a f_k + G_b (f_{k+1} - f_k) + G_a T(r_K) F,

so the only approximation is the hold of the inputs. With ``viscous_drag`` (the default) the
quadratic drag of :mod:`platform_unit.drag` is added to the held force of every internal
step, evaluated from the state at its start (explicit; :func:`kernel.advance`, which steps
the internal steps one by one with or without drag); the linear part stays exact. Time is
integer bookkeeping: t = k dt from the step counter. ``get_state``/``set_state`` copy the
full internal state (for FMU rollback).

Call order: build, ``reset()`` (optional: the constructor resets), then ``step(h, F)``
repeatedly with h a multiple of the internal step.
"""

from __future__ import annotations

import dataclasses
import logging
import math
from typing import Any

import numpy as np
from scipy.linalg import expm

from platform_unit import kernel as _kernel
from platform_unit.database import HydroDatabase, load_database
from platform_unit.frf import exit_point_map
from platform_unit.parameters import PlatformParameters, WaveParameters
from platform_unit.radiation import RadiationModel
from platform_unit.waves import WaveRecord, realise

log = logging.getLogger(__name__)


class PlatformOutputs:
    """Outputs of the platform unit at the end of a step (inertial frame, SI).

    Computed lazily from a snapshot of the state (so that a step costs little when only
    some outputs are read).

    Attributes
    ----------
    time_s : float
        t = k dt [s].
    nu, nu_dot, nu_ddot : ndarray (6,)
        Displacement [m, rad], velocity [m/s, rad/s], acceleration [m/s^2, rad/s^2].
    exit_point : ndarray (3,)
        Tether exit point P_WK [m] (at rest P_OK).
    exit_velocity : ndarray (3,)
        Its velocity [m/s].
    wave_elevation : float
        Free-surface elevation at the origin [m].
    excitation : ndarray (6,)
        Wave excitation force and moment [N, N m].
    tether_force : ndarray (3,)
        The tether force held over the step [N].
    mooring_force : ndarray (3,)
        The mooring lines' force on the platform from the still-water equilibrium [N]:
        -(K_m nu + B_m nu')[0:3] (:attr:`CumminsModel.mooring_rows`; the equivalent line
        inertia M_m is not included, docs/model.md, mooring).
    """

    __slots__ = ("_j", "_model", "_u", "_x", "tether_force", "time_s")

    def __init__(
        self, model: CumminsModel, k: int, x: np.ndarray, u: np.ndarray, force: np.ndarray
    ):
        self._model = model
        self._x = x
        self._u = u
        self._j = k % model._n_rec
        self.time_s = k * model.dt
        self.tether_force = force

    @property
    def nu(self) -> np.ndarray:
        return self._x[0:6].copy()

    @property
    def nu_dot(self) -> np.ndarray:
        return self._x[6:12].copy()

    @property
    def nu_ddot(self) -> np.ndarray:
        m = self._model
        u = self._u + m.drag_force(self._x, self._j)
        return m._acc_rows @ self._x + m._minv @ (m.waves.excitation[self._j] + u)

    @property
    def exit_point(self) -> np.ndarray:
        return self._x[0:3] + self._model.lever(self._x)

    @property
    def exit_velocity(self) -> np.ndarray:
        m = self._model
        vel = self._x[6:9].copy()
        if m.params.exit_point_follows_rotation:
            w = self._x[9:12]
            p = m.p_ok
            vel += np.array(
                [w[1] * p[2] - w[2] * p[1], w[2] * p[0] - w[0] * p[2], w[0] * p[1] - w[1] * p[0]]
            )
        return vel

    @property
    def mooring_force(self) -> np.ndarray:
        out = np.empty(3)
        _kernel.mooring_force(self._x, self._model.mooring_rows.reshape(-1), out)
        return out

    @property
    def wave_elevation(self) -> float:
        return float(self._model.waves.elevation[self._j])

    @property
    def excitation(self) -> np.ndarray:
        return self._model.waves.excitation[self._j].copy()


class CumminsModel:
    """The platform unit: Cummins equation, exact discretisation, waves, exit point.

    Parameters
    ----------
    params : PlatformParameters
        Database, exit point, mooring overrides, radiation realisation, internal step.
    waves : WaveParameters
        Sea state (``enabled: false`` = still water) and the length of its record
        (:func:`platform_unit.waves.record_length`, the same for every run duration); a
        run longer than the record sees it repeat.
    db : HydroDatabase, optional
        Use this database instead of loading ``params.database``.
    """

    def __init__(
        self,
        params: PlatformParameters | None = None,
        waves: WaveParameters | None = None,
        *,
        db: HydroDatabase | None = None,
        external_mooring: bool = False,
    ):
        self.params = params or PlatformParameters()
        #: The lines are a unit of their own: K_m, B_m and M_m are left out and the
        #: lines' load comes in through :meth:`step` (``mooring_load``).
        self.external_mooring = bool(external_mooring)
        self.wave_params = waves or WaveParameters()
        base = db if db is not None else load_database(self.params.database)
        if self.params.mooring_set == "physical":
            base = physical_mooring(base)
        self.db = base.with_mooring(
            damping_diag=(
                None
                if self.params.mooring_damping is None
                else np.asarray(self.params.mooring_damping)
            ),
            mass_diag=(
                None if self.params.mooring_mass is None else np.asarray(self.params.mooring_mass)
            ),
        )
        if self.external_mooring:
            zero = np.zeros((6, 6))
            self.db = dataclasses.replace(
                self.db, mooring_stiffness=zero, mooring_damping=zero, mooring_mass=zero
            )
        self.dt = float(self.params.internal_step_s)
        self.radiation = RadiationModel.cached(
            self.db, order=self.params.radiation_order, method=self.params.radiation_method
        )
        self.p_ok = np.ascontiguousarray(self.params.exit_point_m, dtype=float)
        self._follows = bool(self.params.exit_point_follows_rotation)
        # work vector of the step kernel: force in, P_OK, exit state out
        self._ws = np.zeros(_kernel.WS_SIZE)
        self._ws[_kernel.WS_P_OK : _kernel.WS_P_OK + 3] = self.p_ok
        self._ws[_kernel.WS_EXTERNAL_ON] = float(self.external_mooring)
        #: Exit point [m] and its velocity [m/s] now (a view, updated in place by every step).
        self.exit_state = self._ws[_kernel.WS_EXIT : _kernel.WS_EXIT + 6]
        self._build_system()
        self.waves: WaveRecord = realise(self.wave_params, self.db, dt=self.dt)
        self._n_rec = self.waves.n_samples
        #: Quadratic drag: its description and the wave kinematics (None: linear model).
        self.drag: np.ndarray | None = None
        self.kinematics: np.ndarray | None = None
        if self.params.viscous_drag:
            from platform_unit import drag as _drag

            self.drag = _drag.drag_array(self.params, self.db, self.wave_params.heading_rad)
            self.kinematics = _drag.wave_kinematics(self.params, self.db, self.waves)
        self._drag = self.drag if self.drag is not None else np.zeros(_kernel.D_DATA)
        #: The drag reads the wave kinematics (else still water; None: no drag).
        self._with_kin = self.drag is not None and bool(self.params.drag_wave_kinematics)
        self._kin = self.kinematics if self._with_kin else np.zeros((1, 1))
        self._work = np.empty(self.n_states)
        self._fd = np.empty(6)
        self._warned_step = False
        self._n_cache: dict[float, int] = {}
        self.reset()

    # ------------------------------------------------------------------ set-up
    def _build_system(self) -> None:
        db, rad = self.db, self.radiation
        nr = rad.n_states
        n = 12 + nr
        m_tot = db.mass_matrix + db.added_mass_inf + db.mooring_mass
        minv = np.linalg.inv(m_tot)
        a = np.zeros((n, n))
        a[0:6, 6:12] = np.eye(6)
        a[6:12, 0:6] = -minv @ db.total_stiffness
        a[6:12, 6:12] = -minv @ db.mooring_damping
        a[6:12, 12:] = -minv @ rad.c_r
        a[12:, 6:12] = rad.b_r
        a[12:, 12:] = rad.a_r
        b = np.zeros((n, 6))
        b[6:12] = minv
        self.system_matrix = a
        self.input_matrix = b
        #: [K_m | B_m] rows 0..2 (3, 12): the mooring force on the platform from the
        #: equilibrium is -mooring_rows @ [nu, nu'] (M_m nu'' is not a force on the lines'
        #: fairleads: docs/model.md, mooring).
        self.mooring_rows = np.ascontiguousarray(
            np.hstack([db.mooring_stiffness[0:3], db.mooring_damping[0:3]])
        )
        self._minv = minv
        self._acc_rows = a[6:12]  # nu'' = acc_rows @ s + minv @ u
        # exact FOH/ZOH discretisation via one augmented matrix exponential
        aug = np.zeros((n + 12, n + 12))
        aug[:n, :n] = a * self.dt
        aug[:n, n : n + 6] = b * self.dt
        aug[n : n + 6, n + 6 :] = np.eye(6)
        e = expm(aug)
        self._phi = np.ascontiguousarray(e[:n, :n])
        self._g_a = np.ascontiguousarray(e[:n, n : n + 6])  # ZOH: int_0^dt e^{A tau} d tau B
        self._g_b = np.ascontiguousarray(e[:n, n + 6 :])  # FOH ramp part
        self._g0 = self._g_a - self._g_b
        #: [Phi | G_0 | G_b | G_a] (n, n + 18): the step matrix of :func:`kernel.advance`.
        self.step_matrix = np.ascontiguousarray(
            np.hstack([self._phi, self._g0, self._g_b, self._g_a])
        )
        #: Its transpose (n + 18, n), as the kernel takes it (column by column).
        self.step_matrix_t = np.ascontiguousarray(self.step_matrix.T)
        self._acc_rows = np.ascontiguousarray(a[6:12])
        self.n_states = n
        poles = np.linalg.eigvals(a)
        if self.external_mooring:
            # without the lines, surge, sway and yaw have no restoring: poles at 0
            if np.any(poles.real > 1e-9 * np.max(np.abs(poles))):
                log.warning("the platform system matrix has poles with Re > 0")
        elif np.any(poles.real >= 0):
            log.warning("the platform system matrix has poles with Re >= 0")

    # ------------------------------------------------------------------ interface
    def reset(self, nu0: np.ndarray | None = None, nu_dot0: np.ndarray | None = None) -> None:
        """Back to t = 0, at rest (or at the given displacement [m, rad] and velocity)."""
        self._k = 0
        self._x = np.zeros(self.n_states)
        if nu0 is not None:
            self._x[0:6] = np.asarray(nu0, dtype=float)
        if nu_dot0 is not None:
            self._x[6:12] = np.asarray(nu_dot0, dtype=float)
        self._force = (0.0, 0.0, 0.0)
        self._u = np.zeros(6)
        _kernel.write_exit_state(self._x, self._ws, self._follows)

    @property
    def time_s(self) -> float:
        """Current time t = k dt [s]."""
        return self._k * self.dt

    @property
    def state_vector(self) -> np.ndarray:
        """The state [nu, nu', x_r] now (a copy)."""
        return self._x.copy()

    @property
    def step_count(self) -> int:
        return self._k

    def lever(self, nu: np.ndarray | None = None) -> np.ndarray:
        """r_K: c.o.g. -> exit point, inertial [m] (linearised rotation if it follows)."""
        if not self.params.exit_point_follows_rotation:
            return self.p_ok
        x = self._x if nu is None else nu
        p = self.p_ok
        rx, ry, rz = x[3], x[4], x[5]
        return np.array(
            [
                p[0] + ry * p[2] - rz * p[1],
                p[1] + rz * p[0] - rx * p[2],
                p[2] + rx * p[1] - ry * p[0],
            ]
        )

    def generalised_tether_force(self, force: np.ndarray) -> np.ndarray:
        """[F; r_K x F] for the tether force F [N] at the exit point (current lever)."""
        r = self.lever()
        f = np.asarray(force, dtype=float)
        return np.array(
            [
                f[0],
                f[1],
                f[2],
                r[1] * f[2] - r[2] * f[1],
                r[2] * f[0] - r[0] * f[2],
                r[0] * f[1] - r[1] * f[0],
            ]
        )

    def step(self, h: float, tether_force: Any, mooring_load: Any = None) -> PlatformOutputs:
        """Advance by the caller step h [s] with the tether force held constant.

        Parameters
        ----------
        h : float
            Caller step [s], an integer multiple of the internal step (otherwise it is
            rounded to the nearest multiple, at least one, with a warning).
        tether_force : array-like (3,)
            Force on the platform at the exit point, inertial [N].
        mooring_load : array-like (6,), optional
            With ``external_mooring``: the lines' force and moment on the platform about
            the c.o.g. from the still-water equilibrium, held over the step [N, N m].
        """
        n = self.internal_steps(h)
        ws = self._ws
        ws[0], ws[1], ws[2] = tether_force
        if mooring_load is not None:
            if not self.external_mooring:
                raise ValueError("mooring_load needs a model built with external_mooring=True")
            ws[_kernel.WS_EXTERNAL : _kernel.WS_EXTERNAL + 6] = mooring_load
        k = self._k
        u = np.empty(6)
        x = np.empty(self.n_states)
        _kernel.advance(
            self.step_matrix_t.reshape(-1),
            self.waves.excitation.reshape(-1),
            self._kin.reshape(-1),
            self._kin.shape[1],
            k % self._n_rec,
            n,
            self._x,
            x,
            self._work,
            ws,
            self._follows,
            u,
            self._fd,
            self._drag,
            self.drag is not None,
            self._with_kin,
        )
        k += n
        self._x, self._k = x, k
        self._force = (ws[0], ws[1], ws[2])
        self._u = u
        return PlatformOutputs(self, k, x, u, self._force)

    def internal_steps(self, h: float) -> int:
        """Internal steps per caller step h [s] (a warning if h is not a multiple)."""
        n = self._n_cache.get(h)
        if n is None:
            ratio = h / self.dt
            n = round(ratio)
            if n < 1 or abs(ratio - n) > 1e-9 * max(1.0, ratio):
                n = max(1, n)
                log.warning(
                    "caller step %.6g s is not a multiple of the internal step %.6g s;"
                    " using %d internal steps",
                    h,
                    self.dt,
                    n,
                )
            self._n_cache[h] = n
        return n

    def drag_force(self, x: np.ndarray | None = None, k: int | None = None) -> np.ndarray:
        """The quadratic drag force [N, N m] at state ``x`` and internal step ``k`` (now)."""
        out = np.zeros(6)
        if self.drag is None:
            return out
        x = self._x if x is None else x
        j = (self._k if k is None else k) % self._n_rec
        _kernel.drag_force(
            x, self._kin.reshape(-1), self._kin.shape[1], j, self._with_kin, self.drag, out
        )
        return out

    def outputs(self) -> PlatformOutputs:
        """Outputs at the current time, with the last tether force."""
        return PlatformOutputs(self, self._k, self._x, self._u, self._force)

    # ------------------------------------------------------------------ state
    def get_state(self) -> dict[str, Any]:
        """A deep copy of the full internal state (for FMU rollback)."""
        return {
            "k": self._k,
            "x": self._x.copy(),
            "force": tuple(self._force),
            "u": self._u.copy(),
            "warned_step": self._warned_step,
        }

    def set_state(self, state: dict[str, Any]) -> None:
        """Restore a state returned by :meth:`get_state`."""
        x = np.asarray(state["x"], dtype=float)
        if x.shape != (self.n_states,):
            raise ValueError(f"state vector has shape {x.shape}, expected ({self.n_states},)")
        self._k = int(state["k"])
        self._x = x.copy()
        self._force = tuple(float(v) for v in state["force"])
        self._u = np.asarray(state["u"], dtype=float).copy()
        self._warned_step = bool(state["warned_step"])
        _kernel.write_exit_state(self._x, self._ws, self._follows)

    # ------------------------------------------------------------------ helpers
    def exit_point_force_map(self) -> np.ndarray:
        """T (6x3) at rest: generalised force per unit tether force at P_OK."""
        return exit_point_map(self.p_ok)

    def static_offset(self, force: np.ndarray) -> np.ndarray:
        """Static displacement nu [m, rad] under a constant tether force [N] (at rest lever)."""
        return np.linalg.solve(
            self.db.total_stiffness + 1e-12 * np.eye(6),
            exit_point_map(self.p_ok) @ np.asarray(force, dtype=float),
        )


def physical_mooring(db: HydroDatabase) -> HydroDatabase:
    """The database with the physical mooring inertia and damping of its build (the
    ``physical_mooring_mass_diag`` and ``physical_mooring_damping_diag`` of the design
    report) instead of the identified ones."""
    from platform_unit.database import DatabaseError

    design = db.settings.get("design", {})
    try:
        mass = np.asarray(design["physical_mooring_mass_diag"], dtype=float)
        damping = np.asarray(design["physical_mooring_damping_diag"], dtype=float)
    except KeyError:
        raise DatabaseError(
            db.source,
            "platform.mooring_set: physical needs the physical mooring values of the build "
            "(design report); this database has none",
        ) from None
    return db.with_mooring(damping_diag=damping, mass_diag=mass)


def natural_period_check(model: CumminsModel) -> float:
    """Shortest oscillation period of the system [s] (for choosing output rates)."""
    lam = np.linalg.eigvals(model.system_matrix)
    osc = lam[np.abs(lam.imag) > 1e-9]
    return float(2 * math.pi / np.abs(osc.imag).max()) if osc.size else math.inf


__all__ = ["CumminsModel", "PlatformOutputs", "natural_period_check", "physical_mooring"]
