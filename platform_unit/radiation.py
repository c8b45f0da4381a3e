"""State-space realisation of the radiation memory (docs/model.md, radiation).

The radiation kernel K(t) = (2/pi) int_0^inf B(omega) cos(omega t) d omega has the
frequency response K(i omega) = B(omega) + i omega (A(omega) - A_inf). Each non-zero entry
(11, 22, 33, 44, 55, 15 = 51, 24 = 42 for the axisymmetric spar) is fitted in the
frequency domain by a rational function of order n with relative degree 1 and a zero at
s = 0,

    K_ij(s) = (b_1 s + ... + b_{n-1} s^{n-1}) / (s^n + a_{n-1} s^{n-1} + ... + a_0),

first by Sanathanan-Koerner iterations of a linear least-squares problem, then refined
by a nonlinear least-squares fit on A(omega) and B(omega) themselves (the quantities whose
R^2 is reported); unstable poles are reflected into the left half-plane. The realisation
is the block-diagonal collection of the entries' controllable canonical forms:

    x_r' = A_r x_r + B_r nu_dot,   F_rad,memory = -C_r x_r.

A time-domain Hankel-SVD (eigensystem realisation, ERA) of K(t) is kept as a
cross-check (:func:`era_realisation`). :meth:`RadiationModel.report` gives R^2 on A and B
per entry, the poles and a passivity check (the symmetric real part of the realised
K(i omega) must be positive semi-definite on a wide grid).
"""

from __future__ import annotations

import copy
import hashlib
import json
import logging
import math
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy.linalg import expm, logm
from scipy.optimize import least_squares

from platform_unit.database import DOF_NAMES, HydroDatabase

log = logging.getLogger(__name__)


@dataclass(frozen=True, eq=False)
class EntryFit:
    """One fitted kernel entry K_ij(s) = num(s) / den(s) and its realisation."""

    i: int
    j: int
    num: np.ndarray  # highest power first, length n (last coefficient 0: zero at s = 0)
    den: np.ndarray  # monic, length n + 1
    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    r2_a: float
    r2_b: float
    method: str

    @property
    def order(self) -> int:
        return self.a.shape[0]

    @property
    def poles(self) -> np.ndarray:
        return np.linalg.eigvals(self.a)

    def response(self, omega: np.ndarray) -> np.ndarray:
        """K_ij(i omega) of the realisation (complex, e^{+i omega t})."""
        s = 1j * np.asarray(omega, dtype=float)
        eye = np.eye(self.order)
        out = np.empty(s.size, dtype=complex)
        for k, sk in enumerate(s):
            out[k] = (self.c @ np.linalg.solve(sk * eye - self.a, self.b)).item()
        return out


def _r2(fit: np.ndarray, ref: np.ndarray) -> float:
    ss_res = float(np.sum((fit - ref) ** 2))
    ss_tot = float(np.sum((ref - ref.mean()) ** 2))
    return 1.0 - ss_res / ss_tot if ss_tot > 0 else (1.0 if ss_res == 0 else -np.inf)


def nonzero_entries(
    db: HydroDatabase, *, rtol: float = 1e-3, length_m: float = 10.0
) -> list[tuple[int, int]]:
    """Entries (i <= j) whose radiation data are not negligible (numerical noise).

    A DOF is active when its damping, made comparable across DOFs by dividing rotations
    by ``length_m``^2, exceeds ``rtol`` times the largest; an off-diagonal entry when both
    DOFs are active and its damping exceeds ``rtol`` times the geometric mean of theirs.
    """
    bmax = np.abs(db.radiation_damping).max(axis=0)
    scale = np.array([1.0, 1.0, 1.0, length_m**-2, length_m**-2, length_m**-2])
    diag = np.diag(bmax) * scale
    active = diag > rtol * diag.max()
    out = []
    for i in range(6):
        for j in range(i, 6):
            if not (active[i] and active[j]):
                continue
            if i == j or bmax[i, j] > rtol * np.sqrt(bmax[i, i] * bmax[j, j]):
                out.append((i, j))
    return out


def _realise(num: np.ndarray, den: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Controllable canonical form of num/den (relative degree >= 1), diagonally balanced."""
    from scipy.linalg import matrix_balance

    n = len(den) - 1
    a = np.zeros((n, n))
    a[0, :] = -np.asarray(den[1:]) / den[0]
    a[1:, :-1] = np.eye(n - 1)
    b = np.zeros((n, 1))
    b[0, 0] = 1.0
    c = np.zeros((1, n))
    c[0, n - len(num) :] = np.asarray(num) / den[0]
    _ab, t = matrix_balance(a, permute=False, separate=False)
    tinv = np.diag(1.0 / np.diag(t))
    return tinv @ a @ t, tinv @ b, c @ t


def _fit_rational(
    omega: np.ndarray,
    a_dev: np.ndarray,
    b: np.ndarray,
    a0_dev: float,
    order: int,
    *,
    passive: bool = False,
    bound: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Fit K(s) = N(s)/D(s) (see module docstring); returns (num, den) highest power first.

    With ``passive`` (diagonal entries), negative Re K(i omega) on a wide grid
    (1e-3 .. 1e3 rad/s) is penalised in the nonlinear refinement; with ``bound``
    (off-diagonal entries: sqrt(Re K_ii Re K_jj) on that grid) so is |Re K_ij| > bound,
    which keeps the 2x2 block positive semi-definite.
    """
    w_s = float(np.sqrt(omega[0] * omega[-1]))  # frequency scaling for conditioning
    x = omega / w_s
    k = b + 1j * omega * a_dev
    k_scale = float(np.max(np.abs(k)))
    kn = k / k_scale
    s = 1j * x
    n = order
    # --- Sanathanan-Koerner: N(s) - K D(s) = K s^n, linear in (b_1..b_{n-1}, a_0..a_{n-1})
    weight = np.ones_like(x)
    num_p = den_p = None
    for _ in range(30):
        cols = [s**p for p in range(1, n)] + [-kn * s**p for p in range(n)]
        mat = np.stack(cols, axis=1) * weight[:, None]
        rhs = kn * s**n * weight
        mat_r = np.vstack([mat.real, mat.imag])
        rhs_r = np.concatenate([rhs.real, rhs.imag])
        sol, *_ = np.linalg.lstsq(mat_r, rhs_r, rcond=None)
        num_p = np.concatenate([sol[: n - 1][::-1], [0.0]])  # b_{n-1}..b_1, 0
        den_p = np.concatenate([[1.0], sol[n - 1 :][::-1]])  # 1, a_{n-1}..a_0
        d = np.polyval(den_p, s)
        new_w = 1.0 / np.maximum(np.abs(d), 1e-12)
        if np.allclose(new_w, weight, rtol=1e-8):
            break
        weight = new_w
    assert num_p is not None and den_p is not None

    def stabilise(den: np.ndarray) -> np.ndarray:
        r = np.roots(den)
        r = np.where(r.real > 0, -r.real + 1j * r.imag, r)
        r = np.where(np.abs(r.real) < 1e-6 * np.abs(r), r - 1e-3 * np.abs(r), r)
        return np.real(np.poly(r))

    den_p = stabilise(den_p)
    a_scale = max(np.max(np.abs(a_dev)), 1e-300)
    b_scale = max(np.max(np.abs(b)), 1e-300)

    def model(p: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        num = np.concatenate([p[: n - 1], [0.0]])
        den = np.concatenate([[1.0], p[n - 1 :]])
        kk = np.polyval(num, s) / np.polyval(den, s) * k_scale
        a_fit = kk.imag / omega
        # omega -> 0: K(s)/s -> b_1/a_0 (scaled back to physical frequency)
        a0_fit = (num[-2] / den[-1]) * k_scale / w_s
        return kk.real, a_fit, a0_fit

    s_pen = 1j * PASSIVITY_GRID / w_s

    def resid(p: np.ndarray) -> np.ndarray:
        b_fit, a_fit, a0_fit = model(p)
        parts = [(b_fit - b) / b_scale, (a_fit - a_dev) / a_scale, [(a0_fit - a0_dev) / a_scale]]
        if passive:
            num = np.concatenate([p[: n - 1], [0.0]])
            den = np.concatenate([[1.0], p[n - 1 :]])
            re = (np.polyval(num, s_pen) / np.polyval(den, s_pen)).real * k_scale
            parts.append(1000.0 * np.minimum(re, 0.0) / b_scale)
        if bound is not None:
            num = np.concatenate([p[: n - 1], [0.0]])
            den = np.concatenate([[1.0], p[n - 1 :]])
            re = (np.polyval(num, s_pen) / np.polyval(den, s_pen)).real * k_scale
            parts.append(1000.0 * np.maximum(np.abs(re) - bound, 0.0) / b_scale)
        return np.concatenate(parts)

    p0 = np.concatenate([num_p[:-1], den_p[1:]])
    try:
        res = least_squares(
            resid,
            p0,
            method="lm",
            max_nfev=300 if bound is not None else 4000,
            xtol=1e-12,
            ftol=1e-12,
        )
        p = res.x
        den_try = np.concatenate([[1.0], p[n - 1 :]])
        if np.all(np.roots(den_try).real < 0) and np.sum(res.fun**2) <= np.sum(resid(p0) ** 2):
            p0 = p
    except (ValueError, np.linalg.LinAlgError):  # keep the linear fit
        pass
    num = np.concatenate([p0[: n - 1], [0.0]])
    den = np.concatenate([[1.0], p0[n - 1 :]])
    # back to physical frequency: s_phys = w_s s, coefficient of s^p scales by w_s^-p
    powers_n = np.arange(len(num) - 1, -1, -1)
    powers_d = np.arange(len(den) - 1, -1, -1)
    # N(s/w_s)/D(s/w_s) with D monic in s/w_s: multiply both by w_s^n to make D monic in s
    num_phys = num * k_scale * w_s ** (n - powers_n)
    den_phys = den * w_s ** (n - powers_d)
    return num_phys, den_phys


PASSIVITY_GRID = np.geomspace(1e-3, 1e3, 400)
_FIT_CACHE: dict[str, RadiationModel] = {}  # RadiationModel.cached, by data digest
_FIT_CACHE_SIZE = 8
#: Environment variable: the directory of the fits kept on disk between processes
#: (default ``$XDG_CACHE_HOME/offshore-awe-cosim/radiation``, else
#: ``~/.cache/offshore-awe-cosim/radiation``); ``none`` keeps none.
CACHE_DIR_ENV = "AWE_COSIM_CACHE_DIR"
_FIELDS = ("num", "den", "a", "b", "c")  # the array fields of an EntryFit


def _cache_dir() -> Path | None:
    """Where fitted realisations are kept between processes, or None (:data:`CACHE_DIR_ENV`)."""
    value = os.environ.get(CACHE_DIR_ENV)
    if value is not None:
        return None if value.strip().lower() in ("", "none") else Path(value) / "radiation"
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "offshore-awe-cosim" / "radiation"


def _code_digest() -> str:
    """This module's source and the numerical libraries' versions: a fit kept on disk is
    used only by the code (and the numpy and scipy) that made it."""
    import scipy

    h = hashlib.sha256(Path(__file__).read_bytes())
    h.update(f"{np.__version__}|{scipy.__version__}".encode())
    return h.hexdigest()[:16]


def _cache_path(key: str) -> Path | None:
    """The file of the fit with data digest ``key``, or None (no cache, or this module's
    source cannot be read, e.g. from a zip)."""
    folder = _cache_dir()
    if folder is None:
        return None
    try:
        return folder / f"{key[:32]}-{_code_digest()}.npz"
    except OSError:
        return None


def _save_fit(path: Path, model: RadiationModel) -> None:
    """Write ``model``'s realisation and entries as an npz (no pickle), atomically;
    silently nothing if the directory cannot be written."""
    arrays: dict[str, Any] = {"a_r": model.a_r, "b_r": model.b_r, "c_r": model.c_r}
    arrays["coupling"] = np.array(json.dumps(model.coupling_scale))
    for k, e in enumerate(model.entries):
        for name in _FIELDS:
            arrays[f"e{k}_{name}"] = getattr(e, name)
        arrays[f"e{k}_meta"] = np.array(json.dumps([e.i, e.j, e.r2_a, e.r2_b, e.method]))
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
        try:
            with os.fdopen(fd, "wb") as f:
                np.savez(f, **arrays)
            os.replace(tmp, path)
        except BaseException:
            os.unlink(tmp)
            raise
    except OSError as exc:
        log.debug("radiation fit not kept on disk (%s): %s", path, exc)


def _load_fit(path: Path, db: HydroDatabase, order: int, method: str) -> RadiationModel | None:
    """The model kept at ``path`` (see :func:`_save_fit`), or None if there is none or it
    cannot be read (then it is fitted again and rewritten)."""
    try:
        with np.load(path, allow_pickle=False) as z:
            model = RadiationModel.__new__(RadiationModel)
            model.db, model.order, model.method = db, order, method
            model.a_r, model.b_r, model.c_r = z["a_r"], z["b_r"], z["c_r"]
            model.coupling_scale = json.loads(str(z["coupling"]))
            model.entries = []
            k = 0
            while f"e{k}_meta" in z.files:
                i, j, r2_a, r2_b, how = json.loads(str(z[f"e{k}_meta"]))
                fields = {name: z[f"e{k}_{name}"] for name in _FIELDS}
                model.entries.append(EntryFit(i, j, r2_a=r2_a, r2_b=r2_b, method=how, **fields))
                k += 1
        n = model.a_r.shape[0]
        if model.b_r.shape != (n, 6) or model.c_r.shape != (6, n) or not model.entries:
            raise ValueError("inconsistent shapes")
        model.n_states = n
        return model
    except FileNotFoundError:
        return None
    except Exception as exc:  # a damaged or foreign file: fit again
        log.debug("radiation fit on disk not used (%s): %s", path, exc)
        return None


"""Frequencies [rad/s] on which the fits are kept passive."""


def fit_entry(
    db: HydroDatabase, i: int, j: int, order: int, bound: np.ndarray | None = None
) -> EntryFit:
    """Frequency-domain fit of K_ij with a stable, relative-degree-1 model (zero at s=0).

    ``bound`` (off-diagonal entries only): sqrt(Re K_ii Re K_jj) of the fitted diagonal
    entries on :data:`PASSIVITY_GRID`.
    """
    om = db.omega
    a_dev = db.added_mass[:, i, j] - db.added_mass_inf[i, j]
    b = db.radiation_damping[:, i, j]
    a0_dev = db.added_mass_zero[i, j] - db.added_mass_inf[i, j]
    num, den = _fit_rational(om, a_dev, b, a0_dev, order, passive=(i == j), bound=bound)
    a_m, b_m, c_m = _realise(num, den)
    fit = EntryFit(i, j, num, den, a_m, b_m, c_m, 0.0, 0.0, "fit")
    return _with_quality(fit, db)


def _with_quality(fit: EntryFit, db: HydroDatabase) -> EntryFit:
    i, j = fit.i, fit.j
    kk = fit.response(db.omega)
    r2_b = _r2(kk.real, db.radiation_damping[:, i, j])
    r2_a = _r2(kk.imag / db.omega + db.added_mass_inf[i, j], db.added_mass[:, i, j])
    return EntryFit(i, j, fit.num, fit.den, fit.a, fit.b, fit.c, r2_a, r2_b, fit.method)


def damping_tail_exponent(db: HydroDatabase, i: int, j: int) -> float:
    """Exponent p >= 1 of the tail B_ij(W) (W / omega)^p above the highest frequency W: a
    log-log fit of the top quarter of the stored range (surge, roll and pitch damping has
    not decayed at the top of the range)."""
    w = db.omega
    top_q = w >= w[0] + 0.75 * (w[-1] - w[0])
    bt = db.radiation_damping[top_q, i, j]
    if bt.size < 3 or not np.all(bt > 0):
        return 1.0
    return max(1.0, -float(np.polyfit(np.log(w[top_q]), np.log(bt), 1)[0]))


def damping_extended(db: HydroDatabase, i: int, j: int, omega: np.ndarray) -> np.ndarray:
    """B_ij on any frequency grid: 0 at omega = 0, monotone cubic (PCHIP) between the
    stored frequencies, the power-law tail of :func:`damping_tail_exponent` above."""
    from scipy.interpolate import PchipInterpolator

    om = np.asarray(omega, dtype=float)
    top = float(db.omega[-1])
    b_db = np.concatenate([[0.0], db.radiation_damping[:, i, j]])
    inside = PchipInterpolator(np.concatenate([[0.0], db.omega]), b_db)(np.minimum(om, top))
    p = damping_tail_exponent(db, i, j)
    return np.where(om <= top, inside, b_db[-1] * (top / np.maximum(om, top)) ** p)


def era_entry(
    db: HydroDatabase, i: int, j: int, order: int, *, dt: float = 0.2, n_samples: int = 300
) -> EntryFit:
    """Hankel-SVD (ERA) realisation of K_ij(t) computed from B_ij(omega) (cross-check),
    with B extended above the database by :func:`damping_extended` up to the Nyquist
    frequency of the samples."""
    om = np.linspace(0.0, math.pi / dt, 8001)
    bb = damping_extended(db, i, j, om)
    t = np.arange(n_samples) * dt
    kt = (2 / np.pi) * np.trapezoid(bb[None, :] * np.cos(np.outer(t, om)), om, axis=1)
    rows = n_samples // 2
    h0 = np.array([kt[r : r + rows] for r in range(rows)])
    h1 = np.array([kt[r + 1 : r + 1 + rows] for r in range(rows)])
    u, sv, vt = np.linalg.svd(h0)
    u, sv, vt = u[:, :order], sv[:order], vt[:order]
    sq = np.sqrt(sv)
    ad = (u / sq).T @ h1 @ (vt.T / sq)
    bd = (sq[:, None] * vt)[:, :1]
    cd = (u * sq)[:1, :]
    ac = np.real(logm(ad)) / dt
    if np.any(np.linalg.eigvals(ac).real >= 0):
        log.warning("ERA realisation of K_%d%d has unstable poles", i + 1, j + 1)
    fit = EntryFit(i, j, np.array([]), np.array([]), ac, bd, cd, 0.0, 0.0, "era")
    return _with_quality(fit, db)


class RadiationModel:
    """Block-diagonal state-space realisation of the 6x6 radiation kernel.

    Parameters
    ----------
    db : HydroDatabase
        Source of A(omega), B(omega), A_inf.
    order : int
        States per entry (about 4; above about 6 spurious poles appear).
    method : {"fit", "era"}
        Frequency-domain rational fit (default) or time-domain ERA.
    """

    def __init__(self, db: HydroDatabase, *, order: int = 4, method: str = "fit"):
        if method not in ("fit", "era"):
            raise ValueError(f"method must be 'fit' or 'era', got {method!r}")
        self.db = db
        self.order = order
        self.method = method
        self.entries: list[EntryFit] = []
        pairs = nonzero_entries(db)
        diag: dict[int, EntryFit] = {}
        for i, j in sorted(pairs, key=lambda ij: ij[0] != ij[1]):  # diagonal entries first
            if method == "era":
                e = era_entry(db, i, j, order)
            elif i == j:
                e = fit_entry(db, i, j, order)
            else:
                bound = np.sqrt(
                    np.maximum(diag[i].response(PASSIVITY_GRID).real, 0.0)
                    * np.maximum(diag[j].response(PASSIVITY_GRID).real, 0.0)
                )
                e = fit_entry(db, i, j, order, bound=bound)
            if i == j:
                diag[i] = e
            self.entries.append(e)
        self.entries.sort(key=lambda e: (e.i, e.j))
        self.coupling_scale: dict[str, float] = {}
        if method == "fit":
            self._clip_couplings()
        # one block per (i, j) and, for off-diagonal entries, one more for (j, i)
        blocks = []
        for e in self.entries:
            blocks.append((e.i, e.j, e))
            if e.i != e.j:
                blocks.append((e.j, e.i, e))
        n = sum(e.order for _, _, e in blocks)
        self.a_r = np.zeros((n, n))
        self.b_r = np.zeros((n, 6))
        self.c_r = np.zeros((6, n))
        k = 0
        for row, col, e in blocks:
            m = e.order
            self.a_r[k : k + m, k : k + m] = e.a
            self.b_r[k : k + m, col] = e.b[:, 0]
            self.c_r[row, k : k + m] = e.c[0]
            k += m
        self.n_states = n

    @classmethod
    def cached(cls, db: HydroDatabase, *, order: int = 4, method: str = "fit") -> RadiationModel:
        """The realisation for ``db``'s radiation data, fitted once.

        The fit (about a second) depends only on omega, A(omega), A(0), A_inf and
        B(omega), so models built again from the same data (sweeps, the FMU next to an
        in-process model, repeated runs) share it: the result is keyed by a digest of
        those arrays, the order and the method, kept in the process and on disk
        (:data:`CACHE_DIR_ENV`; the file's name also holds a digest of this module and
        the numpy and scipy versions, so other code fits again). The returned model
        refers to ``db``; its matrices are shared between the models and must not be
        modified.
        """
        digest = hashlib.sha256(f"{order}|{method}".encode())
        for name in ("omega", "added_mass", "added_mass_zero", "added_mass_inf"):
            digest.update(np.ascontiguousarray(getattr(db, name), dtype=float).tobytes())
        digest.update(np.ascontiguousarray(db.radiation_damping, dtype=float).tobytes())
        key = digest.hexdigest()
        model = _FIT_CACHE.get(key)
        if model is None:
            path = _cache_path(key)
            model = None if path is None else _load_fit(path, db, order, method)
            if model is None:
                model = cls(db, order=order, method=method)
                if path is not None:
                    _save_fit(path, model)
            if len(_FIT_CACHE) >= _FIT_CACHE_SIZE:
                _FIT_CACHE.pop(next(iter(_FIT_CACHE)))
            _FIT_CACHE[key] = model
        shared = copy.copy(model)
        shared.db = db
        return shared

    def _clip_couplings(self) -> None:
        """Passivity of coupled pairs: scale an off-diagonal fit so Re K_ii Re K_jj >= Re K_ij^2.

        A rigid body's damping matrix is nearly singular in surge-pitch, so a fit error of a
        fraction of a per cent in K_15 can make the 2x2 block indefinite; shrinking the
        coupling entry by the smallest factor that restores the inequality on the grid
        (1e-3 .. 1e3 rad/s) is the "clip" of docs/model.md. The factors are reported.
        """
        w = np.geomspace(1e-3, 1e3, 3000)
        diag = {e.i: e.response(w).real for e in self.entries if e.i == e.j}
        out = []
        for e in self.entries:
            if e.i == e.j:
                out.append(e)
                continue
            kij = e.response(w).real
            big = (
                (np.abs(kij) > 1e-2 * np.abs(kij).max())
                & (diag[e.i] > 1e-3 * diag[e.i].max())
                & (diag[e.j] > 1e-3 * diag[e.j].max())
            )
            prod = np.maximum(diag[e.i], 0.0) * np.maximum(diag[e.j], 0.0)
            ratio = np.sqrt(prod[big]) / np.abs(kij[big])
            alpha = float(min(1.0, ratio.min() * (1 - 1e-9))) if ratio.size else 1.0
            self.coupling_scale[f"{e.i + 1}{e.j + 1}"] = alpha
            if alpha < 1.0:
                log.debug("radiation K_%d%d scaled by %.6f for passivity", e.i + 1, e.j + 1, alpha)
                e = _with_quality(
                    EntryFit(
                        e.i, e.j, e.num * alpha, e.den, e.a, e.b, e.c * alpha, 0.0, 0.0, e.method
                    ),
                    self.db,
                )
            out.append(e)
        self.entries = out

    def kernel_response(self, omega: np.ndarray) -> np.ndarray:
        """Realised K(i omega), shape (nw, 6, 6)."""
        w = np.asarray(omega, dtype=float)
        out = np.zeros((w.size, 6, 6), dtype=complex)
        for e in self.entries:
            r = e.response(w)
            out[:, e.i, e.j] = r
            out[:, e.j, e.i] = r
        return out

    def impulse_response(self, t: np.ndarray) -> np.ndarray:
        """Realised K(t) (nt, 6, 6) [N s/m ...], via the matrix exponential."""
        out = np.zeros((len(t), 6, 6))
        for e in self.entries:
            vals = np.array([(e.c @ expm(e.a * tk) @ e.b).item() for tk in t])
            out[:, e.i, e.j] = vals
            out[:, e.j, e.i] = vals
        return out

    def passivity(self, omega: np.ndarray | None = None) -> dict[str, Any]:
        """Smallest eigenvalue of Re K(i omega) (symmetric part) over a wide grid.

        Returns ``min_eigenvalue`` (relative to the largest diagonal value of B),
        the frequency where it occurs and ``passive`` (min >= -1e-5 relative: a
        numerical zero, met where all damping is vanishingly small at low frequency).
        """
        w = np.geomspace(1e-3, 1e3, 3000) if omega is None else np.asarray(omega)
        kr = self.kernel_response(w).real
        kr = 0.5 * (kr + np.transpose(kr, (0, 2, 1)))
        active = sorted({e.i for e in self.entries} | {e.j for e in self.entries})
        sub = kr[:, active][:, :, active]
        eig = np.linalg.eigvalsh(sub).min(axis=1)
        scale = max(np.abs(self.db.radiation_damping).max(), 1e-300)
        k = int(np.argmin(eig))
        rel = float(eig[k] / scale)
        return {
            "min_eigenvalue_rel": rel,
            "at_omega_rad_s": float(w[k]),
            "passive": bool(rel >= -1e-5),
        }

    def report(self) -> dict[str, Any]:
        """Fit quality per entry: R^2 on A and B, poles, stability; plus passivity."""
        rows = []
        for e in self.entries:
            poles = e.poles
            rows.append(
                {
                    "entry": f"{e.i + 1}{e.j + 1}",
                    "dofs": f"{DOF_NAMES[e.i]}-{DOF_NAMES[e.j]}",
                    "order": e.order,
                    "r2_added_mass": e.r2_a,
                    "r2_damping": e.r2_b,
                    "stable": bool(np.all(poles.real < 0)),
                    "poles": [complex(p) for p in sorted(poles, key=lambda z: (abs(z), z.imag))],
                }
            )
        return {
            "method": self.method,
            "order": self.order,
            "states": self.n_states,
            "entries": rows,
            "passivity": self.passivity(),
            "coupling_scale": dict(self.coupling_scale),
        }


__all__ = ["EntryFit", "RadiationModel", "era_entry", "fit_entry", "nonzero_entries"]
