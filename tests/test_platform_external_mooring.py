"""A platform whose mooring lines are a unit of their own (``external_mooring``).

The lines' K_m, B_m and M_m leave the Cummins model and their load comes in as six
inputs; without ``external_mooring`` (the default) nothing of this is there.
"""

from __future__ import annotations

import numpy as np
import pytest
from platform_helpers import default_db

from platform_unit.cummins import CumminsModel
from platform_unit.native import N_VALUES, NativePlatform
from platform_unit.parameters import PlatformParameters, WaveParameters
from platform_unit.ports import MOORING_LOAD_INPUTS


def _model(external: bool) -> CumminsModel:
    return CumminsModel(
        PlatformParameters(viscous_drag=False),
        WaveParameters(enabled=False),
        db=default_db(),
        external_mooring=external,
    )


@pytest.fixture(scope="module")
def external():
    return _model(True)


def test_the_lines_leave_the_model(external):
    assert not external.db.mooring_stiffness.any()
    assert not external.db.mooring_damping.any()
    assert not external.db.mooring_mass.any()
    assert not external.mooring_rows.any()  # the platform's own mooring output is 0


def test_a_mooring_load_is_a_generalised_force_on_the_dof(external):
    """A load equal to -K_m nu fed back each step moves the platform as the model with
    K_m (no line damping or inertia): the two agree to the step's hold error."""
    linear = CumminsModel(
        PlatformParameters(viscous_drag=False, mooring_damping=(0.0,) * 6, mooring_mass=(0.0,) * 6),
        WaveParameters(enabled=False),
        db=default_db(),
    )
    km = default_db().mooring_stiffness
    external.reset()
    pull = (2e4, 0.0, 0.0)
    a = b = None
    for _ in range(400):
        load = -km @ external.state_vector[0:6]
        a = external.step(0.05, pull, mooring_load=load)
        b = linear.step(0.05, pull)
    x_ext, x_lin = external.state_vector[0:6], linear.state_vector[0:6]
    assert a is not None and b is not None
    assert abs(x_lin[0]) > 0.3
    np.testing.assert_allclose(x_ext[[0, 4]], x_lin[[0, 4]], rtol=0.02)


def test_linear_model_refuses_a_mooring_load():
    with pytest.raises(ValueError, match="external_mooring"):
        _model(False).step(0.05, (0.0, 0.0, 0.0), mooring_load=np.zeros(6))


def test_load_inputs_are_ports_only_of_an_external_platform(external):
    names = [p.name for p in MOORING_LOAD_INPUTS]
    linear = NativePlatform(_model(False))
    assert not set(names) & {v[0] for v in linear.variables}
    with pytest.raises(KeyError):
        linear.value_reference(names[0])
    native = NativePlatform(external)
    refs = [native.value_reference(n) for n in names]
    assert refs == list(range(N_VALUES, N_VALUES + 6))  # after the outputs
    assert [v[1] for v in native.variables if v[0] in names] == ["input"] * 6
