"""Shared, cached objects of the platform tests (not a conftest: that file belongs to all)."""

from __future__ import annotations

from functools import lru_cache


@lru_cache(maxsize=1)
def default_db():
    """The committed default database."""
    from platform_unit.database import load_database

    return load_database()


@lru_cache(maxsize=4)
def still_model(follows: bool = True, dt: float = 0.05):
    """The linear platform (no viscous drag) in still water with the default database:
    the model whose frequency response and exact discretisation the tests check."""
    from platform_unit.cummins import CumminsModel
    from platform_unit.parameters import PlatformParameters, WaveParameters

    params = PlatformParameters(
        exit_point_follows_rotation=follows, internal_step_s=dt, viscous_drag=False
    )
    return CumminsModel(params, WaveParameters(enabled=False), db=default_db())
