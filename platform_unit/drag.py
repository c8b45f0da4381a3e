"""Quadratic viscous drag on the spar (Morison drag term, strip theory).

Linear potential flow leaves out the damping a real spar gets from flow separation at
the hull and the keel edge. It is added as a generalised force about the c.o.g.:

* **hull** (surge, sway and their roll/pitch moments): ``drag_strips`` horizontal strips
  of height dz between the keel and the still water level, each at height z (from the
  c.o.g.) with the force dF = -0.5 rho C_D D dz |u_r| u_r on the horizontal relative
  velocity u_r = (v_x + omega_y z - u_w cos beta, v_y - omega_x z - u_w sin beta), and the
  moment z x dF;
* **keel** (heave and its roll/pitch moments): the keel disc (radius R) split into
  ``KEEL_RINGS`` x ``KEEL_SECTORS`` cells of area dA at (x, y), each with
  dF_z = -0.5 rho C_k dA |w_r| w_r on w_r = v_z + omega_x y - omega_y x - w_w.

u_w (horizontal, along the wave heading beta) and w_w (vertical) are the undisturbed
linear (Airy, deep-water) particle velocities of the realised wave record on the hull
axis: at each strip height and at the keel centre (the hull is small against the
wavelength: D/lambda < 0.12 for the periods above 3 s). Without ``drag_wave_kinematics``
they are zero (drag on the platform velocity alone, as a quadratic drag matrix).

The geometry (radius, draft, c.o.g.) comes from the database's build settings. The force
is evaluated by :func:`platform_unit.kernel.drag_force` from the state at the start of each
internal step and held over it (explicit); see ``docs/platform.md`` for the step-size
argument and the convergence test.
"""

from __future__ import annotations

import math

import numpy as np

from platform_unit.database import DatabaseError, HydroDatabase
from platform_unit.kernel import D_COS, D_DATA, D_NK, D_NS, D_SIN
from platform_unit.parameters import PlatformParameters
from platform_unit.waves import WaveRecord, particle_velocity_columns

#: Rings (midpoint rule in the radius, exact for the area) and sectors of the keel disc.
KEEL_RINGS, KEEL_SECTORS = 4, 16


def hull_geometry(db: HydroDatabase) -> dict[str, float]:
    """Radius, draft, freeboard, density and the heights (from the c.o.g.) of the keel and
    the still water level [m], from the database's build settings."""
    st = db.settings
    missing = [k for k in ("radius_m", "draft_m", "height_m", "cog_below_deck_m") if k not in st]
    if missing:
        raise DatabaseError(
            db.source,
            f"viscous drag needs the hull geometry in the build settings (missing {missing}); "
            "set platform.viscous_drag: false for this database",
        )
    draft = float(st["draft_m"])
    swl = float(st["cog_below_deck_m"]) - (float(st["height_m"]) - draft)  # SWL above c.o.g.
    return {
        "radius_m": float(st["radius_m"]),
        "draft_m": draft,
        "rho_kg_m3": float(st.get("rho_kg_m3", 1025.0)),
        "g_m_s2": float(st.get("g_m_s2", 9.81)),
        "freeboard_m": float(st["height_m"]) - draft,
        "swl_z_m": swl,
        "keel_z_m": swl - draft,
    }


def strip_heights(db: HydroDatabase, n: int) -> np.ndarray:
    """Heights of the strip midpoints above the c.o.g. [m], keel to still water level."""
    geo = hull_geometry(db)
    dz = geo["draft_m"] / n
    return geo["keel_z_m"] + (np.arange(n) + 0.5) * dz


def drag_array(params: PlatformParameters, db: HydroDatabase, heading_rad: float) -> np.ndarray:
    """The drag description of :func:`platform_unit.kernel.drag_force` (layout ``D_*``)."""
    geo = hull_geometry(db)
    ns, r, rho = int(params.drag_strips), geo["radius_m"], geo["rho_kg_m3"]
    dz = geo["draft_m"] / ns
    z = strip_heights(db, ns)
    c_strip = np.full(ns, 0.5 * rho * params.hull_drag_coefficient * 2 * r * dz)
    dr, dth = r / KEEL_RINGS, 2 * math.pi / KEEL_SECTORS
    rr = (np.arange(KEEL_RINGS) + 0.5) * dr
    th = (np.arange(KEEL_SECTORS) + 0.5) * dth
    rg, tg = np.meshgrid(rr, th, indexing="ij")
    px, py = (rg * np.cos(tg)).ravel(), (rg * np.sin(tg)).ravel()
    c_keel = 0.5 * rho * params.keel_drag_coefficient * (rg * dr * dth).ravel()
    nk = px.size
    out = np.zeros(D_DATA + 2 * ns + 3 * nk)
    out[D_NS], out[D_NK] = ns, nk
    out[D_COS], out[D_SIN] = math.cos(heading_rad), math.sin(heading_rad)
    out[D_DATA : D_DATA + ns] = z
    out[D_DATA + ns : D_DATA + 2 * ns] = c_strip
    k0 = D_DATA + 2 * ns
    out[k0 : k0 + nk], out[k0 + nk : k0 + 2 * nk], out[k0 + 2 * nk :] = px, py, c_keel
    return out


#: Storage type of the wave kinematics (the native platform FMU rounds the same way).
KINEMATICS_DTYPE = np.float32


def wave_kinematics(
    params: PlatformParameters, db: HydroDatabase, record: WaveRecord
) -> np.ndarray:
    """(N, n_s + 1): horizontal particle velocity along the heading at each strip and the
    vertical one at the keel [m/s], on the record's grid (zeros without
    ``drag_wave_kinematics``).

    Stored in single precision (:data:`KINEMATICS_DTYPE`): synthesised in double, rounded
    once (a relative 6e-8, far below the linear wave theory's own error); they are most of
    a long run's memory (n_s + 1 values at every internal step), and the drag force is
    evaluated from them in double."""
    ns = int(params.drag_strips)
    out = np.zeros((record.n_samples, ns + 1), dtype=KINEMATICS_DTYPE)
    if not params.drag_wave_kinematics:
        return out
    depth, vertical, g = kinematics_points(params, db)
    # u at the strips, w at the keel: only the columns kept are synthesised, one at a time
    return particle_velocity_columns(record, depth, vertical != 0.0, g=g, out=out)


def kinematics_points(
    params: PlatformParameters, db: HydroDatabase
) -> tuple[np.ndarray, np.ndarray, float]:
    """Where the drag's wave kinematics are taken: the heights below the still water level
    [m] of the strip midpoints and of the keel (n_s + 1), which of them is a vertical
    velocity (1.0: the keel; 0.0: a horizontal one) and the gravity [m/s^2]."""
    ns = int(params.drag_strips)
    geo = hull_geometry(db)
    depth = np.concatenate([strip_heights(db, ns), [geo["keel_z_m"]]]) - geo["swl_z_m"]
    vertical = (np.arange(ns + 1) == ns).astype(float)
    return depth, vertical, geo["g_m_s2"]


__all__ = [
    "KEEL_RINGS",
    "KEEL_SECTORS",
    "KINEMATICS_DTYPE",
    "drag_array",
    "hull_geometry",
    "kinematics_points",
    "wave_kinematics",
]
