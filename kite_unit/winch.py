"""The winch (ground station) on the platform deck, and its pumping-cycle controller.

A drum with the generator behind a gearbox, reduced to the drum surface: an effective
mass ``m_w = J / r^2`` (``J`` the drum's and the generator's inertia referred to the drum
shaft, ``r`` the drum radius) driven by the tether force ``F`` at the drum and held back
by the generator force ``F_g = tau_g / r`` and a viscous loss ``b v``::

    m_w dv/dt = F - F_g - b v,        dL/dt = v

(``v`` the reel speed, positive reeling out; ``L`` the unstretched tether length paid
out). The generator force is limited to ``|F_g| <= tau_max / r`` (the rated torque).

The controller runs the pumping cycle as a state machine (docs/model.md, winch):

* **reel-out** (phase 0) until ``L >= L_max``: speed control to ``v_out`` (or force
  control: ``F_g`` goes from its value at the end of the transition to ``F_set`` at the
  rate ``r_F`` and is held there; the reel speed follows the kite to where its force is
  ``F_set + b v``. A step of ``F_g`` would excite the drum-tether mode);
* **transition out -> in** (phase 1, ``T_tr``): the kite is depowered over the first half
  (depower 0 -> 1) at the reel-out speed, then the speed reference ramps to ``-v_in``;
* **reel-in** (phase 2) until ``L <= L_min``: speed control to ``-v_in``, kite depowered;
* **transition in -> out** (phase 3, ``T_tr``): the speed ramps to ``v_out`` over the first
  half, then the kite is powered again (depower 1 -> 0); then reel-out, one cycle more.

Speed control: ``F_g = F - b v - m_w K_v (v_ref - v)`` (the measured force fed forward),
so that without the limit the reel speed follows ``dv/dt = K_v (v_ref - v)``.

With ``pumping: false`` the reference holds the start length, ``K_L (L_0 - L)`` (a slow
loop; exactly 0 while nothing moves the drum). The wave-compensating option adds
``-g_c hp(v_e . e_t)`` to the reference: the exit point's velocity along the tether
(``e_t`` the tether direction at the exit point, from the tether force vector) above a
first-order corner frequency ``f_c`` (its slow part, the platform's drift and its
kite-driven surge, is left alone): the drum pays out what the platform's wave motion would
stretch, so the wave-frequency part of the stretch (and of the force) cancels.

Pure numerics: the kernel is compiled with numba (no FMI, no orchestrator).
"""

from __future__ import annotations

import math

import numpy as np

from kite_unit._jit import njit
from kite_unit.parameters import WinchParameters

# Packed constants (float64 array).
W_MASS, W_FRICTION, W_FG_MAX, W_KV = 0, 1, 2, 3
W_PUMPING, W_FORCE_CONTROL, W_V_OUT, W_F_SET, W_V_IN = 4, 5, 6, 7, 8
W_L_MIN, W_L_MAX, W_T_TR, W_GAIN, W_RADIUS = 9, 10, 11, 12, 13
W_CORNER, W_HOLD, W_L_REF, W_RATE = 14, 15, 16, 17
N_CONST = 18

# State (float64 array).
S_V, S_L, S_PHASE, S_T_PHASE, S_CYCLES, S_V_START, S_DEPOWER, S_V_REF, S_FG, S_SLOW = range(10)
N_STATE = 10

# Inputs: tether force magnitude, tether force vector (x, y, z), exit-point velocity.
N_WIN = 7
# Outputs (see kite_unit.ports.WINCH_OUTPUTS).
N_WOUT = 10

PHASE_REEL_OUT, PHASE_OUT_IN, PHASE_REEL_IN, PHASE_IN_OUT = 0.0, 1.0, 2.0, 3.0


def pack_constants(p: WinchParameters) -> np.ndarray:
    """The kernel's constants of ``p``."""
    c = np.zeros(N_CONST)
    c[W_MASS] = p.effective_mass_kg
    c[W_FRICTION] = p.friction_n_s_m
    c[W_FG_MAX] = p.max_generator_force_n
    c[W_KV] = p.speed_bandwidth_rad_s
    c[W_PUMPING] = 1.0 if p.pumping else 0.0
    c[W_FORCE_CONTROL] = 1.0 if p.reel_out_control == "force" else 0.0
    c[W_V_OUT] = p.reel_out_speed_m_s
    c[W_F_SET] = p.reel_out_force_n
    c[W_V_IN] = p.reel_in_speed_m_s
    c[W_L_MIN] = p.min_length_m
    c[W_L_MAX] = p.max_length_m
    c[W_T_TR] = p.transition_time_s
    c[W_GAIN] = p.compensation_gain
    c[W_RADIUS] = p.drum_radius_m
    c[W_CORNER] = 2.0 * math.pi * p.compensation_corner_hz
    c[W_HOLD] = p.length_hold_gain_1_s
    c[W_L_REF] = p.start_length_m()
    c[W_RATE] = p.force_rate_n_s
    return c


def initial_state(p: WinchParameters) -> np.ndarray:
    """Reel-out at the reel-out speed (pumping; with force control at the set force) or at
    rest, at the start length."""
    s = np.zeros(N_STATE)
    s[S_L] = p.start_length_m()
    s[S_V] = p.reel_out_speed_m_s if p.pumping else 0.0
    s[S_V_REF] = s[S_V]
    s[S_V_START] = s[S_V]
    if p.pumping and p.reel_out_control == "force":
        s[S_FG] = p.reel_out_force_n  # a steady reel-out at the set force
    return s


@njit(cache=True)
def _clip(v, lo, hi):
    return lo if v < lo else (hi if v > hi else v)


@njit(cache=True)
def schedule(s, c, dt):
    """Advance the cycle's state machine by ``dt`` [s]; set the reference and depower."""
    if c[W_PUMPING] < 0.5:
        s[S_V_REF] = c[W_HOLD] * (c[W_L_REF] - s[S_L])  # hold the length
        s[S_DEPOWER] = 0.0
        return
    phase = s[S_PHASE]
    half = 0.5 * c[W_T_TR]
    if phase == PHASE_REEL_OUT:
        if s[S_L] >= c[W_L_MAX]:
            s[S_PHASE], s[S_T_PHASE], s[S_V_START] = PHASE_OUT_IN, 0.0, s[S_V]
    elif phase == PHASE_OUT_IN:
        if s[S_T_PHASE] >= c[W_T_TR]:
            s[S_PHASE], s[S_T_PHASE] = PHASE_REEL_IN, 0.0
    elif phase == PHASE_REEL_IN:
        if s[S_L] <= c[W_L_MIN]:
            s[S_PHASE], s[S_T_PHASE], s[S_V_START] = PHASE_IN_OUT, 0.0, s[S_V]
    elif s[S_T_PHASE] >= c[W_T_TR]:
        s[S_PHASE], s[S_T_PHASE] = PHASE_REEL_OUT, 0.0
        s[S_CYCLES] += 1.0
    phase = s[S_PHASE]
    tau = s[S_T_PHASE]
    if phase == PHASE_REEL_OUT:
        s[S_V_REF], s[S_DEPOWER] = c[W_V_OUT], 0.0
    elif phase == PHASE_OUT_IN:
        s[S_DEPOWER] = _clip(tau / half, 0.0, 1.0)
        a = _clip((tau - half) / half, 0.0, 1.0)
        s[S_V_REF] = s[S_V_START] + a * (-c[W_V_IN] - s[S_V_START])
    elif phase == PHASE_REEL_IN:
        s[S_V_REF], s[S_DEPOWER] = -c[W_V_IN], 1.0
    else:
        a = _clip(tau / half, 0.0, 1.0)
        s[S_V_REF] = s[S_V_START] + a * (c[W_V_OUT] - s[S_V_START])
        s[S_DEPOWER] = 1.0 - _clip((tau - half) / half, 0.0, 1.0)
    s[S_T_PHASE] += dt


@njit(cache=True)
def advance(s, c, force, fx, fy, fz, evx, evy, evz, h, n):
    """Advance the winch by ``h`` [s] in ``n`` equal internal steps (force held)."""
    dt = h / n
    along = 0.0
    if force > 0.0:
        along = (evx * fx + evy * fy + evz * fz) / math.sqrt(fx * fx + fy * fy + fz * fz)
    m = c[W_MASS]
    for _ in range(n):
        schedule(s, c, dt)
        v = s[S_V]
        # the wave band of the exit point's motion along the tether: the velocity minus
        # its first-order low-pass (corner W_CORNER; 0 = the whole velocity)
        s[S_SLOW] += dt * c[W_CORNER] * (along - s[S_SLOW])
        v_ref = s[S_V_REF] - c[W_GAIN] * (along - s[S_SLOW])
        if c[W_FORCE_CONTROL] > 0.5 and c[W_PUMPING] > 0.5 and s[S_PHASE] == PHASE_REEL_OUT:
            # the set force, approached from the last generator force at a limited rate
            step = c[W_RATE] * dt
            fg = s[S_FG] + _clip(c[W_F_SET] - s[S_FG], -step, step)
        else:
            fg = force - c[W_FRICTION] * v - m * c[W_KV] * (v_ref - v)
        fg = _clip(fg, -c[W_FG_MAX], c[W_FG_MAX])
        # the linear friction implicitly (stable for any b), the forces explicitly
        v_new = (m * v + dt * (force - fg)) / (m + dt * c[W_FRICTION])
        s[S_L] += 0.5 * dt * (v + v_new)
        s[S_V] = v_new
        s[S_FG] = fg


@njit(cache=True)
def write_outputs(s, c, force, t, out):
    """Output row: reel speed, length, depower, phase, cycles, tether power, generator
    power and torque, reference speed, time."""
    out[0] = s[S_V]
    out[1] = s[S_L]
    out[2] = s[S_DEPOWER]
    out[3] = s[S_PHASE]
    out[4] = s[S_CYCLES]
    out[5] = force * s[S_V]
    out[6] = s[S_FG] * s[S_V]
    out[7] = s[S_FG] * c[W_RADIUS]
    out[8] = s[S_V_REF]
    out[9] = t


class WinchUnit:
    """The winch as a stepping object (the FMU's and the tests' interface).

    Parameters
    ----------
    params : WinchParameters
    """

    def __init__(self, params: WinchParameters | None = None):
        self.params = params or WinchParameters()
        self.constants = pack_constants(self.params)
        self.dt_s = self.params.internal_step_s
        self.state = initial_state(self.params)
        self.time_ns = 0
        self._out = np.zeros(N_WOUT)

    @property
    def time_s(self) -> float:
        """The unit's time [s] (kept in integer nanoseconds)."""
        return self.time_ns * 1e-9

    def reset(self, t0_s: float = 0.0) -> None:
        """The initial state at ``t0_s`` [s]."""
        self.state = initial_state(self.params)
        self.time_ns = round(t0_s * 1e9)

    def internal_steps(self, h: float) -> int:
        """Internal steps in a caller step of ``h`` [s] (at least one)."""
        if not h > 0.0:
            raise ValueError(f"step size must be positive, got {h} s")
        dt_ns = round(self.dt_s * 1e9)
        return max(1, (round(h * 1e9) + dt_ns // 2) // dt_ns)

    def step(self, h: float, inputs: np.ndarray) -> np.ndarray:
        """Advance by ``h`` [s] with the inputs (force, force x/y/z, exit velocity x/y/z)
        held; the output row at the step end (the unit's buffer)."""
        f = inputs
        h_ns = round(h * 1e9)  # the native unit's step, to the nanosecond
        n = self.internal_steps(h)
        advance(
            self.state,
            self.constants,
            f[0],
            f[1],
            f[2],
            f[3],
            f[4],
            f[5],
            f[6],
            h_ns * 1e-9,
            n,
        )
        self.time_ns += h_ns
        return self.outputs(f[0])

    def outputs(self, force: float) -> np.ndarray:
        """The output row for the tether force ``force`` [N] (a copy)."""
        write_outputs(self.state, self.constants, force, self.time_s, self._out)
        return self._out.copy()

    def get_state(self) -> tuple[np.ndarray, int]:
        """A copy of the state and the time [ns]."""
        return self.state.copy(), self.time_ns

    def set_state(self, state: tuple[np.ndarray, int]) -> None:
        """Restore a state of :meth:`get_state`."""
        self.state[:] = state[0]
        self.time_ns = int(state[1])


__all__ = [
    "N_STATE",
    "N_WIN",
    "N_WOUT",
    "WinchParameters",
    "WinchUnit",
    "advance",
    "initial_state",
    "pack_constants",
    "write_outputs",
]
