"""Radiation realisation: fit quality, stability, passivity, structure, ERA cross-check."""

from __future__ import annotations

import numpy as np
import pytest
from platform_helpers import default_db

from platform_unit.radiation import RadiationModel, nonzero_entries


@pytest.fixture(scope="module")
def db():
    return default_db()


@pytest.fixture(scope="module")
def rad(db):
    return RadiationModel(db, order=4)


def test_entries_are_those_of_an_axisymmetric_body(db):
    # 11, 22, 33, 44, 55, 15 (=51), 24 (=42); yaw has no radiation for an axisymmetric hull
    assert set(nonzero_entries(db)) == {(0, 0), (1, 1), (2, 2), (3, 3), (4, 4), (0, 4), (1, 3)}


def test_fit_quality_r2_on_added_mass_and_damping(rad):
    for e in rad.report()["entries"]:
        assert e["r2_added_mass"] >= 0.99, e["entry"]
        assert e["r2_damping"] >= 0.99, e["entry"]
        assert e["stable"], e["entry"]


def test_stable_and_passive(rad):
    assert np.all(np.linalg.eigvals(rad.a_r).real < 0)
    p = rad.passivity()
    assert p["passive"], p


def test_zero_at_origin_and_relative_degree_one(rad):
    k_small = rad.kernel_response(np.array([1e-6]))[0]
    k_peak = np.abs(rad.kernel_response(np.linspace(0.1, 5, 200))).max()
    assert np.abs(k_small).max() < 1e-4 * k_peak
    # relative degree 1: K(i w) ~ c / (i w) at high frequency, so w |K| tends to a constant
    hi = rad.kernel_response(np.array([1e3, 1e4]))
    for e in rad.entries:
        a, b = 1e3 * abs(hi[0, e.i, e.j]), 1e4 * abs(hi[1, e.i, e.j])
        assert b == pytest.approx(a, rel=0.02), (e.i, e.j)


def test_impulse_response_matches_cosine_transform_of_damping(db, rad):
    # two independent computations of K(t): matrix exponential of the realisation and
    # K(t) = (2/pi) int B(w) cos(w t) dw from the BEM damping (densely interpolated, with
    # the power-law tail above the database's highest frequency)
    from platform_unit.radiation import damping_extended

    t = np.linspace(0.0, 30.0, 61)
    k_ss = rad.impulse_response(t)
    w = np.linspace(0.0, 10 * db.omega[-1], 20001)
    for i in range(5):
        b = damping_extended(db, i, i, w)
        k_ref = (2 / np.pi) * np.trapezoid(b[None, :] * np.cos(np.outer(t, w)), w, axis=1)
        err = np.sqrt(np.mean((k_ss[:, i, i] - k_ref) ** 2)) / np.abs(k_ref).max()
        assert err < 0.05, (i, err)


def test_era_cross_check_agrees_with_fit(db, rad):
    era = RadiationModel(db, order=4, method="era")
    w = np.linspace(0.1, 4.0, 300)
    kf = rad.kernel_response(w)
    ke = era.kernel_response(w)
    for i in range(5):
        scale = np.abs(kf[:, i, i]).max()
        assert np.abs(ke[:, i, i] - kf[:, i, i]).max() < 0.15 * scale, i


def test_order_is_a_parameter(db):
    r6 = RadiationModel(db, order=6)
    assert r6.n_states == 6 * 9
    with pytest.raises(ValueError, match="method"):
        RadiationModel(db, method="magic")


def test_cached_fit_is_shared_for_equal_data_and_redone_for_other_data(db, rad):
    import dataclasses

    a = RadiationModel.cached(db, order=4)
    b = RadiationModel.cached(dataclasses.replace(db), order=4)  # equal data, other object
    assert b.a_r is a.a_r and b.db is not a.db
    for name in ("a_r", "b_r", "c_r"):  # the same as a direct fit
        np.testing.assert_array_equal(getattr(a, name), getattr(rad, name))
    other = dataclasses.replace(db, radiation_damping=db.radiation_damping * 1.5)
    c = RadiationModel.cached(other, order=4)
    assert c.a_r is not a.a_r
    w = np.array([0.5, 1.0, 2.0])
    e_a = next(e for e in a.entries if (e.i, e.j) == (2, 2))
    e_c = next(e for e in c.entries if (e.i, e.j) == (2, 2))
    assert not np.allclose(e_a.response(w), e_c.response(w))
    assert RadiationModel.cached(db, order=3).n_states != a.n_states


def _same_model(a: RadiationModel, b: RadiationModel) -> bool:
    entries = all(
        (x.i, x.j, x.r2_a, x.r2_b, x.method) == (y.i, y.j, y.r2_a, y.r2_b, y.method)
        and all(np.array_equal(getattr(x, f), getattr(y, f)) for f in ("num", "den", "a", "b", "c"))
        for x, y in zip(a.entries, b.entries, strict=True)
    )
    return (
        entries
        and a.coupling_scale == b.coupling_scale
        and all(np.array_equal(getattr(a, m), getattr(b, m)) for m in ("a_r", "b_r", "c_r"))
    )


def test_fit_kept_on_disk_is_the_fit(tmp_path, monkeypatch, db):
    """RadiationModel.cached keeps its fit on disk: a later process (here: the in-process
    cache emptied) reads the same realisation, entries and clipping as a fresh fit; a
    damaged file is fitted again and replaced; ``none`` keeps nothing; a directory that
    cannot be made is no error."""
    from platform_unit import radiation

    fresh = RadiationModel(db)
    monkeypatch.setattr(radiation, "_FIT_CACHE", {})
    monkeypatch.setenv(radiation.CACHE_DIR_ENV, str(tmp_path / "cache"))
    first = RadiationModel.cached(db)
    files = list((tmp_path / "cache" / "radiation").glob("*.npz"))
    assert len(files) == 1 and _same_model(first, fresh)
    monkeypatch.setattr(radiation, "_FIT_CACHE", {})
    loaded = RadiationModel.cached(db)
    assert loaded is not first and _same_model(loaded, fresh) and loaded.db is db
    files[0].write_bytes(b"not an npz")  # damaged
    monkeypatch.setattr(radiation, "_FIT_CACHE", {})
    assert _same_model(RadiationModel.cached(db), fresh)
    assert radiation._load_fit(files[0], db, 4, "fit") is not None  # rewritten
    monkeypatch.setenv(radiation.CACHE_DIR_ENV, "none")
    monkeypatch.setattr(radiation, "_FIT_CACHE", {})
    assert radiation._cache_path("x") is None and _same_model(RadiationModel.cached(db), fresh)
    blocker = tmp_path / "file"
    blocker.write_text("a file where the cache directory would go")
    monkeypatch.setenv(radiation.CACHE_DIR_ENV, str(blocker))
    monkeypatch.setattr(radiation, "_FIT_CACHE", {})
    assert _same_model(RadiationModel.cached(db), fresh)
